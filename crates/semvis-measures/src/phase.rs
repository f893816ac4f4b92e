//! Phase analysis of a micrograph: the area fraction of a phase (carbides, say) by automatic image
//! analysis (ASTM E1245) and by a systematic point count (ASTM E562), with particle statistics.
//!
//! The phase is the brightest class of the threshold (`invert`: the darkest): `z > t` for one
//! threshold, above the last of several (multi-level Otsu). Particles are the 8-connected
//! components of the phase; those touching the border are counted but left out of the size
//! statistics (their true size is unknown). The area fraction of a phase equals its volume
//! fraction (stereology, Delesse), so these are estimates of carbide content.
//!
//! Lengths are in pixels, and in micrometres where the pixel size is known.

use crate::particles::LabelledParticles;
use ndarray::Array2;
use semvis_image::morphology::{squared_distance_transform, subtract_background, Element};
use semvis_image::threshold::{multi_otsu, otsu, ThresholdError};
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// How the phase is separated from the rest.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum PhaseThreshold {
    /// Otsu's threshold (two classes).
    #[default]
    Otsu,
    /// Multi-level Otsu with this many classes (2-5); the phase is the brightest (or darkest).
    MultiOtsu(usize),
    /// This grey level.
    Value(f64),
}

impl FromStr for PhaseThreshold {
    type Err = String;

    /// Parses `otsu`, `multi-otsu:K` or a grey level.
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t == "otsu" {
            return Ok(PhaseThreshold::Otsu);
        }
        if let Some(k) = t.strip_prefix("multi-otsu:") {
            return match k.trim().parse::<usize>() {
                Ok(k) if (2..=5).contains(&k) => Ok(PhaseThreshold::MultiOtsu(k)),
                _ => Err(format!("{s:?}: multi-otsu:K needs K from 2 to 5 classes")),
            };
        }
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(PhaseThreshold::Value(v)),
            _ => Err(format!(
                "{s:?}: expected otsu, multi-otsu:K or a finite grey level"
            )),
        }
    }
}

impl std::fmt::Display for PhaseThreshold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PhaseThreshold::Otsu => f.write_str("otsu"),
            PhaseThreshold::MultiOtsu(k) => write!(f, "multi-otsu:{k}"),
            PhaseThreshold::Value(v) => write!(f, "{v}"),
        }
    }
}

/// Denoising before the threshold.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Denoise {
    /// None.
    #[default]
    None,
    /// Gaussian smoothing of this standard deviation, pixels
    /// ([`semvis_image::filters::gaussian`]).
    Gaussian(f64),
    /// The median of the (2R + 1)^2 square of this radius R, pixels
    /// ([`semvis_image::filters::median`]).
    Median(usize),
    /// The least Gaussian of [`AUTO_SIGMAS`] after which the measurement is not fragile (no
    /// warning of [`fragility_warnings`]), else the largest: as little smoothing as the noise
    /// allows, so close particles in dense fields stay apart.
    GaussianAuto,
}

/// The Gaussian standard deviations, pixels, that `gaussian:auto` tries in turn.
pub const AUTO_SIGMAS: [f64; 7] = [0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0];

impl FromStr for Denoise {
    type Err = String;

    /// Parses `none`, `gaussian:SIGMA` (pixels, above 0 and at most 50), `gaussian:auto` or
    /// `median:R` (pixels, 1 to 10).
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t == "none" {
            return Ok(Denoise::None);
        }
        if t == "gaussian:auto" {
            return Ok(Denoise::GaussianAuto);
        }
        if let Some(r) = t.strip_prefix("median:") {
            return match r.trim().parse::<usize>() {
                Ok(r) if (1..=10).contains(&r) => Ok(Denoise::Median(r)),
                _ => Err(format!(
                    "{s:?}: expected median:R with R from 1 to 10 pixels"
                )),
            };
        }
        match t.strip_prefix("gaussian:").map(|v| v.trim().parse::<f64>()) {
            Some(Ok(sigma)) if sigma > 0.0 && sigma <= 50.0 => Ok(Denoise::Gaussian(sigma)),
            _ => Err(format!(
                "{s:?}: expected none, median:R, gaussian:auto or gaussian:SIGMA with SIGMA in \
                 pixels, above 0 and at most 50"
            )),
        }
    }
}

impl std::fmt::Display for Denoise {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Denoise::None => f.write_str("none"),
            Denoise::Gaussian(s) => write!(f, "gaussian:{s}"),
            Denoise::Median(r) => write!(f, "median:{r}"),
            Denoise::GaussianAuto => f.write_str("gaussian:auto"),
        }
    }
}

/// A structuring element's radius, as given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Radius {
    /// Pixels.
    Px(f64),
    /// Micrometres (the image must be calibrated).
    Um(f64),
    /// From the image ([`auto_radius_px`]): larger than every particle of a first pass.
    Auto,
}

impl FromStr for Radius {
    type Err = String;

    /// Parses `auto`, pixels (`50`, `50px`) or micrometres (`2um`, `2µm`), above 0.
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t == "auto" {
            return Ok(Radius::Auto);
        }
        let (number, um) = match t.strip_suffix("um").or_else(|| t.strip_suffix("µm")) {
            Some(n) => (n, true),
            None => (t.strip_suffix("px").unwrap_or(t), false),
        };
        match number.trim().parse::<f64>() {
            Ok(v) if v > 0.0 && v.is_finite() => Ok(if um { Radius::Um(v) } else { Radius::Px(v) }),
            _ => Err(format!(
                "{s:?}: expected a radius above 0 in pixels (50), micrometres (2um) or auto"
            )),
        }
    }
}

impl std::fmt::Display for Radius {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Radius::Px(v) => write!(f, "{v}"),
            Radius::Um(v) => write!(f, "{v}um"),
            Radius::Auto => f.write_str("auto"),
        }
    }
}

/// Flat-field correction of a smooth background before the threshold.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Background {
    /// None.
    #[default]
    None,
    /// A polynomial of this degree (1-4) fitted to the matrix pixels and subtracted
    /// ([`semvis_image::filters::flatten_background`]).
    Poly(usize),
    /// The rolling ball's paraboloid of this radius (ImageJ's sliding paraboloid; grey levels
    /// scaled as ImageJ's 8-bit ball, see [`semvis_image::morphology::ball_curvature`]): the
    /// opening is subtracted ([`semvis_image::morphology::subtract_background`]).
    RollingBall(Radius),
    /// The white top-hat by the flat octagon of this radius (the black one for a dark phase):
    /// particles wider than the element lose their interior, so give a radius above the largest
    /// particle's (or `auto`).
    TopHat(Radius),
}

impl FromStr for Background {
    type Err = String;

    /// Parses `none`, `poly:K` (K from 1 to 4), `rolling-ball:R` or `tophat:R` (R as
    /// [`Radius`]: `50`, `2um`, `auto`).
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t == "none" {
            return Ok(Background::None);
        }
        if let Some(r) = t.strip_prefix("rolling-ball:") {
            return r.parse().map(Background::RollingBall);
        }
        if let Some(r) = t.strip_prefix("tophat:") {
            return r.parse().map(Background::TopHat);
        }
        match t.strip_prefix("poly:").map(|v| v.trim().parse::<usize>()) {
            Some(Ok(k)) if (1..=4).contains(&k) => Ok(Background::Poly(k)),
            _ => Err(format!(
                "{s:?}: expected none, poly:K with K from 1 to 4, rolling-ball:R or tophat:R (R in \
                 pixels, with um for micrometres, or auto)"
            )),
        }
    }
}

