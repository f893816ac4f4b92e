//! The article's "precision" of a model's predictions.
//!
//! The article (Babič et al. 2018, section 3) computes precision "by calculating average of absolute
//! difference between measured and predicted data divided by measured data". Read as one minus the
//! mean relative absolute error, in percent,
//!
//! precision = 100 * (1 - (1/n) * sum_i |m_i - p_i| / |m_i|),
//!
//! it reproduces all four printed values from Table 4: MR 80.87 %, NN 90.57 % (ours 90.564: Table 4
//! prints predictions rounded to two decimals), GP 85.57 % and hybrid 62.98 %. The alternatives
//! (total absolute error over total measured, or dividing by the prediction) do not.

use crate::error::{check_pairs, StatsError};

/// The article's precision of `predicted` against `measured`, in percent (100 = perfect; it is
/// negative when the mean relative error exceeds 100 %). Errors on empty, unequal-length or
/// non-finite input and on a zero measured value.
pub fn article_precision(measured: &[f64], predicted: &[f64]) -> Result<f64, StatsError> {
    check_pairs(measured, predicted)?;
    if let Some(index) = measured.iter().position(|&m| m == 0.0) {
        return Err(StatsError::ZeroMeasured { index });
    }
    let mean_relative_error = measured
        .iter()
        .zip(predicted)
        .map(|(m, p)| (m - p).abs() / m.abs())
        .sum::<f64>()
        / measured.len() as f64;
    Ok(100.0 * (1.0 - mean_relative_error))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_worked_precision() {
        // Relative errors 0.1, 0.5 and 0: mean 0.2, precision 80 %.
        let p = article_precision(&[10.0, 2.0, 5.0], &[11.0, 1.0, 5.0]).unwrap();
        assert!((p - 80.0).abs() < 1e-12, "{p}");
        assert_eq!(article_precision(&[3.0, 4.0], &[3.0, 4.0]).unwrap(), 100.0);
        // Negative measured values use their magnitude: |(-2) - (-3)| / 2 = 0.5.
        assert!((article_precision(&[-2.0], &[-3.0]).unwrap() - 50.0).abs() < 1e-12);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(article_precision(&[], &[]), Err(StatsError::Empty));
        assert_eq!(
            article_precision(&[1.0], &[1.0, 2.0]),
            Err(StatsError::LengthMismatch { x: 1, y: 2 })
        );
        assert_eq!(
            article_precision(&[1.0, 0.0], &[1.0, 2.0]),
            Err(StatsError::ZeroMeasured { index: 1 })
        );
        assert!(matches!(
            article_precision(&[1.0], &[f64::NAN]),
            Err(StatsError::NonFinite { index: 0, .. })
        ));
    }
}
