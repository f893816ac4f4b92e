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
