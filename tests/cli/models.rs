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
        "specimen,prediction,lower,upper,mr,nn,gp,in_domain,leverage,outside"
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    assert_eq!(rows.len(), 22);
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row[0], format!("S{}", r + 1));
        // The six numbers; then in_domain, leverage, outside.
        let v: Vec<f64> = row[1..7].iter().map(|c| c.parse().unwrap()).collect();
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
    let out = predict(dir.path(), &missing, &[]);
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
    let out = predict(dir.path(), &nan, &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nan.csv") && err.contains("row 2") && err.contains("x1_temperature_c"),
        "{err}"
    );

    // Extra columns are ignored and no specimen column means no specimen output column.
    let ok = dir.path().join("ok.csv");
    std::fs::write(&ok, "extra,x2_speed_mm_s,x1_temperature_c\nz,3,1000\n").unwrap();
    let out = predict(dir.path(), &ok, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("prediction,lower,upper,mr,nn,gp,in_domain,leverage,outside\n"),
        "{text}"
    );
    assert_eq!(text.lines().count(), 2);

    // A specimen name with a comma and a quote is quoted in the output, which parses back.
    let named = dir.path().join("named.csv");
    std::fs::write(
        &named,
        "specimen,x2_speed_mm_s,x1_temperature_c\n\"S1, \"\"left\"\"\",3,1000\nS2,4,1100\n",
    )
    .unwrap();
    let out = predict(dir.path(), &named, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let table = semvis::stats::Table::from_bytes("p.csv", text.as_bytes()).unwrap();
    assert_eq!(
        table.headers,
        [
            "specimen",
            "prediction",
            "lower",
            "upper",
            "mr",
            "nn",
            "gp",
            "in_domain",
            "leverage",
            "outside"
        ]
    );
    assert_eq!(table.rows.len(), 2);
    assert_eq!(table.rows[0][0], "S1, \"left\"");
    assert_eq!(table.rows[1][0], "S2");
    assert!(table.rows[0][1].parse::<f64>().unwrap().is_finite());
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

/// A cheap bundle on Table 3's x1, x2 and x5 (2 folds): predict's domain and protocol checks.
fn cheap_model(dir: &Path, csv: &Path) -> PathBuf {
    let model = dir.join("model");
    let out = semvis()
        .args(["train", "--csv"])
        .arg(csv)
        .args([
            "--target",
            "y_carbide_content",
            "--features",
            "x1_temperature_c,x2_speed_mm_s,x5_density_3d_vn",
            "--cv",
            "k=2",
            "--out",
        ])
        .arg(&model)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    model
}

fn predict(model: &Path, csv: &Path, extra: &[&str]) -> std::process::Output {
    semvis()
        .args(["predict", "--model"])
        .arg(model)
        .arg("--csv")
        .arg(csv)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn predictions_outside_the_training_domain_are_flagged() {
    let dir = tempdir();
    let model = cheap_model(dir.path(), &table3());
    // Table 3: x1 in [0, 2000], x2 in [0, 5], x5 in [0.191, 0.291]. S1 as it is; a density of
    // 0.02 (the default analyze's scale) is outside; a temperature of 2500 too.
    let csv = write_file(
        dir.path(),
        "new.csv",
        "specimen,x1_temperature_c,x2_speed_mm_s,x5_density_3d_vn\n\
         S1,1000,2,0.191\nlow,1000,2,0.02\nhot,2500,3,0.2\n",
    );
    let out = predict(&model, &csv, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout.clone()).unwrap();
    let t = semvis::stats::Table::from_bytes("p.csv", text.as_bytes()).unwrap();
    let col = |name: &str| t.headers.iter().position(|h| h == name).unwrap();
    let (ind, outside, lev) = (col("in_domain"), col("outside"), col("leverage"));
    assert_eq!(t.rows[0][ind], "true");
    assert_eq!(t.rows[0][outside], "");
    assert!(t.rows[0][lev].parse::<f64>().unwrap() > 0.0);
    assert_eq!(t.rows[1][ind], "false");
    assert!(
        t.rows[1][outside].starts_with("x5_density_3d_vn=0.02 not in [0.19"),
        "{}",
        t.rows[1][outside]
    );
    assert_eq!(t.rows[2][ind], "false");
    assert!(
        t.rows[2][outside].starts_with("x1_temperature_c=2500 not in [0, 2000]"),
        "{}",
        t.rows[2][outside]
    );
    let warn = stderr(&out);
    assert!(warn.contains("2 of 3 rows lie outside"), "{warn}");
    assert!(warn.contains("low: ") && warn.contains("hot: "), "{warn}");

    // --strict-domain: the two rows are errors (exit 2), S1 is still written.
    let out_file = dir.path().join("strict.csv");
    let out = predict(
        &model,
        &csv,
        &["--strict-domain", "--out", out_file.to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let kept = semvis::stats::Table::read(&out_file).unwrap();
    assert_eq!(kept.rows.len(), 1);
    assert_eq!(kept.rows[0][0], "S1");
}

#[test]
fn features_of_another_protocol_are_refused() {
    let dir = tempdir();
    // data/table3.csv has a sidecar naming the article protocol: the model records it.
    let model = cheap_model(dir.path(), &table3());
    let saved: serde_json::Value =
        serde_json::from_slice(&std::fs::read(model.join("model.json")).unwrap()).unwrap();
    assert_eq!(saved["protocol"], "article");
    let specimens = write_file(
        dir.path(),
        "specimens.csv",
        "specimen,x1_temperature_c,x2_speed_mm_s\nS1,1000,2\n",
    );
    let features = write_file(
        dir.path(),
        "features.csv",
        "file,d2_box,d3,density\nS1_a.tif,1.8,2.3,0.2\n",
    );
    let with_features = ["--features", features.to_str().unwrap()];
    // No sidecar: an unknown protocol is refused too.
    let out = predict(&model, &specimens, &with_features);
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("unknown") && e.contains("protocol article"),
        "{e}"
    );
    write_file(
        dir.path(),
        "features.csv.protocol.json",
        r#"{"protocol": "default"}"#,
    );
    let out = predict(&model, &specimens, &with_features);
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("protocol default") && e.contains("--allow-protocol-mismatch"),
        "{e}"
    );
    let mut allowed = with_features.to_vec();
    allowed.push("--allow-protocol-mismatch");
    let out = predict(&model, &specimens, &allowed);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("going on"), "{}", stderr(&out));
    // The same protocol joins without a word about it.
    write_file(
        dir.path(),
        "features.csv.protocol.json",
        r#"{"protocol": "article"}"#,
    );
    let out = predict(&model, &specimens, &with_features);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("protocol"), "{}", stderr(&out));
    // --protocol overrides the sidecar.
    let csv = dir.path().join("t3.csv");
    std::fs::copy(table3(), &csv).unwrap();
    let other = dir.path().join("other");
    let out = semvis()
        .args(["train", "--csv"])
        .arg(&csv)
        .args([
            "--target",
            "y_carbide_content",
            "--features",
            "x1_temperature_c,x2_speed_mm_s",
            "--cv",
            "k=2",
            "--protocol",
            "custom-lab",
            "--out",
        ])
        .arg(&other)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let saved: serde_json::Value =
        serde_json::from_slice(&std::fs::read(other.join("model.json")).unwrap()).unwrap();
    assert_eq!(saved["protocol"], "custom-lab");
}
