//! Errors of the statistics: inputs on which a statistic is undefined.

/// Why a statistic could not be computed from its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// The sample (or a paired sample) has no values.
    #[error("empty sample")]
    Empty,
    /// A statistic needs more values than it was given.
    #[error("{statistic} needs at least {needed} values, got {got}")]
    TooFew {
        statistic: &'static str,
        needed: usize,
        got: usize,
    },
    /// Paired samples differ in length.
    #[error("paired samples differ in length: {x} and {y} values")]
    LengthMismatch { x: usize, y: usize },
    /// A value is NaN or infinite.
    #[error("value {index} ({value}) is not finite")]
    NonFinite { index: usize, value: f64 },
    /// A measured value is zero, so a relative error is undefined.
    #[error("measured value {index} is zero: the relative error is undefined")]
    ZeroMeasured { index: usize },
    /// Intermediate sums overflowed f64 (values near 1e154 or beyond); rescale the data.
    #[error("{statistic} overflowed f64: the values are too large (rescale them)")]
    Overflow { statistic: &'static str },
    /// A sample is constant, so a correlation coefficient is undefined (0/0).
    #[error("sample {which} is constant: its correlation with anything is undefined")]
    Constant { which: &'static str },
}

/// Checks that a sample is non-empty and finite.
pub(crate) fn check_finite(values: &[f64]) -> Result<(), StatsError> {
    if values.is_empty() {
        return Err(StatsError::Empty);
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StatsError::NonFinite {
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Checks that two paired samples are non-empty, finite and of one length.
pub(crate) fn check_pairs(x: &[f64], y: &[f64]) -> Result<(), StatsError> {
    if x.len() != y.len() {
        return Err(StatsError::LengthMismatch {
            x: x.len(),
            y: y.len(),
        });
    }
    check_finite(x)?;
    check_finite(y)
}