impl std::fmt::Display for Background {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Background::None => f.write_str("none"),
            Background::Poly(k) => write!(f, "poly:{k}"),
            Background::RollingBall(r) => write!(f, "rolling-ball:{r}"),
            Background::TopHat(r) => write!(f, "tophat:{r}"),
        }
    }
}

/// Separating touching particles after the threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Split {
    /// None: each 8-connected blob is one particle.
    #[default]
    None,
    /// The distance transform's marker-controlled watershed ([`crate::split::split_touching`],
    /// markers of dynamic [`crate::split::DEFAULT_H_PX`]): particles joined by a neck are cut.
    /// Isolated elongated particles can be over-split (a few per cent): opt in.
    Watershed,
}

impl FromStr for Split {
    type Err = String;

    /// Parses `none` or `watershed`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "none" => Ok(Split::None),
            "watershed" => Ok(Split::Watershed),
            _ => Err(format!("{s:?}: expected none or watershed")),
        }
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Split::None => "none",
            Split::Watershed => "watershed",
        })
    }
}

/// The smallest particle kept, as given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MinArea {
    /// Pixels (0 or 1: keep all).
    Px(usize),
    /// Square micrometres (the image must be calibrated): particles of fewer pixels than this
    /// area covers, rounded up, are dropped.
    Um2(f64),
}

impl Default for MinArea {
    fn default() -> Self {
        MinArea::Px(0)
    }
}

impl MinArea {
    /// The area in whole pixels for `pixel_size_m` metres per pixel; `None` for micrometres
    /// without a pixel size.
    pub fn pixels(self, pixel_size_m: Option<f64>) -> Option<usize> {
        match self {
            MinArea::Px(n) => Some(n),
            MinArea::Um2(a) => {
                let p = pixel_size_m.filter(|p| *p > 0.0)? * 1e6;
                // Relative slack: 0.0016 um2 at 20 nm is 4 pixels, not 4.000000000000001 -> 5.
                let px = a / (p * p);
                Some((px * (1.0 - 1e-12)).ceil().min(usize::MAX as f64) as usize)
            }
        }
    }
}

impl FromStr for MinArea {
    type Err = String;

    /// Parses pixels (`3`, `3px`) or square micrometres (`0.05um2`, `0.05µm2`, `0.05µm²`).
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        for unit in ["um2", "µm2", "µm²", "um^2"] {
            if let Some(v) = t.strip_suffix(unit) {
                return match v.trim().parse::<f64>() {
                    Ok(a) if a >= 0.0 && a.is_finite() => Ok(MinArea::Um2(a)),
                    _ => Err(format!(
                        "{s:?}: expected an area of at least 0 in square micrometres, e.g. 0.05um2"
                    )),
                };
            }
        }
        t.strip_suffix("px")
            .unwrap_or(t)
            .trim()
            .parse::<usize>()
            .map(MinArea::Px)
            .map_err(|_| {
                format!("{s:?}: expected whole pixels (3) or square micrometres (0.05um2)")
            })
    }
}

impl std::fmt::Display for MinArea {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MinArea::Px(n) => write!(f, "{n}"),
            MinArea::Um2(a) => write!(f, "{a}um2"),
        }
    }
}

/// What is done to the micrograph before and after the threshold, in this order: background
/// correction, denoising, threshold, filling holes, removing small particles, splitting touching
/// ones (the split only separates particles: the area fraction is measured before it).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Preprocess {
    /// Flat-field correction.
    pub background: Background,
    /// Denoising.
    pub denoise: Denoise,
    /// Fill holes in particles (background the border cannot reach, 4-connected).
    pub fill_holes: bool,
    /// Remove particles smaller than this (0 or 1 pixel: keep all).
    pub min_area: MinArea,
    /// Separate touching particles.
    pub split: Split,
}

impl Preprocess {
    /// The steps applied, as their option texts (`poly:2`, `gaussian:1`, `fill-holes`,
    /// `min-area:3`); empty when none.
    pub fn steps(&self) -> Vec<String> {
        let mut v = Vec::new();
        if self.background != Background::None {
            v.push(self.background.to_string());
        }
        if self.denoise != Denoise::None {
            v.push(self.denoise.to_string());
        }
        if self.fill_holes {
            v.push("fill-holes".into());
        }
        let drops = match self.min_area {
            MinArea::Px(n) => n > 1,
            MinArea::Um2(a) => a > 0.0,
        };
        if drops {
            v.push(format!("min-area:{}", self.min_area));
        }
        if self.split != Split::None {
            v.push(format!("split:{}", self.split));
        }
        v
    }
}

/// Options of [`phase_analysis`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhaseOptions {
    /// The threshold.
    pub threshold: PhaseThreshold,
    /// The phase is the darkest class instead of the brightest.
    pub invert: bool,
    /// Systematic point grid of the E562 count, rows x columns; `None`: as E562 suggests for the
    /// measured area fraction (see [`e562_grid`]).
    pub grid: Option<(usize, usize)>,
    /// Filters before and after the threshold (none by default).
    pub preprocess: Preprocess,
}

/// Why a phase analysis cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhaseError {
    /// No threshold (a constant image, a non-finite grey level).
    #[error(transparent)]
    Threshold(#[from] ThresholdError),
    /// The background polynomial is not determined by the image (too few pixels).
    #[error(
        "a background polynomial of degree {degree} cannot be fitted to a {height}x{width} image"
    )]
    Background {
        /// Degree.
        degree: usize,
        /// Image rows.
        height: usize,
        /// Image columns.
        width: usize,
    },
    /// A length or area in micrometres for an image without a pixel size.
    #[error(
        "{background}: given in micrometres but the image has no pixel size; give it in pixels"
    )]
    Uncalibrated {
        /// The option, as typed (`--background tophat:2um`).
        background: String,
    },
    /// The grid has no point, or more points than the image has pixels.
    #[error("point grid {rows}x{cols} does not fit a {height}x{width} image")]
    Grid {
        /// Grid rows.
        rows: usize,
        /// Grid columns.
        cols: usize,
        /// Image rows.
        height: usize,
        /// Image columns.
        width: usize,
    },
}

/// The particles of the phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// All 8-connected particles.
    pub count: usize,
    /// Of which touching the image border (left out of the size statistics).
    pub touching_border: usize,
    /// Particles not touching the border per square micrometre of the field (`None`: uncalibrated).
    pub per_um2: Option<f64>,
    /// Mean area of the particles not touching the border, pixels.
    pub mean_area_px: Option<f64>,
    /// Median of those areas, pixels.
    pub median_area_px: Option<f64>,
    /// Mean area, square micrometres.
    pub mean_area_um2: Option<f64>,
    /// Median area, square micrometres.
    pub median_area_um2: Option<f64>,
    /// Equivalent-circle diameters `sqrt(4 A / pi)` of those particles, micrometres (pixels when
    /// uncalibrated): 10th, 50th and 90th percentiles.
    pub equivalent_diameter_p10_p50_p90: Option<[f64; 3]>,
    /// Mean distance from each particle's centroid to the nearest other one, micrometres (pixels
    /// when uncalibrated); all particles.
    pub nearest_neighbour_mean: Option<f64>,
    /// Mean free path between particles along the rows, `(1 - A_A) / N_L` (`N_L` the particle
    /// chords per unit length of row), micrometres (pixels when uncalibrated).
    pub mean_free_path: Option<f64>,
}

