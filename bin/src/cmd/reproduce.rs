//! `semvis reproduce`: the article's printed numbers recomputed from its tables, side by side.

use anyhow::Result;
use semvis::stats::reproduce::article_checks;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Folder with the article's tables (table3.csv to table6.csv).
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Print the checks as a JSON array (section, name, ours, article, tolerance, matches).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    // Later stages (e.g. the models) extend this list with their own `reproduce::Check`s.
    let checks = article_checks(&args.data)?;
    let failed = checks.iter().filter(|c| !c.matches).count();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&checks)?);
    } else {
        let w = checks.iter().map(|c| c.name.len()).max().unwrap_or(4);
        let mut section = "";
        for c in &checks {
            if c.section != section {
                section = &c.section;
                println!("\n{section}");
                println!(
                    "  {:<w$} {:>18} {:>18} {:>12}  match",
                    "value", "ours", "article", "tolerance"
                );
            }
            println!(
                "  {:<w$} {:>18.7} {:>18.7} {:>12} {}",
                c.name,
                c.ours,
                c.article,
                c.tolerance,
                if c.matches { "  yes" } else { "  NO" }
            );
        }
        println!(
            "\n{} of {} values match the article",
            checks.len() - failed,
            checks.len()
        );
    }
    if failed > 0 {
        eprintln!("semvis: {failed} value(s) do not match the article");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
