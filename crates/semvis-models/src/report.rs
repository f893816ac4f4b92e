//! Reports of trained models: the `train` command's JSON object and the models section of
//! `semvis reproduce` (our four models on Table 3 beside the article's precisions).

use crate::data::{Dataset, ModelError};
use crate::eval::{train, Cv, Trained, MODEL_NAMES};
use crate::hybrid::Settings;
use crate::mr::{article_eq2, ARTICLE_EQ2};
use serde_json::{json, Map, Value};
use std::path::Path;

/// Table 3's feature columns x1..x6, in the article's order.
pub const TABLE3_FEATURES: [&str; 6] = [
    "x1_temperature_c",
    "x2_speed_mm_s",
    "x3_complexity_2d",
    "x4_complexity_3d",
    "x5_density_3d_vn",
    "x6_carbides",
];

/// Table 3's target column (carbide content, %).
pub const TABLE3_TARGET: &str = "y_carbide_content";

/// The article's printed precisions (section 3), percent.
pub const ARTICLE_PRECISION: [(&str, f64); 4] = [
    ("mr", 80.87),
    ("nn", 90.57),
    ("gp", 85.57),
    ("hybrid", 62.98),
];

/// The `train --json` object: key `models` maps each of `selected` (names from [`MODEL_NAMES`];
/// `mean` is always added) to its metrics, formula or description and in-sample predictions.
pub fn train_json(t: &Trained, selected: &[String]) -> Result<Value, ModelError> {
    let mut models = Map::new();
    for (m, name) in MODEL_NAMES.iter().enumerate() {
        if *name != "mean" && !selected.iter().any(|s| s == name) {
            continue;
        }
        let (ins, cv) = t.metrics_of(m)?;
        let mut o = Map::new();
        o.insert("precision_in_sample".into(), json!(ins.precision));
        o.insert("precision_cv".into(), json!(cv.precision));
        // Everything the models choose from the data (the hybrid's weights or committee) is
        // chosen inside each outer fold; the learners' settings are fixed (the article's Tables
        // 1 and 2), so the cross-validation above is the nested one.
        o.insert("precision_nested_cv".into(), json!(cv.precision));
        o.insert(
            "interval_coverage_cv".into(),
            match (*name, &t.coverage) {
                ("hybrid", Some(c)) => json!(c.fraction()),
                _ => Value::Null,
            },
        );
        o.insert("rmse_in_sample".into(), json!(ins.rmse));
        o.insert("rmse_cv".into(), json!(cv.rmse));
        o.insert("mae_in_sample".into(), json!(ins.mae));
        o.insert("mae_cv".into(), json!(cv.mae));
        o.insert("kendall_tau_in_sample".into(), json!(ins.kendall_tau));
        o.insert("kendall_tau_cv".into(), json!(cv.kendall_tau));
        o.insert("pearson_in_sample".into(), json!(ins.pearson));
        o.insert("pearson_cv".into(), json!(cv.pearson));
        o.insert("predictions_in_sample".into(), json!(t.in_sample[m]));
        o.insert("predictions_cv".into(), json!(t.cross_validated[m]));
        let b = &t.hybrid.bases;
        match *name {
            "mr" => {
                o.insert("formula".into(), json!(b.mr.formula()));
                let mut c = Map::new();
                c.insert("intercept".into(), json!(b.mr.intercept));
                for (f, v) in b.mr.features.iter().zip(&b.mr.coefficients) {
                    c.insert(f.clone(), json!(v));
                }
                o.insert("coefficients".into(), Value::Object(c));
                o.insert("std_errors".into(), json!(b.mr.std_errors));
                o.insert("p_values".into(), json!(b.mr.p_values));
                o.insert("r_squared".into(), json!(b.mr.r_squared));
                o.insert("adj_r_squared".into(), json!(b.mr.adj_r_squared));
                if t.features.iter().map(String::as_str).eq(TABLE3_FEATURES) {
                    let pred: Vec<f64> = t.hybrid_rows().iter().map(|r| article_eq2(r)).collect();
                    let p = semvis_stats::article_precision(&t.measured, &pred)
                        .map_err(|e| ModelError::Stats(e.to_string()))?;
                    o.insert(
                        "article_eq2".into(),
                        json!({ "coefficients": ARTICLE_EQ2, "precision_in_sample": p }),
                    );
                }
            }
            "nn" => {
                o.insert("description".into(), json!(b.nn.description()));
            }
            "gp" => {
                o.insert("formula".into(), json!(b.gp.formula()));
                o.insert("tree_nodes".into(), json!(b.gp.tree.nodes.len()));
                o.insert("tree_depth".into(), json!(b.gp.tree.depth()));
            }
            "hybrid" => {
                o.insert("description".into(), json!(t.hybrid.description()));
                o.insert("weights".into(), json!({"mr": t.hybrid.weights[0], "nn": t.hybrid.weights[1], "gp": t.hybrid.weights[2], "mean": t.hybrid.weights[3]}));
                o.insert(
                    "interval".into(),
                    json!(format!(
                        "CV+ (jackknife+ for loo) at {} %",
                        100.0 * (1.0 - t.alpha)
                    )),
                );
            }
            _ => {
                o.insert(
                    "description".into(),
                    json!(format!("Y = {} (mean of the training targets)", b.mean)),
                );
            }
        }
        models.insert((*name).into(), Value::Object(o));
    }
    Ok(json!({
        "rows": t.measured.len(),
        "target": t.target,
        "features": t.features,
        "cv": t.cv.to_string(),
        "seed": t.settings.gp.seed,
        "specimens": t.ids,
        "interval_coverage": t.coverage.as_ref().map(|c| json!({
            "level": c.level,
            "covered": c.covered,
            "rows": c.rows,
            "intervals": c.intervals,
        })),
        "models": models,
    }))
}

/// One row of the models section of `semvis reproduce`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ReproRow {
    /// mr, nn, gp, hybrid or mean.
    pub model: String,
    /// Our precision on the data the model was fitted on, percent.
    pub precision_in_sample: f64,
    /// Our leave-one-out precision (refit per fold), percent.
    pub precision_loo: f64,
    /// The article's printed precision, percent (None for the mean baseline).
    pub article_precision: Option<f64>,
}

/// Trains all models on `data_dir/table3.csv` (seed 0, the article's settings) with leave-one-out
/// and returns one row per model beside the article's precisions. Takes some 15-30 s in release.
pub fn table3_models(data_dir: &Path) -> Result<Vec<ReproRow>, ModelError> {
    let table = semvis_stats::Table::read(data_dir.join("table3.csv"))?;
    let features: Vec<String> = TABLE3_FEATURES.iter().map(|s| s.to_string()).collect();
    let data = Dataset::from_table(&table, &features, TABLE3_TARGET)?;
    let t = train(&data, &Settings::with_seed(0), Cv::Loo, 0.1)?;
    MODEL_NAMES
        .iter()
        .enumerate()
        .map(|(m, name)| {
            let (ins, cv) = t.metrics_of(m)?;
            Ok(ReproRow {
                model: (*name).into(),
                precision_in_sample: ins.precision,
                precision_loo: cv.precision,
                article_precision: ARTICLE_PRECISION.iter().find(|a| a.0 == *name).map(|a| a.1),
            })
        })
        .collect()
}
