//! The article's Hurst method for 3D objects (x4): every row of the height field laid end to end
//! into one long series, H estimated on it, and the surface dimension `D3 = 3 - H`.
//!
//! Two readings are reported for each direction:
//! * `concatenated`: the article's method. Rows (or columns, column-major) are joined into one series
//!   of `rows * cols` values. At each join the last value of one row is followed by the first of the
//!   next, a jump that is not part of either row. On a surface cut from ONE path
//!   ([`semvis_image::synth::fbm_surface`]) the joins are the path's own steps and the method is
//!   exact. On a genuinely 2D surface read as a path, the joins are large steps between unrelated
//!   heights, once every `cols` values: the increments look anti-persistent and H reads low (the
//!   shipped 192 x 192 spectral micrograph with H = 0.8, `data/micrographs/`, reads 0.22 by R/S,
//!   0.25 by DFA, while the per-row mean reads 0.85 and 0.81); read as a noise (the article's reading)
//!   the same file gives 0.70 by R/S and 0.79 by DFA.
//! * `per_line`: H of every row (column) on its own, averaged over the lines. No joins, but each
//!   series is short (`cols` values), so the estimates are noisier and the largest scales are lost;
//!   the smallest R/S window and DFA scale are lowered to 8 for them ([`per_line_options`]), so
//!   lines of 128 values or more are measured.
//!
//! [`Order::Both`] does rows and columns and averages the two directions.

use crate::error::FractalError;
use crate::hurst::{estimate, HurstOptions, HurstReport, SeriesKind};
use ndarray::{Array2, Axis};
use rayon::prelude::*;
use serde::Serialize;

/// Which lines of the height field are laid end to end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Order {
    /// Rows, row-major (the article's method).
    #[default]
    Rows,
    /// Columns, column-major.
    Columns,
    /// Both, and the mean of the two.
    Both,
}

/// Which estimator gives the surface's H (and so D3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// Calibrated rescaled range (the default; the estimator of the article's reference \[7\]).
    #[default]
    Rs,
    /// DFA-1.
    Dfa,
    /// Variogram of the path.
    Variogram,
}

/// Mean of the per-line estimates of one direction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerLineMean {
    /// Mean calibrated R/S Hurst exponent over the lines.
    pub hurst_rs: f64,
    /// Mean DFA-1 Hurst exponent over the lines.
    pub hurst_dfa: f64,
    /// Mean variogram Hurst exponent over the lines.
    pub hurst_variogram: f64,
    /// Lines that gave an estimate.
    pub lines_used: usize,
    /// Lines skipped (constant lines).
    pub lines_skipped: usize,
}

/// Both readings of one direction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DirectionHurst {
    /// The lines laid end to end (the article's method).
    pub concatenated: HurstReport,
    /// Per-line mean; `None` when the lines are too short for the estimators (or all constant).
    pub per_line: Option<PerLineMean>,
    /// Why there is no per-line mean, if there is none.
    pub per_line_error: Option<String>,
}

/// The article's 3D Hurst method on a height field.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurfaceHurst {
    /// How the heights were read.
    pub kind: SeriesKind,
    /// Which lines were joined.
    pub order: Order,
    /// Estimator behind `hurst` and `d3`.
    pub estimator: Estimator,
    /// Rows laid end to end (with `Order::Rows` or `Order::Both`).
    pub rows: Option<DirectionHurst>,
    /// Columns laid end to end (with `Order::Columns` or `Order::Both`).
    pub columns: Option<DirectionHurst>,
    /// H of the concatenated series by the chosen estimator (mean of the directions with `Both`).
    pub hurst: f64,
    /// Surface dimension `3 - hurst`.
    pub d3: f64,
}

/// H of a report by the chosen estimator.
pub fn pick(report: &HurstReport, est: Estimator) -> f64 {
    match est {
        Estimator::Rs => report.rs.hurst,
        Estimator::Dfa => report.dfa.hurst,
        Estimator::Variogram => report.variogram.hurst,
    }
}

fn check_surface(z: &Array2<f32>) -> Result<(), FractalError> {
    let (rows, cols) = z.dim();
    if rows < 2 || cols < 2 {
        return Err(FractalError::TooSmall {
            rows,
            cols,
            method: "the 3D Hurst method",
            need: "at least 2 rows and 2 columns".into(),
        });
    }
    if let Some((index, &v)) = z.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(FractalError::NonFinite {
            index,
            value: v as f64,
        });
    }
    let first = z[[0, 0]];
    if z.iter().all(|&v| v == first) {
        return Err(FractalError::Constant {
            what: "image",
            value: first as f64,
        });
    }
    Ok(())
}

