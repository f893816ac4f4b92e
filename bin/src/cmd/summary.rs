//! `semvis summary`: descriptive statistics of a table's numeric columns.

use anyhow::Result;
use semvis::stats::describe;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// CSV file with a header row (e.g. data/table3.csv).
    pub csv: PathBuf,
    #[command(flatten)]
    pub table_format: super::TableFormat,
    /// Print one JSON object (column name -> statistics) instead of a text table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let table = super::read_table(&args.csv, &args.table_format)?;
    let mut summaries = Vec::new();
    for (c, name) in table.headers.iter().enumerate() {
        if !table.is_numeric(c) {
            eprintln!(
                "semvis: note: {}: column {name:?} is not numeric; skipped",
                args.csv.display()
            );
            continue;
        }
        let values = table.numeric_column(name)?;
        if let Some(s) = describe(&values) {
            summaries.push((name.clone(), s));
        }
    }
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = summaries
            .iter()
            .map(|(n, s)| {
                (
                    n.clone(),
                    serde_json::to_value(s).expect("summary serialises"),
                )
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&map)?);
    } else {
        println!("{} ({} rows)", args.csv.display(), table.len());
        let w = summaries.iter().map(|(n, _)| n.len()).max().unwrap_or(6);
        println!(
            "{:<w$} {:>6} {:>12} {:>12} {:>12} {:>12} {:>12}",
            "column", "count", "mean", "std dev", "min", "median", "max"
        );
        for (name, s) in &summaries {
            println!(
                "{:<w$} {:>6} {:>12.4} {:>12.4} {:>12.4} {:>12.4} {:>12.4}",
                name, s.count, s.mean, s.standard_deviation, s.min, s.median, s.max
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
