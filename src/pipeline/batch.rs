//! Batches over folders: discovery, one read per image (size checked before, hashed and decoded
//! from the same bytes), parallel analysis, resumable result JSONs and the two tables.

use super::discover::{
    discover, json_name, not_a_micrograph, stem_of, Found, Skipped, WalkOptions,
};
use super::manifest::{Manifest, ShardSpec};
use super::options::{hex, parameter_hash, AnalyzeOptions, OptionError};
use super::record::{
    stage_versions, ImageRecord, InputId, Stage, StageError, ARTICLE_COLUMNS, FEATURE_COLUMNS,
    GROUP_COLUMNS, TEXTURE_COLUMNS,
};
use super::stages::{analyze_bytes_reusing, OutputPlace};
use semvis_stats::protocol::{sidecar_path, Protocol};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Instant, SystemTime};

/// Options of a batch that do not change any image's result.
#[derive(Debug, Clone, Default)]
pub struct BatchOptions {
    /// Worker threads (images in parallel); 0 = one per core.
    pub jobs: usize,
    /// Search subfolders.
    pub recursive: bool,
    /// Enter symbolic links to folders (loops are named and not entered).
    pub follow_links: bool,
    /// Recompute even when a result for the same parameters and input exists.
    pub force: bool,
    /// How images are grouped into specimens (`features.csv`'s `specimen` column, then
    /// specimens.csv and the report).
    pub specimen_from: super::grouping::SpecimenRule,
}

/// How one input ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Analysed now.
    Done,
    /// Analysed now although a result for the same parameters and input existed: it was written
    /// by another build of semvis (version, commit or a stage's algorithm differ).
    Recomputed,
    /// A result for the same parameters and input existed.
    UpToDate,
    /// Failed at a stage.
    Failed(StageError),
    /// Not a micrograph.
    NotAnImage,
}

/// Progress reports of [`analyze_batch`], called from worker threads.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// The inputs were found: this many micrographs will be looked at.
    Started {
        /// Micrographs found.
        total: usize,
    },
    /// One micrograph finished.
    Finished {
        /// Its name.
        name: String,
        /// How.
        outcome: Outcome,
    },
}

/// What a batch did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BatchSummary {
    /// Micrographs found.
    pub images: usize,
    /// Analysed in this run.
    pub done: usize,
    /// Reused from an earlier run.
    pub up_to_date: usize,
    /// Analysed again because the earlier result was written by another build (counted in
    /// `done` too).
    pub recomputed: usize,
    /// Failed (now or in the reused results).
    pub failed: usize,
    /// Files skipped as not micrographs.
    pub not_images: usize,
    /// Other entries skipped: loops, duplicates, links not followed, unreadable entries.
    pub skipped: usize,
    /// Wall-clock seconds.
    pub elapsed_s: f64,
    /// The features table.
    pub features_csv: PathBuf,
    /// The errors table.
    pub errors_csv: PathBuf,
    /// Skipped files and folders, in words.
    pub notes: Vec<String>,
    /// Images of one specimen acquired differently (magnification, detector), in words.
    pub warnings: Vec<String>,
}

/// Why a batch could not start.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// An option is out of range.
    #[error(transparent)]
    Options(#[from] OptionError),
    /// The worker threads could not be started.
    #[error("{jobs} worker threads: {message}")]
    Threads {
        /// Threads asked for.
        jobs: usize,
        /// What went wrong.
        message: String,
    },
    /// An input path does not exist or cannot be listed.
    #[error("{path}: {message}")]
    Input {
        /// The input.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The output's file system is full: the batch stopped at once (every file written so far
    /// is whole; rerun when there is space, finished images are reused).
    #[error(
        "{dir}: the file system is full (or the quota used up) while writing {path}: {cause}; \
         the batch stopped; free space and rerun (finished images are kept and reused)"
    )]
    StorageFull {
        /// The output folder.
        dir: PathBuf,
        /// The file being written.
        path: PathBuf,
        /// The error.
        cause: String,
    },
    /// The output folder cannot be written.
    #[error("{path}: {cause}")]
    Output {
        /// The file or folder.
        path: PathBuf,
        /// The error (in the message, not a chained `source`, so `{err:#}` prints it once).
        cause: std::io::Error,
    },
}

