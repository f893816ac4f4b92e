# semvis: the two commands a new machine needs are `make demo` and `make test`.
# Everything they need (libtorch included) is installed by the project itself.

SHELL := /bin/bash
CARGO ?= $(shell command -v cargo 2>/dev/null || echo $(HOME)/.cargo/bin/cargo)
PYTHON ?= python3
LIBTORCH_STAMP := .libtorch/.complete-2.13.0
SEMVIS := target/release/semvis

.PHONY: all bootstrap build install test test-python wheel demo docs check clippy fmt bench bench-peers test-slurm test-memory validate fuzz clean

all: build

# CPU libtorch for tch, from PyPI, into .libtorch/ (idempotent).
bootstrap: $(LIBTORCH_STAMP)
$(LIBTORCH_STAMP): scripts/bootstrap-libtorch.sh
	PYTHON=$(PYTHON) bash scripts/bootstrap-libtorch.sh

# Two cargo invocations: `semvis` without libtorch (its dependency graph has no tch at all), and
# `semvis-models` with the `torch` feature (the one executable that trains).
build: bootstrap
	$(CARGO) build --release --bin semvis
	$(CARGO) build --release --features torch --bin semvis-models

# The two executables, the manual pages and the shell completions under PREFIX (default
# /usr/local; e.g. `make install PREFIX=$HOME/.local`). semvis-models finds libtorch where the
# build put it (.libtorch/ of this checkout).
PREFIX ?= /usr/local
install: build
	install -d $(PREFIX)/bin $(PREFIX)/share/man/man1 $(PREFIX)/share/bash-completion/completions \
		$(PREFIX)/share/zsh/site-functions $(PREFIX)/share/fish/vendor_completions.d
	install -m 755 target/release/semvis target/release/semvis-models $(PREFIX)/bin/
	$(SEMVIS) man --out $(PREFIX)/share/man/man1 > /dev/null
	$(SEMVIS) completions bash > $(PREFIX)/share/bash-completion/completions/semvis
	$(SEMVIS) completions zsh > $(PREFIX)/share/zsh/site-functions/_semvis
	$(SEMVIS) completions fish > $(PREFIX)/share/fish/vendor_completions.d/semvis.fish

test: build
	$(CARGO) test --workspace --release
	@# The network's training tests (libtorch), in their own invocation so that the workspace's
	@# binaries above are built, as shipped, without libtorch.
	$(CARGO) test --release -p semvis-models --features torch
	@# The batch report in a real browser (headless Chromium, installed with apt-get when missing).
	$(CARGO) build --release --bin semvis
	bash scripts/test-report-browser.sh target/release/semvis
	@# Hostile file names in the report, in the same Chromium over the DevTools protocol.
	SEMVIS_CHROMIUM=$$(command -v chromium) $(CARGO) test --release --test cli browser:: -- --ignored
	$(MAKE) test-python

# The Python package (python/, PyO3 + maturin) in its own virtual environment under target/: the
# README's pip command, then its pytest suite (each function against the CLI on the same inputs)
# and the worked example. maturin runs cargo, so cargo's folder goes on PATH.
# The package is the wheel of `make wheel`, installed into a fresh venv with no cargo on PATH (as
# a user without Rust installs it); the tests then put cargo's folder back for the CLI they compare with.
PYVENV := target/pyvenv
test-python: build wheel
	rm -rf $(PYVENV) && $(PYTHON) -m venv $(PYVENV)
	env PATH=/usr/local/bin:/usr/bin:/bin $(PYVENV)/bin/pip install -q $(WHEEL_DIR)/semvis-*-abi3-*.whl pytest networkx matplotlib
	$(PYVENV)/bin/python -m pytest -q python/tests

