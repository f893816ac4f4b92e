//! `semvis synth`: write a set of synthetic micrographs (fBm surfaces with databars) for demos and
//! tests.

use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Folder to write into (created if missing).
    pub dir: PathBuf,
    /// Columns of each micrograph's scanned area, pixels.
    #[arg(long, default_value_t = 256, value_name = "PX")]
    pub cols: usize,
    /// Rows of each micrograph's scanned area, pixels (a databar is added below on three of them).
    #[arg(long, default_value_t = 192, value_name = "PX")]
    pub rows: usize,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let written = semvis::pipeline::write_synthetic_set(&args.dir, args.cols, args.rows)?;
    for p in written {
        println!("{}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
