//! 2D complexity (x3): box-counting dimension of the binarised micrograph, and differential box
//! counting (Sarkar and Chaudhuri 1994) of the grey-level surface.
//!
//! # Binarisation
//! Pixels brighter than the threshold are the foreground (`invert` swaps the two classes). The
//! default threshold is Otsu's: the grey levels are put in 256 equal bins between the image's minimum
//! and maximum, the split of the histogram that maximises the between-class variance is chosen (the
//! first one on ties), and the threshold is the largest grey level of the dark class, so the
//! foreground is exactly the bright class. A constant image has no Otsu threshold (an error); with an
//! explicit threshold it is all foreground or all background.
//!
//! # Box counting
//! For each box size `s` (pixels) the image is covered by a grid of `s x s` boxes from the top-left
//! corner, the last row and column of boxes being partial where `s` does not divide the image (as
//! ImageJ's Fractal Box Count does); `N(s)` is the number of boxes holding at least one foreground
//! pixel, and the dimension is minus the slope of `ln N` on `ln s`. Sizes larger than the image's
//! shorter side are dropped. The default sizes are ImageJ's, [`IMAGEJ_BOX_SIZES`]; they are not
//! powers of a common base, and on self-similar sets whose natural ratio is another number they read
//! low even when every box is counted right: a Sierpinski carpet of depth 5 (log 8 / log 3 = 1.893)
//! reads about 1.84 with them, and exactly 1.893 with `3, 9, 27, 81`.
//!
//! # Outline
//! With `outline`, only the foreground pixels that have a background pixel among their 4 neighbours
//! inside the image are counted (the image border is not an edge).
//!
//! # Differential box counting
//! The image's `M x M'` grid (M the shorter side) is cut into full `s x s` cells; heights are shifted
//! to start at 0 and boxes of height `h = s G / M` are stacked on each cell (`G` the height range);
//! a cell whose heights run from `a` to `b` needs `floor(b/h) - floor(a/h) + 1` boxes. `N(s)` is the
//! sum over the cells and the dimension is minus the slope of `ln N` on `ln s`; sizes `s` are the
//! powers of two from 2 to `M/4` by default. For a surface with Hurst exponent H it estimates
//! `3 - H` (with the known downward bias of the method on rough surfaces).

use crate::error::FractalError;
use crate::fit::LogLogFit;
use ndarray::Array2;
use rayon::prelude::*;
use serde::Serialize;

/// Box sizes of ImageJ's Fractal Box Count, pixels.
pub const IMAGEJ_BOX_SIZES: [usize; 9] = [2, 3, 4, 6, 8, 12, 16, 32, 64];

/// Options of [`box_dimension`].
#[derive(Debug, Clone, PartialEq)]
pub struct BoxOptions {
    /// Grey level above which a pixel is foreground; `None`: Otsu's threshold.
    pub threshold: Option<f64>,
    /// Dark pixels are the foreground instead.
    pub invert: bool,
    /// Count only the outline of the foreground.
    pub outline: bool,
    /// Box sizes, pixels (at least 2 distinct sizes no larger than the image's shorter side).
    pub sizes: Vec<usize>,
}

impl Default for BoxOptions {
    fn default() -> Self {
        BoxOptions {
            threshold: None,
            invert: false,
            outline: false,
            sizes: IMAGEJ_BOX_SIZES.to_vec(),
        }
    }
}

/// Box-counting result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoxDimension {
    /// Box-counting dimension (dimensionless), minus the slope of the fit.
    pub dimension: f64,
    /// Threshold used, grey levels (`None` when a mask was given directly).
    pub threshold: Option<f64>,
    /// Share of the image's pixels that were counted (foreground or outline), in [0, 1].
    pub foreground_fraction: f64,
    /// Box sizes used, pixels.
    pub sizes: Vec<usize>,
    /// Boxes holding foreground at each size.
    pub counts: Vec<usize>,
    /// The fit of `ln N` on `ln s`; its `r2` is the fit's R^2.
    pub fit: LogLogFit,
}

fn check_image(z: &Array2<f32>, method: &'static str) -> Result<(), FractalError> {
    let (rows, cols) = z.dim();
    if rows < 2 || cols < 2 {
        return Err(FractalError::TooSmall {
            rows,
            cols,
            method,
            need: "at least 2 rows and 2 columns".into(),
        });
    }
    if let Some((index, &v)) = z.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(FractalError::NonFinite {
            index,
            value: v as f64,
        });
    }
    Ok(())
}

