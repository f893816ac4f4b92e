//! `semvis merge`: the results of a sharded analyze into one features.csv and errors.csv (see
//! `semvis::pipeline::merge`).

use anyhow::Result;
use semvis::pipeline::{merge_results, Manifest, MergeError};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit codes: 0 merged; 2 some entries have no usable result (listed, with their shard); 1 a
/// usage error (unreadable manifest, unwritable tables).
#[derive(clap::Args)]
#[command(after_help = "\
Checks that every micrograph of the manifest has exactly one result in OUT (done or failed), all
made with one parameter hash and of the content the manifest lists, then writes OUT/features.csv
and OUT/errors.csv atomically: the same bytes as one `semvis analyze` of the same files. Otherwise
writes nothing and exits 2, listing the entries and the shard each belongs to (resubmit those
array tasks, then merge again).")]
pub struct Args {
    /// The output folder the shards wrote into.
    #[arg(value_name = "OUT")]
    pub out: PathBuf,
    /// The manifest the shards analysed.
    #[arg(long, value_name = "FILE")]
    pub manifest: PathBuf,
    /// Shard count, to name the shard of a missing result (default: from OUT's features.K-of-N.csv).
    #[arg(long, value_name = "N")]
    pub shards: Option<usize>,
    /// How images are grouped into specimens, as `analyze --specimen-from`: prefix, regex:PATTERN
    /// (a named group `specimen`), folder or map:FILE.csv (columns file,specimen).
    #[arg(long, default_value = "prefix", value_name = "RULE")]
    pub specimen_from: semvis::pipeline::SpecimenRule,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let manifest = match Manifest::read(&args.manifest) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("semvis merge: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    match merge_results(&args.out, &manifest, args.shards, &args.specimen_from) {
        Ok(s) => {
            eprintln!(
                "semvis merge: {} micrographs: {} analysed, {} failed (parameters {}). Results: {}, {}",
                s.images,
                s.done,
                s.failed,
                s.parameter_hash,
                s.features_csv.display(),
                s.errors_csv.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e @ MergeError::Incomplete { .. }) => {
            eprintln!("semvis merge: {e}");
            eprintln!("semvis merge: nothing written; rerun the shards named, then merge again");
            Ok(ExitCode::from(2))
        }
        Err(e) => {
            eprintln!("semvis merge: {e}");
            Ok(ExitCode::from(1))
        }
    }
}
