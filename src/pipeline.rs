//! The whole pipeline over micrographs: height field -> visibility network -> measures -> fractal
//! estimators (-> figures), one image at a time ([`analyze_image`]) or over folders in parallel,
//! resumable, with one JSON per image and a features table ([`analyze_batch`]); and the join of image
//! features to a specimen table for predictions ([`join_features`]).
//!
//! # What is computed per image
//! 1. **read**: the micrograph is read and cropped (databar) at full resolution
//!    ([`semvis_image::read_height_field`]), optionally levelled.
//! 2. **network**: on a block-mean resampled copy (longer side [`AnalyzeOptions::resample`], default
//!    256 pixels) the exact 3D visibility network over the node set [`AnalyzeOptions::nodes`]
//!    (default `random:1000`, a uniform sample of grid points drawn with the image's seed; the
//!    article's own node set is `extrema`, much slower). Resampling and the node sample keep a
//!    default run to about a second per image; the terrain is always the whole resampled field.
//! 3. **measures**: density (eq. 1), degrees, triangles, clustering, components and the undirected
//!    triadic census of that network; the extreme number (strict local extrema) of the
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
//!   `failed`, stage and message). A later run skips an input whose JSON holds the same
//!   [`parameter_hash`] and the same input SHA-256; `force` recomputes.
//! - `features.csv`: one row per successful image, sorted by file name, columns [`FEATURE_COLUMNS`].
//! - `errors.csv`: `file,stage,message`, one row per failed image (stages read, network, measures,
//!   fractal, figures) and per skipped non-micrograph (stage `skipped`; these do not count as
//!   failures). Both CSVs are rebuilt atomically from the JSONs at the end of a run.
//! - with figures: `<name>.surface.png`, `<name>.network.png`, `<name>.hurst.png`; with edges:
//!   `<name>.edges` (the network's edge list, "u v" per line, node ids as in the JSON's node list
//!   order).
//!
//! # Finding micrographs
//! By content, not by extension: TIFF (`II*\0`, `MM\0*`), PNG, JPEG, BMP and NumPy (`\x93NUMPY`)
//! magic bytes. Other files are skipped with a note. Hidden files (name starting with `.`) and the
//! output folder are never inputs; subfolders are searched only with `recursive`.

use crate::figures;
use semvis_fractal::{
    box_dimension, differential_box_counting, surface_hurst, BoxDimension, BoxOptions, Estimator,
    HurstOptions, LogLogFit, Order, SeriesKind,
};
use semvis_image::{read_height_field, CropSpec, HeightField, ReadOptions};
use semvis_measures::{extreme_number, measure, undirected_census};
use semvis_stats::Table;
use semvis_visibility::network::Terrain;
use semvis_visibility::nodes::NodeSpec;
use semvis_visibility::Criterion;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Every option of the per-image analysis, with defaults; written into each result JSON and hashed
/// into [`parameter_hash`] so a result is reused only for the same options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AnalyzeOptions {
    /// Node set of the 3D visibility network: `all`, `lattice:RxC`, `random:N` or `extrema`.
    /// Default `random:1000`.
    pub nodes: String,
    /// Longer side, pixels, of the block-mean resampled field the network is built on; `None`
    /// builds it on the full-resolution field. Default 256.
    pub resample: Option<usize>,
    /// Databar removal: `auto`, `none`, `bottom:PX` or `x,y,w,h` (pixels). Default `auto`.
    pub crop: String,
    /// Horizontal visibility criterion instead of the natural one. Default false.
    pub horizontal: bool,
    /// Subtract the least-squares plane from the heights before every stage. Default false.
    pub level: bool,
    /// Base seed; each image's seed is derived from it and the image's name. Default 1.
    pub seed: u64,
    /// Page of a multi-page TIFF, counted from 1. Default 1.
    pub page: usize,
    /// Pixel size override, metres; `None` uses the metadata. Default `None`.
    pub pixel_size_m: Option<f64>,
    /// Refuse images declaring more pixels than this. Default 2^27.
    pub max_pixels: u64,
    /// How the Hurst estimators read the heights: `noise` (the article) or `path`. Default `noise`.
    pub hurst_as: String,
    /// Grey level above which a pixel is foreground for box counting; `None`: Otsu. Default `None`.
    pub threshold: Option<f64>,
    /// Dark pixels are the box-counting foreground instead. Default false.
    pub invert: bool,
    /// Write the PNG figures. Default false.
    pub figures: bool,
    /// Lattice side (nodes per row and column) of the network drawn in the network figure.
    /// Default 12.
    pub figure_lattice: u32,
    /// Write the network's edge list `<name>.edges`. Default false.
    pub edges: bool,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            nodes: "random:1000".into(),
            resample: Some(256),
            crop: "auto".into(),
            horizontal: false,
            level: false,
            seed: 1,
            page: 1,
            pixel_size_m: None,
            max_pixels: semvis_image::DEFAULT_MAX_PIXELS,
            hurst_as: "noise".into(),
            threshold: None,
            invert: false,
            figures: false,
            figure_lattice: 12,
            edges: false,
        }
    }
}

impl AnalyzeOptions {
    /// Checks every option before any image is read; the message names the bad option.
    pub fn validate(&self) -> Result<(), String> {
        self.node_spec()?;
        self.crop_spec()?;
        self.series_kind()?;
        if self.page == 0 {
            return Err("--page counts from 1".into());
        }
        if let Some(r) = self.resample {
            if r < semvis_image::MIN_SIDE {
                return Err(format!(
                    "--resample {r} is below {} pixels",
                    semvis_image::MIN_SIDE
                ));
            }
        }
        if let Some(p) = self.pixel_size_m {
            if !(p.is_finite() && p > 0.0) {
                return Err(format!(
                    "--pixel-size {p} is not a positive length in metres"
                ));
            }
        }
        if let Some(t) = self.threshold {
            if !t.is_finite() {
                return Err(format!("--threshold {t} is not a finite grey level"));
            }
        }
        if self.figure_lattice < 2 {
            return Err("--figure-lattice needs at least 2 nodes per side".into());
        }
        Ok(())
    }

    fn node_spec(&self) -> Result<NodeSpec, String> {
        self.nodes
            .parse::<NodeSpec>()
            .map_err(|e| format!("--nodes: {e}"))
    }

    fn crop_spec(&self) -> Result<CropSpec, String> {
        self.crop
            .parse::<CropSpec>()
            .map_err(|e| format!("--crop {:?}: {e}", self.crop))
    }

    fn series_kind(&self) -> Result<SeriesKind, String> {
        match self.hurst_as.as_str() {
            "noise" => Ok(SeriesKind::Noise),
            "path" => Ok(SeriesKind::Path),
            other => Err(format!("--as {other:?}: expected noise or path")),
        }
    }

    fn criterion(&self) -> Criterion {
        if self.horizontal {
            Criterion::Horizontal
        } else {
            Criterion::Natural
        }
    }
}

