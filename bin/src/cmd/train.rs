//! `semvis train`: fit MR, NN, GP and the hybrid on a table, cross-validate them, save the models.

use anyhow::{bail, Result};
use semvis::models::eval::{interval_coverage, train, Cv, MODEL_NAMES};
use semvis::models::hybrid::{Combination, Settings};
use semvis::models::report::train_json;
use semvis::models::Dataset;
use semvis::stats::Protocol;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// CSV file with a header row, one specimen per row (e.g. data/table3.csv).
    #[arg(long)]
    pub csv: PathBuf,
    #[command(flatten)]
    pub table_format: super::TableFormat,
    /// Target column (e.g. y_carbide_content, carbide content in %).
    #[arg(long)]
    pub target: String,
    /// Feature columns, comma-separated, in raw units (e.g. x1_temperature_c,x2_speed_mm_s,...).
    #[arg(long, value_delimiter = ',', required = true)]
    pub features: Vec<String>,
    /// Models to report: any of mr,nn,gp,hybrid (the mean baseline is always reported). All four
    /// are fitted, since the hybrid combines the other three.
    #[arg(long, value_delimiter = ',', default_value = "mr,nn,gp,hybrid")]
    pub models: Vec<String>,
    /// Cross-validation: `loo` (leave-one-out) or `k=N` folds; every fold refits every model.
    #[arg(long, default_value = "loo")]
    pub cv: String,
    /// Seed of the network's initial weights and of genetic programming.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// How the hybrid weighs MR, NN, GP and the training mean: equal (1/4 each), stacked
    /// (convex weights fitted on inner out-of-fold predictions) or auto (whichever of the two
    /// has the smaller error on the training rows' inner folds, chosen inside each outer fold, so
    /// the cross-validation stays honest; about four times the fits of equal).
    #[arg(long, default_value = "auto", value_name = "HOW")]
    pub combination: Combination,
    /// Prediction-interval level in percent (CV+ / jackknife+ from the cross-validation).
    #[arg(long, default_value_t = 90.0)]
    pub level: f64,
    /// Directory to save the trained models in (model.json), for `semvis predict`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of a text table.
    #[arg(long)]
    pub json: bool,
    /// Write a PNG of measured against in-sample predicted values, one panel per model (Fig. 9).
    #[arg(long, value_name = "PNG")]
    pub figure: Option<PathBuf>,
    /// Measurement protocol of the features (e.g. article), recorded in the model so that
    /// `predict --features` refuses features measured another way; default: the protocol in the
    /// CSV's sidecar (`<csv>.protocol.json`), if any.
    #[arg(long, value_name = "NAME")]
    pub protocol: Option<String>,
    /// Also measure how often the hybrid's intervals hold held-out targets: the whole training
    /// is rerun without each outer fold (one more training per fold; minutes for leave-one-out).
    #[arg(long)]
    pub coverage: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    for m in &args.models {
        if !MODEL_NAMES[..4].contains(&m.as_str()) {
            bail!("--models: unknown model {m:?} (expected mr, nn, gp, hybrid)");
        }
    }
    for (j, f) in args.features.iter().enumerate() {
        if args.features[..j].contains(f) {
            bail!("--features: {f:?} is given twice");
        }
    }
    let cv: Cv = args.cv.parse()?;
    if !(args.level > 0.0 && args.level < 100.0) {
        bail!("--level {} is not a percentage in (0, 100)", args.level);
    }
    let table = super::read_table(&args.csv, &args.table_format)?;
    // The dataset errors name the file already (a context would print it twice); the few that
    // cannot (row-shape checks) get it here.
    let data = Dataset::from_table(&table, &args.features, &args.target).map_err(|e| {
        let (msg, file) = (e.to_string(), args.csv.display().to_string());
        if msg.contains(&file) {
            anyhow::anyhow!(msg)
        } else {
            anyhow::anyhow!("{file}: {msg}")
        }
    })?;
    // The fits know nothing of the file; name it here.
    let protocol = match &args.protocol {
        Some(p) => Some(p.clone()),
        None => Protocol::of_table(&args.csv)?.map(|p| p.protocol),
    };
    let settings = Settings {
        combination: args.combination,
        ..Settings::with_seed(args.seed)
    };
    let mut trained = train(&data, &settings, cv, 1.0 - args.level / 100.0)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.csv.display()))?;
    trained.protocol = protocol;
    if args.coverage {
        let c = interval_coverage(&data, &settings, cv, 1.0 - args.level / 100.0)
            .map_err(|e| anyhow::anyhow!("{}: {e}", args.csv.display()))?;
        eprintln!(
            "semvis: held-out coverage of the {} % intervals: {} of {} rows ({:.1} %)",
            args.level,
            c.covered,
            c.rows,
            100.0 * c.fraction()
        );
        trained.coverage = Some(c);
    }
    if let Some(dir) = &args.out {
        trained.save(dir)?;
        eprintln!(
            "semvis: models saved in {}",
            dir.join("model.json").display()
        );
    }
    if let Some(path) = &args.figure {
        let preds: Vec<(&str, &[f64])> = MODEL_NAMES[..4]
            .iter()
            .zip(&trained.in_sample)
            .map(|(n, p)| (*n, p.as_slice()))
            .collect();
        let held_out: Vec<&[f64]> = trained.cross_validated[..4]
            .iter()
            .map(Vec::as_slice)
            .collect();
        let title = format!(
            "{}: measured vs predicted (filled: in-sample, open: {} out-of-fold)",
            data.target, cv
        );
        semvis::figures::measured_vs_predicted(&trained.measured, &preds, &held_out, path, &title)?;
        eprintln!("semvis: figure written to {}", path.display());
    }
    let report = train_json(&trained, &args.models)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{} rows, target {}, cross-validation {}; precision = 100 (1 - mean |m - p| / m), %",
        data.len(),
        data.target,
        cv
    );
    println!(
        "{:<8} {:>10} {:>10} {:>8} {:>8} {:>8}",
        "model", "in-sample", "cv", "rmse_cv", "mae_cv", "tau_cv"
    );
    for (name, m) in report["models"].as_object().into_iter().flatten() {
        let f = |k: &str| m[k].as_f64().map_or("-".to_string(), |v| format!("{v:.2}"));
        let tau = m["kendall_tau_cv"]
            .as_f64()
            .map_or("-".to_string(), |v| format!("{v:.3}"));
        println!(
            "{:<8} {:>10} {:>10} {:>8} {:>8} {:>8}",
            name,
            f("precision_in_sample"),
            f("precision_cv"),
            f("rmse_cv"),
            f("mae_cv"),
            tau
        );
    }
    for (name, m) in report["models"].as_object().into_iter().flatten() {
        if let Some(text) = m
            .get("formula")
            .or(m.get("description"))
            .and_then(|v| v.as_str())
        {
            println!("{name}: {text}");
        }
        if let Some(a) = m.get("article_eq2") {
            println!(
                "mr (article eq. 2 on these data): precision {:.2} %",
                a["precision_in_sample"].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