/// The phase analysis of one field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseReport {
    /// The threshold(s) used, grey levels, ascending.
    pub thresholds: Vec<f64>,
    /// Whether the phase is the darkest class.
    pub invert: bool,
    /// The share of every class, darkest first (sums to 1).
    pub class_fractions: Vec<f64>,
    /// Area fraction `A_A` of the phase (E1245): phase pixels / all pixels.
    pub area_fraction: f64,
    /// Rows and columns of the E562 point grid.
    pub grid: [usize; 2],
    /// Grid points in the phase.
    pub points_in_phase: usize,
    /// Point fraction `P_P` of the field (E562).
    pub point_fraction: f64,
    /// The phase's particles.
    pub particles: Particles,
    /// Metres per pixel, if known.
    pub pixel_size_m: Option<f64>,
    /// Why the measurement may be fragile, in words (see [`fragility_warnings`]); empty when
    /// none applies.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The filters applied ([`Preprocess::steps`]), in order; empty when none.
    #[serde(default)]
    pub preprocess: Vec<String>,
}

/// The grid E562 suggests for an expected area fraction (its Table 1): 100 points below 5 %,
/// 49 below 10 %, 25 below 20 %, 16 above.
pub fn e562_grid(expected_fraction: f64) -> (usize, usize) {
    match expected_fraction {
        f if f < 0.05 => (10, 10),
        f if f < 0.10 => (7, 7),
        f if f < 0.20 => (5, 5),
        _ => (4, 4),
    }
}

/// Analyses the phase of the grey field `z` (row = y); `pixel_size_m` gives micrometre units.
pub fn phase_analysis(
    z: &Array2<f32>,
    pixel_size_m: Option<f64>,
    options: &PhaseOptions,
) -> Result<PhaseReport, PhaseError> {
    analyse(z, pixel_size_m, options, false).map(|(r, _)| r)
}

/// [`phase_analysis`], and the particle table of the phase's pixels as counted (after every
/// filter of [`PhaseOptions::preprocess`]), for `--particles` and the overlay: labelled once for
/// both.
pub fn phase_analysis_with_particles(
    z: &Array2<f32>,
    pixel_size_m: Option<f64>,
    options: &PhaseOptions,
) -> Result<(PhaseReport, LabelledParticles), PhaseError> {
    let (r, table) = analyse(z, pixel_size_m, options, true)?;
    Ok((r, table.expect("asked for")))
}

fn analyse(
    z: &Array2<f32>,
    pixel_size_m: Option<f64>,
    options: &PhaseOptions,
    with_table: bool,
) -> Result<(PhaseReport, Option<LabelledParticles>), PhaseError> {
    let pre = &options.preprocess;
    let mut steps = pre.steps();
    let mut prepared: Option<Array2<f32>> = None;
    let mut ready: Option<(Vec<f64>, Array2<bool>)> = None;
    let (height, width) = z.dim();
    match pre.background {
        Background::None => {}
        Background::Poly(degree) => {
            prepared = Some(
                semvis_image::filters::flatten_background(z, degree, options.invert).ok_or(
                    PhaseError::Background {
                        degree,
                        height,
                        width,
                    },
                )?,
            );
        }
        Background::RollingBall(radius) | Background::TopHat(radius) => {
            let r = match radius {
                Radius::Px(r) => r,
                Radius::Um(um) => match pixel_size_m {
                    Some(p) if p > 0.0 => um * 1e-6 / p,
                    _ => {
                        return Err(PhaseError::Uncalibrated {
                            background: format!("--background {}", pre.background),
                        })
                    }
                },
                Radius::Auto => auto_radius_px(z, options.invert),
            };
            let element = if matches!(pre.background, Background::TopHat(_)) {
                // Beyond the field's half-perimeter the octagon covers the field from every
                // pixel: larger radii give the same result.
                let r = (r.round() as usize).clamp(1, height + width);
                steps[0] = format!("tophat:{r}");
                Element::Octagon(r)
            } else {
                steps[0] = format!("rolling-ball:{}", (r * 100.0).round() / 100.0);
                Element::Ball(r)
            };
            if radius == Radius::Auto || matches!(radius, Radius::Um(_)) {
                steps[0] = format!("{} ({})", steps[0], pre.background);
            }
            prepared = Some(subtract_background(z, element, options.invert));
        }
    }
    match pre.denoise {
        Denoise::None => {}
        Denoise::Gaussian(sigma) => {
            let base = prepared.as_ref().unwrap_or(z);
            prepared = Some(semvis_image::filters::gaussian(base, sigma));
        }
        Denoise::Median(r) => {
            let base = prepared.as_ref().unwrap_or(z);
            prepared = Some(semvis_image::filters::median(base, r));
        }
        Denoise::GaussianAuto => {
            let base = prepared.as_ref().unwrap_or(z);
            let chosen = least_robust_smoothing(base, pixel_size_m, options)?;
            let i = steps
                .iter()
                .position(|s| s == "gaussian:auto")
                .expect("listed");
            steps[i] = format!("gaussian:{} (gaussian:auto)", chosen.sigma);
            prepared = Some(chosen.smooth);
            // The ladder thresholded the chosen smoothing already: keep its phase.
            ready = Some((chosen.thresholds, chosen.mask));
        }
    }
    let z = prepared.as_ref().unwrap_or(z);
    let (thresholds, ready_mask) = match ready {
        Some((thresholds, mask)) => (thresholds, Some(mask)),
        None => (thresholds_of(z, options.threshold)?, None),
    };
    let n = z.len() as f64;
    let mut class_counts = vec![0usize; thresholds.len() + 1];
    for &v in z.iter() {
        class_counts[thresholds.iter().filter(|&&t| v as f64 > t).count()] += 1;
    }
    let class_fractions: Vec<f64> = class_counts.iter().map(|&c| c as f64 / n).collect();
    let min_area_px = pre
        .min_area
        .pixels(pixel_size_m)
        .ok_or(PhaseError::Uncalibrated {
            background: format!("--min-area {}", pre.min_area),
        })?;
    let mut mask = match ready_mask {
        Some(mask) => mask,
        None => cleaned_phase(z, &thresholds, options.invert, pre.fill_holes, min_area_px),
    };
    let area_fraction = mask.iter().filter(|&&m| m).count() as f64 / n;
    let (h, w) = z.dim();
    let (gr, gc) = options.grid.unwrap_or_else(|| e562_grid(area_fraction));
    if gr == 0 || gc == 0 || gr > h || gc > w {
        return Err(PhaseError::Grid {
            rows: gr,
            cols: gc,
            height: h,
            width: w,
        });
    }
    let points_in_phase = grid_points(h, w, gr, gc)
        .filter(|&(y, x)| mask[[y, x]])
        .count();
    if pre.split == Split::Watershed {
        mask = crate::split::split_touching(&mask, crate::split::DEFAULT_H_PX);
    }
    let um = pixel_size_m.map(|p| p * 1e6);
    let (blobs, runs) = label_runs(&mask);
    let particles = particles(&blobs, runs.len(), (h, w), area_fraction, um);
    let table = with_table.then(|| crate::particles::table_from_runs((h, w), &blobs, &runs));
    let areas: Vec<usize> = blobs.iter().map(|b| b.area).collect();
    let warnings = fragility_warnings(z, &thresholds, options.invert, area_fraction, &areas);
    let report = PhaseReport {
        thresholds,
        invert: options.invert,
        class_fractions,
        area_fraction,
        grid: [gr, gc],
        points_in_phase,
        point_fraction: points_in_phase as f64 / (gr * gc) as f64,
        particles,
        pixel_size_m,
        warnings,
        preprocess: steps,
    };
    Ok((report, table))
}