/// Analyses every micrograph found in `inputs` into `out_dir` (see the module docs), calling
/// `progress` as images finish. Per-image failures are recorded, not returned; `Err` only when the
/// batch cannot start or its tables cannot be written.
pub fn analyze_batch(
    inputs: &[PathBuf],
    out_dir: &Path,
    options: &AnalyzeOptions,
    batch: &BatchOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<BatchSummary, BatchError> {
    let start = begin(options, out_dir)?;
    let walk = WalkOptions {
        recursive: batch.recursive,
        follow_links: batch.follow_links,
    };
    let found = discover(inputs, walk, Some(out_dir))?;
    let mut notes = found.notes;
    let images: Vec<Task> = found
        .found
        .iter()
        .filter(|f| f.kind.is_some())
        .map(|f| Task {
            found: f.clone(),
            expected: None,
        })
        .collect();
    let not_images: Vec<Skipped> = found
        .found
        .iter()
        .filter(|f| f.kind.is_none())
        .map(|f| Skipped {
            name: f.name.clone(),
            path: f.path.clone(),
            reason: not_a_micrograph(&f.path),
        })
        .collect();
    notes.extend(not_images.iter().map(|s| format!("{}, skipped", s.reason)));
    notes.extend(found.skipped.iter().map(|s| s.reason.clone()));
    let skipped = SkippedEntries {
        not_images,
        others: found.skipped,
    };
    let tables = TableNames::whole();
    run_tasks(
        &images, &skipped, out_dir, options, batch, progress, &tables, start, notes,
    )
}

/// Analyses shard `shard` of `manifest` into `out_dir` (see [`super::manifest`]): its
/// micrographs' result JSONs as [`analyze_batch`] writes them (so a rerun redoes only the
/// unfinished ones), and the shard's tables `features.K-of-N.csv` and `errors.K-of-N.csv`. An
/// input whose size or SHA-256 differs from the manifest's is recorded as failed.
pub fn analyze_shard(
    manifest: &Manifest,
    shard: ShardSpec,
    out_dir: &Path,
    options: &AnalyzeOptions,
    batch: &BatchOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<BatchSummary, BatchError> {
    let start = begin(options, out_dir)?;
    let entries = manifest
        .shard(shard.k, shard.n)
        .map_err(|e| BatchError::Input {
            path: PathBuf::from(format!("--shard {shard}")),
            message: e.to_string(),
        })?;
    let images: Vec<Task> = entries
        .into_iter()
        .map(|e| Task {
            found: Found {
                path: manifest.locate(e),
                name: e.name.clone(),
                kind: None,
            },
            expected: Some(e.input.clone()),
        })
        .collect();
    let tables = TableNames::shard(shard);
    run_tasks(
        &images,
        &SkippedEntries::default(),
        out_dir,
        options,
        batch,
        progress,
        &tables,
        start,
        Vec::new(),
    )
}

/// The start of a run: the clock, the options checked, the output folder made.
fn begin(options: &AnalyzeOptions, out_dir: &Path) -> Result<Start, BatchError> {
    let start = Start {
        clock: Instant::now(),
        wall: SystemTime::now(),
    };
    options.validate()?;
    std::fs::create_dir_all(out_dir).map_err(|cause| BatchError::Output {
        path: out_dir.to_path_buf(),
        cause,
    })?;
    Ok(start)
}

/// When a run started: the monotonic clock for its duration, the wall clock for run.json.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Start {
    pub(crate) clock: Instant,
    pub(crate) wall: SystemTime,
}

/// One micrograph to analyse, with the content a manifest promised (if any).
struct Task {
    found: Found,
    expected: Option<InputId>,
}

/// The entries of a run that are not analysed: files that are not micrographs, and the rest
/// (loops, duplicates, links not followed, unreadable entries, names clashing).
#[derive(Debug, Clone, Default)]
pub(crate) struct SkippedEntries {
    pub(crate) not_images: Vec<Skipped>,
    pub(crate) others: Vec<Skipped>,
}

/// The file names of a run's tables.
pub(crate) struct TableNames {
    features: String,
    errors: String,
    /// Per-specimen phase statistics: only for whole runs (a shard may hold part of a specimen).
    specimens: Option<String>,
    /// Every image's particles (`particles.csv`, joined from `<name>.particles.csv`): only for
    /// whole runs, like the specimens.
    particles: Option<String>,
    /// The run's record (`run.json`; `run.K-of-N.json` for a shard, whose tasks share a folder).
    pub(crate) run: String,
}

impl TableNames {
    pub(crate) fn whole() -> Self {
        TableNames {
            features: "features.csv".into(),
            errors: "errors.csv".into(),
            specimens: Some("specimens.csv".into()),
            particles: Some("particles.csv".into()),
            run: "run.json".into(),
        }
    }

    fn shard(shard: ShardSpec) -> Self {
        TableNames {
            features: format!("features.{}.csv", shard.tag()),
            errors: format!("errors.{}.csv", shard.tag()),
            specimens: None,
            particles: None,
            run: format!("run.{}.json", shard.tag()),
        }
    }
}

/// What a run did and with what: `OUT/run.json`, written at the end of every run (and by
/// `merge` for the merged run).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunRecord {
    /// The command line of the process (as the operating system gave it, lossily UTF-8).
    pub command_line: Vec<String>,
    /// semvis version.
    pub semvis_version: String,
    /// Git commit of the build (`unknown` outside a git checkout).
    pub semvis_commit: String,
    /// Host name (`unknown` when it cannot be read).
    pub host: String,
    /// Start, UTC, RFC 3339 / ISO 8601 (`2026-12-19T20:36:43Z`).
    pub started_utc: String,
    /// End, UTC, RFC 3339 / ISO 8601.
    pub finished_utc: String,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Worker threads used.
    pub threads: usize,
    /// The measurement protocol of the options (`default`, `article`, `custom-...`).
    pub protocol: String,
    /// [`parameter_hash`] of the options.
    pub parameter_hash: String,
    /// The options.
    pub options: AnalyzeOptions,
    /// What happened to the inputs.
    pub counts: RunCounts,
}

