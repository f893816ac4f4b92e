"""The Python package against the command line on the same inputs (the CLI's JSON is the
independent record: same library, other front end), plus dtypes, shapes, zero-copy input,
exceptions, and the extension's shared library without libtorch.

Run by `make test` (a virtual environment under target/); needs target/release/semvis and
target/release/semvis-models (built by `make build`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import semvis

ROOT = Path(__file__).resolve().parents[2]
SEMVIS = ROOT / "target" / "release" / "semvis"
MICROGRAPHS = ROOT / "data" / "micrographs"
SHIPPED = sorted(p for p in MICROGRAPHS.iterdir() if p.suffix in (".tif", ".png"))


def sem_dir() -> Path | None:
    d = Path(os.environ.get("SEMVIS_SEM_DIR", ROOT.parent / "shared" / "data" / "sem"))
    return d if d.is_dir() else None


def shared_files() -> list[Path]:
    d = sem_dir()
    return sorted(d.glob("*.tif")) if d else []


def cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    if not SEMVIS.exists():
        pytest.fail(f"{SEMVIS} is missing: run `make build` first")
    out = subprocess.run([str(SEMVIS), *args], capture_output=True, text=True)
    if check and out.returncode != 0:
        raise AssertionError(f"semvis {' '.join(args)}: {out.stderr}")
    return out


def cli_json(*args: str) -> dict:
    return json.loads(cli(*args).stdout)


def readable(paths: list[Path]) -> list[Path]:
    """The files the CLI reads without an error (some shared files are blank or broken)."""
    return [p for p in paths if cli("heightfield", str(p), "--json", check=False).returncode == 0]


# --- reading -------------------------------------------------------------------------------


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_read_micrograph_equals_heightfield_json(path, tmp_path):
    m = semvis.read_micrograph(path)
    npy = tmp_path / "h.npy"
    ref = cli_json("heightfield", str(path), "--json", "--save-npy", str(npy))
    assert m.heights.dtype == np.float32 and m.heights.ndim == 2
    assert m.heights.shape == (ref["height"], ref["width"])
    np.testing.assert_array_equal(m.heights, np.load(npy))
    assert m.pixel_size_m == ref["pixel_size_m"]
    assert m.instrument == ref["instrument"]
    assert m.crop["method"] == ref["crop"]["method"]
    assert list(m.crop["xywh"]) == ref["crop_xywh"]
    assert m.calibration["source"] == ref["calibration_source"]
    for key, value in m.metadata.items():
        if key in ref and key != "file":
            assert value == ref[key], key


def test_read_micrograph_of_the_shared_real_files(tmp_path):
    files = readable(shared_files())
    if not files:
        pytest.skip("no shared SEM files (SEMVIS_SEM_DIR or ../shared/data/sem)")
    for path in files:
        m = semvis.read_micrograph(path)
        ref = cli_json("heightfield", str(path), "--json")
        assert m.heights.shape == (ref["height"], ref["width"]), path
        assert m.pixel_size_m == ref["pixel_size_m"], path
        assert m.metadata["warnings"] == ref["warnings"], path


def test_read_errors_are_oserror_and_valueerror_with_the_cli_messages(tmp_path):
    missing = tmp_path / "missing.tif"
    with pytest.raises(OSError) as e:
        semvis.read_micrograph(missing)
    msg = cli("heightfield", str(missing), check=False).stderr
    assert str(e.value) in msg and "missing.tif" in str(e.value)
    text = tmp_path / "notes.tif"
    text.write_text("not an image\n")
    with pytest.raises(ValueError) as e:
        semvis.read_micrograph(text)
    assert str(e.value) in cli("heightfield", str(text), check=False).stderr
    with pytest.raises(ValueError, match="crop"):
        semvis.read_micrograph(SHIPPED[0], crop="sideways")


def test_height_field_from_array_keeps_a_c_contiguous_float32_array():
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    f = semvis.HeightField.from_array(a, pixel_size_m=1e-8)
    assert f.heights is a and f.pixel_size_m == 1e-8
    g = semvis.HeightField.from_array(np.arange(12).reshape(3, 4).T)
    assert g.heights.dtype == np.float32 and g.heights.flags["C_CONTIGUOUS"]
    with pytest.raises(ValueError, match="2D"):
        semvis.HeightField.from_array(np.zeros(5))
    with pytest.raises(ValueError, match="non-finite"):
        semvis.HeightField.from_array(np.array([[0.0, np.nan]]))


# --- networks ------------------------------------------------------------------------------


def field_npy(tmp_path, z) -> Path:
    p = tmp_path / "z.npy"
    np.save(p, np.asarray(z, dtype=np.float32))
    return p


def test_network_of_the_hand_worked_3x3_field(tmp_path):
    # The CLI test's field: a peak in the middle sees everything, corners see across edges.
    z = np.array([[1, 2, 1], [2, 9, 2], [1, 2, 1]], dtype=np.float32)
    net = semvis.network(z, nodes="all")
    ref = cli_json("network", str(field_npy(tmp_path, z)), "--nodes", "all", "--json")
    assert net.n == 9 and net.info["edges"] == ref["edges"]
    assert net.density == ref["density"]
    assert net.edges.dtype == np.uint32 and net.edges.shape == (ref["edges"], 2)
    assert net.degrees.dtype == np.uint32 and net.degrees.sum() == 2 * ref["edges"]
    assert net.node_positions.shape == (9, 2)
    assert net.triad_census() == ref["triad_census"]


@pytest.mark.parametrize("nodes", ["random:300", "lattice:9x11", "extrema"])
@pytest.mark.parametrize("horizontal", [False, True])
def test_network_equals_the_cli_on_a_micrograph(tmp_path, nodes, horizontal):
    path = MICROGRAPHS / "fbm_h030_256x192_8bit_zeissbar.tif"
    m = semvis.read_micrograph(path, resample=64)
    args = ["network", str(path), "--resample", "64", "--nodes", nodes, "--seed", "5", "--json"]
    edges_file = tmp_path / "e.txt"
    args += ["--edges", str(edges_file)]
    if horizontal:
        args.append("--horizontal")
    ref = cli_json(*args)
    net = semvis.network(m, nodes=nodes, seed=5, horizontal=horizontal)
    assert net.info["edges"] == ref["edges"] and net.density == ref["density"]
    assert net.info["pairs"] == ref["pairs"]
    cli_edges = {
        tuple(sorted(map(int, line.split())))
        for line in edges_file.read_text().splitlines()
        if line and not line.startswith("#")
    }
    assert {tuple(sorted(e)) for e in net.edges.tolist()} == cli_edges
    counts = semvis.network(m, nodes=nodes, seed=5, horizontal=horizontal, counts_only=True)
    assert counts.edges is None
    np.testing.assert_array_equal(counts.degrees, net.degrees)


def test_network_resample_equals_reading_resampled():
    path = MICROGRAPHS / "fbm_h050_256x192_8bit.png"
    full = semvis.read_micrograph(path)
    a = semvis.network(full, nodes="lattice:8x8", resample=48)
    b = semvis.network(semvis.read_micrograph(path, resample=48), nodes="lattice:8x8")
    np.testing.assert_array_equal(a.edges, b.edges)


def test_network_to_networkx():
    nx = pytest.importorskip("networkx")
    net = semvis.network(np.random.default_rng(1).random((12, 12)), nodes="all")
    g = net.to_networkx()
    assert isinstance(g, nx.Graph)
    assert g.number_of_nodes() == 144 and g.number_of_edges() == len(net.edges)
    assert g.nodes[13] == {"row": 1, "col": 1}


def test_network_errors():
    with pytest.raises(ValueError, match="nodes"):
        semvis.network(np.zeros((4, 4)), nodes="some")
    with pytest.raises(ValueError, match="non-finite"):
        semvis.network(np.array([[0.0, np.inf], [1.0, 2.0]]))


# --- series, triads, fractal ---------------------------------------------------------------


def test_vg1d_and_triads_equal_the_cli(tmp_path):
    y = np.random.default_rng(3).standard_normal(200)
    series = tmp_path / "y.txt"
    series.write_text("\n".join(repr(float(v)) for v in y))
    for horizontal in (False, True):
        g = semvis.vg1d(y, horizontal=horizontal)
        edges_file = tmp_path / "vg.txt"
        args = ["vg1d", str(series), "--json", "--edges", str(edges_file)]
        if horizontal:
            args.append("--horizontal")
        ref = cli_json(*args)
        assert len(g.edges) == ref["edges"] and g.density == pytest.approx(ref["density"])
        listed = tmp_path / "edges.txt"
        listed.write_text("\n".join(f"{u} {v}" for u, v in g.edges.tolist()))
        t = semvis.triad_census(g.edges, len(y))
        assert t == cli_json("triads", "--edges", str(listed), "--nodes", str(len(y)), "--json")
    # Natural visibility contains horizontal visibility; neighbours always see each other.
    assert len(semvis.vg1d(y).edges) >= len(semvis.vg1d(y, horizontal=True).edges) >= 199
    with pytest.raises(ValueError, match="outside"):
        semvis.triad_census(np.array([[0, 5]]), 3)


def test_hurst_and_box_counting_equal_the_cli(tmp_path):
    path = MICROGRAPHS / "fbm_h070_256x192_16bit_feibar.tif"
    m = semvis.read_micrograph(path)
    assert semvis.hurst(m.heights) == cli_json("hurst", str(path), "--json")
    assert semvis.hurst(m.heights, as_="path") == cli_json("hurst", str(path), "--as", "path", "--json")
    x = np.cumsum(np.random.default_rng(7).standard_normal(4096))
    series = tmp_path / "x.npy"
    np.save(series, x)
    assert semvis.hurst(x, as_="path") == cli_json("hurst", str(series), "--as", "path", "--json")
    assert semvis.box_counting(m.heights) == cli_json("fractal", str(path), "--json")
    got = semvis.box_counting(m.heights, threshold=30000, invert=True)
    assert got == cli_json("fractal", str(path), "--threshold", "30000", "--invert", "--json")
    with pytest.raises(ValueError, match="as_"):
        semvis.hurst(x, as_="walk")
    with pytest.raises(ValueError, match="constant"):
        semvis.box_counting(np.ones((32, 32)))


def test_surface_equals_the_cli_and_its_psd_integrates_to_sq_squared(tmp_path):
    path = MICROGRAPHS / "fbm_h070_256x192_16bit_feibar.tif"
    got = semvis.surface(path)
    psd = got.pop("psd")
    want = cli_json("surface", str(path), "--json")
    for key in ("file", "width", "height", "pixel_size_m"):
        want.pop(key)
    assert got == want
    # The radial PSD as the CLI writes it, and Parseval: sum of ring means x samples x df^2 is
    # Sq^2 (square pixels of `step` lateral units on a 256 x 192 field).
    csv = tmp_path / "psd.csv"
    cli("surface", str(path), "--psd", str(csv))
    table = pd.read_csv(csv)
    assert np.array_equal(table.iloc[:, 0].to_numpy(), psd["frequency"])
    assert np.array_equal(table["samples"].to_numpy(), psd["samples"])
    step = got["step"]
    df2 = (1 / (256 * step)) * (1 / (192 * step))
    total = float(np.sum(psd["psd"] * psd["samples"]) * df2)
    assert abs(total - got["sq"] ** 2) < 1e-9 * total
    # An array: lengths in pixels; another form removal; a bad one is a ValueError.
    m = semvis.read_micrograph(path)
    raw = semvis.surface(m.heights, level="none")
    assert raw["lateral_unit"] == "px" and raw["levelling"] == "none"
    with pytest.raises(ValueError, match="levelling"):
        semvis.surface(m.heights, level="tilt")
    with pytest.raises(ValueError, match="constant"):
        semvis.surface(np.ones((16, 16), dtype=np.float32))


def test_phase_equals_the_cli_with_its_particle_table(tmp_path):
    cli("synth", str(tmp_path), "--carbides", "0.1", "--seed", "4")
    image = tmp_path / "carbides_0.1_s4.tif"
    table = tmp_path / "p.csv"
    ref = cli_json("phase", str(image), "--json", "--particles", str(table))
    got = semvis.phase(image)
    for key in ["area_fraction", "point_fraction", "thresholds", "grid"]:
        assert got[key] == ref[key], key
    assert got["particles"] == ref["particles"]
    df = got["particle_table"]
    pd.testing.assert_frame_equal(df, pd.read_csv(table))
    assert len(df) == ref["particles"]["count"]
    assert df["area_px"].sum() == round(ref["area_fraction"] * ref["width"] * ref["height"])
    # An array: the same numbers without calibration (no µm columns filled).
    arr = semvis.phase(semvis.read_micrograph(image).heights)
    assert arr["area_fraction"] == ref["area_fraction"]
    assert arr["particle_table"]["area_um2"].isna().all()
    with pytest.raises(ValueError, match="threshold"):
        semvis.phase(image, threshold="sometimes")
    # The carbide preset and a filter typed over it, as the CLI layers them.
    ref = cli_json("phase", str(image), "--json", "--preset", "carbide", "--split", "none")
    got = semvis.phase(image, preset="carbide", split="none")
    assert got["preprocess"] == ref["preprocess"]
    assert "split:watershed" not in got["preprocess"] and "fill-holes" in got["preprocess"]
    assert got["area_fraction"] == ref["area_fraction"]
    assert got["particles"] == ref["particles"]
    with pytest.raises(ValueError, match="split"):
        semvis.phase(image, split="voronoi")


# --- analyze and predict -------------------------------------------------------------------


def test_analyze_equals_the_cli_features(tmp_path):
    out = tmp_path / "cli"
    cli("analyze", str(MICROGRAPHS), "--out", str(out), "--preset", "article", "-q")
    ref = pd.read_csv(out / "features.csv")
    df = semvis.analyze(MICROGRAPHS, preset="article", jobs=2)
    assert list(df.columns) == list(ref.columns)
    pd.testing.assert_frame_equal(df, ref)
    assert df.attrs["summary"]["images"] == len(SHIPPED)
    errors = df.attrs["errors"]
    assert list(errors.columns) == ["file", "stage", "message"]
    assert (errors["stage"] == "skipped").all()  # README.md is not a micrograph
    # An option overrides the preset, as on the command line.
    cli("analyze", str(MICROGRAPHS), "--out", str(tmp_path / "cli2"), "--nodes", "random:200",
        "--resample", "64", "--seed", "3", "-q")
    ref2 = pd.read_csv(tmp_path / "cli2" / "features.csv")
    df2 = semvis.analyze(MICROGRAPHS, nodes="random:200", resample=64, seed=3)
    pd.testing.assert_frame_equal(df2, ref2)
    with pytest.raises(ValueError, match="unknown option"):
        semvis.analyze(MICROGRAPHS, colour="red")


def test_options_typed_beat_the_preset_even_when_equal_to_the_default(tmp_path):
    # Typed equal to the built-in defaults (resample 256, random:1000), they still beat
    # the article preset's 16 and all, on both front ends.
    one = MICROGRAPHS / "fbm_h030_256x192_8bit_zeissbar.tif"
    cli("analyze", str(one), "--out", str(tmp_path / "cli"), "--preset", "article",
        "--resample", "256", "--nodes", "random:1000", "-q")
    py_out = tmp_path / "py"
    semvis.analyze(one, preset="article", resample=256, nodes="random:1000", out=py_out)
    name = one.name + ".json"
    cli_params = json.loads((tmp_path / "cli" / name).read_text())["parameters"]
    py_params = json.loads((py_out / name).read_text())["parameters"]
    assert cli_params == py_params
    assert cli_params["resample"] == 256
    assert cli_params["nodes"] == "random:1000"
    # The carbide preset's filters, one of them typed back to its default.
    semvis.analyze(one, preset="carbide", min_area=0, out=tmp_path / "carbide")
    carbide = json.loads((tmp_path / "carbide" / name).read_text())["parameters"]
    assert carbide["background"] == "poly:2" and carbide["fill_holes"] is True
    assert carbide["split"] == "watershed" and carbide["denoise"] == "gaussian:auto"
    assert "min_area" not in carbide
    # Untyped options keep the preset's: the article's all-node network at 16 pixels.
    semvis.analyze(one, preset="article", out=tmp_path / "plain")
    plain = json.loads((tmp_path / "plain" / name).read_text())["parameters"]
    assert (plain["resample"], plain["nodes"]) == (16, "all")


def test_analyze_of_a_missing_folder_is_an_oserror(tmp_path):
    with pytest.raises(OSError, match="nowhere"):
        semvis.analyze(tmp_path / "nowhere")


@pytest.fixture(scope="session")
def model_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("model")
    cli("train", "--csv", str(ROOT / "data" / "table3.csv"), "--target", "y_carbide_content",
        "--features", "x1_temperature_c,x2_speed_mm_s,x3_complexity_2d,x4_complexity_3d,"
        "x5_density_3d_vn,x6_carbides", "--out", str(d))
    return d


def test_predict_equals_the_cli(model_dir, tmp_path):
    table = ROOT / "data" / "table3.csv"
    out = tmp_path / "p.csv"
    cli("predict", "--model", str(model_dir), "--csv", str(table), "--out", str(out))
    ref = pd.read_csv(out, keep_default_na=False, dtype={"specimen": str})
    got = semvis.predict(model_dir, table)
    assert list(got.columns) == list(ref.columns)
    for c in ["prediction", "lower", "upper", "mr", "nn", "gp"]:
        np.testing.assert_array_equal(got[c].to_numpy(), ref[c].to_numpy(), err_msg=c)
    assert got["in_domain"].dtype == bool
    assert list(got["in_domain"]) == list(ref["in_domain"].astype(str).str.lower() == "true")
    # From a DataFrame, the same numbers; a row outside the training range is flagged.
    df = pd.read_csv(table)
    df.loc[0, "x1_temperature_c"] = 5000
    flagged = semvis.predict(model_dir, df)
    assert not flagged["in_domain"][0] and "x1_temperature_c" in flagged["outside"][0]
    np.testing.assert_array_equal(flagged["mr"][1:], got["mr"][1:])
    with pytest.raises(ValueError, match="x6_carbides"):
        semvis.predict(model_dir, df.drop(columns=["x6_carbides"]))


# --- packaging -----------------------------------------------------------------------------


def test_the_extension_does_not_link_libtorch():
    lib = Path(semvis._native.__file__)
    ldd = subprocess.run(["ldd", str(lib)], capture_output=True, text=True).stdout
    dynamic = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True).stdout
    needed = [line for line in dynamic.splitlines() if "(NEEDED)" in line]
    assert needed, dynamic
    assert not [n for n in needed if "torch" in n or "c10" in n], needed
    assert "libtorch" not in ldd and "libc10" not in ldd, ldd


def test_the_package_is_the_installed_abi3_wheel():
    # `make test-python` installs the wheel of `make wheel`, not the source tree: the extension
    # is built for the stable ABI (one file for every CPython >= 3.9) and sits in site-packages.
    native = Path(semvis._native.__file__)
    assert native.name.endswith(".abi3.so"), native
    assert "site-packages" in native.parts, native


def test_version_matches_the_crates():
    manifest = (ROOT / "Cargo.toml").read_text()
    line = next(l for l in manifest.splitlines() if l.startswith("version = "))
    assert semvis.__version__ == line.split('"')[1]
    # The same build: the command line names the commit the extension was built from.
    expected = f"semvis {semvis.__version__} (commit {semvis.__commit__})"
    assert cli("--version").stdout.strip() == expected


def test_the_worked_example_runs(tmp_path):
    example = ROOT / "examples" / "python" / "micrograph_to_prediction.py"
    out = subprocess.run([sys.executable, str(example), "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "predictions.csv").exists()
    assert "prediction" in out.stdout
