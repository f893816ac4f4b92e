//! Stage 3 of semvis: Hurst exponent and fractal dimensions of series and height fields.
//!
//! * [`hurst`]: H of a 1D series by calibrated rescaled range, DFA-1 and the variogram, reading the
//!   series as a noise or as a path ([`SeriesKind`]).
//! * [`surface`]: the article's 3D method (x4): rows laid end to end, H, and `D3 = 3 - H`; also the
//!   per-row mean of H.
//! * [`boxcount`]: the box-counting dimension of the binarised micrograph (x3) and differential box
//!   counting of the grey surface.
//!
//! Every estimator returns its log-log fit (points, slope, R^2) so a plot can show it, and refuses
//! input it cannot measure (too short, constant, too thin, not finite) with a [`FractalError`].

/// The array crate of the surfaces' type, re-exported so callers name the same version.
pub use ndarray;

pub mod boxcount;
pub mod error;
pub mod fit;
pub mod hurst;
pub mod input;
mod rs_table;
pub mod surface;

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
