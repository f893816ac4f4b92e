//! The program as a whole: a first command on a shipped table, and the error for a
//! missing input.

use crate::common::{data, semvis};

#[test]
fn summary_of_table3_gives_the_hand_computed_means() {
    let out = semvis()
        .args(["summary", "--json"])
        .arg(data("table3.csv"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // x1: 4 x 1000 + 4 x 1400, twice, then 800, 1400, 2000, 950, 850, 0 -> 25200 / 22.
    let x1 = &json["x1_temperature_c"];
    assert!((x1["mean"].as_f64().unwrap() - 25200.0 / 22.0).abs() < 1e-9);
    assert_eq!(x1["count"], 22);
    assert_eq!(x1["min"], 0.0);
    assert_eq!(x1["max"], 2000.0);
    // The specimen names are text: skipped with a note, not an error.
    assert!(json.get("specimen").is_none());
    assert!(String::from_utf8_lossy(&out.stderr).contains("\"specimen\" is not numeric"));
}

#[test]
fn missing_file_is_a_clear_error() {
    let out = semvis()
        .args(["summary", "no-such-table.csv"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no-such-table.csv") && err.contains("cannot read"),
        "{err}"
    );
}