/// Hex SHA-256 of the options' JSON: equal options, equal hash.
pub fn parameter_hash(options: &AnalyzeOptions) -> String {
    let json = serde_json::to_vec(options).expect("options serialise");
    hex(&Sha256::digest(&json))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The seed of one image: the first 8 bytes (little-endian) of SHA-256 over a fixed tag, the base
/// seed (8 bytes, little-endian) and the image's name (UTF-8).
pub fn image_seed(base: u64, name: &str) -> u64 {
    let mut h = Sha256::new();
    h.update(b"semvis image seed\0");
    h.update(base.to_le_bytes());
    h.update(name.as_bytes());
    let d = h.finalize();
    u64::from_le_bytes(d[..8].try_into().expect("8 bytes"))
}

/// The pipeline stage at which an image failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// Reading, calibrating, cropping.
    Read,
    /// Building the visibility network.
    Network,
    /// Network measures and the extreme number.
    Measures,
    /// Hurst exponents and box counting.
    Fractal,
    /// Drawing the figures or writing the edge list.
    Figures,
}

impl Stage {
    /// Lower-case name, as in errors.csv.
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Read => "read",
            Stage::Network => "network",
            Stage::Measures => "measures",
            Stage::Fractal => "fractal",
            Stage::Figures => "figures",
        }
    }
}

/// An image that could not be analysed: the stage and what went wrong (the message names the file).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error, Serialize, Deserialize)]
#[error("{stage:?} stage: {message}")]
pub struct StageError {
    /// Where it failed.
    pub stage: Stage,
    /// Why, in words.
    pub message: String,
}

fn fail(stage: Stage, path: &Path, e: impl std::fmt::Display) -> StageError {
    let message = e.to_string();
    let p = path.display().to_string();
    StageError {
        stage,
        message: if message.contains(&p) {
            message
        } else {
            format!("{p}: {message}")
        },
    }
}

/// Seconds spent in each stage (wall clock). Kept in the JSON only, never in features.csv.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Timings {
    /// Reading and cropping, s.
    pub read_s: f64,
    /// Network, s.
    pub network_s: f64,
    /// Measures, s.
    pub measures_s: f64,
    /// Fractal estimators, s.
    pub fractal_s: f64,
    /// Figures and edge list, s.
    pub figures_s: f64,
    /// All of it, s.
    pub total_s: f64,
}

/// Calibration and provenance of the analysed field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageInfo {
    /// Decoded format, e.g. "TIFF 8-bit palette".
    pub format: String,
    /// Page read (1-based) and pages in the file.
    pub page: usize,
    /// Pages in the file.
    pub page_count: usize,
    /// Columns of the stored frame.
    pub original_width: usize,
    /// Rows of the stored frame.
    pub original_height: usize,
    /// Columns after cropping (full resolution).
    pub width: usize,
    /// Rows after cropping (full resolution).
    pub height: usize,
    /// Metres per pixel of the cropped field; `None`: uncalibrated.
    pub pixel_size_m: Option<f64>,
    /// Where the pixel size came from (zeiss, fei, jeol, tiff_resolution, user, uncalibrated).
    pub calibration_source: String,
    /// How it was computed.
    pub calibration_detail: String,
    /// Vendor and model, if known.
    pub instrument: Option<String>,
    /// Crop method: none, metadata, detected, user.
    pub crop_method: String,
    /// First kept column and row of the stored frame, kept columns and rows.
    pub crop_xywh: [usize; 4],
    /// Rows removed below the kept region (databar).
    pub crop_removed_bottom_rows: usize,
    /// The crop in words.
    pub crop_detail: String,
    /// Least-squares plane subtracted.
    pub levelled: bool,
    /// Minimum, maximum and mean height (grey levels).
    pub min: f64,
    /// Maximum height.
    pub max: f64,
    /// Mean height.
    pub mean: f64,
    /// Metadata problems that did not stop the analysis.
    pub warnings: Vec<String>,
}

/// The visibility network and its measures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetworkInfo {
    /// Node set as given.
    pub node_set: String,
    /// `natural` or `horizontal`.
    pub criterion: String,
    /// Columns of the field the network is built on.
    pub field_width: usize,
    /// Rows of that field.
    pub field_height: usize,
    /// Source pixels per field pixel along each axis (1 = full resolution).
    pub resample_factor: f64,
    /// Node count n.
    pub nodes: u64,
    /// Edge count m.
    pub edges: u64,
    /// 2m / (n(n-1)) (the article's eq. 1).
    pub density: Option<f64>,
    /// 2m / n.
    pub mean_degree: Option<f64>,
    /// Smallest degree.
    pub min_degree: u64,
    /// Largest degree.
    pub max_degree: u64,
    /// Triangles (= triad type 300 of the undirected census).
    pub triangles: u64,
    /// Transitivity 3T / connected triples.
    pub global_clustering: Option<f64>,
    /// Mean local clustering (degree < 2 counts 0).
    pub mean_local_clustering: Option<f64>,
    /// Connected components.
    pub components: u64,
    /// Nodes in the largest component.
    pub largest_component: u64,
    /// Undirected triadic census: 003, 102, 201, 300 (the other 12 types are 0).
    pub triad_census: BTreeMap<String, u128>,
}

/// The fractal estimates with their log-log fits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FractalInfo {
    /// `noise` or `path`.
    pub hurst_as: String,
    /// Calibrated R/S Hurst exponent of the rows laid end to end.
    pub hurst_rs: f64,
    /// Raw R/S slope.
    pub hurst_rs_raw: f64,
    /// DFA-1 Hurst exponent.
    pub hurst_dfa: f64,
    /// Variogram Hurst exponent.
    pub hurst_variogram: f64,
    /// 3 - hurst_rs (the article's x4).
    pub d3: f64,
    /// Per-row mean of the calibrated R/S H (no joins), if the rows are long enough.
    pub hurst_rs_per_row: Option<f64>,
    /// R/S fit: ln n against ln R/S.
    pub fit_rs: LogLogFitData,
    /// DFA fit: ln s against ln F(s).
    pub fit_dfa: LogLogFitData,
    /// Box-counting dimension of the binarised image (the article's x3).
    pub d2_box: f64,
    /// Threshold used (grey levels).
    pub box_threshold: Option<f64>,
    /// Foreground share.
    pub box_foreground_fraction: f64,
    /// Box-counting fit: ln s against ln N(s).
    pub fit_box: LogLogFitData,
    /// Differential box counting dimension of the grey surface, if measurable.
    pub d_dbc: Option<f64>,
}

/// A log-log fit as stored in the JSON (the fractal crate's [`LogLogFit`], deserialisable).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogLogFitData {
    /// ln of the scales.
    pub log_scale: Vec<f64>,
    /// ln of the statistic.
    pub log_value: Vec<f64>,
    /// Slope.
    pub slope: f64,
    /// Intercept.
    pub intercept: f64,
    /// R^2.
    pub r2: f64,
}

