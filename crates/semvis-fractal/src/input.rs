//! What the `hurst` and `fractal` commands read, and the flat reports they print.
//!
//! Inputs, told apart by content: a series as [`semvis_image::series`] reads it (text with one
//! number per line, or a 1D `.npy` array), or a surface: a 2D `.npy` array or a micrograph read as
//! [`semvis_image::read_height_field`] reads it (first page, databar removed automatically).

use crate::boxcount::{box_dimension, differential_box_counting, BoxDimension, BoxOptions};
use crate::error::FractalError;
use crate::fit::LogLogFit;
use crate::hurst::{estimate, HurstOptions, HurstReport, SeriesKind};
use crate::surface::{pick, surface_hurst, Estimator, Order, PerLineMean, SurfaceHurst};
use ndarray::Array2;
use semvis_image::series::{self, SeriesOrImage};
use semvis_image::{height_field_from_bytes, HeightField, ImageError, ReadOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Why an input cannot be read or measured.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file cannot be read as a series, a micrograph or a 2D array.
    #[error(transparent)]
    Image(#[from] ImageError),
    /// The command needs a surface but the file holds a series.
    #[error("{}: holds a 1D series of {len} values; this command needs an image or a 2D array", path.display())]
    NotASurface {
        /// The file.
        path: PathBuf,
        /// Length of the series.
        len: usize,
    },
    /// The estimator refused the data.
    #[error("{}: {cause}", path.display())]
    Fractal {
        /// The file.
        path: PathBuf,
        /// Why (in the message, not a chained `source`).
        cause: FractalError,
    },
}

/// A series or a surface read from a file.
#[derive(Debug, Clone)]
pub enum Input {
    /// A 1D series (text or 1D `.npy`).
    Series(Vec<f64>),
    /// A height field (image or 2D `.npy`).
    Surface(Box<HeightField>),
}

/// Reads a series or a surface (see the module docs), micrographs with the default
/// [`ReadOptions`].
pub fn read_input(path: &Path) -> Result<Input, InputError> {
    read_input_with(path, &ReadOptions::default())
}

/// [`read_input`] with the options used for micrographs and 2D arrays (e.g. `max_pixels`). The
/// file is told a series or an image by its content ([`semvis_image::series::classify`]), so
/// this accepts the series files of `semvis vg1d` too.
pub fn read_input_with(path: &Path, options: &ReadOptions) -> Result<Input, InputError> {
    let bytes = semvis_image::read_image_bytes(path, options.max_pixels)?;
    match series::classify(path, &bytes)? {
        SeriesOrImage::Series => Ok(Input::Series(series::series_from_bytes(path, &bytes)?)),
        SeriesOrImage::Image => Ok(Input::Surface(Box::new(height_field_from_bytes(
            path, &bytes, options,
        )?))),
    }
}

/// The three estimates' fits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fits {
    /// R/S: `ln n` against `ln R/S(n)`.
    pub rs: LogLogFit,
    /// DFA-1: `ln s` against `ln F(s)`.
    pub dfa: LogLogFit,
    /// Variogram: `ln k` against `ln V(k)`.
    pub variogram: LogLogFit,
}

/// R^2 of the three fits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct R2 {
    /// R/S fit.
    pub rs: f64,
    /// DFA fit.
    pub dfa: f64,
    /// Variogram fit.
    pub variogram: f64,
}