/// The counts of a [`RunRecord`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct RunCounts {
    /// Micrographs looked at.
    pub images: usize,
    /// Analysed in this run (including the recomputed).
    pub analysed: usize,
    /// Reused results of an earlier run of this build.
    pub reused: usize,
    /// Analysed again: the earlier result was written by another build.
    pub recomputed: usize,
    /// Failed images (now or in reused results).
    pub failed: usize,
    /// Entries not analysed: not micrographs, loops, duplicates, links not followed.
    pub skipped: usize,
}

impl RunRecord {
    /// The record of a run of this build and process that started at `start` and ends now.
    pub(crate) fn now(
        start: Start,
        threads: usize,
        options: &AnalyzeOptions,
        counts: RunCounts,
    ) -> Self {
        let utc = |t: SystemTime| humantime::format_rfc3339_seconds(t).to_string();
        RunRecord {
            command_line: std::env::args_os()
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
            semvis_version: crate::VERSION.to_string(),
            semvis_commit: crate::COMMIT.to_string(),
            host: host_name(),
            started_utc: utc(start.wall),
            finished_utc: utc(SystemTime::now()),
            wall_s: start.clock.elapsed().as_secs_f64(),
            threads,
            protocol: options.protocol(),
            parameter_hash: parameter_hash(options),
            options: options.clone(),
            counts,
        }
    }

    /// Writes it atomically to `path`.
    pub(crate) fn write(&self, path: &Path) -> Result<(), BatchError> {
        let json = serde_json::to_vec_pretty(self).expect("run records serialise");
        crate::output::write_atomic(path, &json).map_err(|cause| output_error(path, cause))
    }
}

