//! `semvis correlate`: Kendall's tau-b (and p-value), Pearson's r and Spearman's rho of two columns.

use anyhow::{Context, Result};
use semvis::stats::correlate;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// CSV file with a header row.
    #[arg(long)]
    pub csv: PathBuf,
    #[command(flatten)]
    pub table_format: super::TableFormat,
    /// First column.
    #[arg(long)]
    pub x: String,
    /// Second column.
    #[arg(long)]
    pub y: String,
    /// Print one JSON object (kendall_tau, kendall_p, pearson_r, spearman_rho).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let table = super::read_table(&args.csv, &args.table_format)?;
    let x = table.numeric_column(&args.x)?;
    let y = table.numeric_column(&args.y)?;
    let c = correlate(&x, &y).with_context(|| {
        format!(
            "{}: columns {:?} and {:?}",
            args.csv.display(),
            args.x,
            args.y
        )
    })?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        println!("{} vs {} ({} pairs)", args.x, args.y, x.len());
        println!(
            "Kendall tau-b  {:>10.6}  (p = {:.6})",
            c.kendall_tau, c.kendall_p
        );
        println!("Pearson r      {:>10.6}", c.pearson_r);
        println!("Spearman rho   {:>10.6}", c.spearman_rho);
    }
    Ok(ExitCode::SUCCESS)
}