/// The report of `semvis hurst`: one flat object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HurstSummary {
    /// How the data were read.
    pub kind: SeriesKind,
    /// `series` or `surface`.
    pub input: &'static str,
    /// Values in the analysed series (`rows * cols` for a surface).
    pub len: usize,
    /// Rows of the surface (`None` for a series).
    pub rows: Option<usize>,
    /// Columns of the surface.
    pub cols: Option<usize>,
    /// Lines joined (surfaces only).
    pub order: Option<Order>,
    /// Calibrated R/S Hurst exponent (mean of the directions for `Order::Both`).
    pub hurst_rs: f64,
    /// Raw R/S slope.
    pub hurst_rs_raw: f64,
    /// Anis-Lloyd-Peters corrected R/S.
    pub hurst_rs_anis_lloyd: f64,
    /// DFA-1 Hurst exponent.
    pub hurst_dfa: f64,
    /// Variogram Hurst exponent (of the path; of the profile for a noise).
    pub hurst_variogram: f64,
    /// Estimator behind `hurst` and `d3`.
    pub estimator: Estimator,
    /// H by that estimator.
    pub hurst: f64,
    /// `3 - hurst`, the article's surface dimension.
    pub d3: f64,
    /// R^2 of the fits (of the rows' series for `Order::Both`; the columns' are in `surface`).
    pub r2: R2,
    /// The log-log fits (as for `r2`).
    pub fit: Fits,
    /// Per-line mean of H (surfaces; rows, or columns with `Order::Columns`).
    pub per_line_mean: Option<PerLineMean>,
    /// Why there is no per-line mean.
    pub per_line_error: Option<String>,
    /// Every detail of the surface method (surfaces only).
    pub surface: Option<SurfaceHurst>,
    /// Estimates outside `(0, 1)` or an R/S slope outside the calibration table, in words (see
    /// [`HurstReport::range_warnings`]); empty when all is in range.
    pub warnings: Vec<String>,
}

fn from_report(r: &HurstReport) -> (Fits, R2) {
    (
        Fits {
            rs: r.rs.fit.clone(),
            dfa: r.dfa.fit.clone(),
            variogram: r.variogram.fit.clone(),
        },
        R2 {
            rs: r.rs.fit.r2,
            dfa: r.dfa.fit.r2,
            variogram: r.variogram.fit.r2,
        },
    )
}

/// `semvis hurst` on a series.
pub fn summarise_series(
    x: &[f64],
    kind: SeriesKind,
    estimator: Estimator,
    opt: &HurstOptions,
) -> Result<HurstSummary, FractalError> {
    let r = estimate(x, kind, opt)?;
    let (fit, r2) = from_report(&r);
    let hurst = pick(&r, estimator);
    Ok(HurstSummary {
        kind,
        input: "series",
        len: x.len(),
        rows: None,
        cols: None,
        order: None,
        hurst_rs: r.rs.hurst,
        hurst_rs_raw: r.rs.hurst_raw,
        hurst_rs_anis_lloyd: r.rs.hurst_anis_lloyd,
        hurst_dfa: r.dfa.hurst,
        hurst_variogram: r.variogram.hurst,
        estimator,
        hurst,
        d3: 3.0 - hurst,
        r2,
        fit,
        per_line_mean: None,
        per_line_error: None,
        surface: None,
        warnings: r.range_warnings(),
    })
}

/// `semvis hurst` on a surface (the article's method, see [`crate::surface`]).
pub fn summarise_surface(
    z: &Array2<f32>,
    kind: SeriesKind,
    order: Order,
    estimator: Estimator,
    opt: &HurstOptions,
) -> Result<HurstSummary, FractalError> {
    let s = surface_hurst(z, kind, order, estimator, opt)?;
    let dirs: Vec<&crate::surface::DirectionHurst> =
        [&s.rows, &s.columns].into_iter().flatten().collect();
    let first = dirs[0];
    let mean = |f: &dyn Fn(&HurstReport) -> f64| {
        dirs.iter().map(|d| f(&d.concatenated)).sum::<f64>() / dirs.len() as f64
    };
    let (fit, r2) = from_report(&first.concatenated);
    let warnings = [("rows", &s.rows), ("columns", &s.columns)]
        .into_iter()
        .filter_map(|(n, d)| d.as_ref().map(|d| (n, d)))
        .flat_map(|(n, d)| {
            d.concatenated
                .range_warnings()
                .into_iter()
                .map(move |w| format!("{n}: {w}"))
        })
        .collect();
    Ok(HurstSummary {
        kind,
        input: "surface",
        len: z.len(),
        rows: Some(z.nrows()),
        cols: Some(z.ncols()),
        order: Some(order),
        hurst_rs: mean(&|r| r.rs.hurst),
        hurst_rs_raw: mean(&|r| r.rs.hurst_raw),
        hurst_rs_anis_lloyd: mean(&|r| r.rs.hurst_anis_lloyd),
        hurst_dfa: mean(&|r| r.dfa.hurst),
        hurst_variogram: mean(&|r| r.variogram.hurst),
        estimator,
        hurst: s.hurst,
        d3: s.d3,
        r2,
        fit,
        per_line_mean: first.per_line.clone(),
        per_line_error: first.per_line_error.clone(),
        surface: Some(s),
        warnings,
    })
}