impl From<&LogLogFit> for LogLogFitData {
    fn from(f: &LogLogFit) -> Self {
        LogLogFitData {
            log_scale: f.log_scale.clone(),
            log_value: f.log_value.clone(),
            slope: f.slope,
            intercept: f.intercept,
            r2: f.r2,
        }
    }
}

/// The numbers of one image as written in `features.csv` ([`FEATURE_COLUMNS`] order after `file`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Features {
    /// Columns after cropping (full resolution), pixels.
    pub width: usize,
    /// Rows after cropping, pixels.
    pub height: usize,
    /// Metres per pixel; empty when uncalibrated.
    pub pixel_size_m: Option<f64>,
    /// Network nodes.
    pub nodes: u64,
    /// Network edges.
    pub edges: u64,
    /// Network density (eq. 1; the article's x5).
    pub density: Option<f64>,
    /// Mean degree.
    pub mean_degree: Option<f64>,
    /// Largest degree.
    pub max_degree: u64,
    /// Strict local extrema of the full-resolution field.
    pub extreme_number: u64,
    /// Of which maxima.
    pub extrema_maxima: u64,
    /// Of which minima.
    pub extrema_minima: u64,
    /// Triad type 300 (triangles).
    pub triads_300: u128,
    /// Triad type 201.
    pub triads_201: u128,
    /// Triad type 102.
    pub triads_102: u128,
    /// Triad type 003.
    pub triads_003: u128,
    /// Transitivity.
    pub global_clustering: Option<f64>,
    /// Mean local clustering.
    pub mean_local_clustering: Option<f64>,
    /// Connected components.
    pub components: u64,
    /// Calibrated R/S Hurst exponent (rows laid end to end).
    pub hurst_rs: f64,
    /// DFA-1 Hurst exponent.
    pub hurst_dfa: f64,
    /// Variogram Hurst exponent.
    pub hurst_variogram: f64,
    /// 3 - hurst_rs (x4).
    pub d3: f64,
    /// Box-counting dimension (x3).
    pub d2_box: f64,
    /// Differential box counting dimension.
    pub d_dbc: Option<f64>,
}

/// The columns of `features.csv`, in order.
pub const FEATURE_COLUMNS: [&str; 25] = [
    "file",
    "width",
    "height",
    "pixel_size_m",
    "nodes",
    "edges",
    "density",
    "mean_degree",
    "max_degree",
    "extreme_number",
    "extrema_maxima",
    "extrema_minima",
    "triads_300",
    "triads_201",
    "triads_102",
    "triads_003",
    "global_clustering",
    "mean_local_clustering",
    "components",
    "hurst_rs",
    "hurst_dfa",
    "hurst_variogram",
    "d3",
    "d2_box",
    "d_dbc",
];

fn cell_f(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

impl Features {
    /// The CSV cells after `file`, in [`FEATURE_COLUMNS`] order (empty for missing values).
    pub fn cells(&self) -> Vec<String> {
        vec![
            self.width.to_string(),
            self.height.to_string(),
            cell_f(self.pixel_size_m),
            self.nodes.to_string(),
            self.edges.to_string(),
            cell_f(self.density),
            cell_f(self.mean_degree),
            self.max_degree.to_string(),
            self.extreme_number.to_string(),
            self.extrema_maxima.to_string(),
            self.extrema_minima.to_string(),
            self.triads_300.to_string(),
            self.triads_201.to_string(),
            self.triads_102.to_string(),
            self.triads_003.to_string(),
            cell_f(self.global_clustering),
            cell_f(self.mean_local_clustering),
            self.components.to_string(),
            self.hurst_rs.to_string(),
            self.hurst_dfa.to_string(),
            self.hurst_variogram.to_string(),
            self.d3.to_string(),
            self.d2_box.to_string(),
            cell_f(self.d_dbc),
        ]
    }
}

/// Everything computed for one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageResult {
    /// The image's seed (see [`image_seed`]).
    pub image_seed: u64,
    /// Calibration, crop and heights.
    pub image: ImageInfo,
    /// The network and its measures.
    pub network: NetworkInfo,
    /// Hurst exponents and box counting.
    pub fractal: FractalInfo,
    /// The features.csv row.
    pub features: Features,
    /// Figure files written (names in the output folder).
    pub figures: Vec<String>,
    /// Edge-list file written, if any.
    pub edge_list: Option<String>,
    /// Seconds per stage.
    pub timings: Timings,
}

/// Size and SHA-256 of an input file: what a later run compares to decide whether to reuse.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputId {
    /// Bytes.
    pub size_bytes: u64,
    /// Hex SHA-256 of the content.
    pub sha256: String,
}

/// The JSON written per input (`OUT/<name>.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    /// semvis version that wrote it.
    pub semvis_version: String,
    /// The image's name (path relative to the input folder, `/` separators).
    pub file: String,
    /// The path as found.
    pub path: String,
    /// `ok` or `failed`.
    pub status: String,
    /// The input's identity.
    pub input: InputId,
    /// Options used.
    pub parameters: AnalyzeOptions,
    /// [`parameter_hash`] of them.
    pub parameter_hash: String,
    /// The results (status ok).
    pub result: Option<ImageResult>,
    /// The failure (status failed).
    pub error: Option<StageError>,
}

/// Analyses one micrograph with the seed of its file name (see [`image_seed`]); no files written.
pub fn analyze_image(path: &Path, options: &AnalyzeOptions) -> Result<ImageResult, StageError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    analyze_image_named(path, &name, None, options)
}

/// Analyses one micrograph called `name` (which gives its seed); with `out` (folder, file stem),
/// writes its figures and edge list there when the options ask for them.
pub fn analyze_image_named(
    path: &Path,
    name: &str,
    out: Option<(&Path, &str)>,
    options: &AnalyzeOptions,
) -> Result<ImageResult, StageError> {
    // A panic in a stage (a bug) fails this image at that stage; the batch goes on.
    let stage = std::cell::Cell::new(Stage::Read);
    let run = std::panic::AssertUnwindSafe(|| analyze_stages(path, name, out, options, &stage));
    match std::panic::catch_unwind(run) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(fail(
                stage.get(),
                path,
                format!("internal error (a bug in semvis; please report it): {what}"),
            ))
        }
    }
}

