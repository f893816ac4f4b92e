//! `semvis reproduce`: the article's printed numbers recomputed from its tables, side by side.

use anyhow::Result;
use semvis::models::report::table3_models;
use semvis::stats::reproduce::article_checks;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Folder with the article's tables (table3.csv to table6.csv).
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Print one JSON object: `checks` (section, name, ours, article, tolerance, matches) and
    /// `models` (our models' precisions, or null with --no-models).
    #[arg(long)]
    pub json: bool,
    /// Skip the section that trains our four models on Table 3 (it takes some 15-30 s).
    #[arg(long)]
    pub no_models: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    // Later stages (e.g. the models) extend this list with their own `reproduce::Check`s.
    let checks = article_checks(&args.data)?;
    let failed = checks.iter().filter(|c| !c.matches).count();
    // Our models are not expected to equal the article's: they are shown beside its precisions, and
    // the cross-validated column is the honest one (the article measured on its training data).
    let models = if args.no_models {
        None
    } else {
        Some(table3_models(&args.data)?)
    };
    if args.json {
        let json = serde_json::json!({ "checks": checks, "models": models });
        println!("{}", serde_json::to_string_pretty(&json)?);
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
        if let Some(rows) = &models {
            println!("\nOur models on Table 3 (seed 0, the article's settings; precision %)");
            println!(
                "  {:<8} {:>12} {:>16} {:>10}",
                "model", "in-sample", "leave-one-out", "article"
            );
            for r in rows {
                let article = r
                    .article_precision
                    .map_or_else(|| "-".to_owned(), |p| format!("{p:.2}"));
                println!(
                    "  {:<8} {:>12.2} {:>16.2} {:>10}",
                    r.model, r.precision_in_sample, r.precision_loo, article
                );
            }
        }
    }
    if failed > 0 {
        eprintln!("semvis: {failed} value(s) do not match the article");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
