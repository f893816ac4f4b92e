//! End-to-end tests of `semvis hurst` and `semvis fractal`.

use crate::common::{
    json_file, json_of, lcg, micrograph, run, s, sem_file, semvis, stderr, tempdir, write_file,
    write_height_field, write_lines, write_npy_f64,
};
use semvis::fractal::ndarray;
use semvis::image::synth::{fbm_surface, fractional_gaussian_noise};
use std::path::{Path, PathBuf};
use std::process::Output;

fn run_json(args: &[&str], file: &Path) -> serde_json::Value {
    json_of(
        &semvis()
            .args(args)
            .arg(file)
            .arg("--json")
            .output()
            .unwrap(),
    )
}

fn run_fail(args: &[&str], file: &Path) -> String {
    let out: Output = semvis().args(args).arg(file).output().unwrap();
    assert!(!out.status.success(), "expected failure for {file:?}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn hurst_of_a_text_series_and_a_1d_npy() {
    let dir = tempdir();
    let x = fractional_gaussian_noise(1 << 14, 0.7, 3);
    for file in [
        write_lines(dir.path(), "fgn.txt", &x),
        write_npy_f64(dir.path(), "fgn.npy", &[x.len()], &x),
    ] {
        let j = run_json(&["hurst"], &file);
        assert_eq!(j["input"], "series");
        assert_eq!(j["len"], 1 << 14);
        assert_eq!(j["kind"], "noise");
        for key in ["hurst_rs", "hurst_dfa", "hurst_variogram"] {
            let h = j[key].as_f64().unwrap();
            assert!((h - 0.7).abs() < 0.08, "{key}: {h}");
        }
        let h = j["hurst"].as_f64().unwrap();
        assert_eq!(h, j["hurst_rs"].as_f64().unwrap());
        assert!((j["d3"].as_f64().unwrap() - (3.0 - h)).abs() < 1e-12);
        for est in ["rs", "dfa", "variogram"] {
            let r2 = j["r2"][est].as_f64().unwrap();
            assert!(r2 > 0.9 && r2 <= 1.0, "{est}: {r2}");
            let fit = &j["fit"][est];
            let n = fit["log_scale"].as_array().unwrap().len();
            assert!(n >= 3 && n == fit["log_value"].as_array().unwrap().len());
        }
    }
}

#[test]
fn hurst_of_an_fbm_surface_read_as_a_path() {
    let dir = tempdir();
    let file = write_height_field(dir.path(), "fbm.npy", fbm_surface(128, 512, 0.3, 9));
    let j = run_json(&["hurst", "--as", "path"], &file);
    assert_eq!(j["input"], "surface");
    assert_eq!(
        (j["rows"].as_u64(), j["cols"].as_u64()),
        (Some(128), Some(512))
    );
    let h = j["hurst"].as_f64().unwrap();
    assert!((h - 0.3).abs() < 0.05, "{h}");
    assert!((j["d3"].as_f64().unwrap() - 2.7).abs() < 0.05);
    assert!((j["hurst_variogram"].as_f64().unwrap() - 0.3).abs() < 0.05);
    assert_eq!(j["per_line_mean"]["lines_used"], 128);
    // Both directions: the columns of a row-cut path are not fBm, but the mean is reported.
    let b = run_json(&["hurst", "--as", "path", "--order", "both"], &file);
    let r = b["surface"]["rows"]["concatenated"]["rs"]["hurst"]
        .as_f64()
        .unwrap();
    let c = b["surface"]["columns"]["concatenated"]["rs"]["hurst"]
        .as_f64()
        .unwrap();
    assert!((b["hurst"].as_f64().unwrap() - (r + c) / 2.0).abs() < 1e-12);
}

#[test]
fn box_counting_of_a_sierpinski_carpet() {
    let dir = tempdir();
    let n = 243;
    let carpet = ndarray::Array2::from_shape_fn((n, n), |(mut y, mut x)| {
        for _ in 0..5 {
            if y % 3 == 1 && x % 3 == 1 {
                return 0.0f32;
            }
            y /= 3;
            x /= 3;
        }
        1.0
    });
    let file = write_height_field(dir.path(), "carpet.npy", carpet);
    let j = run_json(&["fractal", "--box-sizes", "3,9,27,81"], &file);
    let d = j["d2_box"].as_f64().unwrap();
    assert!((d - 8f64.ln() / 3f64.ln()).abs() < 0.03, "{d}");
    assert_eq!(j["box_counts"], serde_json::json!([4096, 512, 64, 8]));
    assert_eq!(j["box_sizes"], serde_json::json!([3, 9, 27, 81]));
    assert!(j["r2"].as_f64().unwrap() > 0.999);
    // Default ImageJ sizes read low on the carpet; --invert counts the holes instead.
    let dj = run_json(&["fractal"], &file)["d2_box"].as_f64().unwrap();
    assert!(dj < d - 0.02, "{dj}");
    let inv = run_json(&["fractal", "--invert"], &file);
    assert!(
        (inv["foreground_fraction"].as_f64().unwrap() - (1.0 - (8.0f64 / 9.0).powi(5))).abs()
            < 1e-9
    );
}

#[test]
fn bad_inputs_give_clear_errors() {
    let dir = tempdir();
    let constant = write_lines(dir.path(), "flat.txt", &vec![4.0; 5000]);
    let e = run_fail(&["hurst"], &constant);
    assert!(e.contains("flat.txt") && e.contains("constant"), "{e}");
    let short = write_lines(
        dir.path(),
        "short.txt",
        &fractional_gaussian_noise(100, 0.5, 1),
    );
    let e = run_fail(&["hurst"], &short);
    assert!(e.contains("short.txt") && e.contains("too short"), "{e}");
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "1.0\n2.0\nabc\n").unwrap();
    let e = run_fail(&["hurst"], &bad);
    assert!(e.contains("bad.txt") && e.contains("line 3"), "{e}");
    let e = run_fail(&["fractal"], &short);
    assert!(e.contains("short.txt") && e.contains("1D series"), "{e}");
    let flat = write_height_field(
        dir.path(),
        "flat.npy",
        ndarray::Array2::from_elem((64, 64), 2.0),
    );
    for cmd in ["hurst", "fractal"] {
        let e = run_fail(&[cmd], &flat);
        assert!(
            e.contains("flat.npy") && e.contains("constant"),
            "{cmd}: {e}"
        );
    }
    let thin = write_height_field(
        dir.path(),
        "thin.npy",
        ndarray::Array2::from_shape_fn((400, 1), |(y, _)| (y % 5) as f32),
    );
    // A (400, 1) array is a series, as for vg1d: hurst measures it, fractal needs a surface.
    let e = run_fail(&["fractal"], &thin);
    assert!(e.contains("thin.npy") && e.contains("400"), "{e}");
    let series = run_json(&["hurst"], &thin);
    assert_eq!(series["input"], "series");
    assert_eq!(series["len"], 400);
}

