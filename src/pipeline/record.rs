//! What the pipeline writes per image: the result JSON's parts and the features.csv row.

use super::options::{AnalyzeOptions, StageSet};
use semvis_fractal::LogLogFit;
use semvis_image::HeightField;
use semvis_measures::phase::PhaseReport;
use semvis_measures::{ExtremeNumber, GraphMeasures};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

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
    /// Surface texture: the ISO 25178-2 parameters and the PSD's slope.
    Texture,
    /// Drawing the figures or writing the edge list.
    Figures,
    /// Writing the image's output files (its result file, figures, edge list): a name too long
    /// for the file system, no permission.
    Write,
}

impl Stage {
    /// Lower-case name, as in errors.csv.
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Read => "read",
            Stage::Network => "network",
            Stage::Measures => "measures",
            Stage::Fractal => "fractal",
            Stage::Texture => "texture",
            Stage::Figures => "figures",
            Stage::Write => "write",
        }
    }
}

/// The version of each stage's algorithm, written into every result file: a batch reuses a
/// result only when its stages' versions are these (and its semvis version and commit this
/// build's). Raise a stage's number whenever a change makes it compute a different number for
/// the same input and options, so that a release build also recomputes.
pub const STAGE_VERSIONS: [(Stage, u32); 6] = [
    (Stage::Read, 1),
    (Stage::Network, 1),
    // 2: Otsu's class means from the pixels' grey levels.
    (Stage::Measures, 2),
    (Stage::Fractal, 2),
    (Stage::Texture, 1),
    (Stage::Figures, 1),
];

/// [`STAGE_VERSIONS`] as the result file holds them (stage name -> version).
pub fn stage_versions() -> BTreeMap<String, u32> {
    STAGE_VERSIONS
        .iter()
        .map(|(s, v)| (s.as_str().to_string(), *v))
        .collect()
}

/// An image that could not be analysed: the stage and what went wrong (the message names the file).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error, Serialize, Deserialize)]
#[error("{stage:?} stage: {message}")]
pub struct StageError {
    /// Where it failed.
    pub stage: Stage,
    /// Why, in words.
    pub message: String,
    /// The output's file system is full (or over its quota): not this image's fault, so a batch
    /// stops rather than failing every image after it. Not serialised.
    #[serde(skip)]
    pub storage_full: bool,
}

impl StageError {
    /// A failure at `stage` of the image at `path`; the message names the path once.
    pub fn new(stage: Stage, path: &Path, e: impl std::fmt::Display) -> Self {
        let message = e.to_string();
        let p = path.display().to_string();
        StageError {
            stage,
            message: if message.contains(&p) {
                message
            } else {
                format!("{p}: {message}")
            },
            storage_full: false,
        }
    }

    /// A failure to write `path`, an output file of the image (stage [`Stage::Write`]).
    pub fn write(path: &Path, e: &std::io::Error) -> Self {
        StageError {
            storage_full: crate::output::is_storage_full(e),
            ..StageError::new(Stage::Write, path, e)
        }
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
    /// Surface texture, s.
    #[serde(default)]
    pub texture_s: f64,
    /// Figures and edge list, s.
    pub figures_s: f64,
    /// All of it, s.
    pub total_s: f64,
}

/// Calibration and provenance of a height field: the `image` part of the analyze record and the
/// body of `semvis heightfield --json`.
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
    /// Columns after cropping (and resampling, if any), pixels.
    pub width: usize,
    /// Rows after cropping (and resampling, if any), pixels.
    pub height: usize,
    /// Metres per pixel of the field; `None`: uncalibrated.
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
    /// Minimum height (grey levels).
    pub min: f64,
    /// Maximum height (grey levels).
    pub max: f64,
    /// Mean height (grey levels).
    pub mean: f64,
    /// Metadata problems that did not stop the analysis.
    pub warnings: Vec<String>,
    /// How the micrograph was acquired (magnification, beam, detector, stage, date; nulls
    /// where the metadata is silent). Absent in results written before it was recorded.
    #[serde(default)]
    pub acquisition: semvis_image::acquisition::Acquisition,
}