# One abi3 wheel of the Python package (CPython >= 3.9, every version), built by maturin from its
# own venv into target/wheels/: `pip install target/wheels/semvis-*.whl` needs no Rust.
WHEEL_DIR := target/wheels
BUILDVENV := target/buildvenv
wheel:
	test -x $(BUILDVENV)/bin/maturin || ($(PYTHON) -m venv $(BUILDVENV) && $(BUILDVENV)/bin/pip install -q "maturin>=1.8,<2")
	rm -f $(WHEEL_DIR)/semvis-*.whl
	PATH="$(dir $(CARGO)):$$PATH" $(BUILDVENV)/bin/maturin build --release --strip -m python/Cargo.toml --out $(WHEEL_DIR)

# The main job: synthetic micrographs with databars -> `semvis analyze` with figures; models
# trained on the article's Table 3, their predictions; and predictions from the images' features.
DEMO := target/demo
FEATURES3 := x1_temperature_c,x2_speed_mm_s,x3_complexity_2d,x4_complexity_3d,x5_density_3d_vn,x6_carbides
demo: build
	rm -rf $(DEMO) && mkdir -p $(DEMO)
	@# A small lab's carbide micrographs with a known answer: 8 specimens x 3 fields, FEI and
	@# Zeiss databars and metadata, noise, a mild gradient and vignetting; specimens.csv with the truth.
	$(SEMVIS) synth $(DEMO) --demo-lab > /dev/null
	@# One analysis: the article's features and the carbide recipe (data/demo/protocol.toml).
	$(SEMVIS) analyze $(DEMO)/micrographs --out $(DEMO)/analysis --options data/demo/protocol.toml --figures
	@# The article's models (Table 3) and their predictions for the demo specimens, flagged where
	@# they extrapolate.
	$(SEMVIS) train --csv data/table3.csv --target y_carbide_content --features $(FEATURES3) \
		--out $(DEMO)/model_table3 --figure $(DEMO)/measured_vs_predicted_table3.png > /dev/null
	$(SEMVIS) predict --model $(DEMO)/model_table3 --csv $(DEMO)/specimens.csv \
		--features $(DEMO)/analysis/features.csv --out $(DEMO)/predictions_table3_model.csv
	@# Calibrated on the lab's own specimens: their measured area fraction and process parameters.
	$(SEMVIS) join --specimens $(DEMO)/specimens.csv --features $(DEMO)/analysis/features.csv \
		--columns area_fraction --out $(DEMO)/joined.csv
	$(SEMVIS) train --csv $(DEMO)/joined.csv --target true_carbide_pct \
		--features x1_temperature_c,x2_speed_mm_s,area_fraction --out $(DEMO)/model_lab \
		--figure $(DEMO)/measured_vs_predicted_lab.png
	$(SEMVIS) report $(DEMO)/analysis --model $(DEMO)/model_lab --specimens $(DEMO)/joined.csv \
		--measured true_carbide_pct
	@echo
	@echo "semvis demo outputs, in $(DEMO)/:"
	@echo "  micrographs/                  24 synthetic carbide micrographs (8 specimens x 3 fields), FEI and Zeiss"
	@echo "  specimens.csv, truth.csv      process parameters and true carbide content; per-field truth"
	@echo "  analysis/features.csv         one row per micrograph (specimen, x3, x4, x5, area_fraction, ...)"
	@echo "  analysis/specimens.csv        per specimen: mean area fraction, E562 point count and 95 % CI, particles"
	@echo "  analysis/*.phase.png          each micrograph with the counted particles outlined"
	@echo "  predictions_table3_model.csv  the article's models on the demo specimens, with domain flags"
	@echo "  model_lab/, joined.csv        models calibrated on the demo specimens (nested LOO in their output)"
	@echo "  analysis/report.html          the batch on one self-contained page (open it in a browser)"
	@echo
	@echo "Measured (analysis/specimens.csv) against the truth (specimens.csv), carbide area %:"
	@paste -d, <(cut -d, -f1,5 $(DEMO)/specimens.csv) <(cut -d, -f3 $(DEMO)/analysis/specimens.csv) | \
		awk -F, 'NR == 1 { print "specimen  true  measured"; next } { printf "%-8s %5.2f %8.2f\n", $$1, $$2, 100 * $$3 }'

