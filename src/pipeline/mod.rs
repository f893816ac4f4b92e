//! The whole pipeline over micrographs: height field -> visibility network -> measures -> fractal
//! estimators (-> figures), one image at a time ([`analyze_image`]) or over folders in parallel,
//! resumable, with one JSON per image and a features table ([`analyze_batch`]); and the join of image
//! features to a specimen table for predictions ([`join_features`]).
//!
//! # What is computed per image
//! 1. **read**: the file's size is checked against the pixel limit, its bytes are read once
//!    (hashed for the result file, then decoded: [`semvis_image::height_field_from_bytes`]); the
//!    micrograph is cropped (databar) at full resolution, optionally levelled.
//! 2. **network**: on a block-mean resampled copy (longer side [`AnalyzeOptions::resample`], default
//!    256 pixels) the exact 3D visibility network over the node set [`AnalyzeOptions::nodes`]
//!    (default `random:1000`, a uniform sample of grid points drawn with the image's seed; the
//!    article's own node set is `extrema`, much slower). Resampling and the node sample keep a
//!    default run to about a second per image; the terrain is always the whole resampled field.
//! 3. **measures**: density (eq. 1), degrees, triangles, clustering, components and the undirected
//!    triadic census of that network (from the same triangle count); the phase analysis of the
//!    full-resolution field binarised as for box counting (area fraction, E562 point fraction,
//!    particles: [`semvis_measures::phase`]); the extreme number (strict local extrema) of the
//!    full-resolution field.
//! 4. **fractal**: on the full-resolution field, the article's 3D Hurst method (rows laid end to end,
//!    read as a noise by default) by calibrated R/S, DFA-1 and the variogram, `d3 = 3 - H(R/S)`; the
//!    box-counting dimension `d2_box` of the Otsu-binarised image (x3) and differential box
//!    counting `d_dbc`.
//! 5. **figures** (optional): PNGs, see [`crate::figures`].
//!
//! # Determinism
//! Every image has its own seed, derived from [`AnalyzeOptions::seed`] and the image's name (its
//! path relative to the input folder), never from the order of processing. The network stage runs
//! in parallel (its results are integer counts, exact whatever the threads); the measures and the
//! fractal stages run on one thread per image, because parallel floating-point sums depend on how
//! the work was split. So results do not depend on `--jobs`.
//!
//! # Files written by [`analyze_batch`] into the output folder
//! - `<name>.json` per input (name: the path relative to the input folder, `/` replaced by `__`,
//!   plus `.json`): an [`ImageRecord`], written atomically; failed images get one too (status
//!   `failed`, stage and message). A later run reuses an input's JSON only when it holds the same
//!   [`parameter_hash`], the same input SHA-256 and was written by this build (semvis version,
//!   git commit and [`STAGE_VERSIONS`]); a result of another build is recomputed and counted as
//!   such; `force` recomputes all.
//! - `run.json`: the run's [`RunRecord`] (command line, version, commit, host, start and end in
//!   UTC, options, counts, wall time, threads); `run.K-of-N.json` for a shard.
//! - `features.csv`: one row per successful image, sorted by file name, columns [`FEATURE_COLUMNS`].
//! - `errors.csv`: `file,stage,message`, one row per failed image (stages read, network, measures,
//!   fractal, figures, write: an output file that could not be written) and per skipped entry
//!   (stage `skipped`: not a micrograph, a link loop, a duplicate path of a file, a link not
//!   followed; these do not count as failures). Both CSVs are rebuilt atomically from the JSONs at the end of a run.
//! - `specimens.csv`: per specimen (images grouped by [`specimen_of_file`], as `predict
//!   --features` groups them), the fields' mean area fraction and the ASTM E562 statistics of their
//!   point fractions (mean, sd, 95 % CI, relative accuracy): [`specimens`], [`SPECIMEN_COLUMNS`];
//!   then the particles not touching a border pooled over the fields (count, per µm², diameter
//!   percentiles): [`SPECIMEN_PARTICLE_COLUMNS`].
//!   Not written per shard; `semvis merge` writes it.
//! - `particles.csv`: every particle of every analysed image (`file`, `id`, centroid, area,
//!   equivalent diameter, Feret, perimeter, circularity, touching border:
//!   [`PARTICLE_COLUMNS`]), joined from the images' `<name>.particles.csv`; not written per
//!   shard (`semvis merge` writes it).
//! - with figures: `<name>.surface.png`, `<name>.network.png`, `<name>.hurst.png` and
//!   `<name>.phase.png` (the phase as counted: particle outlines over the micrograph); with edges:
//!   `<name>.edges` (the network's edge list, "u v" per line, node ids as in the JSON's node list
//!   order).
//!
//! # Finding micrographs
//! By content, not by extension: the magic bytes of TIFF, PNG, JPEG, BMP, NumPy, GSF and SDF, as
//! [`semvis_image::sniff`] (the reader's own sniffer) tells them. Other files are skipped with a
//! note. Hidden files (name starting with `.`) and the output folder are never inputs;
//! subfolders are searched only with `recursive`, symbolic links to folders entered only with
//! `follow_links` (see [`discover`] for loops and duplicates).
//!
//! # Full disks
//! A full file system (or quota) while writing stops the batch at once with
//! [`BatchError::StorageFull`], naming the output folder; every file is written atomically, so
//! what was written is whole, and a rerun reuses the finished images. Any other write failure
//! (a name too long, no permission) fails that image at stage `write` and the batch goes on.

