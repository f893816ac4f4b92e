//! Errors of the fractal stage.

/// Why a Hurst exponent or a fractal dimension cannot be estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FractalError {
    /// The series is shorter than the estimator's smallest usable set of scales.
    #[error("series of {len} values is too short for {method}: it needs at least {min} values")]
    TooShort {
        /// Estimator that refused.
        method: &'static str,
        /// Length given.
        len: usize,
        /// Smallest length that works with the chosen scales.
        min: usize,
    },
    /// Every value is the same: there is no fluctuation to measure.
    #[error("{what} is constant (every value {value}); it has no roughness to measure")]
    Constant {
        /// What was constant ("series", "image", ...).
        what: &'static str,
        /// The constant value.
        value: f64,
    },
    /// A value is NaN or infinite.
    #[error("value {index} of the input is not finite ({value})")]
    NonFinite {
        /// Position of the first bad value (row-major for images).
        index: usize,
        /// The value.
        value: f64,
    },
    /// The image is too thin for the method (for example one pixel wide).
    #[error("image of {rows} x {cols} pixels is too small for {method}: {need}")]
    TooSmall {
        /// Rows of the image.
        rows: usize,
        /// Columns of the image.
        cols: usize,
        /// Estimator that refused.
        method: &'static str,
        /// What is needed.
        need: String,
    },
    /// A binarised image has no foreground pixel.
    #[error("the binarised image has no foreground pixel ({detail}); invert the image (dark pixels as foreground) or choose another threshold")]
    EmptyForeground {
        /// How the image was binarised.
        detail: String,
    },
    /// An option value makes no sense.
    #[error("invalid option: {0}")]
    InvalidOption(String),
}