fn analyze_stages(
    path: &Path,
    name: &str,
    out: Option<(&Path, &str)>,
    options: &AnalyzeOptions,
    stage: &std::cell::Cell<Stage>,
) -> Result<ImageResult, StageError> {
    let t_all = Instant::now();
    options.validate().map_err(|m| fail(Stage::Read, path, m))?;
    let seed = image_seed(options.seed, name);
    let mut timings = Timings::default();

    // read
    let t = Instant::now();
    let read_opts = ReadOptions {
        page: options.page,
        crop: options
            .crop_spec()
            .map_err(|m| fail(Stage::Read, path, m))?,
        resample: None,
        level: options.level,
        max_pixels: options.max_pixels,
        pixel_size_m: options.pixel_size_m,
    };
    let field = read_height_field(path, &read_opts).map_err(|e| fail(Stage::Read, path, e))?;
    let mut image = image_info(&field);
    timings.read_s = t.elapsed().as_secs_f64();

    // network (parallel: integer results only)
    stage.set(Stage::Network);
    let t = Instant::now();
    let mut small = field.clone();
    if let Some(target) = options.resample {
        small.resample(target);
    }
    let mut spec = options
        .node_spec()
        .map_err(|m| fail(Stage::Network, path, m))?;
    // A fixed default such as random:1000 must not fail on a small image: with fewer pixels than
    // asked for, every pixel is a node (the count used is the network's `nodes`).
    if let NodeSpec::Random { count } = spec {
        if count >= small.heights.len() {
            spec = NodeSpec::All;
        }
    }
    let node_list = spec
        .build(&small.heights, seed)
        .map_err(|e| fail(Stage::Network, path, e))?;
    let terrain = Terrain::new(&small.heights).map_err(|e| fail(Stage::Network, path, e))?;
    let graph = terrain
        .network(&node_list, options.criterion())
        .map_err(|e| fail(Stage::Network, path, e))?;
    timings.network_s = t.elapsed().as_secs_f64();

    // The floating-point stages run on one thread, so their sums do not depend on --jobs.
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| fail(Stage::Measures, path, e))?;

    // measures
    stage.set(Stage::Measures);
    let t = Instant::now();
    let (gm, census, extremes) = single.install(|| {
        (
            measure(&graph),
            undirected_census(&graph),
            extreme_number(&field.heights),
        )
    });
    let triad_census: BTreeMap<String, u128> = census
        .iter()
        .filter(|(n, _)| ["003", "102", "201", "300"].contains(n))
        .map(|(n, c)| (n.to_string(), c))
        .collect();
    let network = NetworkInfo {
        node_set: options.nodes.clone(),
        criterion: if options.horizontal {
            "horizontal".into()
        } else {
            "natural".into()
        },
        field_width: small.width(),
        field_height: small.height(),
        resample_factor: small.provenance.resample_factor,
        nodes: gm.nodes,
        edges: gm.edges,
        density: gm.density,
        mean_degree: gm.mean_degree,
        min_degree: gm.min_degree,
        max_degree: gm.max_degree,
        triangles: gm.triangles,
        global_clustering: gm.global_clustering,
        mean_local_clustering: gm.mean_local_clustering,
        components: gm.components,
        largest_component: gm.largest_component,
        triad_census,
    };
    timings.measures_s = t.elapsed().as_secs_f64();

    // fractal
    stage.set(Stage::Fractal);
    let t = Instant::now();
    let kind = options
        .series_kind()
        .map_err(|m| fail(Stage::Fractal, path, m))?;
    let box_opts = BoxOptions {
        threshold: options.threshold,
        invert: options.invert,
        ..Default::default()
    };
    let (hurst, boxes, dbc) = single.install(|| {
        let h = surface_hurst(
            &field.heights,
            kind,
            Order::Rows,
            Estimator::Rs,
            &HurstOptions::default(),
        );
        let b = box_dimension(&field.heights, &box_opts);
        let d = differential_box_counting(&field.heights, None).ok();
        (h, b, d)
    });
    let hurst = hurst.map_err(|e| fail(Stage::Fractal, path, e))?;
    // Out-of-range H values are reported as they are, with a warning beside them.
    for (dir, d) in [("rows", &hurst.rows), ("columns", &hurst.columns)] {
        if let Some(d) = d {
            for w in d.concatenated.range_warnings() {
                image.warnings.push(format!("hurst ({dir}): {w}"));
            }
        }
    }
    let boxes: BoxDimension = boxes.map_err(|e| fail(Stage::Fractal, path, e))?;
    let rows = hurst
        .rows
        .as_ref()
        .ok_or_else(|| fail(Stage::Fractal, path, "no row estimate"))?;
    let rep = &rows.concatenated;
    let fractal = FractalInfo {
        hurst_as: options.hurst_as.clone(),
        hurst_rs: rep.rs.hurst,
        hurst_rs_raw: rep.rs.hurst_raw,
        hurst_dfa: rep.dfa.hurst,
        hurst_variogram: rep.variogram.hurst,
        d3: hurst.d3,
        hurst_rs_per_row: rows.per_line.as_ref().map(|p| p.hurst_rs),
        fit_rs: (&rep.rs.fit).into(),
        fit_dfa: (&rep.dfa.fit).into(),
        d2_box: boxes.dimension,
        box_threshold: boxes.threshold,
        box_foreground_fraction: boxes.foreground_fraction,
        fit_box: (&boxes.fit).into(),
        d_dbc: dbc.map(|d| d.dimension),
    };
    let numbers = [
        fractal.hurst_rs,
        fractal.hurst_dfa,
        fractal.hurst_variogram,
        fractal.d3,
        fractal.d2_box,
    ];
    if numbers.iter().any(|v| !v.is_finite()) {
        return Err(fail(
            Stage::Fractal,
            path,
            "an estimator returned a non-finite value",
        ));
    }
    timings.fractal_s = t.elapsed().as_secs_f64();

    // figures and edge list
    stage.set(Stage::Figures);
    let t = Instant::now();
    let mut figure_files = Vec::new();
    let mut edge_list = None;
    if let Some((dir, stem)) = out {
        if options.figures {
            let f = |e: figures::FigureError| fail(Stage::Figures, path, e);
            let name = format!("{stem}.surface.png");
            figures::surface_3d(
                &small.heights,
                &dir.join(&name),
                &format!("{name_} height field", name_ = name_of(path)),
            )
            .map_err(f)?;
            figure_files.push(name);
            let name = format!("{stem}.network.png");
            let k = options.figure_lattice;
            let lat = NodeSpec::Lattice { rows: k, cols: k }
                .build(&small.heights, seed)
                .map_err(|e| fail(Stage::Figures, path, e))?;
            let g = terrain
                .network(&lat, options.criterion())
                .map_err(|e| fail(Stage::Figures, path, e))?;
            figures::network_overlay(
                &small.heights,
                &lat,
                &g,
                &dir.join(&name),
                &format!(
                    "{} {k}x{k} lattice, {} edges",
                    name_of(path),
                    g.edge_count()
                ),
            )
            .map_err(f)?;
            figure_files.push(name);
            let name = format!("{stem}.hurst.png");
            figures::loglog_fits(
                &[("R/S", &rep.rs.fit), ("DFA-1", &rep.dfa.fit)],
                &dir.join(&name),
                &format!(
                    "{}: H(R/S) = {:.3}, H(DFA) = {:.3}",
                    name_of(path),
                    fractal.hurst_rs,
                    fractal.hurst_dfa
                ),
                "ln window (samples)",
                "ln statistic",
            )
            .map_err(f)?;
            figure_files.push(name);
        }
        if options.edges {
            let name = format!("{stem}.edges");
            let mut text = format!(
                "# semvis {} visibility network of {name}: {} nodes (row col per node id below), {} edges\n",
                crate::VERSION,
                node_list.len(),
                graph.edge_count()
            );
            for (i, (r, c)) in node_list.iter().enumerate() {
                text.push_str(&format!("# node {i} {r} {c}\n"));
            }
            for (u, v) in graph.edges() {
                text.push_str(&format!("{u} {v}\n"));
            }
            crate::output::write_atomic(dir.join(&name), text.as_bytes())
                .map_err(|e| fail(Stage::Figures, path, e))?;
            edge_list = Some(name);
        }
    }
    timings.figures_s = t.elapsed().as_secs_f64();
    timings.total_s = t_all.elapsed().as_secs_f64();

    let features = Features {
        width: image.width,
        height: image.height,
        pixel_size_m: image.pixel_size_m,
        nodes: network.nodes,
        edges: network.edges,
        density: network.density,
        mean_degree: network.mean_degree,
        max_degree: network.max_degree,
        extreme_number: extremes.total,
        extrema_maxima: extremes.maxima,
        extrema_minima: extremes.minima,
        triads_300: census.get("300").unwrap_or(0),
        triads_201: census.get("201").unwrap_or(0),
        triads_102: census.get("102").unwrap_or(0),
        triads_003: census.get("003").unwrap_or(0),
        global_clustering: network.global_clustering,
        mean_local_clustering: network.mean_local_clustering,
        components: network.components,
        hurst_rs: fractal.hurst_rs,
        hurst_dfa: fractal.hurst_dfa,
        hurst_variogram: fractal.hurst_variogram,
        d3: fractal.d3,
        d2_box: fractal.d2_box,
        d_dbc: fractal.d_dbc,
    };
    Ok(ImageResult {
        image_seed: seed,
        image,
        network,
        fractal,
        features,
        figures: figure_files,
        edge_list,
        timings,
    })
}

