//! End-to-end tests of review fixes: stats column errors, Hurst range warnings, analyze on small
//! images, train error messages, cosmetic hurst/fractal output.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_semvis");

fn semvis(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run semvis")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("semvis_review_fixes_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const TABLE: &str = "specimen,a,b\nS1,1,2\nS2,NaN,3\nS3,3,4\n";

#[test]
fn stats_named_column_with_nan_is_an_error_naming_row() {
    let p = write("nan.csv", TABLE);
    let o = semvis(&["stats", "--csv", s(&p), "--columns", "a", "--json"]);
    assert!(
        !o.status.success(),
        "stdout {}",
        String::from_utf8_lossy(&o.stdout)
    );
    let e = stderr(&o);
    assert!(
        e.contains("nan.csv") && e.contains("\"a\"") || e.contains("nan.csv") && e.contains(" a"),
        "{e}"
    );
    assert!(e.contains('2'), "row 2 named: {e}");
}

#[test]
fn stats_blank_cell_in_mostly_numeric_column_is_an_error_without_columns() {
    let p = write("blank.csv", "specimen,a,b\nS1,1,2\nS2,,3\nS3,3,4\n");
    let o = semvis(&["stats", "--csv", s(&p), "--json"]);
    assert!(
        !o.status.success(),
        "stdout {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(stderr(&o).contains("blank.csv"), "{}", stderr(&o));
}

#[test]
fn stats_text_column_still_skipped_and_numeric_ones_described() {
    let p = write("ok.csv", "specimen,a\nS1,1\nS2,2\nS3,3\n");
    let o = semvis(&["stats", "--csv", s(&p), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("\"specimen\" is not numeric"));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let m = v.as_object().unwrap();
    assert_eq!(m.keys().collect::<Vec<_>>(), vec!["a"]);
}

#[test]
fn stats_file_without_numeric_column_is_an_error() {
    let p = write("text.csv", "name,colour\nx,red\ny,blue\n");
    let o = semvis(&["stats", "--csv", s(&p), "--json"]);
    assert!(
        !o.status.success(),
        "stdout {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(stderr(&o).contains("no numeric column"), "{}", stderr(&o));
}

/// Deterministic pseudo-random values in [0, 1) (64-bit LCG, top 53 bits).
fn lcg(n: usize, seed: u64) -> Vec<f64> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

/// Writes a little-endian f64 .npy (format 1.0) of shape `rows x cols`.
fn write_npy(name: &str, rows: usize, cols: usize, v: &[f64]) -> PathBuf {
    let mut header =
        format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    b.extend_from_slice(header.as_bytes());
    for x in v {
        b.extend_from_slice(&x.to_le_bytes());
    }
    let p = tmp(name);
    std::fs::write(&p, b).unwrap();
    p
}

fn json_file(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

#[test]
fn analyze_random_nodes_beyond_pixel_count_uses_every_pixel() {
    let img = write_npy("small16.npy", 16, 16, &lcg(256, 7));
    let out = tmp("an16");
    let o = semvis(&["analyze", s(&img), "--out", s(&out), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json_file(&out.join("small16.npy.json"));
    let net = &v["result"]["network"];
    assert_eq!(net["node_set"], "random:1000");
    assert_eq!(net["nodes"], 256, "{net}");
    // 8 x 8: the network stage no longer fails (the series is then too short for R/S).
    let img8 = write_npy("small8.npy", 8, 8, &lcg(64, 8));
    let out8 = tmp("an8");
    let _ = semvis(&["analyze", s(&img8), "--out", s(&out8), "-q"]);
    let v = json_file(&out8.join("small8.npy.json"));
    assert_ne!(v["error"]["stage"], "network", "{v}");
}

fn fbm_png() -> Option<PathBuf> {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/micrographs/fbm_h050_256x192_8bit.png");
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
    let o = semvis(&["hurst", s(&p), "--json"]);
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
    let o = semvis(&["hurst", s(&p)]);
    assert!(o.status.success());
    assert!(stderr(&o).contains("outside (0, 1)"), "{}", stderr(&o));
    let t = String::from_utf8(o.stdout).unwrap();
    assert!(
        t.contains("read as a noise") && t.contains("(H by R/S)"),
        "{t}"
    );
    let o = semvis(&["hurst", s(&p), "--as", "path", "--estimator", "dfa"]);
    let t = String::from_utf8(o.stdout).unwrap();
    assert!(
        t.contains("read as a path") && t.contains("(H by DFA)"),
        "{t}"
    );
    // analyze carries the warning in the image's warnings.
    let out = tmp("anfbm");
    let o = semvis(&["analyze", s(&p), "--out", s(&out), "-q"]);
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
    let text: String = lcg(4096, 3).iter().map(|x| format!("{x}\n")).collect();
    let p = write("noise.txt", &text);
    let o = semvis(&["hurst", s(&p), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["warnings"], serde_json::json!([]), "{v}");
    assert!((v["hurst_rs"].as_f64().unwrap() - 0.5).abs() < 0.1);
}

fn train_err(csv: &Path, features: &str) -> String {
    let o = semvis(&[
        "train",
        "--csv",
        s(csv),
        "--target",
        "y",
        "--features",
        features,
    ]);
    assert!(
        !o.status.success(),
        "stdout {}",
        String::from_utf8_lossy(&o.stdout)
    );
    stderr(&o)
}

#[test]
fn train_errors_name_file_row_and_column() {
    let few = write("few.csv", "a,b,y\n1,2,5\n2,5,3\n3,1,4\n");
    let e = train_err(&few, "a,b");
    assert!(
        e.contains("few.csv") && e.contains("3 rows are too few"),
        "{e}"
    );
    let zero = write("zero.csv", "a,b,y\n1,2,5\n2,5,3\n3,1,0\n4,4,2\n5,0,6\n");
    let e = train_err(&zero, "a,b");
    assert!(
        e.contains("zero.csv") && e.contains("data row 3") && e.contains("\"y\""),
        "{e}"
    );
    let e = train_err(&zero, "a,a");
    assert!(
        e.contains("--features") && e.contains("\"a\" is given twice"),
        "{e}"
    );
    let c = write("const.csv", "a,k,y\n1,9,5\n2,9,3\n3,9,1\n4,9,2\n5,9,6\n");
    let e = train_err(&c, "a,k");
    assert!(
        e.contains("const.csv") && e.contains("\"k\" is constant"),
        "{e}"
    );
}

#[test]
fn fractal_of_one_bright_pixel_prints_plus_zero() {
    let mut v = vec![0.0; 64 * 64];
    v[10 * 64 + 20] = 255.0;
    let p = write_npy("onepix.npy", 64, 64, &v);
    let o = semvis(&["fractal", s(&p), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = String::from_utf8(o.stdout).unwrap();
    assert!(t.contains("\"d2_box\": 0.0"), "{t}");
    assert!(!t.contains("-0.0"), "{t}");
}