/// The least of [`AUTO_SIGMAS`] whose smoothing of `z` gives a phase without fragility
/// warnings (threshold of `options`, holes and small particles as `options` says), and the
/// smoothed field; the largest when none does.
fn least_robust_smoothing(
    z: &Array2<f32>,
    pixel_size_m: Option<f64>,
    options: &PhaseOptions,
) -> Result<Smoothing, PhaseError> {
    let pre = &options.preprocess;
    let min_area_px = pre.min_area.pixels(pixel_size_m).unwrap_or(0);
    let mut last = None;
    for sigma in AUTO_SIGMAS {
        let smooth = semvis_image::filters::gaussian(z, sigma);
        let thresholds = thresholds_of(&smooth, options.threshold)?;
        let mask = cleaned_phase(
            &smooth,
            &thresholds,
            options.invert,
            pre.fill_holes,
            min_area_px,
        );
        let fraction = mask.iter().filter(|&&m| m).count() as f64 / mask.len().max(1) as f64;
        let (blobs, _) = label_runs(&mask);
        let areas: Vec<usize> = blobs.iter().map(|b| b.area).collect();
        let robust =
            fragility_warnings(&smooth, &thresholds, options.invert, fraction, &areas).is_empty();
        let chosen = Smoothing {
            sigma,
            smooth,
            thresholds,
            mask,
        };
        if robust {
            return Ok(chosen);
        }
        last = Some(chosen);
    }
    Ok(last.expect("a ladder of sigmas"))
}

/// One rung of `gaussian:auto`'s ladder: the smoothing, its thresholds and its cleaned phase.
struct Smoothing {
    sigma: f64,
    smooth: Array2<f32>,
    thresholds: Vec<f64>,
    mask: Array2<bool>,
}

/// The phase of `z` at `thresholds`, holes filled if asked, particles below `min_area_px` pixels
/// dropped.
fn cleaned_phase(
    z: &Array2<f32>,
    thresholds: &[f64],
    invert: bool,
    fill_holes: bool,
    min_area_px: usize,
) -> Array2<bool> {
    let mut mask = phase_mask(z, thresholds, invert);
    if fill_holes {
        mask = crate::particles::fill_holes(&mask);
    }
    if min_area_px > 1 {
        mask = crate::particles::remove_small(&mask, min_area_px);
    }
    mask
}

fn thresholds_of(z: &Array2<f32>, threshold: PhaseThreshold) -> Result<Vec<f64>, PhaseError> {
    Ok(match threshold {
        PhaseThreshold::Otsu => vec![otsu(z)?],
        PhaseThreshold::MultiOtsu(k) => multi_otsu(z, k)?,
        PhaseThreshold::Value(v) => vec![v],
    })
}

/// Smallest radius `auto` gives, pixels.
pub const AUTO_RADIUS_MIN_PX: f64 = 5.0;

/// The background radius of `auto`, pixels: `2 rho + 1` for `rho` the largest distance from a
/// phase pixel to the matrix (the largest particle's inscribed radius) in a first pass (degree-2
/// polynomial background, Gaussian of 1 pixel, Otsu, holes filled, specks below 3 pixels
/// dropped), so that no particle of that pass fits the element; at least
/// [`AUTO_RADIUS_MIN_PX`], at most half the field's shorter side.
pub fn auto_radius_px(z: &Array2<f32>, invert: bool) -> f64 {
    let (h, w) = z.dim();
    let upper = (h.min(w) as f64 / 2.0).max(AUTO_RADIUS_MIN_PX);
    let flat = semvis_image::filters::flatten_background(z, 2, invert);
    let smooth = semvis_image::filters::gaussian(flat.as_ref().unwrap_or(z), 1.0);
    let Ok(t) = otsu(&smooth) else {
        return AUTO_RADIUS_MIN_PX;
    };
    let mask = crate::particles::remove_small(
        &crate::particles::fill_holes(&phase_mask(&smooth, &[t], invert)),
        3,
    );
    let rho = squared_distance_transform(&mask)
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |a, &b| a.max(b))
        .sqrt();
    (2.0 * rho + 1.0).clamp(AUTO_RADIUS_MIN_PX, upper)
}

/// Bins of the grey-level histogram the fragility checks use.
const FRAGILITY_BINS: usize = 256;

/// An area fraction that moves by more than this (1 point) when the threshold moves by one
/// histogram bin is fragile.
pub const FRAGILE_FRACTION_STEP: f64 = 0.01;

/// A threshold bin holding more than this share of the fullest bin lies on a mode, not in a
/// valley.
pub const FRAGILE_MODE_SHARE: f64 = 0.2;

/// Bins on each side of the threshold's that the mode check averages.
const FRAGILE_SIDE_BINS: usize = 2;

/// A particle count of which more than this share is single pixels is dominated by noise.
pub const FRAGILE_SPECK_SHARE: f64 = 0.5;