impl From<&HeightField> for ImageInfo {
    fn from(f: &HeightField) -> Self {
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
            acquisition: p.acquisition.clone(),
        }
    }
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
    /// Density (eq. 1), degrees, triangles, clustering, components.
    #[serde(flatten)]
    pub measures: GraphMeasures,
    /// Undirected triadic census: 003, 102, 201, 300 (the other 12 types are 0).
    #[serde(deserialize_with = "census_from_json")]
    pub triad_census: BTreeMap<String, u128>,
    /// How the network's pairs were decided (`lanes`, `sweep` or `pairwise`: the same network
    /// whichever ran); absent in records written before it was kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<String>,
    /// The lanes' vector level (`avx2` or `scalar`), when the lanes ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simd: Option<String>,
}

/// Reads the census back. A struct with a flattened part is buffered by serde, whose buffer has
/// no 128-bit integers, so the counts come back as u64: exact up to 1.8e19 triads (the census of
/// 4.8 million nodes), beyond any network the exact 3D algorithm can build.
fn census_from_json<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<BTreeMap<String, u128>, D::Error> {
    let counts = BTreeMap::<String, u64>::deserialize(d)?;
    Ok(counts.into_iter().map(|(k, v)| (k, v as u128)).collect())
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
    pub fit_rs: LogLogFit,
    /// DFA fit: ln s against ln F(s).
    pub fit_dfa: LogLogFit,
    /// Largest R/S window and DFA segment, samples (`None`: the estimators' default, a quarter of
    /// the joined rows).
    #[serde(default)]
    pub hurst_max_window: Option<usize>,
    /// Curvature of the R/S fit's points (quadratic coefficient, per squared ln unit; 0 for a
    /// power law); warned about above [`super::stages::CURVATURE_WARNING`] in magnitude.
    #[serde(default)]
    pub fit_rs_curvature: Option<f64>,
    /// Curvature of the DFA fit's points.
    #[serde(default)]
    pub fit_dfa_curvature: Option<f64>,
    /// Box-counting dimension of the binarised image (the article's x3).
    pub d2_box: f64,
    /// Threshold used (grey levels).
    pub box_threshold: Option<f64>,
    /// Foreground share.
    pub box_foreground_fraction: f64,
    /// Box-counting fit: ln s against ln N(s).
    pub fit_box: LogLogFit,
    /// Differential box counting dimension of the grey surface, if measurable.
    pub d_dbc: Option<f64>,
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
    /// Area fraction of the bright phase (dark with invert), ASTM E1245.
    #[serde(default)]
    pub area_fraction: f64,
    /// Point fraction of the E562 systematic grid.
    #[serde(default)]
    pub point_fraction: f64,
    /// 8-connected particles of the phase.
    #[serde(default)]
    pub particle_count: usize,
    /// Particles not touching the border per µm² (empty when uncalibrated).
    #[serde(default)]
    pub particles_per_um2: Option<f64>,
    /// Their mean area, µm² (empty when uncalibrated or none).
    #[serde(default)]
    pub mean_particle_area_um2: Option<f64>,
    /// The stages whose columns these are (`analyze --stages`; all when absent).
    #[serde(default, skip_serializing_if = "StageSet::is_all")]
    pub ran: StageSet,
}

/// The stage (of [`StageSet::NAMES`]) that computes a column of [`FEATURE_COLUMNS`]; `None` for
/// the read stage's (file, size, pixel size).
pub fn column_stage(column: &str) -> Option<&'static str> {
    Some(match column {
        "file" | "width" | "height" | "pixel_size_m" => return None,
        "extreme_number" | "extrema_maxima" | "extrema_minima" => "measures",
        "hurst_rs" | "hurst_dfa" | "hurst_variogram" | "d3" | "d2_box" | "d_dbc" => "fractal",
        "area_fraction"
        | "point_fraction"
        | "particle_count"
        | "particles_per_um2"
        | "mean_particle_area_um2" => "phase",
        _ => "network",
    })
}

