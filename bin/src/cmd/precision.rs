//! `semvis precision`: the article's precision of predicted columns against a measured one.

use anyhow::{Context, Result};
use semvis::stats::article_precision;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// CSV file with a header row (e.g. data/table4.csv).
    #[arg(long)]
    pub csv: PathBuf,
    #[command(flatten)]
    pub table_format: super::TableFormat,
    /// Column of measured values (none may be 0).
    #[arg(long)]
    pub measured: String,
    /// Comma-separated columns of predictions.
    #[arg(long, value_delimiter = ',', required = true)]
    pub predicted: Vec<String>,
    /// Print one JSON object: predicted column -> precision in percent.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let table = super::read_table(&args.csv, &args.table_format)?;
    let measured = table.numeric_column(&args.measured)?;
    let mut out = serde_json::Map::new();
    for col in &args.predicted {
        let predicted = table.numeric_column(col)?;
        let p = article_precision(&measured, &predicted).with_context(|| {
            format!(
                "{}: precision of {col:?} against {:?}",
                args.csv.display(),
                args.measured
            )
        })?;
        if !args.json {
            println!("{col:<12} {p:>8.2} %");
        }
        out.insert(col.clone(), p.into());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(ExitCode::SUCCESS)
}
