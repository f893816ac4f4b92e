//! `semvis stats`: the ten descriptive statistics of the article's Table 6 for a table's columns.

use anyhow::{Context, Result};
use semvis::stats::{descriptive, Descriptive, Table};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// CSV file with a header row (e.g. data/table5.csv).
    #[arg(long)]
    pub csv: PathBuf,
    #[command(flatten)]
    pub table_format: super::TableFormat,
    /// Comma-separated column names (default: every column); non-numeric ones are skipped.
    #[arg(long, value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Print one JSON object: column name -> the ten statistics (null where undefined).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let table = super::read_table(&args.csv, &args.table_format)?;
    let names = match &args.columns {
        Some(cols) => {
            for c in cols {
                table.column_index(c)?;
            }
            cols.clone()
        }
        None => table.headers.clone(),
    };
    let mut results: Vec<(String, Descriptive)> = Vec::new();
    for name in &names {
        // A column asked for by name must be numeric; without --columns only a text column
        // (at most half its cells parse as numbers, e.g. `specimen`) is skipped: a mostly numeric
        // column with a NaN or blank cell is a data error, reported by numeric_column.
        if args.columns.is_none() && !mostly_numeric(&table, table.column_index(name)?) {
            eprintln!(
                "semvis: note: {}: column {name:?} is not numeric; skipped",
                args.csv.display()
            );
            continue;
        }
        let values = table.numeric_column(name)?;
        let d = descriptive(&values)
            .with_context(|| format!("{}: column {name:?}", args.csv.display()))?;
        results.push((name.clone(), d));
    }
    if results.is_empty() {
        anyhow::bail!(
            "{}: no numeric column to describe (columns: {})",
            args.csv.display(),
            table.headers.join(", ")
        );
    }
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = results
            .iter()
            .map(|(n, d)| Ok((n.clone(), serde_json::to_value(d)?)))
            .collect::<Result<_, serde_json::Error>>()?;
        println!("{}", serde_json::to_string_pretty(&map)?);
    } else {
        let w = Descriptive::NAMES
            .iter()
            .map(|n| n.len())
            .max()
            .unwrap_or(0);
        print!("{:<w$}", "statistic");
        for (n, _) in &results {
            print!(" {n:>20}");
        }
        println!();
        for stat in Descriptive::NAMES {
            print!("{stat:<w$}");
            for (_, d) in &results {
                match d.get(stat).flatten() {
                    Some(v) => print!(" {v:>20.7}"),
                    None => print!(" {:>20}", "undefined"),
                }
            }
            println!();
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Whether more than half of column `c`'s cells parse as numbers (NaN and infinities count, so a
/// numeric column with a bad cell is not mistaken for a text column).
fn mostly_numeric(table: &Table, c: usize) -> bool {
    let n = table
        .rows
        .iter()
        .filter(|r| r[c].trim().parse::<f64>().is_ok())
        .count();
    2 * n > table.rows.len()
}