# The picture of README.md from the demo: the report's first screen (headless Chromium), into
# docs/report-summary.png.
docs: demo
	bash scripts/docs-screenshots.sh $(DEMO)/analysis/report.html docs

check: bootstrap
	$(CARGO) fmt --all -- --check
	$(MAKE) clippy
	$(MAKE) test

clippy: bootstrap
	$(CARGO) clippy --workspace --all-targets --release -- -D warnings
	$(CARGO) clippy --workspace --all-targets --release --features torch -- -D warnings

fmt:
	$(CARGO) fmt --all

# Criterion benchmarks: each stage's in crates/<stage>/benches/, the whole pipeline's in benches/.
bench: bootstrap
	$(CARGO) bench --workspace
	$(CARGO) bench -p semvis-models --features torch

# Side-by-side benchmarks against peer tools: its own venv, seeded inputs, RESULTS.md.
# PEERS_ARGS=--quick for a smoke test.
PEERS_VENV := benches/peers/.venv
bench-peers: build
	$(CARGO) build --release --example peers
	$(CARGO) build --release --features torch --example peers_models
	test -x $(PEERS_VENV)/bin/python || $(PYTHON) -m venv $(PEERS_VENV)
	$(PEERS_VENV)/bin/pip install -q -r benches/peers/requirements.txt
	$(PEERS_VENV)/bin/python benches/peers/run.py $(PEERS_ARGS)

# A real single-node Slurm cluster (installed with apt-get when missing) runs a 4-task array and
# its merge on data/micrographs; the merged tables must equal one process's byte for byte.
test-slurm: bootstrap
	$(CARGO) build --release --bin semvis
	bash scripts/slurm/test-cluster.sh target/release/semvis

# The ground-truth study: 40 synthetic specimens x 3 micrographs of known carbide content through
# analyze, the join and train (LOO), and the carbide artefact study (11 micrographs with SEM
# artefacts: semvis's recipes and the scikit-image pipelines of benches/peers/carbide.py, in the
# peers' venv); rewrites docs/validation.md and its figures (about 6 minutes on 2 cores).
ARTEFACTS := target/validation/artefacts
validate: build
	test -x $(PEERS_VENV)/bin/python || $(PYTHON) -m venv $(PEERS_VENV)
	$(PEERS_VENV)/bin/pip install -q -r benches/peers/requirements.txt
	$(SEMVIS) synth $(ARTEFACTS) --artefact-set
	$(PEERS_VENV)/bin/python benches/peers/carbide.py $(ARTEFACTS) --out $(ARTEFACTS)/peers.json
	$(SEMVIS) validate --out target/validation --doc docs/validation.md --artefacts $(ARTEFACTS) \
		--artefact-peers $(ARTEFACTS)/peers.json

# Ten 8192 x 8192 16-bit micrographs through analyze --jobs 2: the peak resident memory must stay
# below 4 GiB (a few minutes and 134 MB of disk; the test is #[ignore]d in make test).
test-memory: bootstrap
	$(CARGO) test --release --test cli -- --ignored ten_8192_square --nocapture

# Fuzzing of the readers of hostile input (fuzz/, cargo-fuzz on the nightly toolchain, both
# installed when missing): each target for FUZZ_SECONDS (default 60) with -rss_limit_mb=2048 and
# -timeout=5; prints the executions per target, fails on a crash, hang or OOM. Builds in
# fuzz/target only. `FUZZ_SECONDS=600 make fuzz` for a longer run.
FUZZ_SECONDS ?= 60
fuzz:
	CARGO=$(CARGO) FUZZ_SECONDS=$(FUZZ_SECONDS) bash scripts/fuzz.sh

clean:
	$(CARGO) clean