#[test]
fn real_sem_micrographs() {
    for name in [
        "test_tiff_Zeiss_SEM_512pix.tif",
        "test_tiff_Zeiss_SEM_1k.tif",
    ] {
        let Some(file) = sem_file(name) else { return };
        let j = run_json(&["hurst"], &file);
        let h = j["hurst"].as_f64().unwrap();
        assert!(h > 0.0 && h < 1.5, "{name}: {h}");
        assert_eq!(j["d3"].as_f64().unwrap(), 3.0 - h);
        for est in ["rs", "dfa", "variogram"] {
            let r2 = j["r2"][est].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&r2), "{name} {est}: {r2}");
        }
        // The databar is cut off before the analysis: fewer rows than stored.
        assert!(j["rows"].as_u64().unwrap() < j["cols"].as_u64().unwrap());
        let f = run_json(&["fractal"], &file);
        let d = f["d2_box"].as_f64().unwrap();
        assert!(
            d > 1.0 && d < 2.0 && f["r2"].as_f64().unwrap() > 0.9,
            "{name}: {d}"
        );
        let o = run_json(&["fractal", "--outline"], &file);
        assert!(
            o["d2_box"].as_f64().unwrap() < d,
            "the outline is thinner than the foreground"
        );
    }
    // The FEI sample files carry metadata but all-zero pixels: a clear error, not NaN.
    let Some(file) = sem_file("FEI-Helios-Ebeam-8bits.tif") else {
        return;
    };
    let e = run_fail(&["hurst"], &file);
    assert!(
        e.contains("FEI-Helios-Ebeam-8bits.tif") && e.contains("constant"),
        "{e}"
    );
}

fn fbm_png() -> Option<PathBuf> {
    let p = micrograph("fbm_h050_256x192_8bit.png");
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} absent", p.display());
        None
    }
}

#[test]
fn hurst_out_of_range_is_warned_not_clamped() {
    let Some(p) = fbm_png() else { return };
    let o = run(&["hurst", s(&p), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let h = v["hurst_rs"].as_f64().unwrap();
    assert!(h > 1.0, "this fBm path read as a noise gives H > 1: {h}");
    assert!((v["d3"].as_f64().unwrap() - (3.0 - h)).abs() < 1e-12);
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().contains("outside (0, 1)")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().contains("calibration table")),
        "{w:?}"
    );
    // Text mode: the same warnings on stderr, plain words on stdout.
    let o = run(&["hurst", s(&p)]);
    assert!(o.status.success());
    assert!(stderr(&o).contains("outside (0, 1)"), "{}", stderr(&o));
    let t = String::from_utf8(o.stdout).unwrap();
    assert!(
        t.contains("read as a noise") && t.contains("(H by R/S)"),
        "{t}"
    );
    let o = run(&["hurst", s(&p), "--as", "path", "--estimator", "dfa"]);
    let t = String::from_utf8(o.stdout).unwrap();
    assert!(
        t.contains("read as a path") && t.contains("(H by DFA)"),
        "{t}"
    );
    // analyze carries the warning in the image's warnings.
    let dir = tempdir();
    let out = dir.path().join("anfbm");
    let o = run(&["analyze", s(&p), "--out", s(&out), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json_file(&out.join("fbm_h050_256x192_8bit.png.json"));
    let w = v["result"]["image"]["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().contains("outside (0, 1)")),
        "{w:?}"
    );
}

#[test]
fn hurst_of_white_noise_has_no_warnings() {
    let dir = tempdir();
    let text: String = lcg(4096, 3).iter().map(|x| format!("{x}\n")).collect();
    let p = write_file(dir.path(), "noise.txt", &text);
    let o = run(&["hurst", s(&p), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["warnings"], serde_json::json!([]), "{v}");
    assert!((v["hurst_rs"].as_f64().unwrap() - 0.5).abs() < 0.1);
}

#[test]
fn fractal_of_one_bright_pixel_prints_plus_zero() {
    let dir = tempdir();
    let mut v = vec![0.0; 64 * 64];
    v[10 * 64 + 20] = 255.0;
    let p = write_npy_f64(dir.path(), "onepix.npy", &[64, 64], &v);
    let o = run(&["fractal", s(&p), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = String::from_utf8(o.stdout).unwrap();
    assert!(t.contains("\"d2_box\": 0.0"), "{t}");
    assert!(!t.contains("-0.0"), "{t}");
}
