//! `semvis predict`: carbide content of new specimens from models saved by `semvis train`.

use anyhow::{Context, Result};
use semvis::models::data::{feature_rows, specimen_ids};
use semvis::models::eval::Trained;
use semvis::stats::Table;
use std::fmt::Write as _;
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
}

pub fn run(args: Args) -> Result<ExitCode> {
    let trained = Trained::load(&args.model)?;
    let table = Table::read(&args.csv)?;
    let rows = feature_rows(&table, &trained.features)?;
    let ids = specimen_ids(&table);
    let mut csv = String::new();
    if ids.is_some() {
        csv.push_str("specimen,");
    }
    csv.push_str("prediction,lower,upper,mr,nn,gp\n");
    for (r, row) in rows.iter().enumerate() {
        let p = trained
            .predict_row(row)
            .with_context(|| format!("{}: row {}", args.csv.display(), r + 1))?;
        if let Some(ids) = &ids {
            write!(csv, "{},", ids[r])?;
        }
        // Shortest round-trip formatting: the numbers parse back to the same f64.
        writeln!(
            csv,
            "{},{},{},{},{},{}",
            p.hybrid, p.lower, p.upper, p.mr, p.nn, p.gp
        )?;
    }
    match &args.out {
        Some(path) => semvis::output::write_atomic(path, csv.as_bytes())
            .with_context(|| format!("{}: cannot write predictions", path.display()))?,
        None => print!("{csv}"),
    }
    Ok(ExitCode::SUCCESS)
}