//!
//! # Modules
//! [`options`] (typed options, their hash, per-image seeds), [`record`] (the result JSON and the
//! features row), [`stages`] (one function per stage), [`discover`] (finding micrographs),
//! [`batch`] (batches, resumable results, the tables), [`manifest`] (frozen file lists and their
//! shards, for job arrays), [`merge`] (the shards' results into one pair of tables), [`join`]
//! (image features to specimens), [`specimens`] (per-specimen phase statistics).

pub mod batch;
pub mod discover;
pub mod grouping;
pub mod join;
pub mod manifest;
pub mod merge;
pub mod options;
pub mod particles;
pub mod predict;
pub mod record;
pub mod specimens;
pub mod stages;

pub use batch::{
    analyze_batch, analyze_shard, written_by_this_build, BatchError, BatchOptions, BatchSummary,
    Outcome, Progress, RunCounts, RunRecord,
};
pub use discover::{discover, json_name, Discovery, Found, Skipped, WalkOptions};
pub use grouping::{SpecimenOf, SpecimenRule};
pub use join::{
    join_features, join_map_for, specimen_of_file, JoinError, Joined, DEFAULT_JOIN_MAP,
};
pub use manifest::{Manifest, ManifestEntry, ManifestError, ShardSpec};
pub use merge::{merge_results, MergeError, MergeProblem, MergeSummary};
pub use options::{
    image_seed, min_area_value, parameter_hash, AnalyzeOptions, MaxWindow, OptionError,
    OptionsFormat, ProtocolError, ProtocolFile, StageSet, OPTION_NAMES, PRESETS,
};
pub use particles::{particle_rows, particles_csv, PARTICLE_COLUMNS};
pub use predict::{predictions_csv, PREDICTION_COLUMNS};
pub use record::{
    stage_versions, Features, FractalInfo, ImageInfo, ImageRecord, ImageResult, InputId,
    NetworkInfo, Stage, StageError, Timings, ARTICLE_COLUMNS, FEATURE_COLUMNS, GROUP_COLUMNS,
    STAGE_VERSIONS, TEXTURE_COLUMNS,
};
pub use specimens::{
    field_particles, specimen_diameters, specimen_particle_summaries, specimen_phase_summaries,
    FieldParticle, SpecimenParticles, SpecimenPhase, SPECIMEN_COLUMNS, SPECIMEN_PARTICLE_COLUMNS,
};
pub use stages::{analyze_bytes, analyze_image, analyze_image_named, OutputPlace};

use std::path::{Path, PathBuf};

/// Writes the synthetic demo micrographs of [`semvis_image::micrograph::demo_set`] (`cols x rows`
/// pixels of scanned area each) into `dir`, atomically; returns the paths written.
pub fn write_synthetic_set(
    dir: &Path,
    cols: usize,
    rows: usize,
) -> Result<Vec<PathBuf>, semvis_image::ImageError> {
    let io = |p: &Path, cause| semvis_image::ImageError::Io {
        path: p.to_path_buf(),
        cause,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let mut written = Vec::new();
    for (name, bytes) in semvis_image::micrograph::demo_set(cols, rows)? {
        let p = dir.join(name);
        crate::output::write_atomic(&p, &bytes).map_err(|e| io(&p, e))?;
        written.push(p);
    }
    Ok(written)
}

/// Writes a synthetic carbide micrograph (see [`semvis_image::carbides`]) as
/// `dir/<stem>.tif` and its truth as `dir/<stem>.truth.csv`, atomically; returns both paths.
pub fn write_carbide_micrograph(
    dir: &Path,
    stem: &str,
    spec: &semvis_image::carbides::CarbideSpec,
    bits: semvis_image::micrograph::BitDepth,
    pixel_size_m: Option<f64>,
    style: semvis_image::micrograph::DatabarStyle,
) -> Result<[PathBuf; 2], semvis_image::ImageError> {
    let io = |p: &Path, cause| semvis_image::ImageError::Io {
        path: p.to_path_buf(),
        cause,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let (tiff, truth) = semvis_image::carbides::carbide_tiff(spec, bits, pixel_size_m, style)?;
    let image = dir.join(format!("{stem}.tif"));
    let table = dir.join(format!("{stem}.truth.csv"));
    crate::output::write_atomic(&image, &tiff).map_err(|e| io(&image, e))?;
    let name = format!("{stem}.tif");
    crate::output::write_atomic(&table, truth.csv(&name).as_bytes()).map_err(|e| io(&table, e))?;
    Ok([image, table])
}
