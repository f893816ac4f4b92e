//! `semvis join`: image features averaged per specimen into a specimen table (the table `train`
//! calibrates on and `predict` predicts from), as `predict --features` joins them.

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The specimen table: a `specimen` column and any others (process parameters, measured
    /// carbide content).
    #[arg(long, value_name = "CSV")]
    pub specimens: PathBuf,
    /// features.csv of `semvis analyze`: each image belongs to a specimen by its `specimen`
    /// column (the run's --specimen-from), else by its file-name prefix.
    #[arg(long, value_name = "FILE")]
    pub features: PathBuf,
    /// Feature columns to average per specimen besides the article's x3, x4, x5 (which are
    /// always joined), comma-separated, e.g. area_fraction,particles_per_um2.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub columns: Vec<String>,
    #[command(flatten)]
    pub table_format: super::TableFormat,
    /// Write the joined table here (atomically; with the features' protocol sidecar beside it,
    /// so `train --csv` records it) instead of standard output.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let specimens = super::read_table(&args.specimens, &args.table_format)?;
    let features = super::read_table(&args.features, &args.table_format)?;
    let mut map: Vec<(&str, &str)> = semvis::pipeline::join_map_for(&features);
    for c in args.columns.iter().map(|c| c.trim()) {
        if !map.iter().any(|(to, _)| *to == c) {
            map.push((c, c));
        }
    }
    let joined = semvis::pipeline::join_features(&specimens, &features, "specimen", &map)?;
    super::note_unmatched("join", &joined, &args.features, &args.specimens);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&joined.table.headers)?;
    for row in &joined.table.rows {
        w.write_record(row)?;
    }
    let bytes = w.into_inner().context("writing the joined table")?;
    match &args.out {
        None => {
            use std::io::Write;
            std::io::stdout().write_all(&bytes)?;
        }
        Some(path) => {
            semvis::output::write_atomic(path, &bytes)
                .with_context(|| format!("writing {}", path.display()))?;
            // The features' protocol travels with the table made of them.
            let sidecar = |p: &std::path::Path| {
                let mut s = p.as_os_str().to_owned();
                s.push(".protocol.json");
                PathBuf::from(s)
            };
            if let Ok(protocol) = std::fs::read(sidecar(&args.features)) {
                semvis::output::write_atomic(sidecar(path), &protocol)
                    .with_context(|| format!("writing {}", sidecar(path).display()))?;
            }
        }
    }
    eprintln!(
        "semvis join: {} specimens ({} images) joined",
        joined.images_per_specimen.len(),
        joined
            .images_per_specimen
            .iter()
            .map(|(_, n)| n)
            .sum::<usize>()
    );
    Ok(ExitCode::SUCCESS)
}
