//! `semvis triads`: triadic census and size of a graph given as an edge list.

use anyhow::{Context, Result};
use semvis::measures::edgelist::{read_edge_list, EdgeListError};
use semvis::measures::triads::census_report;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Edge list: one "u v" pair of node ids (integers from 0) per line; `#` starts a comment.
    /// Loops and repeated pairs are dropped.
    #[arg(long)]
    pub edges: PathBuf,
    /// Read each line as an arc u -> v (a pair listed both ways is a mutual dyad); default: the
    /// graph is undirected and every edge is a mutual dyad.
    #[arg(long)]
    pub directed: bool,
    /// Number of nodes, counting isolated ones (default: largest id + 1, at most 2^24; give it
    /// explicitly for a larger graph).
    #[arg(long)]
    pub nodes: Option<usize>,
    /// Print one JSON object (nodes, edges, density, triangles, triad_census).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let list = read_edge_list(&args.edges, args.nodes).map_err(|e| {
        let hint = matches!(e, EdgeListError::ImplicitTooLarge { .. });
        let e = anyhow::Error::from(e);
        if hint {
            e.context("pass --nodes N to declare the node count")
        } else {
            e
        }
    })?;
    let report = census_report(list.nodes, &list.edges, args.directed)
        .with_context(|| args.edges.display().to_string())?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let kind = if args.directed { "arcs" } else { "edges" };
        println!(
            "{}: {} nodes, {} {kind}, density {}, {} triangles",
            args.edges.display(),
            report.nodes,
            report.edges,
            report
                .density
                .map_or("undefined".to_owned(), |d| format!("{d:.6}")),
            report.triangles
        );
        for (name, count) in report.triad_census.iter() {
            println!("{name:>5} {count:>24}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
