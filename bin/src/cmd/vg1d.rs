//! `semvis vg1d`: the natural (or horizontal) visibility graph of a 1D series.

use anyhow::{Context, Result};
use semvis::visibility::series::{visibility_counts, visibility_graph};
use semvis::visibility::{export, Criterion};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The series: a 1D NumPy .npy array (or (n, 1), (1, n)), or text with one number per line.
    pub series: PathBuf,
    /// Horizontal visibility (every point between strictly below both ends) instead of natural.
    #[arg(long)]
    pub horizontal: bool,
    /// Write the edge list ("i j" per line, series indices, each edge once) to this file.
    #[arg(long, value_name = "FILE")]
    pub edges: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let y = semvis::image::series::read_series(&args.series)?;
    let criterion = if args.horizontal {
        Criterion::Horizontal
    } else {
        Criterion::Natural
    };
    let counts = match &args.edges {
        Some(path) => {
            let g = visibility_graph(&y, criterion)?;
            let mut buf = Vec::new();
            export::write_edge_list(&g, &mut buf)?;
            semvis::output::write_atomic(path, &buf)
                .with_context(|| format!("writing {}", path.display()))?;
            g.counts()
        }
        None => visibility_counts(&y, criterion)?,
    };
    if args.json {
        let out = json!({
            "file": args.series.display().to_string(),
            "criterion": criterion.name(),
            "nodes": counts.node_count(),
            "edges": counts.edges,
            "density": counts.density(),
            "mean_degree": counts.mean_degree(),
            "max_degree": counts.max_degree(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: {} points, {} visibility graph, {} edges, mean degree {:.4}",
            args.series.display(),
            counts.node_count(),
            criterion.name(),
            counts.edges,
            counts.mean_degree().unwrap_or(0.0)
        );
    }
    Ok(ExitCode::SUCCESS)
}
