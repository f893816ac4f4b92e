//! The article's printed numbers come out of our statistics applied to its tables in data/.

use semvis_stats::reproduce::{article_checks, ReproduceError};
use std::path::Path;

fn data_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

#[test]
fn every_printed_value_matches() {
    let checks = article_checks(&data_dir()).unwrap();
    // 4 precisions, 10 statistics x 3 columns of Table 6, 2 Kendall coefficients.
    assert_eq!(checks.len(), 4 + 30 + 2);
    let failed: Vec<_> = checks.iter().filter(|c| !c.matches).collect();
    assert!(failed.is_empty(), "{failed:#?}");
}

#[test]
fn a_wrong_printed_value_is_caught() {
    // Copy the tables, alter one Table 6 cell by two printed units, and expect exactly that miss.
    let dir = tempfile::tempdir().unwrap();
    for f in ["table3.csv", "table4.csv", "table5.csv", "table6.csv"] {
        std::fs::copy(data_dir().join(f), dir.path().join(f)).unwrap();
    }
    let t6 = std::fs::read_to_string(dir.path().join("table6.csv")).unwrap();
    let altered = t6.replace("kurtosis,5.90,", "kurtosis,5.88,");
    assert_ne!(t6, altered);
    std::fs::write(dir.path().join("table6.csv"), altered).unwrap();
    let checks = article_checks(dir.path()).unwrap();
    let failed: Vec<_> = checks
        .iter()
        .filter(|c| !c.matches)
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(failed, ["kurtosis of extreme_number"]);
}

#[test]
fn a_missing_table_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let err = article_checks(dir.path()).unwrap_err();
    assert!(matches!(err, ReproduceError::Table(_)));
    assert!(err.to_string().contains("table4.csv"), "{err}");
}