/// The columns of `features.csv`, in order: `file`, then the fields of [`Features`] (a test ties
/// the two together).
pub const FEATURE_COLUMNS: [&str; 30] = [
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
    "area_fraction",
    "point_fraction",
    "particle_count",
    "particles_per_um2",
    "mean_particle_area_um2",
];

/// The last columns of `features.csv` (after the group and article columns): the surface
/// texture of the full-resolution field (ISO 25178-2, `semvis_fractal::texture`) after the
/// batch's `texture_level` form removal. Heights in grey levels; `sal` in µm when the image is
/// calibrated, else pixels (`sdq` per µm or per pixel likewise); `sdr` in percent, `std` in
/// degrees; `psd_slope` the radial PSD's log-log slope and `psd_hurst` = -(slope + 2) / 2. Empty
/// when the texture stage did not run.
pub const TEXTURE_COLUMNS: [&str; 14] = [
    "sa",
    "sq",
    "ssk",
    "sku",
    "sp",
    "sv",
    "sz",
    "sdq",
    "sdr",
    "sal",
    "str",
    "std",
    "psd_slope",
    "psd_hurst",
];

/// The cells of [`TEXTURE_COLUMNS`] (empty when the stage did not run or a value is undefined).
pub fn texture_cells(t: Option<&semvis_fractal::SurfaceTexture>) -> Vec<String> {
    let Some(t) = t else {
        return vec![String::new(); TEXTURE_COLUMNS.len()];
    };
    let x = &t.texture;
    let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    vec![
        x.sa.to_string(),
        x.sq.to_string(),
        x.ssk.to_string(),
        x.sku.to_string(),
        x.sp.to_string(),
        x.sv.to_string(),
        x.sz.to_string(),
        x.sdq.to_string(),
        x.sdr.to_string(),
        x.sal.to_string(),
        x.str.to_string(),
        x.std.to_string(),
        opt(t.psd_slope),
        opt(t.psd_hurst),
    ]
}

/// The columns of `features.csv` after [`FEATURE_COLUMNS`]: the image's specimen (by the
/// batch's `--specimen-from` rule; empty when the rule places it nowhere) and how it was
/// acquired, as its metadata states (empty when it does not).
pub const GROUP_COLUMNS: [&str; 7] = [
    "specimen",
    "magnification",
    "beam_voltage_v",
    "working_distance_m",
    "detector",
    "date_time",
    "instrument",
];

/// The cells of [`GROUP_COLUMNS`] for an image of `specimen` acquired as `a`.
pub fn group_cells(
    specimen: Option<&str>,
    a: &semvis_image::acquisition::Acquisition,
) -> Vec<String> {
    let num = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    vec![
        specimen.unwrap_or_default().to_string(),
        num(a.magnification),
        num(a.beam_voltage_v),
        num(a.working_distance_m),
        a.detector.clone().unwrap_or_default(),
        a.date_time.clone().unwrap_or_default(),
        a.instrument.clone().unwrap_or_default(),
    ]
}

/// The article's names of three features (Table 3's columns) and the features they are:
/// x3 = `d2_box`, x4 = `d3`, x5 = `density`. features.csv of the article protocol carries them
/// after [`FEATURE_COLUMNS`].
pub const ARTICLE_COLUMNS: [(&str, &str); 3] = [
    ("x3_complexity_2d", "d2_box"),
    ("x4_complexity_3d", "d3"),
    ("x5_density_3d_vn", "density"),
];

