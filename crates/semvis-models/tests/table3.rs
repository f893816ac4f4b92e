//! Acceptance checks of the models on the article's Table 3 (data/table3.csv).

use semvis_models::eval::{train, Cv, MODEL_NAMES};
use semvis_models::hybrid::Settings;
use semvis_models::mr::Mr;
use semvis_models::report::{TABLE3_FEATURES, TABLE3_TARGET};
use semvis_models::Dataset;
use std::path::Path;

fn table3() -> Dataset {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/table3.csv");
    let table = semvis_stats::Table::read(path).unwrap();
    let features: Vec<String> = TABLE3_FEATURES.iter().map(|s| s.to_string()).collect();
    Dataset::from_table(&table, &features, TABLE3_TARGET).unwrap()
}

/// Least squares by the normal equations on standardised columns (so that x1 ~ 1e3 and
/// x5 ~ 0.2 do not ruin the conditioning), Gaussian elimination with partial pivoting in f64,
/// mapped back to raw units. Independent of linfa's SVD-based solver.
#[allow(clippy::needless_range_loop)] // index form mirrors the algebra
fn normal_equations(x: &[Vec<f64>], y: &[f64]) -> (f64, Vec<f64>) {
    let n = x.len();
    let p = x[0].len();
    let mean: Vec<f64> = (0..p)
        .map(|j| x.iter().map(|r| r[j]).sum::<f64>() / n as f64)
        .collect();
    let sd: Vec<f64> = (0..p)
        .map(|j| (x.iter().map(|r| (r[j] - mean[j]).powi(2)).sum::<f64>() / n as f64).sqrt())
        .collect();
    let ym = y.iter().sum::<f64>() / n as f64;
    let z: Vec<Vec<f64>> = x
        .iter()
        .map(|r| (0..p).map(|j| (r[j] - mean[j]) / sd[j]).collect())
        .collect();
    let mut a = vec![vec![0.0; p + 1]; p];
    for i in 0..p {
        for j in 0..p {
            a[i][j] = z.iter().map(|r| r[i] * r[j]).sum();
        }
        a[i][p] = z.iter().zip(y).map(|(r, y)| r[i] * (y - ym)).sum();
    }
    for c in 0..p {
        let piv = (c..p)
            .max_by(|&u, &v| a[u][c].abs().total_cmp(&a[v][c].abs()))
            .unwrap();
        a.swap(c, piv);
        for r in 0..p {
            if r != c {
                let f = a[r][c] / a[c][c];
                for k in c..=p {
                    a[r][k] -= f * a[c][k];
                }
            }
        }
    }
    let b: Vec<f64> = (0..p).map(|j| a[j][p] / a[j][j] / sd[j]).collect();
    let intercept = ym - (0..p).map(|j| b[j] * mean[j]).sum::<f64>();
    (intercept, b)
}

fn precision(m: &[f64], p: &[f64]) -> f64 {
    // Independent of semvis-stats: 100 (1 - mean |m - p| / m).
    100.0
        * (1.0
            - m.iter()
                .zip(p)
                .map(|(m, p)| ((m - p) / m).abs())
                .sum::<f64>()
                / m.len() as f64)
}

#[test]
fn mr_coefficients_equal_normal_equations() {
    let d = table3();
    let mr = Mr::fit(&d).unwrap();
    let (a, b) = normal_equations(&d.x, &d.y);
    let rel = |u: f64, v: f64| (u - v).abs() / v.abs();
    assert!(
        rel(mr.intercept, a) < 1e-8,
        "intercept {} vs {a}",
        mr.intercept
    );
    for (j, (ours, reference)) in mr.coefficients.iter().zip(&b).enumerate() {
        assert!(
            rel(*ours, *reference) < 1e-8,
            "x{}: {ours} vs {reference}",
            j + 1
        );
    }
    let se = mr.std_errors.as_ref().unwrap();
    let pv = mr.p_values.as_ref().unwrap();
    assert_eq!(se.len(), 7);
    assert!(pv.iter().all(|p| (0.0..=1.0).contains(p)));
    assert!(mr.r_squared > 0.0 && mr.r_squared < 1.0);
    assert!(mr.adj_r_squared.unwrap() < mr.r_squared);
}

