//! Batches over folders: discovery, one read per image (size checked before, hashed and decoded
//! from the same bytes), parallel analysis, resumable result JSONs and the two tables.

use super::discover::{discover, json_name, not_a_micrograph, stem_of, Found};
use super::manifest::{Manifest, ShardSpec};
use super::options::{hex, parameter_hash, AnalyzeOptions, OptionError};
use super::record::{ImageRecord, InputId, Stage, StageError, ARTICLE_COLUMNS, FEATURE_COLUMNS};
use super::stages::{analyze_bytes, OutputPlace};
use semvis_stats::protocol::{sidecar_path, Protocol};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of a batch that do not change any result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BatchOptions {
    /// Worker threads (images in parallel); 0 = one per core.
    pub jobs: usize,
    /// Search subfolders.
    pub recursive: bool,
    /// Recompute even when a result for the same parameters and input exists.
    pub force: bool,
}

/// How one input ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Analysed now.
    Done,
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
    /// Failed (now or in the reused results).
    pub failed: usize,
    /// Files skipped as not micrographs.
    pub not_images: usize,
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
    /// Two inputs would write the same result file.
    #[error("{a} and {b} both have the name {name:?}; analyse them in separate runs or folders")]
    NameClash {
        /// First path.
        a: PathBuf,
        /// Second path.
        b: PathBuf,
        /// The shared name.
        name: String,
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
    let mut notes = Vec::new();
    let found = discover(inputs, batch.recursive, Some(out_dir), &mut notes)?;
    let images: Vec<Task> = found
        .iter()
        .filter(|f| f.kind.is_some())
        .map(|f| Task {
            found: f.clone(),
            expected: None,
        })
        .collect();
    let skipped: Vec<&Found> = found.iter().filter(|f| f.kind.is_none()).collect();
    for s in &skipped {
        notes.push(format!("{}, skipped", not_a_micrograph(&s.path)));
    }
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
        &[],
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
fn begin(options: &AnalyzeOptions, out_dir: &Path) -> Result<Instant, BatchError> {
    let start = Instant::now();
    options.validate()?;
    std::fs::create_dir_all(out_dir).map_err(|cause| BatchError::Output {
        path: out_dir.to_path_buf(),
        cause,
    })?;
    Ok(start)
}

/// One micrograph to analyse, with the content a manifest promised (if any).
struct Task {
    found: Found,
    expected: Option<InputId>,
}

/// The file names of a run's tables.
pub(crate) struct TableNames {
    features: String,
    errors: String,
    /// Per-specimen phase statistics: only for whole runs (a shard may hold part of a specimen).
    specimens: Option<String>,
}

impl TableNames {
    pub(crate) fn whole() -> Self {
        TableNames {
            features: "features.csv".into(),
            errors: "errors.csv".into(),
            specimens: Some("specimens.csv".into()),
        }
    }

    fn shard(shard: ShardSpec) -> Self {
        TableNames {
            features: format!("features.{}.csv", shard.tag()),
            errors: format!("errors.{}.csv", shard.tag()),
            specimens: None,
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn run_tasks(
    images: &[Task],
    skipped: &[&Found],
    out_dir: &Path,
    options: &AnalyzeOptions,
    batch: &BatchOptions,
    progress: &(dyn Fn(Progress) + Sync),
    tables: &TableNames,
    start: Instant,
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
    let slots: Vec<std::sync::Mutex<Option<Result<Outcome, BatchError>>>> =
        images.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(t) = images.get(i) else { break };
                let r = pool.install(|| run_one(t, out_dir, options, &hash, batch.force));
                if let Ok(o) = &r {
                    progress(Progress::Finished {
                        name: t.found.name.clone(),
                        outcome: o.clone(),
                    });
                }
                *slots[i].lock().expect("no panics while held") = Some(r);
            });
        }
    });
    let outcomes: Vec<Result<Outcome, BatchError>> = slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .expect("no panics while held")
                .expect("every image was taken")
        })
        .collect();
    let mut summary = BatchSummary {
        images: images.len(),
        not_images: skipped.len(),
        ..Default::default()
    };
    for o in outcomes {
        match o? {
            Outcome::Done => summary.done += 1,
            Outcome::UpToDate => summary.up_to_date += 1,
            Outcome::Failed(_) => summary.failed += 1,
            Outcome::NotAnImage => {}
        }
    }
    let found: Vec<&Found> = images.iter().map(|t| &t.found).collect();
    let (features_csv, errors_csv, failed) =
        write_tables(out_dir, &found, skipped, options, tables)?;
    let acquired: Vec<(String, semvis_image::acquisition::Acquisition)> = found
        .iter()
        .filter_map(|f| {
            let r = read_record(&out_dir.join(json_name(&f.name)))?;
            Some((f.name.clone(), r.result?.image.acquisition))
        })
        .collect();
    summary.warnings = super::specimens::acquisition_warnings(&acquired);
    summary.failed = failed;
    summary.features_csv = features_csv;
    summary.errors_csv = errors_csv;
    summary.notes = notes;
    summary.elapsed_s = start.elapsed().as_secs_f64();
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
    if !force {
        if let Some(old) = read_record(&json_path) {
            let promised = t.expected.as_ref().map_or(true, |e| *e == input);
            if old.parameter_hash == hash && old.input == input && promised {
                return Ok(match old.error {
                    Some(e) => Outcome::Failed(e),
                    None => Outcome::UpToDate,
                });
            }
        }
    }
    let stem = stem_of(&f.name);
    let place = OutputPlace {
        dir: out_dir,
        stem: &stem,
    };
    let result = bytes.and_then(|b| analyze_bytes(&f.path, &b, &f.name, Some(place), options));
    let (status, result, error) = match result {
        Ok(r) => ("ok", Some(r), None),
        Err(e) => ("failed", None, Some(e)),
    };
    let record = ImageRecord {
        semvis_version: crate::VERSION.to_string(),
        file: f.name.clone(),
        path: f.path.display().to_string(),
        status: status.to_string(),
        input,
        parameters: options.clone(),
        parameter_hash: hash.to_string(),
        result,
        error: error.clone(),
    };
    let json = serde_json::to_vec_pretty(&record).expect("records serialise");
    crate::output::write_atomic(&json_path, &json).map_err(|cause| BatchError::Output {
        path: json_path.clone(),
        cause,
    })?;
    Ok(match error {
        Some(e) => Outcome::Failed(e),
        None => Outcome::Done,
    })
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
    /// The file name and the features' cells, and the article columns' cells.
    Features(Vec<String>, Vec<String>),
    /// `file, stage, message`.
    Error([String; 3]),
}