impl Features {
    /// The cells of [`ARTICLE_COLUMNS`], in order (empty for stages that did not run).
    pub fn article_cells(&self) -> Vec<String> {
        let fractal = self.ran.has("fractal");
        vec![
            if fractal {
                self.d2_box.to_string()
            } else {
                String::new()
            },
            if fractal {
                self.d3.to_string()
            } else {
                String::new()
            },
            self.density
                .filter(|_| self.ran.has("network"))
                .map(|d| d.to_string())
                .unwrap_or_default(),
        ]
    }

    /// Gathers the row from the record's parts; a stage that did not run (`None`) leaves its
    /// columns empty in [`Features::cells`] (its numbers are 0 in the JSON, and `ran` says so).
    pub fn new(
        image: &ImageInfo,
        network: Option<&NetworkInfo>,
        extrema: Option<ExtremeNumber>,
        fractal: Option<&FractalInfo>,
        phase: Option<&PhaseReport>,
        texture: bool,
    ) -> Self {
        let ran = StageSet::of(
            phase.is_some(),
            network.is_some(),
            extrema.is_some(),
            fractal.is_some(),
            texture,
        );
        let m = network.map(|n| n.measures.clone()).unwrap_or_default();
        let triads = |t: &str| {
            network
                .and_then(|n| n.triad_census.get(t).copied())
                .unwrap_or(0)
        };
        let extrema = extrema.unwrap_or_default();
        let f = |get: fn(&FractalInfo) -> f64| fractal.map_or(0.0, get);
        let p = |get: fn(&PhaseReport) -> f64| phase.map_or(0.0, get);
        Features {
            width: image.width,
            height: image.height,
            pixel_size_m: image.pixel_size_m,
            nodes: m.nodes,
            edges: m.edges,
            density: m.density,
            mean_degree: m.mean_degree,
            max_degree: m.max_degree,
            extreme_number: extrema.total,
            extrema_maxima: extrema.maxima,
            extrema_minima: extrema.minima,
            triads_300: triads("300"),
            triads_201: triads("201"),
            triads_102: triads("102"),
            triads_003: triads("003"),
            global_clustering: m.global_clustering,
            mean_local_clustering: m.mean_local_clustering,
            components: m.components,
            hurst_rs: f(|x| x.hurst_rs),
            hurst_dfa: f(|x| x.hurst_dfa),
            hurst_variogram: f(|x| x.hurst_variogram),
            d3: f(|x| x.d3),
            d2_box: f(|x| x.d2_box),
            d_dbc: fractal.and_then(|x| x.d_dbc),
            area_fraction: p(|x| x.area_fraction),
            point_fraction: p(|x| x.point_fraction),
            particle_count: phase.map_or(0, |x| x.particles.count),
            particles_per_um2: phase.and_then(|x| x.particles.per_um2),
            mean_particle_area_um2: phase.and_then(|x| x.particles.mean_area_um2),
            ran,
        }
    }

    /// The CSV cells after `file`, in [`FEATURE_COLUMNS`] order (empty for missing values and
    /// for the columns of stages that did not run; numbers in Rust's shortest round-trip form).
    pub fn cells(&self) -> Vec<String> {
        let mut cells = self.all_cells();
        for (cell, column) in cells.iter_mut().zip(&FEATURE_COLUMNS[1..]) {
            if column_stage(column).is_some_and(|stage| !self.ran.has(stage)) {
                cell.clear();
            }
        }
        cells
    }

    fn all_cells(&self) -> Vec<String> {
        fn opt(v: Option<f64>) -> String {
            v.map(|x| x.to_string()).unwrap_or_default()
        }
        vec![
            self.width.to_string(),
            self.height.to_string(),
            opt(self.pixel_size_m),
            self.nodes.to_string(),
            self.edges.to_string(),
            opt(self.density),
            opt(self.mean_degree),
            self.max_degree.to_string(),
            self.extreme_number.to_string(),
            self.extrema_maxima.to_string(),
            self.extrema_minima.to_string(),
            self.triads_300.to_string(),
            self.triads_201.to_string(),
            self.triads_102.to_string(),
            self.triads_003.to_string(),
            opt(self.global_clustering),
            opt(self.mean_local_clustering),
            self.components.to_string(),
            self.hurst_rs.to_string(),
            self.hurst_dfa.to_string(),
            self.hurst_variogram.to_string(),
            self.d3.to_string(),
            self.d2_box.to_string(),
            opt(self.d_dbc),
            self.area_fraction.to_string(),
            self.point_fraction.to_string(),
            self.particle_count.to_string(),
            opt(self.particles_per_um2),
            opt(self.mean_particle_area_um2),
        ]
    }
}

