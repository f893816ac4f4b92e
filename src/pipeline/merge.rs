//! The merge of a sharded batch: every manifest entry must have exactly one result, made with one
//! set of parameters; then `features.csv` and `errors.csv` are written exactly as a single
//! [`super::analyze_batch`] over the same files writes them.

use super::batch::{
    table_row, write_rows, BatchError, RunCounts, RunRecord, SkippedEntries, Start, TableNames,
    TableRow,
};
use super::discover::{json_name, not_a_micrograph, Skipped};
use super::manifest::Manifest;
use super::options::AnalyzeOptions;
use super::record::ImageRecord;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A manifest entry without a usable result.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MergeProblem {
    /// The entry's name.
    pub name: String,
    /// The shard it belongs to (when the shard count is known): the task to resubmit.
    pub shard: Option<usize>,
    /// What is wrong, in words.
    pub problem: String,
}

impl std::fmt::Display for MergeProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.shard {
            Some(k) => write!(f, "{} (shard {k}): {}", self.name, self.problem),
            None => write!(f, "{}: {}", self.name, self.problem),
        }
    }
}

/// What a merge did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MergeSummary {
    /// Micrographs in the manifest.
    pub images: usize,
    /// With a successful result.
    pub done: usize,
    /// With a failed result (listed in errors.csv).
    pub failed: usize,
    /// The one parameter hash of every result.
    pub parameter_hash: String,
    /// The tables written.
    pub features_csv: PathBuf,
    /// The errors table.
    pub errors_csv: PathBuf,
}

/// Why a merge wrote nothing.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// Entries without a usable result; no table was written.
    #[error("{} of {images} micrographs have no usable result in {}:\n  {}", problems.len(), out.display(), problems.iter().map(|p| p.to_string()).collect::<Vec<_>>().join("\n  "))]
    Incomplete {
        /// The output folder.
        out: PathBuf,
        /// Micrographs in the manifest.
        images: usize,
        /// The entries, in name order.
        problems: Vec<MergeProblem>,
    },
    /// The tables could not be written.
    #[error(transparent)]
    Batch(#[from] BatchError),
}

/// One entry's result as checked: its parameter hash and whether it succeeded, or the problem.
type Checked = Result<(String, bool), String>;

/// The shard count of the shard tables in `out` (`features.K-of-N.csv`), if exactly one.
pub fn shard_count_in(out: &Path) -> Option<usize> {
    let mut counts: Vec<usize> = std::fs::read_dir(out)
        .ok()?
        .filter_map(|e| {
            let name = e.ok()?.file_name().to_string_lossy().into_owned();
            let tag = name.strip_prefix("features.")?.strip_suffix(".csv")?;
            let (_, n) = tag.split_once("-of-")?;
            n.parse().ok()
        })
        .collect();
    counts.sort_unstable();
    counts.dedup();
    match counts[..] {
        [n] => Some(n),
        _ => None,
    }
}

