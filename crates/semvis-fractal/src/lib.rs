//! Stage 3 of semvis: Hurst exponent and fractal dimensions of series and height fields.
//!
//! * [`hurst`]: H of a 1D series by calibrated rescaled range, DFA-1 and the variogram, reading the
//!   series as a noise or as a path ([`SeriesKind`]; see "Noise or path" there).
//! * [`surface`]: the article's 3D method (x4): rows laid end to end, H, and `D3 = 3 - H`; also the
//!   per-row mean of H, which has no jumps at the row joins but works on short series.
//! * [`boxcount`]: the box-counting dimension of the binarised micrograph (x3) and differential box
//!   counting of the grey surface.
//! * [`texture`](mod@texture): the ISO 25178-2 areal texture parameters (height, hybrid, spatial) after form
//!   removal, and the 2D and radial power spectral density.
//! * [`input`]: reading text series, `.npy` arrays and micrographs; the flat reports of the CLI.
//!
//! Every estimator returns its log-log fit (points, slope, R^2) so a plot can show it, and refuses
//! input it cannot measure (too short, constant, too thin, not finite) with a [`FractalError`].
//!
//! # Example
//! A bright 32 x 32 square in the corner of a dark 64 x 64 image: Otsu's threshold splits the two
//! grey levels, boxes of side `s` cover the square with `(32 / s)^2` boxes, and the dimension is 2.
//! ```
//! use semvis_fractal::ndarray::Array2;
//! use semvis_fractal::{box_dimension, BoxOptions};
//!
//! let z = Array2::from_shape_fn((64, 64), |(y, x)| if y < 32 && x < 32 { 1.0f32 } else { 0.0 });
//! let options = BoxOptions {
//!     sizes: vec![1, 2, 4, 8, 16, 32],
//!     ..BoxOptions::default()
//! };
//! let d = box_dimension(&z, &options)?;
//! assert_eq!(d.threshold, Some(0.0));
//! assert_eq!(d.counts, vec![1024, 256, 64, 16, 4, 1]);
//! assert_eq!(d.foreground_fraction, 0.25);
//! assert!((d.dimension - 2.0).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # How far off the Hurst estimators are
//! Exact fGn (Davies-Harte, [`semvis_image::synth::fractional_gaussian_noise`]) of 2^16 points,
//! seeds 0..10, default options (`examples/hurst_study.rs` prints this table; the test
//! `tests/hurst.rs` asserts calibrated R/S within 0.05 and DFA within 0.03 of H for every seed and
//! for the mean). Each cell: bias (mean estimate - H) / mean absolute error / largest error.
//!
//! | H   | R/S calibrated        | R/S Anis-Lloyd-Peters | R/S raw               | DFA-1                 | variogram of profile  |
//! |-----|-----------------------|-----------------------|-----------------------|-----------------------|-----------------------|
//! | 0.2 | +0.004 / 0.008 / 0.018 | +0.046 / 0.046 / 0.057 | +0.076 / 0.076 / 0.088 | +0.005 / 0.007 / 0.013 | +0.001 / 0.004 / 0.009 |
//! | 0.4 | +0.005 / 0.012 / 0.023 | +0.014 / 0.015 / 0.029 | +0.044 / 0.044 / 0.060 | +0.004 / 0.010 / 0.018 | +0.002 / 0.006 / 0.012 |
//! | 0.5 | +0.006 / 0.014 / 0.023 | +0.002 / 0.011 / 0.020 | +0.032 / 0.032 / 0.047 | +0.004 / 0.011 / 0.019 | +0.002 / 0.007 / 0.013 |
//! | 0.6 | +0.006 / 0.015 / 0.022 | -0.009 / 0.012 / 0.034 | +0.022 / 0.022 / 0.035 | +0.004 / 0.011 / 0.020 | +0.000 / 0.008 / 0.015 |
//! | 0.8 | +0.008 / 0.018 / 0.030 | -0.037 / 0.037 / 0.066 | -0.007 / 0.013 / 0.036 | +0.003 / 0.013 / 0.021 | -0.012 / 0.014 / 0.034 |
//! | 0.9 | +0.009 / 0.021 / 0.039 | -0.065 / 0.065 / 0.094 | -0.034 / 0.034 / 0.063 | +0.003 / 0.013 / 0.024 | -0.033 / 0.033 / 0.056 |
//!
//! The Anis-Lloyd-Peters correction alone reads 0.84 at H = 0.9, like a widely used Python
//! package's R/S (0.83); the calibration against simulated exact fGn (see [`hurst`]) removes that
//! bias. The variogram of the *profile* of a noise (the running sum after removing the mean) reads
//! low at high H because removing the mean removes a random linear trend; on a path itself
//! (`SeriesKind::Path`, no mean removed) it has no such bias. On fBm surfaces cut from one path
//! (128 x 512, H = 0.3 and 0.7) all three estimators with `SeriesKind::Path` recover H within 0.05
//! (`tests/hurst.rs`).
//!
//! # How far off the dimensions are
//! Box counting gives exactly 2 on a filled image and 1 on a straight line, exactly
//! log 8 / log 3 = 1.893 on a Sierpinski carpet of depth 5 with box sizes 3, 9, 27, 81 (1.843 with
//! ImageJ's default sizes, which are not powers of 3), and 1.259 on a rasterised Koch curve of depth
//! 6 (log 4 / log 3 = 1.262) with sizes 3 .. 243. Differential box counting reads low on rough
//! surfaces, as is known of the method: 2.34 on a spectral fBm surface with H = 0.2 (3 - H = 2.8),
//! 2.03 with H = 0.8 (2.2), 1.99 on a tilted plane; use it to compare surfaces, not as `3 - H`.

/// The array crate of the surfaces' type, re-exported so callers name the same version.
pub use ndarray;

pub mod boxcount;
pub mod error;
pub mod fit;
pub mod hurst;
pub mod input;
mod rs_table;
pub mod surface;
pub mod texture;

pub use boxcount::{
    box_dimension, box_dimension_of_mask, differential_box_counting, otsu_threshold, BoxDimension,
    BoxOptions, DbcDimension, IMAGEJ_BOX_SIZES,
};
pub use error::FractalError;
pub use fit::LogLogFit;
pub use hurst::{
    dfa, estimate, increments, profile, rescaled_range, variogram, DfaOptions, HurstEstimate,
    HurstOptions, HurstReport, RsEstimate, RsOptions, SeriesKind, VariogramOptions,
};
pub use input::{read_input, FractalSummary, HurstSummary, Input, InputError};
pub use surface::{surface_hurst, Estimator, Order, SurfaceHurst};
pub use texture::{
    psd, surface_texture, texture, Levelling, Psd, RadialPsd, SurfaceTexture, Texture,
    TextureOptions,
};