/// Otsu's threshold of a grey image (see the module docs): the largest grey level of the dark class.
/// Errors for a constant image.
pub fn otsu_threshold(z: &Array2<f32>) -> Result<f64, FractalError> {
    use semvis_image::threshold::{otsu, ThresholdError};
    otsu(z).map_err(|e| match e {
        ThresholdError::Constant { value } => FractalError::Constant {
            what: "image",
            value,
        },
        ThresholdError::NonFinite => {
            let (index, &value) = z
                .iter()
                .enumerate()
                .find(|(_, v)| !v.is_finite())
                .expect("a non-finite value exists");
            FractalError::NonFinite {
                index,
                value: value as f64,
            }
        }
        other => FractalError::InvalidOption(other.to_string()),
    })
}

/// Foreground mask: `z > threshold` (or `<=` with `invert`).
pub fn binarize(z: &Array2<f32>, threshold: f64, invert: bool) -> Array2<bool> {
    z.mapv(|v| (v as f64 > threshold) != invert)
}

/// Foreground pixels with a background 4-neighbour inside the image.
pub fn outline(mask: &Array2<bool>) -> Array2<bool> {
    let (rows, cols) = mask.dim();
    Array2::from_shape_fn((rows, cols), |(y, x)| {
        mask[[y, x]]
            && ((y > 0 && !mask[[y - 1, x]])
                || (y + 1 < rows && !mask[[y + 1, x]])
                || (x > 0 && !mask[[y, x - 1]])
                || (x + 1 < cols && !mask[[y, x + 1]]))
    })
}

/// Number of `s x s` boxes (grid from the top-left, partial boxes at the edges) holding at least one
/// `true` pixel.
pub fn count_boxes(mask: &Array2<bool>, s: usize) -> usize {
    let (rows, cols) = mask.dim();
    let bc = cols.div_ceil(s);
    (0..rows.div_ceil(s))
        .into_par_iter()
        .map(|by| {
            let mut hit = vec![false; bc];
            for y in by * s..((by + 1) * s).min(rows) {
                for (x, &m) in mask.row(y).iter().enumerate() {
                    if m {
                        hit[x / s] = true;
                    }
                }
            }
            hit.iter().filter(|&&h| h).count()
        })
        .sum()
}

fn usable_sizes(sizes: &[usize], limit: usize, method: &str) -> Result<Vec<usize>, FractalError> {
    let mut s: Vec<usize> = sizes.iter().copied().filter(|&s| s >= 1).collect();
    s.sort_unstable();
    s.dedup();
    s.retain(|&v| v <= limit);
    if s.len() < 2 {
        return Err(FractalError::InvalidOption(format!(
            "{method} needs at least 2 distinct box sizes between 1 and {limit} pixels (got {sizes:?})"
        )));
    }
    Ok(s)
}

/// Box-counting dimension of a mask (see the module docs).
pub fn box_dimension_of_mask(
    mask: &Array2<bool>,
    sizes: &[usize],
) -> Result<BoxDimension, FractalError> {
    let (rows, cols) = mask.dim();
    if rows < 2 || cols < 2 {
        return Err(FractalError::TooSmall {
            rows,
            cols,
            method: "box counting",
            need: "at least 2 rows and 2 columns".into(),
        });
    }
    let on = mask.iter().filter(|&&m| m).count();
    if on == 0 {
        return Err(FractalError::EmptyForeground {
            detail: "the mask is all false".into(),
        });
    }
    let sizes = usable_sizes(sizes, rows.min(cols), "box counting")?;
    let counts: Vec<usize> = sizes.par_iter().map(|&s| count_boxes(mask, s)).collect();
    let fit = LogLogFit::new(
        sizes.iter().map(|&s| (s as f64).ln()).collect(),
        counts.iter().map(|&c| (c as f64).ln()).collect(),
    )
    .expect("2 distinct sizes");
    Ok(BoxDimension {
        // `+ 0.0` turns the -0.0 of a flat fit (one box at every size) into 0.0.
        dimension: -fit.slope + 0.0,
        threshold: None,
        foreground_fraction: on as f64 / mask.len() as f64,
        sizes,
        counts,
        fit,
    })
}