/// The host name: the kernel's (Linux), else `$HOSTNAME`, else `unknown`.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// The error of a failed write of `path`: a full file system stops the batch as such.
pub(crate) fn output_error(path: &Path, cause: std::io::Error) -> BatchError {
    if crate::output::is_storage_full(&cause) {
        BatchError::StorageFull {
            dir: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            path: path.to_path_buf(),
            cause: cause.to_string(),
        }
    } else {
        BatchError::Output {
            path: path.to_path_buf(),
            cause,
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn run_tasks(
    images: &[Task],
    skipped: &SkippedEntries,
    out_dir: &Path,
    options: &AnalyzeOptions,
    batch: &BatchOptions,
    progress: &(dyn Fn(Progress) + Sync),
    tables: &TableNames,
    start: Start,
    notes: Vec<String>,
) -> Result<BatchSummary, BatchError> {
    let hash = parameter_hash(options);
    progress(Progress::Started {
        total: images.len(),
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(batch.jobs)
        .build()
        .map_err(|e| BatchError::Threads {
            jobs: batch.jobs,
            message: e.to_string(),
        })?;
    // At most `jobs` images in flight: plain threads take the images one at a time, and each
    // image's own parallel work runs in the pool. (Images as rayon tasks of the same pool let a
    // thread waiting inside one image's join start another image: ten 8192^2 micrographs with
    // two jobs had four or more in memory at once, 5.9 GiB instead of 3.)
    let workers = pool.current_num_threads().clamp(1, images.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    // A full disk stops every worker before its next image.
    let stop = AtomicBool::new(false);
    let slots: Vec<std::sync::Mutex<Option<Result<Outcome, BatchError>>>> =
        images.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(t) = images.get(i) else { break };
                let r = pool.install(|| run_one(t, out_dir, options, &hash, batch.force));
                match &r {
                    Ok(o) => progress(Progress::Finished {
                        name: t.found.name.clone(),
                        outcome: o.clone(),
                    }),
                    Err(_) => stop.store(true, Ordering::Relaxed),
                }
                *slots[i].lock().expect("no panics while held") = Some(r);
            });
        }
    });
    let outcomes: Vec<Option<Result<Outcome, BatchError>>> = slots
        .into_iter()
        .map(|m| m.into_inner().expect("no panics while held"))
        .collect();
    let mut summary = BatchSummary {
        images: images.len(),
        not_images: skipped.not_images.len(),
        skipped: skipped.others.len(),
        ..Default::default()
    };
    // Images whose result file could not be written: their rows come from here, not the disk.
    let mut unwritten: Vec<Option<StageError>> = vec![None; images.len()];
    for (i, o) in outcomes.into_iter().enumerate() {
        // An image not taken (the batch stopped) leaves no outcome; the error that stopped it
        // is among the others.
        let Some(o) = o else { continue };
        match o? {
            Outcome::Done => summary.done += 1,
            Outcome::Recomputed => {
                summary.done += 1;
                summary.recomputed += 1;
            }
            Outcome::UpToDate => summary.up_to_date += 1,
            Outcome::Failed(e) => {
                summary.failed += 1;
                if e.stage == Stage::Write {
                    unwritten[i] = Some(e);
                }
            }
            Outcome::NotAnImage => {}
        }
    }
    let rows: Vec<TableRow> = images
        .iter()
        .zip(&unwritten)
        .map(|(t, unwritten)| {
            let name = &t.found.name;
            match unwritten {
                Some(e) => TableRow::Error([
                    name.clone(),
                    e.stage.as_str().to_string(),
                    e.message.clone(),
                ]),
                None => {
                    let p = out_dir.join(json_name(name));
                    table_row(name, &p, read_record(&p).as_ref(), &batch.specimen_from)
                }
            }
        })
        .collect();
    let (features_csv, errors_csv, failed) = write_rows(out_dir, rows, skipped, options, tables)?;
    let specimens: Vec<Option<String>> = images
        .iter()
        .map(|t| batch.specimen_from.specimen(&t.found.name, &t.found.path))
        .collect();
    let acquired: Vec<(String, semvis_image::acquisition::Acquisition)> = images
        .iter()
        .filter_map(|t| {
            let r = read_record(&out_dir.join(json_name(&t.found.name)))?;
            Some((t.found.name.clone(), r.result?.image.acquisition))
        })
        .collect();
    let placed = super::grouping::SpecimenOf::from_pairs(
        images
            .iter()
            .zip(&specimens)
            .map(|(t, s)| (t.found.name.as_str(), s.as_deref().unwrap_or(""))),
    );
    summary.warnings = super::specimens::acquisition_warnings(&acquired, &placed);
    let unplaced: Vec<&str> = images
        .iter()
        .zip(&specimens)
        .filter(|(_, s)| s.is_none())
        .map(|(t, _)| t.found.name.as_str())
        .collect();
    if let Some(first) = unplaced.first() {
        summary.warnings.push(format!(
            "{} images belong to no specimen under --specimen-from {} (their specimen cell is \
             empty; first: {first})",
            unplaced.len(),
            batch.specimen_from
        ));
    }
    summary.failed = failed;
    summary.features_csv = features_csv;
    summary.errors_csv = errors_csv;
    summary.notes = notes;
    summary.elapsed_s = start.clock.elapsed().as_secs_f64();
    let counts = RunCounts {
        images: summary.images,
        analysed: summary.done,
        reused: summary.up_to_date,
        recomputed: summary.recomputed,
        failed: summary.failed,
        skipped: summary.not_images + summary.skipped,
    };
    RunRecord::now(start, pool.current_num_threads(), options, counts)
        .write(&out_dir.join(&tables.run))?;
    Ok(summary)
}

/// The input's bytes (read once, after the size check of semvis-image) and its identity; a file
/// that is too large or unreadable gets an identity saying so, and the read failure.
fn read_input(f: &Found, max_pixels: u64) -> (InputId, Result<Vec<u8>, StageError>) {
    match semvis_image::read_image_bytes(&f.path, max_pixels) {
        Ok(bytes) => (
            InputId {
                size_bytes: bytes.len() as u64,
                sha256: hex(&Sha256::digest(&bytes)),
            },
            Ok(bytes),
        ),
        Err(e) => {
            let size_bytes = std::fs::metadata(&f.path).map(|m| m.len()).unwrap_or(0);
            let id = InputId {
                size_bytes,
                sha256: format!("not read: {e}"),
            };
            (id, Err(StageError::new(Stage::Read, &f.path, e)))
        }
    }
}

fn read_record(path: &Path) -> Option<ImageRecord> {
    let bytes = std::fs::read(path).ok()?;
    serde_json::from_slice(&bytes).ok()
}

/// Whether `record` was written by this build: the same version, commit and stage algorithms.
pub fn written_by_this_build(record: &ImageRecord) -> bool {
    record.semvis_version == crate::VERSION
        && record.semvis_commit == crate::COMMIT
        && record.stage_versions == stage_versions()
}

fn run_one(
    t: &Task,
    out_dir: &Path,
    options: &AnalyzeOptions,
    hash: &str,
    force: bool,
) -> Result<Outcome, BatchError> {
    let f = &t.found;
    let json_path = out_dir.join(json_name(&f.name));
    let (input, mut bytes) = read_input(f, options.max_pixels);
    if let Some(expected) = &t.expected {
        if bytes.is_ok() && *expected != input {
            bytes = Err(StageError::new(
                Stage::Read,
                &f.path,
                format!(
                    "changed since the manifest: {} bytes, SHA-256 {} (the manifest: {} bytes, \
                     SHA-256 {}); make a new manifest",
                    input.size_bytes, input.sha256, expected.size_bytes, expected.sha256
                ),
            ));
        }
    }
    let mut recomputed = false;
    // A result of this input by this build with the same options but other stages: what it ran
    // is taken rather than run again (stage results are reused per stage).
    let mut earlier: Option<super::record::ImageResult> = None;
    if !force {
        if let Some(old) = read_record(&json_path) {
            let promised = t.expected.as_ref().is_none_or(|e| *e == input);
            if old.parameter_hash == hash && old.input == input && promised {
                if !written_by_this_build(&old) {
                    recomputed = true;
                } else {
                    return Ok(match old.error {
                        Some(e) => Outcome::Failed(e),
                        None => Outcome::UpToDate,
                    });
                }
            } else if old.input == input && promised && written_by_this_build(&old) {
                let other_stages = AnalyzeOptions {
                    stages: options.stages,
                    ..old.parameters.clone()
                };
                if other_stages == *options {
                    earlier = old.result;
                }
            }
        }
    }
    let stem = stem_of(&f.name);
    let place = OutputPlace {
        dir: out_dir,
        stem: &stem,
    };
    let result = bytes.and_then(|b| {
        analyze_bytes_reusing(&f.path, &b, &f.name, Some(place), options, earlier.as_ref())
    });
    if let Err(e) = &result {
        if e.storage_full {
            return Err(BatchError::StorageFull {
                dir: out_dir.to_path_buf(),
                path: out_dir.join(&stem),
                cause: e.message.clone(),
            });
        }
    }
    let (status, result, error) = match result {
        Ok(r) => ("ok", Some(r), None),
        Err(e) => ("failed", None, Some(e)),
    };
    let record = ImageRecord {
        semvis_version: crate::VERSION.to_string(),
        semvis_commit: crate::COMMIT.to_string(),
        stage_versions: stage_versions(),
        file: f.name.clone(),
        path: f.path.display().to_string(),
        path_bytes: ImageRecord::path_bytes_of(&f.path),
        status: status.to_string(),
        input,
        parameters: options.clone(),
        parameter_hash: hash.to_string(),
        result,
        error: error.clone(),
    };
    let json = serde_json::to_vec_pretty(&record).expect("records serialise");
    if let Err(cause) = crate::output::write_atomic(&json_path, &json) {
        let e = StageError::write(&json_path, &cause);
        if e.storage_full {
            return Err(output_error(&json_path, cause));
        }
        return Ok(Outcome::Failed(e));
    }
    Ok(match error {
        Some(e) => Outcome::Failed(e),
        None if recomputed => Outcome::Recomputed,
        None => Outcome::Done,
    })
}

/// The rows of the particle tables `<name>.particles.csv` of `names` (in that order); an image
/// without one (analysed by a build before particle tables) adds none.
fn joined_particles(out_dir: &Path, names: &[&str]) -> Vec<Vec<String>> {
    let mut rows: Vec<Vec<String>> = Vec::new();
    for name in names {
        let p = out_dir.join(format!("{}.particles.csv", stem_of(name)));
        let Ok(mut r) = csv::Reader::from_path(&p) else {
            continue;
        };
        rows.extend(
            r.records()
                .filter_map(Result::ok)
                .map(|rec| rec.iter().map(str::to_string).collect()),
        );
    }
    rows
}

fn csv_bytes(headers: &[&str], rows: &[Vec<String>]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(headers).expect("in memory");
    for r in rows {
        w.write_record(r).expect("in memory");
    }
    w.into_inner().expect("in memory")
}

/// One image's row of the tables: its features (with the article's names of them), or why it has
/// none.
pub(crate) enum TableRow {
    /// The file name and the features' cells, the [`GROUP_COLUMNS`] cells, the article
    /// columns' cells and the [`TEXTURE_COLUMNS`] cells.
    Features(Vec<String>, Vec<String>, Vec<String>, Vec<String>),
    /// `file, stage, message`.
    Error([String; 3]),
}

/// The row of image `name` from its result file `json` as read (`None`: missing or unreadable).
pub(crate) fn table_row(
    name: &str,
    json: &Path,
    record: Option<&ImageRecord>,
    specimen_from: &super::grouping::SpecimenRule,
) -> TableRow {
    match record {
        Some(
            rec @ ImageRecord {
                result: Some(r), ..
            },
        ) => {
            let mut row = vec![name.to_string()];
            row.extend(r.features.cells());
            let specimen = specimen_from.specimen(name, Path::new(&rec.path));
            TableRow::Features(
                row,
                super::record::group_cells(specimen.as_deref(), &r.image.acquisition),
                r.features.article_cells(),
                super::record::texture_cells(r.texture.as_ref()),
            )
        }
        Some(ImageRecord { error: Some(e), .. }) => TableRow::Error([
            name.to_string(),
            e.stage.as_str().to_string(),
            e.message.clone(),
        ]),
        _ => TableRow::Error([
            name.to_string(),
            "read".into(),
            format!("{}: no readable result file", json.display()),
        ]),
    }
}

/// Writes the tables (`tables`) of `rows` and the `skipped` files atomically, with the protocol
/// sidecar; returns their paths and the number of failed images.
pub(crate) fn write_rows(
    out_dir: &Path,
    rows: Vec<TableRow>,
    skipped: &SkippedEntries,
    options: &AnalyzeOptions,
    tables: &TableNames,
) -> Result<(PathBuf, PathBuf, usize), BatchError> {
    let protocol = options.protocol();
    // The article protocol's features also carry the article's column names, so that train
    // and predict read them with no mapping.
    let image_protocol = options.image_protocol();
    let article = image_protocol == "article";
    let mut features = Vec::new();
    let mut errors = Vec::new();
    for row in rows {
        match row {
            TableRow::Features(mut cells, group, article_cells, texture) => {
                cells.extend(group);
                if article {
                    cells.extend(article_cells);
                }
                cells.extend(texture);
                features.push(cells);
            }
            TableRow::Error(e) => errors.push(e.to_vec()),
        }
    }
    let failed = errors.len();
    for s in skipped.not_images.iter().chain(&skipped.others) {
        errors.push(vec![s.name.clone(), "skipped".into(), s.reason.clone()]);
    }
    features.sort();
    errors.sort();
    let fp = out_dir.join(&tables.features);
    let ep = out_dir.join(&tables.errors);
    let w = |p: &Path, b: Vec<u8>| {
        crate::output::write_atomic(p, &b).map_err(|cause| output_error(p, cause))
    };
    let mut header: Vec<&str> = FEATURE_COLUMNS.to_vec();
    header.extend(GROUP_COLUMNS);
    if article {
        header.extend(ARTICLE_COLUMNS.iter().map(|(name, _)| *name));
    }
    header.extend(TEXTURE_COLUMNS);
    w(&fp, csv_bytes(&header, &features))?;
    w(&ep, csv_bytes(&["file", "stage", "message"], &errors))?;
    if let Some(name) = &tables.specimens {
        let col = |c: &str| FEATURE_COLUMNS.iter().position(|n| *n == c).expect(c);
        let (file, area, point) = (col("file"), col("area_fraction"), col("point_fraction"));
        let fields: Vec<(String, f64, f64)> = features
            .iter()
            .map(|r| {
                let num = |i: usize| r[i].parse().unwrap_or(f64::NAN);
                (r[file].clone(), num(area), num(point))
            })
            .collect();
        let names: Vec<&str> = features.iter().map(|r| r[0].as_str()).collect();
        let specimen_at = FEATURE_COLUMNS.len();
        let specimen_of = super::grouping::SpecimenOf::from_pairs(
            features
                .iter()
                .map(|r| (r[file].as_str(), r[specimen_at].as_str())),
        );
        let particles = joined_particles(out_dir, &names);
        let (width, height, pixel) = (col("width"), col("height"), col("pixel_size_m"));
        let field_areas: Vec<(String, Option<f64>)> = features
            .iter()
            .map(|r| {
                let um2 = r[pixel].parse::<f64>().ok().and_then(|p| {
                    let (w, h) = (
                        r[width].parse::<f64>().ok()?,
                        r[height].parse::<f64>().ok()?,
                    );
                    Some(w * h * (p * 1e6).powi(2))
                });
                (r[file].clone(), um2)
            })
            .collect();
        let field_particles = super::specimens::field_particles(&particles);
        let pooled = super::specimens::specimen_particle_summaries(
            &field_areas,
            &field_particles,
            &specimen_of,
        );
        let rows: Vec<Vec<String>> =
            super::specimens::specimen_phase_summaries(&fields, &specimen_of)
                .iter()
                .zip(&pooled)
                .map(|(s, p)| {
                    debug_assert_eq!(s.specimen, p.specimen);
                    let mut cells = s.cells();
                    cells.extend(p.cells());
                    cells
                })
                .collect();
        let mut header = super::specimens::SPECIMEN_COLUMNS.to_vec();
        header.extend(super::specimens::SPECIMEN_PARTICLE_COLUMNS);
        w(&out_dir.join(name), csv_bytes(&header, &rows))?;
        if let Some(name) = &tables.particles {
            w(
                &out_dir.join(name),
                super::particles::particles_csv(&particles),
            )?;
        }
    }
    let sidecar = Protocol {
        parameter_hash: Some(parameter_hash(options)),
        semvis_version: Some(crate::VERSION.to_string()),
        source: Some("semvis analyze".into()),
        image_protocol: (image_protocol != protocol).then_some(image_protocol),
        ..Protocol::named(protocol)
    };
    w(&sidecar_path(&fp), sidecar.to_json())?;
    Ok((fp, ep, failed))
}