/// Warnings when the phase measurement of `z` at `thresholds` may be fragile: the threshold lies
/// on a mode of the grey-level histogram (the two bins of 256 over the grey range on each side of
/// its own both hold, on average, more than [`FRAGILE_MODE_SHARE`] of the fullest bin's pixels)
/// rather than in a valley; the area fraction moves by more than [`FRAGILE_FRACTION_STEP`] when
/// the threshold moves by one bin, whichever way; or more than [`FRAGILE_SPECK_SHARE`] of at least ten particles are single pixels
/// (noise); `particle_areas` are the particles' pixel counts. Noise in the image is the usual
/// cause of all three: denoise before thresholding.
pub fn fragility_warnings(
    z: &Array2<f32>,
    thresholds: &[f64],
    invert: bool,
    area_fraction: f64,
    particle_areas: &[usize],
) -> Vec<String> {
    use rayon::prelude::*;
    let mut warnings = Vec::new();
    let z = z.as_standard_layout();
    let pixels = z.as_slice().expect("standard layout");
    // Chunks in parallel: extremes and integer counts, the same whatever the threads.
    const CHUNK: usize = 1 << 16;
    let (lo, hi) = pixels
        .par_chunks(CHUNK)
        .map(|c| {
            c.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v as f64), b.max(v as f64))
                })
        })
        .reduce(
            || (f64::INFINITY, f64::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    let t = if invert {
        thresholds.first()
    } else {
        thresholds.last()
    };
    if let (Some(&t), true) = (t, hi > lo) {
        let step = (hi - lo) / FRAGILITY_BINS as f64;
        let bin = |v: f64| (((v - lo) / step) as usize).min(FRAGILITY_BINS - 1);
        // One pass: the histogram and the phase at one bin either side of the threshold.
        let (below, above) = (t - step, t + step);
        let (hist, at_below, at_above) = pixels
            .par_chunks(CHUNK)
            .map(|c| {
                let mut hist = vec![0usize; FRAGILITY_BINS];
                let (mut at_below, mut at_above) = (0usize, 0usize);
                for &v in c {
                    let v = v as f64;
                    hist[bin(v)] += 1;
                    if invert {
                        at_below += usize::from(v <= below);
                        at_above += usize::from(v <= above);
                    } else {
                        at_below += usize::from(v > below);
                        at_above += usize::from(v > above);
                    }
                }
                (hist, at_below, at_above)
            })
            .reduce(
                || (vec![0usize; FRAGILITY_BINS], 0, 0),
                |mut a, b| {
                    a.0.iter_mut().zip(&b.0).for_each(|(x, y)| *x += y);
                    (a.0, a.1 + b.1, a.2 + b.2)
                },
            );
        let peak = *hist.iter().max().unwrap_or(&1) as f64;
        // Populated on both sides: a threshold at the edge of an empty gap (where Otsu puts it
        // between separated classes) is in a valley, however full its own bin.
        let tb = bin(t.clamp(lo, hi));
        let side = |r: std::ops::Range<usize>| {
            r.clone().map(|i| hist[i]).sum::<usize>() as f64 / r.len().max(1) as f64
        };
        let at = side(tb.saturating_sub(FRAGILE_SIDE_BINS)..tb).min(side(
            tb + 1..(tb + 1 + FRAGILE_SIDE_BINS).min(FRAGILITY_BINS),
        ));
        if at > FRAGILE_MODE_SHARE * peak {
            warnings.push(format!(
                "phase: the threshold {t:.1} lies on a mode of the grey-level histogram (the \
                 bins on either side hold {:.0} % of the fullest bin's pixels), not in a valley \
                 between phases: noise or an uneven background may be splitting a phase",
                100.0 * at / peak
            ));
        }
        let n = z.len() as f64;
        // Both ways: at the edge of a gap one way moves nothing, the other a whole class.
        let moved = [at_below, at_above]
            .map(|c| (c as f64 / n - area_fraction).abs())
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        if moved > FRAGILE_FRACTION_STEP {
            warnings.push(format!(
                "phase: the area fraction moves by {:.2} points when the threshold moves by one \
                 of {FRAGILITY_BINS} grey-level bins ({step:.2}): the measurement depends on the \
                 exact threshold",
                100.0 * moved
            ));
        }
    }
    let specks = particle_areas.iter().filter(|&&a| a == 1).count();
    let count = particle_areas.len();
    if count >= 10 && specks as f64 > FRAGILE_SPECK_SHARE * count as f64 {
        warnings.push(format!(
            "phase: {specks} of the {count} particles are single pixels: the count is dominated \
             by noise"
        ));
    }
    warnings
}

/// The phase's pixels: above the last of `thresholds` (`invert`: at or below the first), as
/// [`phase_analysis`] counts them; `report.thresholds` and `report.invert` give them again.
pub fn phase_mask(z: &Array2<f32>, thresholds: &[f64], invert: bool) -> Array2<bool> {
    match (invert, thresholds.first(), thresholds.last()) {
        (true, Some(&t), _) => z.mapv(|v| v as f64 <= t),
        (false, _, Some(&t)) => z.mapv(|v| v as f64 > t),
        _ => Array2::from_elem(z.dim(), false),
    }
}

/// The points of an `rows x cols` systematic grid over an `h x w` field: cell centres, as
/// pixel indices.
pub fn grid_points(
    h: usize,
    w: usize,
    rows: usize,
    cols: usize,
) -> impl Iterator<Item = (usize, usize)> {
    (0..rows).flat_map(move |r| {
        (0..cols).map(move |c| ((2 * r + 1) * h / (2 * rows), (2 * c + 1) * w / (2 * cols)))
    })
}

/// One labelled particle.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Blob {
    pub(crate) area: usize,
    pub(crate) sum_y: f64,
    pub(crate) sum_x: f64,
    pub(crate) border: bool,
}

/// A run of phase pixels on one row: columns `start..end`.
#[derive(Debug, Clone, Copy)]
struct Run {
    start: usize,
    end: usize,
    label: u32,
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        parent[a as usize] = parent[parent[a as usize] as usize];
        a = parent[a as usize];
    }
    a
}

/// A row run of a labelled particle: row, columns `start..end`, particle index (in the order of
/// the particles' first pixels, row by row).
pub(crate) type LabelledRun = (usize, usize, usize, u32);

/// 8-connected components of `mask` from its row runs: a run joins every run of the row above
/// that overlaps it or touches it diagonally (columns `start - 1 ..= end`), by union-find.
/// Returns the particles and every run (the chords along the rows) with its particle's index.
pub(crate) fn label_runs(mask: &Array2<bool>) -> (Vec<Blob>, Vec<LabelledRun>) {
    label_runs_of(mask, true, Connectivity::Eight)
}

/// Which neighbours join two pixels into one component.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Connectivity {
    /// Edge neighbours only (the background around 8-connected particles).
    Four,
    /// Edge and corner neighbours (the particles).
    Eight,
}

/// The components of the pixels of `mask` equal to `value`, as [`label_runs`] for `value` true
/// and 8-connectivity.
pub(crate) fn label_runs_of(
    mask: &Array2<bool>,
    value: bool,
    connectivity: Connectivity,
) -> (Vec<Blob>, Vec<LabelledRun>) {
    // A run above [a, b) touches [start, end) when a < end + reach and b + reach > start.
    let reach = usize::from(connectivity == Connectivity::Eight);
    let (h, w) = mask.dim();
    let mut parent: Vec<u32> = Vec::new();
    let mut runs: Vec<(usize, Run)> = Vec::new();
    let (mut above, mut here): (Vec<Run>, Vec<Run>) = (Vec::new(), Vec::new());
    for (y, row) in mask.rows().into_iter().enumerate() {
        here.clear();
        let cells = row.as_slice();
        let mut x = 0;
        let mut k = 0; // first run above that may still touch
        while x < w {
            let on = match cells {
                Some(c) => c[x],
                None => row[x],
            };
            if on != value {
                x += 1;
                continue;
            }
            let start = x;
            while x < w
                && match cells {
                    Some(c) => c[x],
                    None => row[x],
                } == value
            {
                x += 1;
            }
            let end = x;
            let mut mine = u32::MAX;
            while k < above.len() && above[k].end + reach <= start {
                k += 1;
            }
            let mut j = k;
            while j < above.len() && above[j].start < end + reach {
                let root = find(&mut parent, above[j].label);
                if mine == u32::MAX {
                    mine = root;
                } else if root != mine {
                    let (a, b) = (mine.min(root), mine.max(root));
                    parent[b as usize] = a;
                    mine = a;
                }
                j += 1;
            }
            if mine == u32::MAX {
                mine = parent.len() as u32;
                parent.push(mine);
            }
            here.push(Run {
                start,
                end,
                label: mine,
            });
        }
        runs.extend(here.iter().map(|r| (y, *r)));
        std::mem::swap(&mut above, &mut here);
    }
    let mut index = vec![u32::MAX; parent.len()];
    let mut blobs: Vec<Blob> = Vec::new();
    let mut labelled = Vec::with_capacity(runs.len());
    for &(y, r) in &runs {
        let root = find(&mut parent, r.label) as usize;
        if index[root] == u32::MAX {
            index[root] = blobs.len() as u32;
            blobs.push(Blob::default());
        }
        labelled.push((y, r.start, r.end, index[root]));
        let b = &mut blobs[index[root] as usize];
        let len = r.end - r.start;
        b.area += len;
        b.sum_y += (y * len) as f64;
        // Sum of start..end.
        b.sum_x += (r.start + r.end - 1) as f64 * len as f64 / 2.0;
        b.border |= y == 0 || y + 1 == h || r.start == 0 || r.end == w;
    }
    (blobs, labelled)
}