/// Merges the results in `out` of every entry of `manifest` (see the module docs). `shards`
/// (else the count found in `out`) attributes missing results to their shard.
pub fn merge_results(
    out: &Path,
    manifest: &Manifest,
    shards: Option<usize>,
    specimen_from: &super::grouping::SpecimenRule,
) -> Result<MergeSummary, MergeError> {
    let start = Start {
        clock: std::time::Instant::now(),
        wall: std::time::SystemTime::now(),
    };
    let shard_of = match shards.or_else(|| shard_count_in(out)) {
        Some(n) => manifest.shards(n).map_err(|e| BatchError::Input {
            path: PathBuf::from(format!("--shards {n}")),
            message: e.to_string(),
        })?,
        None => vec![None; manifest.entries.len()],
    };
    let micrographs: Vec<usize> = (0..manifest.entries.len())
        .filter(|&i| manifest.entries[i].micrograph)
        .collect();
    // Read every result once, in parallel (O(files) time and memory: each record is reduced to
    // its check and its row of the tables, and the first one's options are kept).
    let checked: Vec<(usize, Checked, TableRow, Option<AnalyzeOptions>)> = micrographs
        .par_iter()
        .map(|&i| {
            let e = &manifest.entries[i];
            let p = out.join(json_name(&e.name));
            let record = match std::fs::read(&p) {
                Err(err) if err.kind() == std::io::ErrorKind::NotFound => {
                    Err(format!("no result ({} is missing)", p.display()))
                }
                Err(err) => Err(format!("{}: {err}", p.display())),
                Ok(bytes) => serde_json::from_slice::<ImageRecord>(&bytes)
                    .map_err(|err| format!("{}: not a semvis result ({err})", p.display())),
            };
            let check = match &record {
                Err(problem) => Err(problem.clone()),
                Ok(rec) if rec.file != e.name => Err(format!(
                    "{} holds the result of {:?}, not of this entry",
                    p.display(),
                    rec.file
                )),
                // A failure is a result (its error goes to errors.csv), whatever it read; a
                // success must be of the content the manifest lists.
                Ok(rec) if rec.error.is_none() && rec.input != e.input => Err(format!(
                    "the result is of other content ({} bytes, SHA-256 {}) than the \
                     manifest lists; rerun its shard",
                    rec.input.size_bytes, rec.input.sha256
                )),
                Ok(rec) => Ok((rec.parameter_hash.clone(), rec.error.is_none())),
            };
            let row = table_row(&e.name, &p, record.as_ref().ok(), specimen_from);
            let options = (Some(&i) == micrographs.first())
                .then(|| record.ok().map(|r| r.parameters))
                .flatten();
            (i, check, row, options)
        })
        .collect();
    // The parameter hash of most results is the batch's; the others were made differently.
    let mut votes: HashMap<&str, usize> = HashMap::new();
    for (_, r, _, _) in &checked {
        if let Ok((h, _)) = r {
            *votes.entry(h.as_str()).or_default() += 1;
        }
    }
    let hash = votes
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then_with(|| b.0.cmp(a.0)))
        .map(|(h, _)| h.to_string())
        .unwrap_or_default();
    let mut problems = Vec::new();
    let (mut done, mut failed) = (0, 0);
    for (i, r, _, _) in &checked {
        let e = &manifest.entries[*i];
        let problem = match r {
            Err(p) => Some(p.clone()),
            Ok((h, _)) if *h != hash => Some(format!(
                "made with other parameters (hash {h}, the batch's {hash}); rerun its shard \
                 with the batch's options"
            )),
            Ok((_, ok)) => {
                if *ok {
                    done += 1;
                } else {
                    failed += 1;
                }
                None
            }
        };
        if let Some(problem) = problem {
            problems.push(MergeProblem {
                name: e.name.clone(),
                shard: shard_of[*i],
                problem,
            });
        }
    }
    if !problems.is_empty() {
        return Err(MergeError::Incomplete {
            out: out.to_path_buf(),
            images: micrographs.len(),
            problems,
        });
    }
    // The options of the batch, from its first result (all share the hash).
    let options = checked.iter().find_map(|c| c.3.clone()).unwrap_or_default();
    let skipped = SkippedEntries {
        not_images: manifest
            .entries
            .iter()
            .filter(|e| !e.micrograph)
            .map(|e| Skipped {
                path: e.path.clone(),
                name: e.name.clone(),
                reason: not_a_micrograph(&e.path),
            })
            .collect(),
        others: Vec::new(),
    };
    let rows = checked.into_iter().map(|c| c.2).collect();
    let tables = TableNames::whole();
    let (features_csv, errors_csv, _) = write_rows(out, rows, &skipped, &options, &tables)?;
    let counts = RunCounts {
        images: micrographs.len(),
        analysed: done + failed,
        failed,
        skipped: skipped.not_images.len(),
        ..RunCounts::default()
    };
    RunRecord::now(start, rayon::current_num_threads(), &options, counts)
        .write(&out.join(&tables.run))?;
    Ok(MergeSummary {
        images: micrographs.len(),
        done,
        failed,
        parameter_hash: hash,
        features_csv,
        errors_csv,
    })
}