/// Options of the per-line estimates: the smallest R/S window and DFA scale are lowered to 8 (the
/// smallest tabulated R/S window) so that lines of 128 values or more get an estimate.
pub fn per_line_options(opt: &HurstOptions) -> HurstOptions {
    let mut o = *opt;
    o.rs.min_window = o.rs.min_window.min(8);
    o.dfa.min_scale = o.dfa.min_scale.min(8);
    o
}

/// The estimates of the lines of `joined` (lines of `line_len` samples laid end to end): of the
/// whole series and the mean of the per-line ones.
fn direction(
    joined: Vec<f64>,
    line_len: usize,
    kind: SeriesKind,
    opt: &HurstOptions,
) -> Result<DirectionHurst, FractalError> {
    let concatenated = estimate(&joined, kind, opt)?;
    let line_opt = per_line_options(opt);
    let results: Vec<Result<HurstReport, FractalError>> = joined
        .par_chunks(line_len)
        .map(|l| estimate(l, kind, &line_opt))
        .collect();
    let ok: Vec<&HurstReport> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
    let skipped = results
        .iter()
        .filter(|r| matches!(r, Err(FractalError::Constant { .. })))
        .count();
    let other_error = results.iter().find_map(|r| match r {
        Err(FractalError::Constant { .. }) | Ok(_) => None,
        Err(e) => Some(e.to_string()),
    });
    let (per_line, per_line_error) = if let Some(e) = other_error {
        (None, Some(format!("per-line estimate: {e}")))
    } else if ok.is_empty() {
        (
            None,
            Some("per-line estimate: every line is constant".into()),
        )
    } else {
        let m = |f: &dyn Fn(&HurstReport) -> f64| {
            ok.iter().map(|r| f(r)).sum::<f64>() / ok.len() as f64
        };
        (
            Some(PerLineMean {
                hurst_rs: m(&|r| r.rs.hurst),
                hurst_dfa: m(&|r| r.dfa.hurst),
                hurst_variogram: m(&|r| r.variogram.hurst),
                lines_used: ok.len(),
                lines_skipped: skipped,
            }),
            None,
        )
    };
    Ok(DirectionHurst {
        concatenated,
        per_line,
        per_line_error,
    })
}

/// The lines along `axis` (rows for `Axis(0)`) as f64, laid end to end, and their length.
fn lines_of(z: &Array2<f32>, axis: Axis) -> (Vec<f64>, usize) {
    let line_len = z.len_of(Axis(1 - axis.index()));
    let joined = z
        .axis_iter(axis)
        .flat_map(|l| l.into_iter().map(|&v| v as f64))
        .collect();
    (joined, line_len)
}

/// The article's 3D Hurst method (see the module docs) on heights `z[[row, col]]`, read as `kind`,
/// joined in `order`, with `estimator` giving `hurst` and `d3`. Errors for images with fewer than 2
/// rows or columns, constant or non-finite images, and lines too short for the estimators.
pub fn surface_hurst(
    z: &Array2<f32>,
    kind: SeriesKind,
    order: Order,
    estimator: Estimator,
    opt: &HurstOptions,
) -> Result<SurfaceHurst, FractalError> {
    check_surface(z)?;
    let rows = match order {
        Order::Rows | Order::Both => {
            let (joined, len) = lines_of(z, Axis(0));
            Some(direction(joined, len, kind, opt)?)
        }
        Order::Columns => None,
    };
    let columns = match order {
        Order::Columns | Order::Both => {
            let (joined, len) = lines_of(z, Axis(1));
            Some(direction(joined, len, kind, opt)?)
        }
        Order::Rows => None,
    };
    let hs: Vec<f64> = [&rows, &columns]
        .iter()
        .filter_map(|d| d.as_ref().map(|d| pick(&d.concatenated, estimator)))
        .collect();
    let hurst = hs.iter().sum::<f64>() / hs.len() as f64;
    Ok(SurfaceHurst {
        kind,
        order,
        estimator,
        rows,
        columns,
        hurst,
        d3: 3.0 - hurst,
    })
}