/// The row of image `name` from its result file `json` as read (`None`: missing or unreadable).
pub(crate) fn table_row(name: &str, json: &Path, record: Option<&ImageRecord>) -> TableRow {
    match record {
        Some(ImageRecord {
            result: Some(r), ..
        }) => {
            let mut row = vec![name.to_string()];
            row.extend(r.features.cells());
            TableRow::Features(row, r.features.article_cells())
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

/// Rebuilds the features and errors tables (`tables`) from the JSONs of `images`; returns their
/// paths and the number of failed images.
pub(crate) fn write_tables(
    out_dir: &Path,
    images: &[&Found],
    skipped: &[&Found],
    options: &AnalyzeOptions,
    tables: &TableNames,
) -> Result<(PathBuf, PathBuf, usize), BatchError> {
    let rows = images
        .iter()
        .map(|f| {
            let p = out_dir.join(json_name(&f.name));
            table_row(&f.name, &p, read_record(&p).as_ref())
        })
        .collect();
    write_rows(out_dir, rows, skipped, options, tables)
}

/// Writes the tables (`tables`) of `rows` and the `skipped` files atomically, with the protocol
/// sidecar; returns their paths and the number of failed images.
pub(crate) fn write_rows(
    out_dir: &Path,
    rows: Vec<TableRow>,
    skipped: &[&Found],
    options: &AnalyzeOptions,
    tables: &TableNames,
) -> Result<(PathBuf, PathBuf, usize), BatchError> {
    let protocol = options.protocol();
    // The article protocol's features also carry the article's column names, so that train
    // and predict read them with no mapping.
    let article = protocol == "article";
    let mut features = Vec::new();
    let mut errors = Vec::new();
    for row in rows {
        match row {
            TableRow::Features(mut cells, article_cells) => {
                if article {
                    cells.extend(article_cells);
                }
                features.push(cells);
            }
            TableRow::Error(e) => errors.push(e.to_vec()),
        }
    }
    let failed = errors.len();
    for s in skipped {
        errors.push(vec![
            s.name.clone(),
            "skipped".into(),
            not_a_micrograph(&s.path),
        ]);
    }
    features.sort();
    errors.sort();
    let fp = out_dir.join(&tables.features);
    let ep = out_dir.join(&tables.errors);
    let w = |p: &Path, b: Vec<u8>| {
        crate::output::write_atomic(p, &b).map_err(|cause| BatchError::Output {
            path: p.to_path_buf(),
            cause,
        })
    };
    let mut header: Vec<&str> = FEATURE_COLUMNS.to_vec();
    if article {
        header.extend(ARTICLE_COLUMNS.iter().map(|(name, _)| *name));
    }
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
        let rows: Vec<Vec<String>> = super::specimens::specimen_phase_summaries(&fields)
            .iter()
            .map(|s| s.cells())
            .collect();
        w(
            &out_dir.join(name),
            csv_bytes(&super::specimens::SPECIMEN_COLUMNS, &rows),
        )?;
    }
    let sidecar = Protocol {
        parameter_hash: Some(parameter_hash(options)),
        semvis_version: Some(crate::VERSION.to_string()),
        source: Some("semvis analyze".into()),
        ..Protocol::named(protocol)
    };
    w(&sidecar_path(&fp), sidecar.to_json())?;
    Ok((fp, ep, failed))
}
