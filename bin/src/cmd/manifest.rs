//! `semvis manifest`: the frozen list of micrographs of a sharded batch (see
//! `semvis::pipeline::manifest`).

use anyhow::{Context, Result};
use semvis::pipeline::{Manifest, WalkOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(after_help = "\
Lists every file of the inputs as `semvis analyze` would find it (micrographs by content; other
files as skipped), with its size and SHA-256, sorted by name, into a tab-separated file. Every task
of a job array then analyses the same list (`semvis analyze --manifest M --shard K/N`), even if
files arrive later, and `semvis merge` checks the results against it.")]
pub struct Args {
    /// Folders of micrographs (or single files).
    #[arg(required = true, value_name = "DIR|FILE")]
    pub inputs: Vec<PathBuf>,
    /// Search subfolders too.
    #[arg(long, short)]
    pub recursive: bool,
    /// Enter symbolic links to folders (loops are named and not entered; a file reached twice
    /// is listed once).
    #[arg(long)]
    pub follow_links: bool,
    /// The manifest to write (atomically).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Files hashed at once (threads); 0 = one per core.
    #[arg(long, short, default_value_t = 0, value_name = "N")]
    pub jobs: usize,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let mut notes = Vec::new();
    let walk = WalkOptions {
        recursive: args.recursive,
        follow_links: args.follow_links,
    };
    let m = Manifest::build(&args.inputs, walk, args.jobs, &mut notes)?;
    semvis::output::write_atomic(&args.out, &m.to_tsv())
        .with_context(|| format!("writing {}", args.out.display()))?;
    for n in &notes {
        eprintln!("note: {n}");
    }
    let micrographs = m.entries.iter().filter(|e| e.micrograph).count();
    let bytes: u64 = m
        .entries
        .iter()
        .filter(|e| e.micrograph)
        .map(|e| e.input.size_bytes)
        .sum();
    eprintln!(
        "semvis manifest: {micrographs} micrographs ({bytes} bytes), {} other files, in {}",
        m.entries.len() - micrographs,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