fn name_of(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

fn image_info(f: &HeightField) -> ImageInfo {
    let p = &f.provenance;
    let (min, max, mean) = f.min_max_mean().unwrap_or((0.0, 0.0, 0.0));
    ImageInfo {
        format: p.format.clone(),
        page: p.page,
        page_count: p.page_count,
        original_width: p.original_size.0,
        original_height: p.original_size.1,
        width: f.width(),
        height: f.height(),
        pixel_size_m: f.pixel_size_m,
        calibration_source: p.calibration_source.as_str().to_string(),
        calibration_detail: p.calibration_detail.clone(),
        instrument: p.instrument.clone(),
        crop_method: p.crop.method.as_str().to_string(),
        crop_xywh: [p.crop.x, p.crop.y, p.crop.width, p.crop.height],
        crop_removed_bottom_rows: p.crop.removed_bottom_rows,
        crop_detail: p.crop.detail.clone(),
        levelled: p.levelled,
        min,
        max,
        mean,
        warnings: f.warnings.clone(),
    }
}

// ---------------------------------------------------------------------------------------------
// Finding micrographs

/// What the first bytes of a file say it is.
pub fn sniff(head: &[u8]) -> Option<&'static str> {
    if head.starts_with(b"II*\0") || head.starts_with(b"MM\0*") {
        Some("tiff")
    } else if head.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("png")
    } else if head.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some("jpeg")
    } else if head.starts_with(b"BM") && head.len() >= 14 {
        Some("bmp")
    } else if head.starts_with(b"\x93NUMPY") {
        Some("npy")
    } else {
        None
    }
}

fn sniff_file(path: &Path) -> std::io::Result<Option<&'static str>> {
    use std::io::Read;
    let mut head = [0u8; 16];
    let mut f = std::fs::File::open(path)?;
    let mut n = 0;
    while n < head.len() {
        let k = f.read(&mut head[n..])?;
        if k == 0 {
            break;
        }
        n += k;
    }
    if n == 0 {
        // A zero-byte file named like a micrograph is a broken micrograph, not some other file:
        // it goes to the reader, which records "the file is empty" as a read failure.
        return Ok(image_extension(path));
    }
    Ok(sniff(&head[..n]))
}

/// The format a micrograph file name promises by its extension (case-insensitive), if any.
fn image_extension(path: &Path) -> Option<&'static str> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "tif" | "tiff" => Some("tiff"),
        "png" => Some("png"),
        "jpg" | "jpeg" => Some("jpeg"),
        "bmp" => Some("bmp"),
        "npy" => Some("npy"),
        _ => None,
    }
}

/// A file found in the inputs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    /// Path as found.
    pub path: PathBuf,
    /// Name relative to its input folder (`/` separators), or the file name of a file input.
    pub name: String,
    /// Format by magic bytes; `None`: not a micrograph.
    pub kind: Option<&'static str>,
}

/// Why a batch could not start.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// An option is invalid.
    #[error("{0}")]
    Options(String),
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

/// Finds the files to analyse (see the module docs). `notes` receives what was skipped and why.
pub fn discover(
    inputs: &[PathBuf],
    recursive: bool,
    out_dir: Option<&Path>,
    notes: &mut Vec<String>,
) -> Result<Vec<Found>, BatchError> {
    let out_canon = out_dir.and_then(|d| std::fs::canonicalize(d).ok());
    let mut found = Vec::new();
    for input in inputs {
        let meta = std::fs::metadata(input).map_err(|e| BatchError::Input {
            path: input.clone(),
            message: e.to_string(),
        })?;
        if meta.is_dir() {
            walk(
                input,
                "",
                recursive,
                out_canon.as_deref(),
                &mut found,
                notes,
            )?;
        } else {
            let name = name_of(input);
            let kind = sniff_file(input).map_err(|e| BatchError::Input {
                path: input.clone(),
                message: e.to_string(),
            })?;
            found.push(Found {
                path: input.clone(),
                name,
                kind,
            });
        }
    }
    let mut by_json: HashMap<String, usize> = HashMap::new();
    for (i, f) in found.iter().enumerate() {
        if let Some(&j) = by_json.get(&json_name(&f.name)) {
            return Err(BatchError::NameClash {
                a: found[j].path.clone(),
                b: f.path.clone(),
                name: f.name.clone(),
            });
        }
        by_json.insert(json_name(&f.name), i);
    }
    found.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(found)
}