/// Everything computed for one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageResult {
    /// The image's seed (see [`super::image_seed`]).
    pub image_seed: u64,
    /// Calibration, crop and heights.
    pub image: ImageInfo,
    /// The network and its measures (`None` when the network stage did not run).
    pub network: Option<NetworkInfo>,
    /// Hurst exponents and box counting (`None` when the fractal stage did not run).
    pub fractal: Option<FractalInfo>,
    /// The features.csv row.
    pub features: Features,
    /// Area fraction, E562 point count and particles (absent in results of earlier versions).
    #[serde(default)]
    pub phase: Option<PhaseReport>,
    /// Surface texture (ISO 25178-2) and the PSD's slope (`None` when the texture stage did not
    /// run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<semvis_fractal::SurfaceTexture>,
    /// Figure files written (names in the output folder).
    pub figures: Vec<String>,
    /// Edge-list file written, if any.
    pub edge_list: Option<String>,
    /// The particle table written (`<name>.particles.csv`, rows of
    /// [`super::particles::PARTICLE_COLUMNS`]), if any: a batch joins them into `particles.csv`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles_file: Option<String>,
    /// Seconds per stage.
    pub timings: Timings,
    /// The stages taken from an earlier result of the same image and options (a run with more
    /// `--stages` reuses what a run with fewer did), by name.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reused_stages: Vec<String>,
}

/// Size and SHA-256 of an input file: what a later run compares to decide whether to reuse.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputId {
    /// Bytes.
    pub size_bytes: u64,
    /// Hex SHA-256 of the content (or why it was not read).
    pub sha256: String,
}

/// The JSON written per input (`OUT/<name>.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    /// semvis version that wrote it.
    pub semvis_version: String,
    /// Git commit of the build that wrote it (`unknown` outside a git checkout; missing in
    /// records of earlier builds).
    #[serde(default)]
    pub semvis_commit: String,
    /// The version of each stage's algorithm ([`super::STAGE_VERSIONS`]) in the build that wrote
    /// it; a record is reused only by a build with the same.
    #[serde(default)]
    pub stage_versions: BTreeMap<String, u32>,
    /// The image's name (path relative to the input folder, `/` separators).
    pub file: String,
    /// The path as found (lossily, where it is not UTF-8).
    pub path: String,
    /// The path's bytes where they are not UTF-8 (Unix file names may hold any bytes but `/`
    /// and NUL), so that the file can be found again; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_bytes: Option<Vec<u8>>,
    /// `ok` or `failed`.
    pub status: String,
    /// The input's identity.
    pub input: InputId,
    /// Options used.
    pub parameters: AnalyzeOptions,
    /// [`super::parameter_hash`] of them.
    pub parameter_hash: String,
    /// The results (status ok).
    pub result: Option<ImageResult>,
    /// The failure (status failed).
    pub error: Option<StageError>,
}

