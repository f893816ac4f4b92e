//! The ASTM E562 statistics of a systematic point count over several fields: the mean point
//! fraction, its standard deviation, the 95 % confidence interval `t(0.975, n - 1) s / sqrt(n)`
//! and the relative accuracy `100 CI / mean` (E562's %RA).

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// The E562 summary of the point fractions of one specimen's fields.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct E562Summary {
    /// Fields counted.
    pub fields: usize,
    /// Mean point fraction (0..1).
    pub mean: f64,
    /// Sample standard deviation of the fields' point fractions (`None` for one field).
    pub std_dev: Option<f64>,
    /// Half-width of the 95 % confidence interval of the mean (`None` for one field).
    pub ci95: Option<f64>,
    /// Relative accuracy, percent: `100 ci95 / mean` (`None` for one field or a zero mean).
    pub relative_accuracy_pct: Option<f64>,
}

/// Summarises the point fractions `pp` of the fields of one specimen (at least one).
pub fn e562_summary(pp: &[f64]) -> Option<E562Summary> {
    let n = pp.len();
    if n == 0 {
        return None;
    }
    let mean = pp.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Some(E562Summary {
            fields: 1,
            mean,
            std_dev: None,
            ci95: None,
            relative_accuracy_pct: None,
        });
    }
    let s = (pp.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .expect("n - 1 >= 1 degrees of freedom")
        .inverse_cdf(0.975);
    let ci = t * s / (n as f64).sqrt();
    Some(E562Summary {
        fields: n,
        mean,
        std_dev: Some(s),
        ci95: Some(ci),
        relative_accuracy_pct: (mean > 0.0).then(|| 100.0 * ci / mean),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_confidence_interval_follows_the_formula() {
        // Five fields: mean 0.2, deviations -0.02, 0, 0.02, -0.01, 0.01: s^2 = 0.001 / 4.
        let pp = [0.18, 0.20, 0.22, 0.19, 0.21];
        let r = e562_summary(&pp).unwrap();
        assert!((r.mean - 0.2).abs() < 1e-15);
        let s = (0.001f64 / 4.0).sqrt();
        assert!((r.std_dev.unwrap() - s).abs() < 1e-15);
        // t(0.975, 4) = 2.776445 (tables).
        let ci = r.ci95.unwrap();
        assert!((ci - 2.776445 * s / 5f64.sqrt()).abs() < 1e-6, "{ci}");
        assert!((r.relative_accuracy_pct.unwrap() - 100.0 * ci / 0.2).abs() < 1e-9);
        // Two fields: t(0.975, 1) = 12.7062.
        let r = e562_summary(&[0.1, 0.3]).unwrap();
        let s = 0.02f64.sqrt();
        assert!((r.ci95.unwrap() - 12.7062 * s / 2f64.sqrt()).abs() < 1e-3);
        let one = e562_summary(&[0.25]).unwrap();
        assert_eq!((one.mean, one.ci95), (0.25, None));
        assert_eq!(e562_summary(&[]), None);
    }
}