/// Box-counting dimension of a grey image binarised as `opt` says (see the module docs). Errors for
/// images with fewer than 2 rows or columns, non-finite values, a constant image without an explicit
/// threshold, an empty foreground and unusable box sizes.
pub fn box_dimension(z: &Array2<f32>, opt: &BoxOptions) -> Result<BoxDimension, FractalError> {
    check_image(z, "box counting")?;
    let threshold = match opt.threshold {
        Some(t) if t.is_finite() => t,
        Some(t) => return Err(FractalError::InvalidOption(format!("threshold {t}"))),
        None => otsu_threshold(z)?,
    };
    let mut mask = binarize(z, threshold, opt.invert);
    if opt.outline {
        mask = outline(&mask);
    }
    let mut r = box_dimension_of_mask(&mask, &opt.sizes).map_err(|e| match e {
        FractalError::EmptyForeground { .. } => FractalError::EmptyForeground {
            detail: format!(
                "threshold {threshold}, {}{}",
                if opt.invert {
                    "dark pixels"
                } else {
                    "bright pixels"
                },
                if opt.outline { ", outline" } else { "" }
            ),
        },
        e => e,
    })?;
    r.threshold = Some(threshold);
    Ok(r)
}

/// Differential box counting result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DbcDimension {
    /// Surface dimension (dimensionless, between 2 and 3 for a surface), minus the slope of the fit.
    pub dimension: f64,
    /// Cell sizes used, pixels.
    pub sizes: Vec<usize>,
    /// Box counts `N(s)`.
    pub counts: Vec<f64>,
    /// The fit of `ln N` on `ln s`.
    pub fit: LogLogFit,
}

/// Total box count of differential box counting at cell size `s` (see the module docs); `lo` and
/// `range` are the image's minimum and height range, `m` the shorter side.
fn dbc_count(z: &Array2<f32>, s: usize, lo: f64, range: f64, m: usize) -> f64 {
    let (rows, cols) = z.dim();
    let h = range * s as f64 / m as f64;
    (0..rows / s)
        .into_par_iter()
        .map(|by| {
            let mut total = 0.0;
            for bx in 0..cols / s {
                let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
                for y in by * s..(by + 1) * s {
                    for x in bx * s..(bx + 1) * s {
                        let v = z[[y, x]] as f64 - lo;
                        a = a.min(v);
                        b = b.max(v);
                    }
                }
                total += (b / h).floor() - (a / h).floor() + 1.0;
            }
            total
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum() // in row order, so the result does not depend on the threads
}

/// Differential box counting (Sarkar-Chaudhuri) of a grey surface, cell sizes `sizes` in pixels
/// (`None`: powers of two from 2 to a quarter of the shorter side). Errors for images with fewer
/// than 2 rows or columns, non-finite or constant images and unusable sizes.
pub fn differential_box_counting(
    z: &Array2<f32>,
    sizes: Option<&[usize]>,
) -> Result<DbcDimension, FractalError> {
    check_image(z, "differential box counting")?;
    let (lo, hi) = z
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v as f64), b.max(v as f64))
        });
    if lo >= hi {
        return Err(FractalError::Constant {
            what: "image",
            value: lo,
        });
    }
    let m = z.nrows().min(z.ncols());
    let default: Vec<usize> = (1..usize::BITS)
        .map(|k| 1usize << k)
        .take_while(|&s| s <= m / 4)
        .collect();
    let sizes = usable_sizes(
        sizes.unwrap_or(&default),
        (m / 2).max(1),
        "differential box counting",
    )?;
    if sizes[0] < 2 {
        return Err(FractalError::InvalidOption(
            "differential box counting needs cell sizes of at least 2 pixels".into(),
        ));
    }
    let counts: Vec<f64> = sizes
        .iter()
        .map(|&s| dbc_count(z, s, lo, hi - lo, m))
        .collect();
    let fit = LogLogFit::new(
        sizes.iter().map(|&s| (s as f64).ln()).collect(),
        counts.iter().map(|c| c.ln()).collect(),
    )
    .expect("2 distinct sizes");
    Ok(DbcDimension {
        // `+ 0.0` turns the -0.0 of a flat fit (one box at every size) into 0.0.
        dimension: -fit.slope + 0.0,
        sizes,
        counts,
        fit,
    })
}