fn walk(
    dir: &Path,
    prefix: &str,
    recursive: bool,
    out_canon: Option<&Path>,
    found: &mut Vec<Found>,
    notes: &mut Vec<String>,
) -> Result<(), BatchError> {
    let listing = std::fs::read_dir(dir).map_err(|e| BatchError::Input {
        path: dir.to_path_buf(),
        message: format!("cannot list: {e}"),
    })?;
    let mut entries: Vec<PathBuf> = listing.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        let file = name_of(&p);
        if file.starts_with('.') {
            continue;
        }
        let name = format!("{prefix}{file}");
        let Ok(meta) = std::fs::metadata(&p) else {
            notes.push(format!("{}: unreadable, skipped", p.display()));
            continue;
        };
        if meta.is_dir() {
            if out_canon.is_some() && std::fs::canonicalize(&p).ok().as_deref() == out_canon {
                continue;
            }
            if recursive {
                walk(&p, &format!("{name}/"), true, out_canon, found, notes)?;
            } else {
                notes.push(format!(
                    "{}: a folder, skipped (use --recursive)",
                    p.display()
                ));
            }
        } else if meta.is_file() {
            let kind = match sniff_file(&p) {
                Ok(k) => k,
                Err(e) => {
                    notes.push(format!("{}: cannot read ({e}), skipped", p.display()));
                    continue;
                }
            };
            found.push(Found {
                path: p,
                name,
                kind,
            });
        }
    }
    Ok(())
}

/// The result file name of an image name: `/` replaced by `__`, plus `.json`.
pub fn json_name(name: &str) -> String {
    format!("{}.json", stem_of(name))
}

fn stem_of(name: &str) -> String {
    name.replace('/', "__")
}

// ---------------------------------------------------------------------------------------------
// Batches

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
}

fn sha256_file(path: &Path) -> std::io::Result<InputId> {
    let bytes = std::fs::read(path)?;
    Ok(InputId {
        size_bytes: bytes.len() as u64,
        sha256: hex(&Sha256::digest(&bytes)),
    })
}

