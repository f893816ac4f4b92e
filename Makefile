# semvis: the two commands a new machine needs are `make demo` and `make test`.
# Everything they need (libtorch included) is installed by the project itself.

SHELL := /bin/bash
CARGO ?= $(shell command -v cargo 2>/dev/null || echo $(HOME)/.cargo/bin/cargo)
PYTHON ?= python3
LIBTORCH_STAMP := .libtorch/.complete-2.13.0
SEMVIS := target/release/semvis

.PHONY: all bootstrap build test demo check clippy fmt bench clean

all: build

# CPU libtorch for tch, from PyPI, into .libtorch/ (idempotent).
bootstrap: $(LIBTORCH_STAMP)
$(LIBTORCH_STAMP): scripts/bootstrap-libtorch.sh
	PYTHON=$(PYTHON) bash scripts/bootstrap-libtorch.sh

build: bootstrap
	$(CARGO) build --release --bin semvis

test: bootstrap
	$(CARGO) test --workspace --release

# The main job on the shipped data.
demo: build
	$(SEMVIS) summary data/table3.csv

check: bootstrap
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --release -- -D warnings
	$(CARGO) test --workspace --release

clippy: bootstrap
	$(CARGO) clippy --workspace --all-targets --release -- -D warnings

fmt:
	$(CARGO) fmt --all

bench: bootstrap
	$(CARGO) bench --workspace

clean:
	$(CARGO) clean