#[test]
#[cfg_attr(
    not(feature = "torch"),
    ignore = "trains the network: needs --features torch"
)]
fn in_sample_at_least_the_article_and_hybrid_wins_leave_one_out() {
    let d = table3();
    let t = train(&d, &Settings::with_seed(0), Cv::Loo, 0.1).unwrap();
    let idx = |name: &str| MODEL_NAMES.iter().position(|m| *m == name).unwrap();
    let ins = |name: &str| precision(&d.y, &t.in_sample[idx(name)]);
    let loo = |name: &str| precision(&d.y, &t.cross_validated[idx(name)]);
    assert!(ins("mr") >= 80.87, "MR in-sample {}", ins("mr"));
    assert!(ins("nn") >= 90.57, "NN in-sample {}", ins("nn"));
    assert!(ins("gp") >= 85.57, "GP in-sample {}", ins("gp"));
    for other in ["mr", "nn", "gp", "mean"] {
        assert!(
            loo("hybrid") > loo(other),
            "hybrid LOO {} vs {other} {}",
            loo("hybrid"),
            loo(other)
        );
    }
    // The leave-one-out mean predictor is (sum - y_i) / (n - 1): checks that folds hold row i out.
    let sum: f64 = d.y.iter().sum();
    for (i, y) in d.y.iter().enumerate() {
        assert!((t.cross_validated[idx("mean")][i] - (sum - y) / 21.0).abs() < 1e-12);
    }
    // CV+ intervals contain the hybrid's prediction and are ordered.
    for row in &d.x {
        let p = t.predict_row(row).unwrap();
        assert!(p.lower <= p.hybrid && p.hybrid <= p.upper, "{p:?}");
    }
    // Sanity check of the interval width: most measured values fall inside the 90 % intervals
    // (a guarantee holds only for new rows; these are training rows, 80 % is a loose floor).
    let covered = (0..d.len())
        .filter(|&i| {
            let p = t.predict_row(&d.x[i]).unwrap();
            p.lower <= d.y[i] && d.y[i] <= p.upper
        })
        .count();
    assert!(
        covered as f64 >= 0.8 * d.len() as f64,
        "covered {covered} of 22"
    );
}

mod from_table_checks {
    use semvis_models::Dataset;
    use semvis_stats::Table;

    fn table(csv: &str) -> Table {
        Table::from_bytes("t.csv", csv.as_bytes()).unwrap()
    }

    fn err(csv: &str, features: &[&str]) -> String {
        let f: Vec<String> = features.iter().map(|s| s.to_string()).collect();
        Dataset::from_table(&table(csv), &f, "y")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn zero_target_names_file_column_and_row() {
        let e = err("a,b,y\n1,2,5\n2,5,0\n3,1,4\n", &["a", "b"]);
        assert!(
            e.contains("t.csv") && e.contains("data row 2") && e.contains("\"y\""),
            "{e}"
        );
    }

    #[test]
    fn duplicate_feature_name_is_named() {
        let e = err("a,b,y\n1,2,5\n2,5,3\n3,1,4\n", &["a", "a"]);
        assert!(e.contains("\"a\" is named twice"), "{e}");
    }

    #[test]
    fn constant_and_identical_columns_are_named() {
        let e = err("a,b,c,y\n1,7,1,5\n2,7,2,3\n3,7,3,4\n", &["a", "b"]);
        assert!(e.contains("\"b\" is constant (7)"), "{e}");
        let e = err("a,b,c,y\n1,7,1,5\n2,8,2,3\n3,6,3,4\n", &["a", "b", "c"]);
        assert!(e.contains("\"a\" and \"c\" hold the same values"), "{e}");
    }

    #[test]
    fn varied_distinct_columns_pass() {
        let f = vec!["a".to_string(), "b".to_string()];
        let d = Dataset::from_table(&table("a,b,y\n1,2,5\n2,5,3\n3,1,4\n"), &f, "y").unwrap();
        assert_eq!(d.len(), 3);
    }
}