/// The `p` quantile (0..1) of ascending `sorted` (not empty), by linear interpolation between
/// closest ranks (NumPy's default).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    // Linear interpolation between closest ranks (NumPy's default).
    let pos = p * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos - pos.floor());
    if i + 1 < sorted.len() {
        sorted[i] * (1.0 - f) + sorted[i + 1] * f
    } else {
        sorted[i]
    }
}

fn particles(
    blobs: &[Blob],
    chords: usize,
    (h, w): (usize, usize),
    area_fraction: f64,
    um_per_px: Option<f64>,
) -> Particles {
    let scale = um_per_px.unwrap_or(1.0);
    let mut areas: Vec<f64> = blobs
        .iter()
        .filter(|b| !b.border)
        .map(|b| b.area as f64)
        .collect();
    areas.sort_by(f64::total_cmp);
    let interior = areas.len();
    let mean = (interior > 0).then(|| areas.iter().sum::<f64>() / interior as f64);
    let median = (interior > 0).then(|| percentile(&areas, 0.5));
    let diameters: Vec<f64> = areas
        .iter()
        .map(|a| (4.0 * a / std::f64::consts::PI).sqrt() * scale)
        .collect();
    let centroids: Vec<(f64, f64)> = blobs
        .iter()
        .map(|b| (b.sum_x / b.area as f64, b.sum_y / b.area as f64))
        .collect();
    // Chords along the rows: each run of phase pixels is one intercept.
    let n_l = chords as f64 / (h * w) as f64;
    let area_um2 = um_per_px.map(|u| (h * w) as f64 * u * u);
    Particles {
        count: blobs.len(),
        touching_border: blobs.len() - interior,
        per_um2: area_um2.map(|a| interior as f64 / a),
        mean_area_px: mean,
        median_area_px: median,
        mean_area_um2: um_per_px.and(mean).map(|m| m * scale * scale),
        median_area_um2: um_per_px.and(median).map(|m| m * scale * scale),
        equivalent_diameter_p10_p50_p90: (interior > 0)
            .then(|| [0.1, 0.5, 0.9].map(|p| percentile(&diameters, p))),
        nearest_neighbour_mean: nearest_neighbour_mean(&centroids).map(|d| d * scale),
        mean_free_path: (chords > 0).then(|| (1.0 - area_fraction) / n_l * scale),
    }
}

