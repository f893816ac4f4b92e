//! `semvis predict`: carbide content of new specimens from models saved by `semvis train`.

use anyhow::{Context, Result};
use semvis::models::data::{feature_rows, specimen_ids};
use semvis::models::eval::Trained;
use semvis::stats::Table;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Directory written by `semvis train --out` (or its model.json).
    #[arg(long)]
    pub model: PathBuf,
    /// CSV with the feature columns the models were trained on (extra columns are ignored).
    #[arg(long)]
    pub csv: PathBuf,
    /// Write the predictions CSV here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// features.csv of `semvis analyze`: sets x3_complexity_2d (= d2_box), x4_complexity_3d (= d3)
    /// and x5_density_3d_vn (= density) of each --csv specimen to the mean over its images. An
    /// image belongs to a specimen by its `specimen` cell if the file has that column, else by its
    /// file name up to the first `_`, `-`, `.` or space (S1_01.tif -> S1). Unmatched specimens
    /// (left out) and images are listed on stderr.
    #[arg(long, value_name = "FILE")]
    pub features: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let trained = Trained::load(&args.model)?;
    let mut table = Table::read(&args.csv)?;
    if let Some(f) = &args.features {
        let joined = semvis::pipeline::join_features(
            &table,
            &Table::read(f)?,
            "specimen",
            &semvis::pipeline::DEFAULT_JOIN_MAP,
        )?;
        if !joined.unmatched_specimens.is_empty() {
            eprintln!(
                "semvis predict: {} specimens without an image in {}, left out: {}",
                joined.unmatched_specimens.len(),
                f.display(),
                joined.unmatched_specimens.join(", ")
            );
        }
        if !joined.unmatched_images.is_empty() {
            eprintln!(
                "semvis predict: {} images of no specimen in {}: {}",
                joined.unmatched_images.len(),
                args.csv.display(),
                joined.unmatched_images.join(", ")
            );
        }
        table = joined.table;
    }
    let rows = feature_rows(&table, &trained.features)?;
    let ids = specimen_ids(&table);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["prediction", "lower", "upper", "mr", "nn", "gp"];
    if ids.is_some() {
        header.insert(0, "specimen");
    }
    w.write_record(&header)?;
    for (r, row) in rows.iter().enumerate() {
        let p = trained
            .predict_row(row)
            .with_context(|| format!("{}: row {}", args.csv.display(), r + 1))?;
        // Shortest round-trip formatting: the numbers parse back to the same f64.
        let mut record: Vec<String> = [p.hybrid, p.lower, p.upper, p.mr, p.nn, p.gp]
            .iter()
            .map(|v| v.to_string())
            .collect();
        if let Some(ids) = &ids {
            record.insert(0, ids[r].clone());
        }
        w.write_record(&record)?;
    }
    let csv = w.into_inner().context("predictions CSV")?;
    match &args.out {
        Some(path) => semvis::output::write_atomic(path, &csv)
            .with_context(|| format!("{}: cannot write predictions", path.display()))?,
        None => std::io::Write::write_all(&mut std::io::stdout(), &csv)?,
    }
    Ok(ExitCode::SUCCESS)
}