/// The report of `semvis fractal`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FractalSummary {
    /// Rows of the image.
    pub rows: usize,
    /// Columns of the image.
    pub cols: usize,
    /// Box-counting dimension of the binarised image (the article's x3).
    pub d2_box: f64,
    /// Threshold used, grey levels.
    pub threshold: f64,
    /// Whether dark pixels were the foreground.
    pub invert: bool,
    /// Whether only the outline was counted.
    pub outline: bool,
    /// Share of pixels counted.
    pub foreground_fraction: f64,
    /// Box sizes, pixels.
    pub box_sizes: Vec<usize>,
    /// Boxes holding foreground at each size.
    pub box_counts: Vec<usize>,
    /// R^2 of the box-counting fit.
    pub r2: f64,
    /// The box-counting fit (`ln s` against `ln N`).
    pub fit: LogLogFit,
    /// Differential box counting dimension of the grey surface (`None` if the image is too small
    /// or constant for it).
    pub d_dbc: Option<f64>,
    /// Its fit.
    pub fit_dbc: Option<LogLogFit>,
}

/// `semvis fractal` on a grey image.
pub fn summarise_fractal(
    z: &Array2<f32>,
    opt: &BoxOptions,
) -> Result<FractalSummary, FractalError> {
    let b: BoxDimension = box_dimension(z, opt)?;
    let dbc = differential_box_counting(z, None).ok();
    Ok(FractalSummary {
        rows: z.nrows(),
        cols: z.ncols(),
        d2_box: b.dimension,
        threshold: b.threshold.expect("set by box_dimension"),
        invert: opt.invert,
        outline: opt.outline,
        foreground_fraction: b.foreground_fraction,
        box_sizes: b.sizes,
        box_counts: b.counts,
        r2: b.fit.r2,
        fit: b.fit,
        d_dbc: dbc.as_ref().map(|d| d.dimension),
        fit_dbc: dbc.map(|d| d.fit),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A version-1 `.npy` file with a hand-written header and 16 data bytes (~80 bytes in all).
    fn crafted(dict: &str) -> Vec<u8> {
        semvis_image::export::npy_v1_bytes(dict, &[0u8; 16])
    }

    #[test]
    fn huge_declared_shapes_are_refused_before_allocation() {
        // No tempfile dev-dependency here: a per-process directory under the system temp dir.
        let dir = std::env::temp_dir().join(format!("semvis-fractal-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, shape) in [
            ("big.npy", "(100000, 100000)"),
            ("big1d.npy", "(20000000000,)"),
        ] {
            let f = dir.join(name);
            let dict = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}");
            std::fs::write(&f, crafted(&dict)).unwrap();
            let err = read_input(&f).unwrap_err().to_string();
            assert!(
                err.contains(name) && err.contains("the file has 16"),
                "{err}"
            );
        }
        // Two f8 values fit the 16 data bytes: read as a series.
        let f = dir.join("two.npy");
        std::fs::write(
            &f,
            crafted("{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }"),
        )
        .unwrap();
        assert!(matches!(read_input(&f).unwrap(), Input::Series(v) if v == vec![0.0, 0.0]));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn os_error_is_printed_once_in_the_chain() {
        let e = read_input(Path::new("/nonexistent/s.npy")).unwrap_err();
        let mut chain = e.to_string();
        let mut src = std::error::Error::source(&e);
        while let Some(c) = src {
            chain += &format!(": {c}");
            src = c.source();
        }
        assert_eq!(chain.matches("os error").count(), 1, "{chain}");
    }
}