impl ImageRecord {
    /// The bytes of `path` for [`ImageRecord::path_bytes`]: `None` when it is UTF-8.
    pub fn path_bytes_of(path: &Path) -> Option<Vec<u8>> {
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            path.to_str()
                .is_none()
                .then(|| path.as_os_str().as_bytes().to_vec())
        }
        #[cfg(not(unix))]
        {
            let _ = path;
            None
        }
    }

    /// The path of the analysed file, exactly as found.
    pub fn source_path(&self) -> std::path::PathBuf {
        #[cfg(unix)]
        if let Some(bytes) = &self.path_bytes {
            use std::os::unix::ffi::OsStrExt;
            return std::ffi::OsStr::from_bytes(bytes).into();
        }
        std::path::PathBuf::from(&self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row whose every field differs from the others, so a swapped cell is seen.
    fn distinct() -> Features {
        Features {
            width: 1,
            height: 2,
            pixel_size_m: Some(1e-8),
            nodes: 3,
            edges: 4,
            density: None,
            mean_degree: Some(0.5),
            max_degree: 5,
            extreme_number: 6,
            extrema_maxima: 7,
            extrema_minima: 8,
            triads_300: 9,
            triads_201: 10,
            triads_102: 11,
            triads_003: 12,
            global_clustering: Some(0.25),
            mean_local_clustering: None,
            components: 13,
            hurst_rs: 0.375,
            hurst_dfa: 0.625,
            hurst_variogram: 0.75,
            d3: 2.5,
            d2_box: 1.75,
            d_dbc: Some(2.125),
            area_fraction: 0.3125,
            point_fraction: 0.4375,
            particle_count: 14,
            particles_per_um2: Some(0.0625),
            mean_particle_area_um2: None,
            ran: StageSet::ALL,
        }
    }

    #[test]
    fn features_header_is_file_then_the_fields_in_order() {
        // The csv crate writes a struct's field names, in declaration order, as its header.
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(distinct()).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        assert_eq!(header, FEATURE_COLUMNS[1..]);
        assert_eq!(FEATURE_COLUMNS[0], "file");
    }

    #[test]
    fn each_cell_is_the_field_of_its_column() {
        let f = distinct();
        let json = serde_json::to_value(&f).unwrap();
        let cells = f.cells();
        assert_eq!(cells.len(), FEATURE_COLUMNS.len() - 1);
        for (column, cell) in FEATURE_COLUMNS[1..].iter().zip(&cells) {
            let field = &json[*column];
            let expected = match field {
                serde_json::Value::Null => String::new(),
                v if v.is_u64() => v.as_u64().unwrap().to_string(),
                v => v.as_f64().unwrap().to_string(),
            };
            assert_eq!(cell, &expected, "column {column}");
        }
        assert_eq!(cells[2], "0.00000001");
    }

    #[test]
    fn network_info_round_trips_through_json_with_the_measures_flat() {
        // A triangle with a pendant: 4 nodes, 4 edges, 1 triangle, 5 connected triples.
        let g = semvis_visibility::graph::Csr::from_edges(4, &[(0, 1), (1, 2), (0, 2), (2, 3)]);
        let measures = semvis_measures::measure(&g);
        let census = semvis_measures::undirected_census(&g);
        let info = NetworkInfo {
            node_set: "all".into(),
            criterion: "natural".into(),
            field_width: 2,
            field_height: 2,
            resample_factor: 1.0,
            measures,
            triad_census: census
                .iter()
                .filter(|(_, c)| *c > 0)
                .map(|(n, c)| (n.to_string(), c))
                .collect(),
            algorithm: Some("lanes".into()),
            simd: Some("avx2".into()),
        };
        let json = serde_json::to_value(&info).unwrap();
        assert_eq!(json["edges"], 4);
        assert_eq!(json["triangles"], 1);
        assert_eq!(json["connected_triples"], 5);
        assert_eq!(json["triad_census"]["300"], 1);
        assert!(json.get("measures").is_none(), "flattened: {json}");
        let back: NetworkInfo = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(back, info);
        // A record from before the algorithm was kept still reads.
        let mut old = json;
        old.as_object_mut().unwrap().remove("algorithm");
        old.as_object_mut().unwrap().remove("simd");
        let back: NetworkInfo = serde_json::from_value(old).unwrap();
        assert_eq!((back.algorithm, back.simd), (None, None));
    }
}
