//! End-to-end tests of `semvis train` and `semvis predict` on the article's Table 3, and the
//! messages of `train` for unusable tables.

use crate::common::{data, run, s, semvis, stderr, tempdir, write_file};
use std::path::{Path, PathBuf};

fn table3() -> PathBuf {
    data("table3.csv")
}

const FEATURES: &str =
    "x1_temperature_c,x2_speed_mm_s,x3_complexity_2d,x4_complexity_3d,x5_density_3d_vn,x6_carbides";

fn train(dir: &Path) -> serde_json::Value {
    let out = semvis()
        .args(["train", "--csv"])
        .arg(table3())
        .args([
            "--target",
            "y_carbide_content",
            "--features",
            FEATURES,
            "--cv",
            "k=5",
            "--seed",
            "3",
            "--json",
            "--out",
        ])
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn train_reports_every_model_and_a_reloaded_model_predicts_bit_identically() {
    let dir = tempdir();
    let report = train(dir.path());
    let models = report["models"].as_object().unwrap();
    for name in ["mr", "nn", "gp", "hybrid", "mean"] {
        let m = &models[name];
        for key in ["precision_in_sample", "precision_cv", "rmse_cv", "mae_cv"] {
            assert!(
                m[key].as_f64().is_some_and(f64::is_finite),
                "{name}.{key}: {}",
                m[key]
            );
        }
        assert!(m.get("kendall_tau_cv").is_some(), "{name}");
        assert!(
            m.get("formula")
                .or(m.get("description"))
                .is_some_and(|v| v.is_string()),
            "{name}"
        );
    }
    let coefficients = models["mr"]["coefficients"].as_object().unwrap();
    assert_eq!(coefficients.len(), 7);
    assert!(coefficients.contains_key("intercept") && coefficients.contains_key("x6_carbides"));
    // The article's eq. (2) on Table 3, printed beside ours: 81.18 % by hand from its coefficients.
    let eq2 = models["mr"]["article_eq2"]["precision_in_sample"]
        .as_f64()
        .unwrap();
    assert!((eq2 - 81.18).abs() < 0.01, "{eq2}");

    // A new process loads the saved models and must give the very same f64 as training did.
    let pred_path = dir.path().join("pred.csv");
    let out = semvis()
        .args(["predict", "--model"])
        .arg(dir.path())
        .arg("--csv")
        .arg(table3())
        .arg("--out")
        .arg(&pred_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&pred_path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "specimen,prediction,lower,upper,mr,nn,gp"
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    assert_eq!(rows.len(), 22);
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row[0], format!("S{}", r + 1));
        let v: Vec<f64> = row[1..].iter().map(|c| c.parse().unwrap()).collect();
        for (col, name) in [(0, "hybrid"), (3, "mr"), (4, "nn"), (5, "gp")] {
            let trained = models[name]["predictions_in_sample"][r].as_f64().unwrap();
            assert_eq!(
                v[col].to_bits(),
                trained.to_bits(),
                "row {r} {name}: {} vs {trained}",
                v[col]
            );
        }
        assert!(v[1] <= v[0] && v[0] <= v[2], "interval {v:?}");
    }
}

#[test]
fn predict_names_the_missing_column_and_the_bad_cell() {
    let dir = tempdir();
    // A cheap bundle: the point here is the error messages of predict.
    let out = semvis()
        .args(["train", "--csv"])
        .arg(table3())
        .args([
            "--target",
            "y_carbide_content",
            "--features",
            "x1_temperature_c,x2_speed_mm_s",
            "--cv",
            "k=2",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let missing = dir.path().join("missing.csv");
    std::fs::write(&missing, "specimen,x1_temperature_c,extra\nA,1000,7\n").unwrap();
    let out = semvis()
        .args(["predict", "--model"])
        .arg(dir.path())
        .arg("--csv")
        .arg(&missing)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("missing.csv") && err.contains("x2_speed_mm_s"),
        "{err}"
    );

    let nan = dir.path().join("nan.csv");
    std::fs::write(
        &nan,
        "x2_speed_mm_s,x1_temperature_c,extra\n3,1000,a\n4,NaN,b\n",
    )
    .unwrap();
    let out = semvis()
        .args(["predict", "--model"])
        .arg(dir.path())
        .arg("--csv")
        .arg(&nan)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nan.csv") && err.contains("row 2") && err.contains("x1_temperature_c"),
        "{err}"
    );

    // Extra columns are ignored and no specimen column means no specimen output column.
    let ok = dir.path().join("ok.csv");
    std::fs::write(&ok, "extra,x2_speed_mm_s,x1_temperature_c\nz,3,1000\n").unwrap();
    let out = semvis()
        .args(["predict", "--model"])
        .arg(dir.path())
        .arg("--csv")
        .arg(&ok)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("prediction,lower,upper,mr,nn,gp\n"),
        "{text}"
    );
    assert_eq!(text.lines().count(), 2);
}

#[test]
fn train_rejects_bad_options_and_names_the_problem() {
    let out = semvis()
        .args(["train", "--csv"])
        .arg(table3())
        .args([
            "--target",
            "y_carbide_content",
            "--features",
            "x1_temperature_c,nope",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope"));
    let out = semvis()
        .args(["train", "--csv"])
        .arg(table3())
        .args([
            "--target",
            "y_carbide_content",
            "--features",
            "x1_temperature_c",
            "--cv",
            "k=1",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("k=1"));
}

fn train_err(csv: &Path, features: &str) -> String {
    let o = run(&[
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
    let dir = tempdir();
    let few = write_file(dir.path(), "few.csv", "a,b,y\n1,2,5\n2,5,3\n3,1,4\n");
    let e = train_err(&few, "a,b");
    assert!(
        e.contains("few.csv") && e.contains("3 rows are too few"),
        "{e}"
    );
    let zero = write_file(
        dir.path(),
        "zero.csv",
        "a,b,y\n1,2,5\n2,5,3\n3,1,0\n4,4,2\n5,0,6\n",
    );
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
    let c = write_file(
        dir.path(),
        "const.csv",
        "a,k,y\n1,9,5\n2,9,3\n3,9,1\n4,9,2\n5,9,6\n",
    );
    let e = train_err(&c, "a,k");
    assert!(
        e.contains("const.csv") && e.contains("\"k\" is constant"),
        "{e}"
    );
}