fn read_record(path: &Path) -> Option<ImageRecord> {
    let bytes = std::fs::read(path).ok()?;
    serde_json::from_slice(&bytes).ok()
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
    let start = Instant::now();
    options.validate().map_err(BatchError::Options)?;
    std::fs::create_dir_all(out_dir).map_err(|cause| BatchError::Output {
        path: out_dir.to_path_buf(),
        cause,
    })?;
    let mut notes = Vec::new();
    let found = discover(inputs, batch.recursive, Some(out_dir), &mut notes)?;
    let images: Vec<&Found> = found.iter().filter(|f| f.kind.is_some()).collect();
    let skipped: Vec<&Found> = found.iter().filter(|f| f.kind.is_none()).collect();
    for s in &skipped {
        notes.push(format!(
            "{}: not a micrograph (no TIFF, PNG, JPEG, BMP or NumPy signature), skipped",
            s.path.display()
        ));
    }
    let hash = parameter_hash(options);
    progress(Progress::Started {
        total: images.len(),
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(batch.jobs)
        .build()
        .map_err(|e| BatchError::Options(format!("--jobs {}: {e}", batch.jobs)))?;
    let outcomes: Vec<Result<Outcome, BatchError>> = pool.install(|| {
        use rayon::prelude::*;
        images
            .par_iter()
            .with_max_len(1)
            .map(|f| {
                let o = run_one(f, out_dir, options, &hash, batch.force)?;
                progress(Progress::Finished {
                    name: f.name.clone(),
                    outcome: o.clone(),
                });
                Ok(o)
            })
            .collect()
    });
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
    let (features_csv, errors_csv, failed) = write_tables(out_dir, &images, &skipped)?;
    summary.failed = failed;
    summary.features_csv = features_csv;
    summary.errors_csv = errors_csv;
    summary.notes = notes;
    summary.elapsed_s = start.elapsed().as_secs_f64();
    Ok(summary)
}

fn run_one(
    f: &Found,
    out_dir: &Path,
    options: &AnalyzeOptions,
    hash: &str,
    force: bool,
) -> Result<Outcome, BatchError> {
    let json_path = out_dir.join(json_name(&f.name));
    let input = match sha256_file(&f.path) {
        Ok(id) => id,
        Err(e) => {
            // Unreadable now: recorded as a read failure.
            InputId {
                size_bytes: 0,
                sha256: format!("unreadable: {e}"),
            }
        }
    };
    if !force {
        if let Some(old) = read_record(&json_path) {
            if old.parameter_hash == hash && old.input == input {
                return Ok(match old.error {
                    Some(e) => Outcome::Failed(e),
                    None => Outcome::UpToDate,
                });
            }
        }
    }
    let stem = stem_of(&f.name);
    let result = analyze_image_named(&f.path, &f.name, Some((out_dir, &stem)), options);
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

/// Rebuilds `features.csv` and `errors.csv` from the JSONs of `images`; returns their paths and
/// the number of failed images.
fn write_tables(
    out_dir: &Path,
    images: &[&Found],
    skipped: &[&Found],
) -> Result<(PathBuf, PathBuf, usize), BatchError> {
    let mut features = Vec::new();
    let mut errors = Vec::new();
    for f in images {
        let p = out_dir.join(json_name(&f.name));
        match read_record(&p) {
            Some(ImageRecord {
                result: Some(r), ..
            }) => {
                let mut row = vec![f.name.clone()];
                row.extend(r.features.cells());
                features.push(row);
            }
            Some(ImageRecord { error: Some(e), .. }) => {
                errors.push(vec![
                    f.name.clone(),
                    e.stage.as_str().to_string(),
                    e.message.clone(),
                ]);
            }
            _ => errors.push(vec![
                f.name.clone(),
                "read".into(),
                format!("{}: no readable result file", p.display()),
            ]),
        }
    }
    let failed = errors.len();
    for s in skipped {
        errors.push(vec![
            s.name.clone(),
            "skipped".into(),
            format!(
                "{}: not a micrograph (no TIFF, PNG, JPEG, BMP or NumPy signature)",
                s.path.display()
            ),
        ]);
    }
    features.sort();
    errors.sort();
    let fp = out_dir.join("features.csv");
    let ep = out_dir.join("errors.csv");
    let w = |p: &Path, b: Vec<u8>| {
        crate::output::write_atomic(p, &b).map_err(|cause| BatchError::Output {
            path: p.to_path_buf(),
            cause,
        })
    };
    w(&fp, csv_bytes(&FEATURE_COLUMNS, &features))?;
    w(&ep, csv_bytes(&["file", "stage", "message"], &errors))?;
    Ok((fp, ep, failed))
}

// ---------------------------------------------------------------------------------------------
// Synthetic demo micrographs

/// An 8-bit palette TIFF (PhotometricInterpretation 3, a grey ColorMap), as Zeiss instruments
/// write, holding `grey` as indices.
pub fn palette_tiff_bytes(grey: &ndarray::Array2<u8>) -> Result<Vec<u8>, String> {
    use tiff::encoder::{colortype, TiffEncoder};
    use tiff::tags::Tag;
    let (h, w) = grey.dim();
    let map: Vec<u16> = {
        let g: Vec<u16> = (0..256u32).map(|i| (i * 257) as u16).collect();
        [g.clone(), g.clone(), g].concat()
    };
    let e = |e: tiff::TiffError| format!("palette TIFF: {e}");
    let mut out = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out).map_err(e)?;
    let mut img = enc
        .new_image::<colortype::Gray8>(w as u32, h as u32)
        .map_err(e)?;
    img.encoder()
        .write_tag(Tag::PhotometricInterpretation, 3u16)
        .map_err(e)?;
    img.encoder()
        .write_tag(Tag::ColorMap, &map[..])
        .map_err(e)?;
    let data: Vec<u8> = grey.iter().copied().collect();
    img.write_data(&data).map_err(e)?;
    Ok(out.into_inner())
}

/// Writes a set of synthetic micrographs (fBm surfaces, see `semvis_image::micrograph`) into
/// `dir`: an 8-bit TIFF with a Zeiss-like databar, a 16-bit TIFF with an FEI-like databar, an 8-bit
/// palette TIFF with a Zeiss-like databar, an 8-bit PNG and a 16-bit spectral PNG, each `cols x
/// rows` pixels of scanned area (databar rows extra). Returns the paths written.
pub fn write_synthetic_set(dir: &Path, cols: usize, rows: usize) -> Result<Vec<PathBuf>, String> {
    use semvis_image::micrograph::{
        encode_micrograph, micrograph_grey, BitDepth, DatabarStyle, FileFormat, MicrographSpec,
        SurfaceKind,
    };
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let bar = (rows / 8).max(8);
    let base = MicrographSpec {
        rows,
        cols,
        pixel_size_m: Some(10e-9),
        ..Default::default()
    };
    let mut written = Vec::new();
    let mut put = |name: String, bytes: Vec<u8>| -> Result<(), String> {
        let p = dir.join(name);
        crate::output::write_atomic(&p, &bytes).map_err(|e| format!("{}: {e}", p.display()))?;
        written.push(p);
        Ok(())
    };
    let specs = [
        (
            format!("fbm_h030_{cols}x{rows}_8bit_zeissbar.tif"),
            MicrographSpec {
                hurst: 0.3,
                seed: 30,
                databar_rows: bar,
                ..base.clone()
            },
            FileFormat::Tiff,
        ),
        (
            format!("fbm_h070_{cols}x{rows}_16bit_feibar.tif"),
            MicrographSpec {
                hurst: 0.7,
                seed: 70,
                bits: BitDepth::Sixteen,
                databar_rows: bar,
                databar_style: DatabarStyle::FeiBand,
                ..base.clone()
            },
            FileFormat::Tiff,
        ),
        (
            format!("fbm_h050_{cols}x{rows}_8bit.png"),
            MicrographSpec {
                hurst: 0.5,
                seed: 50,
                pixel_size_m: None,
                ..base.clone()
            },
            FileFormat::Png,
        ),
        (
            format!("fbm_h080_spectral_{cols}x{rows}_16bit.png"),
            MicrographSpec {
                hurst: 0.8,
                seed: 80,
                surface: SurfaceKind::Spectral,
                bits: BitDepth::Sixteen,
                pixel_size_m: None,
                ..base.clone()
            },
            FileFormat::Png,
        ),
    ];
    for (name, spec, format) in specs {
        let (bytes, _) = encode_micrograph(&spec, format).map_err(|e| e.to_string())?;
        put(name, bytes)?;
    }
    let pal = MicrographSpec {
        hurst: 0.6,
        seed: 60,
        databar_rows: bar,
        ..base
    };
    let grey = micrograph_grey(&pal).map_err(|e| e.to_string())?;
    let grey8 = grey.mapv(|v| v.min(255) as u8);
    put(
        format!("fbm_h060_{cols}x{rows}_palette_zeissbar.tif"),
        palette_tiff_bytes(&grey8)?,
    )?;
    Ok(written)
}

// ---------------------------------------------------------------------------------------------
// Specimen join

/// Which image feature fills which specimen-table column, by default: the article's x3 (2D
/// complexity) from `d2_box`, x4 (3D complexity) from `d3`, x5 (network density) from `density`.
pub const DEFAULT_JOIN_MAP: [(&str, &str); 3] = [
    ("x3_complexity_2d", "d2_box"),
    ("x4_complexity_3d", "d3"),
    ("x5_density_3d_vn", "density"),
];

/// The specimen an image row belongs to: its `specimen` cell when the features table has that
/// column, else the prefix of the file's base name up to the first `_`, `-`, `.` or space
/// (`S1_01.tif` and `sub/S1-b.png` both belong to `S1`).
pub fn specimen_of_file(file: &str) -> String {
    let base = file.rsplit('/').next().unwrap_or(file);
    base.split(['_', '-', '.', ' '])
        .next()
        .unwrap_or(base)
        .to_string()
}

/// The joined table and what did not match.
#[derive(Debug, Clone, PartialEq)]
pub struct Joined {
    /// The specimen rows that have images, with the mapped columns set to the mean of their
    /// images' features (added when the table lacks them), other columns as they were.
    pub table: Table,
    /// Images per joined specimen, in table order.
    pub images_per_specimen: Vec<(String, usize)>,
    /// Specimens of the table with no image (left out of `table`).
    pub unmatched_specimens: Vec<String>,
    /// Image rows (file names) whose specimen is not in the table.
    pub unmatched_images: Vec<String>,
}

/// Why a join failed.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// A column is missing or a cell is not a number.
    #[error(transparent)]
    Table(#[from] semvis_stats::table::TableError),
    /// Nothing matched.
    #[error("no image of {features} belongs to a specimen of {specimens} (by the specimen column or the file-name prefix)")]
    NothingMatched {
        /// The features table.
        features: PathBuf,
        /// The specimen table.
        specimens: PathBuf,
    },
}

/// Joins image features (`features.csv` of [`analyze_batch`]) to specimen rows by
/// `specimen_column` of `specimens` (see [`specimen_of_file`] for an image's specimen), averaging
/// the images of one specimen, filling the columns of `map` (`(specimen column, feature column)`).
pub fn join_features(
    specimens: &Table,
    features: &Table,
    specimen_column: &str,
    map: &[(&str, &str)],
) -> Result<Joined, JoinError> {
    let sc = specimens.column_index(specimen_column)?;
    let ids: Vec<String> = if features.headers.iter().any(|h| h == "specimen") {
        features
            .text_column("specimen")?
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        features
            .text_column("file")?
            .iter()
            .map(|f| specimen_of_file(f))
            .collect()
    };
    let files: Vec<String> = match features.text_column("file") {
        Ok(f) => f.iter().map(|s| s.to_string()).collect(),
        Err(_) => ids.clone(),
    };
    let values: Vec<Vec<f64>> = map
        .iter()
        .map(|(_, feat)| features.numeric_column(feat))
        .collect::<Result<_, _>>()?;
    let known: std::collections::HashSet<&str> =
        specimens.rows.iter().map(|r| r[sc].as_str()).collect();
    let unmatched_images: Vec<String> = ids
        .iter()
        .zip(&files)
        .filter(|(id, _)| !known.contains(id.as_str()))
        .map(|(_, f)| f.clone())
        .collect();
    let mut headers = specimens.headers.clone();
    let cols: Vec<usize> = map
        .iter()
        .map(|(col, _)| match headers.iter().position(|h| h == col) {
            Some(c) => c,
            None => {
                headers.push(col.to_string());
                headers.len() - 1
            }
        })
        .collect();
    let mut rows = Vec::new();
    let mut per = Vec::new();
    let mut unmatched_specimens = Vec::new();
    for row in &specimens.rows {
        let id = &row[sc];
        let mine: Vec<usize> = (0..ids.len()).filter(|&i| &ids[i] == id).collect();
        if mine.is_empty() {
            unmatched_specimens.push(id.clone());
            continue;
        }
        let mut out = row.clone();
        out.resize(headers.len(), String::new());
        for (k, &c) in cols.iter().enumerate() {
            let mean = mine.iter().map(|&i| values[k][i]).sum::<f64>() / mine.len() as f64;
            out[c] = mean.to_string();
        }
        per.push((id.clone(), mine.len()));
        rows.push(out);
    }
    if rows.is_empty() {
        return Err(JoinError::NothingMatched {
            features: features.source.clone(),
            specimens: specimens.source.clone(),
        });
    }
    Ok(Joined {
        table: Table {
            source: specimens.source.clone(),
            headers,
            rows,
        },
        images_per_specimen: per,
        unmatched_specimens,
        unmatched_images,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        Table::from_bytes("t.csv", text.as_bytes()).unwrap()
    }

    #[test]
    fn magic_bytes() {
        assert_eq!(sniff(b"II*\0rest"), Some("tiff"));
        assert_eq!(sniff(b"MM\0*rest"), Some("tiff"));
        assert_eq!(sniff(b"\x89PNG\r\n\x1a\nxx"), Some("png"));
        assert_eq!(sniff(&[0xFF, 0xD8, 0xFF, 0xE0]), Some("jpeg"));
        assert_eq!(sniff(b"BM0123456789abcdef"), Some("bmp"));
        assert_eq!(sniff(b"\x93NUMPY\x01\x00"), Some("npy"));
        assert_eq!(sniff(b"hello world"), None);
        assert_eq!(sniff(b""), None);
        assert_eq!(sniff(b"II"), None);
    }

    #[test]
    fn seeds_depend_on_name_and_base_only() {
        assert_eq!(image_seed(1, "a.tif"), image_seed(1, "a.tif"));
        assert_ne!(image_seed(1, "a.tif"), image_seed(2, "a.tif"));
        assert_ne!(image_seed(1, "a.tif"), image_seed(1, "sub/a.tif"));
    }

    #[test]
    fn parameter_hash_tracks_every_option() {
        let a = AnalyzeOptions::default();
        let mut b = a.clone();
        assert_eq!(parameter_hash(&a), parameter_hash(&b));
        b.nodes = "random:999".into();
        assert_ne!(parameter_hash(&a), parameter_hash(&b));
        let mut c = a.clone();
        c.figures = true;
        assert_ne!(parameter_hash(&a), parameter_hash(&c));
        // Defaults round-trip through JSON, missing keys taking their defaults.
        let back: AnalyzeOptions = serde_json::from_str("{}").unwrap();
        assert_eq!(back, a);
    }

    #[test]
    fn bad_options_are_named() {
        let o = AnalyzeOptions {
            nodes: "grid".into(),
            ..Default::default()
        };
        assert!(o.validate().unwrap_err().contains("--nodes"));
        let o = AnalyzeOptions {
            crop: "left".into(),
            ..Default::default()
        };
        assert!(o.validate().unwrap_err().contains("--crop"));
        let o = AnalyzeOptions {
            hurst_as: "signal".into(),
            ..Default::default()
        };
        assert!(o.validate().unwrap_err().contains("--as"));
    }

    #[test]
    fn specimen_prefix_rule() {
        assert_eq!(specimen_of_file("S1_01.tif"), "S1");
        assert_eq!(specimen_of_file("sub/S10-b.png"), "S10");
        assert_eq!(specimen_of_file("S2.tif"), "S2");
        assert_eq!(specimen_of_file("S3 x.tif"), "S3");
    }

    #[test]
    fn join_averages_images_of_a_specimen_and_lists_the_unmatched() {
        let spec = table("specimen,x1,x3_complexity_2d\nS1,1000,9\nS2,1100,9\nS3,1200,9\n");
        let feat = table(
            "file,d2_box,d3,density\nS1_a.tif,1.8,2.2,0.1\nS1_b.tif,2.0,2.4,0.3\nS2.png,1.5,2.5,0.2\nX9_a.tif,1,1,1\n",
        );
        let j = join_features(&spec, &feat, "specimen", &DEFAULT_JOIN_MAP).unwrap();
        assert_eq!(
            j.table.headers,
            [
                "specimen",
                "x1",
                "x3_complexity_2d",
                "x4_complexity_3d",
                "x5_density_3d_vn"
            ]
        );
        assert_eq!(j.table.rows.len(), 2);
        let r1 = &j.table.rows[0];
        assert_eq!(r1[0], "S1");
        assert_eq!(r1[1], "1000");
        assert!((r1[2].parse::<f64>().unwrap() - 1.9).abs() < 1e-12);
        assert!((r1[3].parse::<f64>().unwrap() - 2.3).abs() < 1e-12);
        assert!((r1[4].parse::<f64>().unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(j.table.rows[1][2], "1.5");
        assert_eq!(
            j.images_per_specimen,
            [("S1".to_string(), 2), ("S2".to_string(), 1)]
        );
        assert_eq!(j.unmatched_specimens, ["S3"]);
        assert_eq!(j.unmatched_images, ["X9_a.tif"]);
    }

    #[test]
    fn join_prefers_a_specimen_column_and_refuses_no_match() {
        let spec = table("specimen,x1\nA,1\n");
        let feat = table("file,specimen,d2_box,d3,density\nS1_a.tif,A,1,2,0.5\n");
        let j = join_features(&spec, &feat, "specimen", &DEFAULT_JOIN_MAP).unwrap();
        assert_eq!(j.table.rows, [["A", "1", "1", "2", "0.5"]]);
        let feat = table("file,d2_box,d3,density\nS1_a.tif,1,2,0.5\n");
        assert!(matches!(
            join_features(&spec, &feat, "specimen", &DEFAULT_JOIN_MAP),
            Err(JoinError::NothingMatched { .. })
        ));
        let feat = table("file,d3,density\nA_1.tif,2,0.5\n");
        assert!(join_features(&spec, &feat, "specimen", &DEFAULT_JOIN_MAP)
            .unwrap_err()
            .to_string()
            .contains("d2_box"));
    }
}