/// Mean over the points of the distance to their nearest other point (`None` below 2 points):
/// points sorted by x, each scanning outward until the x gap exceeds its best distance.
fn nearest_neighbour_mean(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let mut p = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut total = 0.0;
    for i in 0..p.len() {
        let mut best = f64::INFINITY;
        for j in (i + 1)..p.len() {
            let dx = p[j].0 - p[i].0;
            if dx * dx >= best {
                break;
            }
            best = best.min(dx * dx + (p[j].1 - p[i].1).powi(2));
        }
        for j in (0..i).rev() {
            let dx = p[i].0 - p[j].0;
            if dx * dx >= best {
                break;
            }
            best = best.min(dx * dx + (p[j].1 - p[i].1).powi(2));
        }
        total += best.sqrt();
    }
    Some(total / p.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform deviates in [0, 1) of a seeded ChaCha stream.
    fn uniform(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
        use rand::Rng;
        rng.gen::<f64>()
    }

    /// A gaussian deviate from two of the tests' uniforms (Box-Muller).
    fn normal(st: &mut rand_chacha::ChaCha8Rng) -> f64 {
        let (u, v) = (uniform(st).max(1e-300), uniform(st));
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }

    #[test]
    fn background_and_denoising_recover_a_phase_a_global_threshold_misses() {
        // 3 % of discs (radius 5) of +90 over a matrix of 80 with a gradient of 40 % of the
        // contrast and gaussian noise of sd 18 (CNR 5): the artefacts of carbide micrographs.
        let (h, w) = (192, 256);
        let mut st = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(9);
        let mut truth = Array2::from_elem((h, w), false);
        let centres = [
            (30, 40),
            (60, 200),
            (100, 120),
            (150, 60),
            (170, 220),
            (40, 150),
            (120, 20),
            (90, 240),
        ];
        for &(cy, cx) in &centres {
            for y in cy - 5..=cy + 5 {
                for x in cx - 5..=cx + 5 {
                    let (dy, dx) = (y as f64 - cy as f64, x as f64 - cx as f64);
                    if dy * dy + dx * dx <= 25.0 {
                        truth[[y, x]] = true;
                    }
                }
            }
        }
        let true_fraction = truth.iter().filter(|&&t| t).count() as f64 / (h * w) as f64;
        let z = Array2::from_shape_fn((h, w), |(y, x)| {
            let ramp = 36.0 * (x as f64 / w as f64 + 0.5 * y as f64 / h as f64);
            let phase = if truth[[y, x]] { 90.0 } else { 0.0 };
            (80.0 + ramp + phase + 18.0 * normal(&mut st)) as f32
        });
        let plain = phase_analysis(&z, None, &PhaseOptions::default()).unwrap();
        assert!(
            (plain.area_fraction - true_fraction).abs() > 0.05,
            "{}",
            plain.area_fraction
        );
        assert!(
            !plain.warnings.is_empty(),
            "a fragile measurement is warned"
        );
        let recipe = PhaseOptions {
            preprocess: Preprocess {
                background: Background::Poly(1),
                denoise: Denoise::Gaussian(1.5),
                fill_holes: true,
                min_area: MinArea::Px(5),
                split: Split::None,
            },
            ..Default::default()
        };
        let (r, table) = phase_analysis_with_particles(&z, None, &recipe).unwrap();
        let mask = table.labels.mapv(|l| l != 0);
        assert!(
            (r.area_fraction - true_fraction).abs() < 0.005,
            "{} vs {true_fraction}",
            r.area_fraction
        );
        assert_eq!(r.particles.count, centres.len());
        assert_eq!(
            r.preprocess,
            ["poly:1", "gaussian:1.5", "fill-holes", "min-area:5"]
        );
        assert_eq!(
            mask.iter().filter(|&&m| m).count() as f64 / (h * w) as f64,
            r.area_fraction
        );
    }

    #[test]
    fn minimum_areas_in_pixels_and_square_micrometres() {
        assert_eq!("3".parse::<MinArea>().unwrap(), MinArea::Px(3));
        assert_eq!("3px".parse::<MinArea>().unwrap(), MinArea::Px(3));
        assert_eq!("0.05um2".parse::<MinArea>().unwrap(), MinArea::Um2(0.05));
        assert_eq!("0.05µm²".parse::<MinArea>().unwrap(), MinArea::Um2(0.05));
        assert!("-1um2".parse::<MinArea>().is_err());
        assert!("2.5".parse::<MinArea>().is_err());
        for t in ["3", "0.05um2"] {
            assert_eq!(t.parse::<MinArea>().unwrap().to_string(), t);
        }
        // 20 nm pixels are 0.0004 um2: 0.0016 um2 is 4 pixels, 0.0017 rounds up to 5.
        assert_eq!(MinArea::Um2(0.0016).pixels(Some(20e-9)), Some(4));
        assert_eq!(MinArea::Um2(0.0017).pixels(Some(20e-9)), Some(5));
        assert_eq!(MinArea::Um2(0.0016).pixels(None), None);
        assert_eq!(MinArea::Px(7).pixels(None), Some(7));
        // An area in um2 on an uncalibrated image is an error naming the option.
        let z = Array2::from_shape_fn((20, 20), |(y, x)| ((x + y) % 7) as f32);
        let options = PhaseOptions {
            preprocess: Preprocess {
                min_area: MinArea::Um2(0.01),
                ..Default::default()
            },
            ..Default::default()
        };
        let e = phase_analysis(&z, None, &options).unwrap_err();
        assert!(e.to_string().contains("--min-area 0.01um2"), "{e}");
        let r = phase_analysis(&z, Some(20e-9), &options).unwrap();
        assert_eq!(r.preprocess, ["min-area:0.01um2"]);
    }

    #[test]
    fn filter_options_parse_and_print_as_typed() {
        for t in ["none", "gaussian:1.5", "median:2"] {
            assert_eq!(t.parse::<Denoise>().unwrap().to_string(), t);
        }
        for t in [
            "none",
            "poly:2",
            "rolling-ball:50",
            "tophat:2.5um",
            "tophat:auto",
            "rolling-ball:auto",
        ] {
            assert_eq!(t.parse::<Background>().unwrap().to_string(), t);
        }
        assert_eq!(
            "tophat:30px".parse::<Background>().unwrap(),
            Background::TopHat(Radius::Px(30.0))
        );
        assert_eq!(
            "rolling-ball:2µm".parse::<Background>().unwrap(),
            Background::RollingBall(Radius::Um(2.0))
        );
        assert!("tophat:0".parse::<Background>().is_err());
        assert!("tophat:-3".parse::<Background>().is_err());
        assert!("rolling-ball:".parse::<Background>().is_err());
        for t in ["none", "watershed"] {
            assert_eq!(t.parse::<Split>().unwrap().to_string(), t);
        }
        assert!("voronoi".parse::<Split>().is_err());
        assert!("gaussian:0".parse::<Denoise>().is_err());
        assert!("gaussian:x".parse::<Denoise>().is_err());
        assert!("median:0".parse::<Denoise>().is_err());
        assert!("median:11".parse::<Denoise>().is_err());
        assert!("poly:5".parse::<Background>().is_err());
    }

    #[test]
    fn fragility_is_warned_on_noise_and_not_on_a_clean_field() {
        let mut st = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        // Clean: matrix 80 and 12 squares of 170 (about 15 %), each pixel +-3 of its level.
        let mut clean = Array2::from_shape_fn((120, 160), |_| 80.0f32);
        for k in 0..12 {
            let (y0, x0) = (10 + 35 * (k / 4), 10 + 38 * (k % 4));
            for y in y0..y0 + 15 {
                for x in x0..x0 + 15 {
                    clean[[y, x]] = 170.0;
                }
            }
        }
        clean.mapv_inplace(|v| v + (6.0 * uniform(&mut st) - 3.0) as f32);
        let r = phase_analysis(&clean, None, &PhaseOptions::default()).unwrap();
        assert_eq!(r.particles.count, 12);
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        // Noise alone: Otsu splits its one mode; a high threshold leaves thousands of specks.
        let noise = Array2::from_shape_fn((120, 160), |_| (255.0 * uniform(&mut st)) as f32);
        let r = phase_analysis(&noise, None, &PhaseOptions::default()).unwrap();
        assert!(
            r.warnings.iter().any(|w| w.contains("on a mode")),
            "{:?}",
            r.warnings
        );
        let high = PhaseOptions {
            threshold: PhaseThreshold::Value(240.0),
            ..Default::default()
        };
        let r = phase_analysis(&noise, None, &high).unwrap();
        assert!(
            r.warnings.iter().any(|w| w.contains("single pixels")),
            "{:?}",
            r.warnings
        );
        // A threshold inside a narrow crowd of grey levels: the fraction moves with every bin.
        let crowd = Array2::from_shape_fn((50, 200), |(_, x)| match x % 10 {
            0 => 0.0,
            1 => 255.0,
            _ => (49.0 + 2.0 * uniform(&mut st)) as f32,
        });
        let at50 = PhaseOptions {
            threshold: PhaseThreshold::Value(50.0),
            ..Default::default()
        };
        let r = phase_analysis(&crowd, None, &at50).unwrap();
        assert!(
            r.warnings.iter().any(|w| w.contains("moves by")),
            "{:?}",
            r.warnings
        );
    }

    /// A 20 x 20 field: background 10, phase pixels 200.
    fn field(cells: &[(usize, usize)]) -> Array2<f32> {
        let mut z = Array2::from_elem((20, 20), 10.0f32);
        for &(y, x) in cells {
            z[[y, x]] = 200.0;
        }
        z
    }

    fn square(y0: usize, x0: usize, side: usize) -> Vec<(usize, usize)> {
        (y0..y0 + side)
            .flat_map(|y| (x0..x0 + side).map(move |x| (y, x)))
            .collect()
    }

    #[test]
    fn squares_of_known_area_inside_and_on_the_border() {
        // A 3x3 square, a 4x4 square and a 2x2 square in the corner (touching the border).
        let cells = [square(3, 3, 3), square(10, 10, 4), square(0, 0, 2)].concat();
        let r = phase_analysis(&field(&cells), Some(1e-6), &PhaseOptions::default()).unwrap();
        assert_eq!(r.thresholds, vec![10.0]);
        assert_eq!(r.area_fraction, (9 + 16 + 4) as f64 / 400.0);
        let p = &r.particles;
        assert_eq!((p.count, p.touching_border), (3, 1));
        assert_eq!(p.mean_area_px, Some(12.5));
        assert_eq!(p.median_area_px, Some(12.5));
        // 1 µm pixels: the same numbers in µm^2; 2 interior particles on 400 µm^2.
        assert_eq!(p.mean_area_um2, Some(12.5));
        assert_eq!(p.per_um2, Some(2.0 / 400.0));
        // Centroids (4, 4), (11.5, 11.5), (0.5, 0.5): nearest distances 3.5 sqrt 2, 7.5 sqrt 2,
        // 3.5 sqrt 2.
        let nn = (3.5 + 7.5 + 3.5) * 2f64.sqrt() / 3.0;
        assert!((p.nearest_neighbour_mean.unwrap() - nn).abs() < 1e-12);
        // Chords: 3 rows of the 3x3, 4 of the 4x4, 2 of the corner square.
        let n_l = 9.0 / 400.0;
        assert!((p.mean_free_path.unwrap() - (1.0 - 29.0 / 400.0) / n_l).abs() < 1e-9);
    }

    #[test]
    fn diagonal_neighbours_join_but_a_gap_separates() {
        // Two pixels touching only at a corner are one 8-connected particle (they would be two
        // 4-connected ones); a pixel one column further away is its own particle.
        let r = phase_analysis(
            &field(&[(5, 5), (6, 6), (5, 9)]),
            None,
            &PhaseOptions::default(),
        )
        .unwrap();
        assert_eq!(r.particles.count, 2);
        assert_eq!(r.particles.touching_border, 0);
        assert_eq!(r.particles.mean_area_px, Some(1.5));
        assert_eq!(r.particles.per_um2, None);
        // A U shape whose arms join only at the bottom row: one particle after the merge.
        let u = [(2, 2), (3, 2), (4, 2), (4, 3), (4, 4), (3, 4), (2, 4)];
        let r = phase_analysis(&field(&u), None, &PhaseOptions::default()).unwrap();
        assert_eq!(r.particles.count, 1);
        assert_eq!(r.particles.mean_area_px, Some(7.0));
    }

    #[test]
    fn a_disc_of_known_area_and_the_point_count() {
        // Disc of radius 6 about (10, 10): the pixels whose centres lie inside.
        let cells: Vec<(usize, usize)> = (0..20)
            .flat_map(|y| (0..20).map(move |x| (y, x)))
            .filter(|&(y, x)| {
                let (dy, dx) = (y as f64 - 10.0, x as f64 - 10.0);
                dy * dy + dx * dx <= 36.0
            })
            .collect();
        let area = cells.len();
        assert_eq!(area, 113);
        let opt = PhaseOptions {
            grid: Some((4, 4)),
            ..Default::default()
        };
        let r = phase_analysis(&field(&cells), None, &opt).unwrap();
        assert_eq!(r.area_fraction, 113.0 / 400.0);
        assert_eq!(r.particles.count, 1);
        // Grid points at rows and columns 2, 7, 12, 17: inside the disc (7,7), (7,12), (12,7),
        // (12,12) only.
        assert_eq!(r.points_in_phase, 4);
        assert_eq!(r.point_fraction, 0.25);
        let d = (4.0 * 113.0 / std::f64::consts::PI).sqrt();
        assert_eq!(r.particles.equivalent_diameter_p10_p50_p90, Some([d, d, d]));
        // The default grid follows E562's table for 28 %: 16 points.
        let r = phase_analysis(&field(&cells), None, &PhaseOptions::default()).unwrap();
        assert_eq!(r.grid, [4, 4]);
        // Inverted: the matrix is the phase.
        let opt = PhaseOptions {
            invert: true,
            ..Default::default()
        };
        let r = phase_analysis(&field(&cells), None, &opt).unwrap();
        assert_eq!(r.area_fraction, 287.0 / 400.0);
        assert_eq!(r.particles.count, 1);
        assert_eq!(r.particles.touching_border, 1);
    }

    #[test]
    fn thresholds_parse_and_grids_must_fit() {
        assert_eq!("otsu".parse::<PhaseThreshold>(), Ok(PhaseThreshold::Otsu));
        assert_eq!(
            "multi-otsu:3".parse::<PhaseThreshold>(),
            Ok(PhaseThreshold::MultiOtsu(3))
        );
        assert_eq!(
            "127.5".parse::<PhaseThreshold>(),
            Ok(PhaseThreshold::Value(127.5))
        );
        assert!("multi-otsu:9".parse::<PhaseThreshold>().is_err());
        assert!("NaN".parse::<PhaseThreshold>().is_err());
        let opt = PhaseOptions {
            grid: Some((30, 2)),
            ..Default::default()
        };
        assert!(matches!(
            phase_analysis(&field(&[(1, 1)]), None, &opt),
            Err(PhaseError::Grid { .. })
        ));
        let flat = Array2::from_elem((4, 4), 1.0f32);
        assert!(matches!(
            phase_analysis(&flat, None, &PhaseOptions::default()),
            Err(PhaseError::Threshold(ThresholdError::Constant { .. }))
        ));
        assert_eq!(e562_grid(0.03), (10, 10));
        assert_eq!(e562_grid(0.07), (7, 7));
        assert_eq!(e562_grid(0.15), (5, 5));
        assert_eq!(e562_grid(0.35), (4, 4));
    }

    #[test]
    fn three_phases_by_multi_otsu() {
        let mut z = field(&square(2, 2, 5));
        for (y, x) in square(10, 10, 6) {
            z[[y, x]] = 100.0;
        }
        let opt = PhaseOptions {
            threshold: PhaseThreshold::MultiOtsu(3),
            ..Default::default()
        };
        let r = phase_analysis(&z, None, &opt).unwrap();
        assert_eq!(r.thresholds, vec![10.0, 100.0]);
        assert_eq!(
            r.class_fractions,
            vec![(400.0 - 61.0) / 400.0, 36.0 / 400.0, 25.0 / 400.0]
        );
        assert_eq!(r.area_fraction, 25.0 / 400.0);
        let inv = phase_analysis(
            &z,
            None,
            &PhaseOptions {
                invert: true,
                ..opt
            },
        )
        .unwrap();
        assert_eq!(inv.area_fraction, 339.0 / 400.0);
    }

    /// Flood fill of 8-connected components, the slow obvious way: (area, touches border) sorted.
    fn flood(mask: &Array2<bool>) -> Vec<(usize, bool)> {
        let (h, w) = mask.dim();
        let mut seen = Array2::from_elem((h, w), false);
        let mut out = Vec::new();
        for y0 in 0..h {
            for x0 in 0..w {
                if !mask[[y0, x0]] || seen[[y0, x0]] {
                    continue;
                }
                let (mut area, mut border, mut stack) = (0, false, vec![(y0, x0)]);
                seen[[y0, x0]] = true;
                while let Some((y, x)) = stack.pop() {
                    area += 1;
                    border |= y == 0 || x == 0 || y + 1 == h || x + 1 == w;
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            let (ny, nx) = (y as i64 + dy, x as i64 + dx);
                            if ny < 0 || nx < 0 || ny >= h as i64 || nx >= w as i64 {
                                continue;
                            }
                            let (ny, nx) = (ny as usize, nx as usize);
                            if mask[[ny, nx]] && !seen[[ny, nx]] {
                                seen[[ny, nx]] = true;
                                stack.push((ny, nx));
                            }
                        }
                    }
                }
                out.push((area, border));
            }
        }
        out.sort();
        out
    }

    #[test]
    fn run_labelling_agrees_with_a_flood_fill_on_random_masks() {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f64 / (1u64 << 31) as f64
        };
        for trial in 0..200 {
            let (h, w) = (1 + trial % 13, 1 + (trial * 7) % 17);
            let density = 0.2 + 0.6 * next();
            let mask = Array2::from_shape_fn((h, w), |_| next() < density);
            let (blobs, runs) = label_runs(&mask);
            let runs = runs.len();
            let mut got: Vec<(usize, bool)> = blobs.iter().map(|b| (b.area, b.border)).collect();
            got.sort();
            assert_eq!(got, flood(&mask), "trial {trial}: {mask:?}");
            let expected_runs: usize = mask
                .rows()
                .into_iter()
                .map(|r| {
                    let v: Vec<bool> = r.iter().copied().collect();
                    (0..v.len())
                        .filter(|&i| v[i] && (i == 0 || !v[i - 1]))
                        .count()
                })
                .sum();
            assert_eq!(runs, expected_runs);
        }
    }
}
