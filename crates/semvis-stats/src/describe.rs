//! Descriptive statistics of a sample.

use crate::error::{check_finite, StatsError};

/// Basic location and spread of a sample of finite values.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Number of values.
    pub count: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divisor n - 1); 0 for a single value.
    pub standard_deviation: f64,
    /// Smallest value.
    pub min: f64,
    /// Median (mean of the two middle values for an even count).
    pub median: f64,
    /// Largest value.
    pub max: f64,
}

/// Summarises a non-empty sample of finite values; `None` for an empty one.
pub fn describe(values: &[f64]) -> Option<Summary> {
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let ss: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
    let standard_deviation = if n > 1 {
        (ss / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    };
    Some(Summary {
        count: n,
        mean,
        standard_deviation,
        min: sorted[0],
        median,
        max: sorted[n - 1],
    })
}

/// The ten descriptive statistics the article's Table 6 prints, with the definitions that reproduce
/// it from Table 5 (checked by `semvis reproduce`). Moments: m_k = (1/n) sum (x - mean)^k, s the
/// sample standard deviation. Statistics undefined for a sample are `None` (JSON `null`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Descriptive {
    /// Arithmetic mean, in the sample's unit.
    pub mean: f64,
    /// Sample standard deviation s = sqrt(sum (x - mean)^2 / (n - 1)), in the sample's unit.
    pub standard_deviation: f64,
    /// Standard error of the mean, s / sqrt(n), in the sample's unit.
    pub standard_error: f64,
    /// Median (mean of the two middle values for an even count), in the sample's unit.
    pub median: f64,
    /// Geometric mean exp(mean(ln x)); `None` unless every value is > 0.
    pub geometric_mean: Option<f64>,
    /// Harmonic mean n / sum(1/x); `None` unless every value is > 0.
    pub harmonic_mean: Option<f64>,
    /// Kurtosis b2 = m4 / m2^2 (Pearson's, not excess: 3 for a normal sample), dimensionless. The
    /// article prints this one truncated (5.90 for 5.909). `None` for a constant sample.
    pub kurtosis: Option<f64>,
    /// Fisher's G2, the bias-corrected sample excess kurtosis (spreadsheets' KURT):
    /// G2 = (n - 1) / ((n - 2)(n - 3)) * ((n + 1) g2 + 6) with g2 = b2 - 3; dimensionless. `None` for
    /// fewer than four values or a constant sample.
    pub fishers_g2: Option<f64>,
    /// Coefficient of variation s / |mean| (sample s), dimensionless; `None` when the mean is 0.
    pub coefficient_of_variation: Option<f64>,
    /// Coefficient of dispersion: mean absolute deviation from the median over |median|,
    /// (1/n) sum |x - median| / |median|, dimensionless; `None` when the median is 0.
    pub coefficient_of_dispersion: Option<f64>,
}

impl Descriptive {
    /// The statistics' names, as the JSON keys and the rows of `data/table6.csv`, in Table 6's order.
    pub const NAMES: [&'static str; 10] = [
        "mean",
        "standard_deviation",
        "standard_error",
        "median",
        "geometric_mean",
        "harmonic_mean",
        "kurtosis",
        "fishers_g2",
        "coefficient_of_variation",
        "coefficient_of_dispersion",
    ];

    /// The statistic called `name` (one of [`Self::NAMES`]); outer `None` for an unknown name,
    /// inner `None` when the statistic is undefined for this sample.
    pub fn get(&self, name: &str) -> Option<Option<f64>> {
        Some(match name {
            "mean" => Some(self.mean),
            "standard_deviation" => Some(self.standard_deviation),
            "standard_error" => Some(self.standard_error),
            "median" => Some(self.median),
            "geometric_mean" => self.geometric_mean,
            "harmonic_mean" => self.harmonic_mean,
            "kurtosis" => self.kurtosis,
            "fishers_g2" => self.fishers_g2,
            "coefficient_of_variation" => self.coefficient_of_variation,
            "coefficient_of_dispersion" => self.coefficient_of_dispersion,
            _ => return None,
        })
    }
}

/// The ten statistics of a sample of at least two finite values.
pub fn descriptive(values: &[f64]) -> Result<Descriptive, StatsError> {
    check_finite(values)?;
    let n = values.len();
    if n < 2 {
        return Err(StatsError::TooFew {
            statistic: "the descriptive statistics",
            needed: 2,
            got: n,
        });
    }
    let nf = n as f64;
    let mean = values.iter().sum::<f64>() / nf;
    let (mut m2, mut m4) = (0.0, 0.0);
    for v in values {
        let d2 = (v - mean).powi(2);
        m2 += d2;
        m4 += d2 * d2;
    }
    if !(mean.is_finite() && m2.is_finite()) {
        return Err(StatsError::Overflow {
            statistic: "the descriptive statistics",
        });
    }
    let standard_deviation = (m2 / (nf - 1.0)).sqrt();
    m2 /= nf;
    m4 /= nf;
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    };
    let positive = values.iter().all(|&v| v > 0.0);
    let geometric_mean = positive.then(|| (values.iter().map(|v| v.ln()).sum::<f64>() / nf).exp());
    let harmonic_mean = positive.then(|| nf / values.iter().map(|v| 1.0 / v).sum::<f64>());
    // A constant sample has m2 = 0 exactly only if every value equals the first.
    let constant = values.iter().all(|&v| v == values[0]);
    // m4 may overflow where m2 does not: then the kurtosis is reported undefined.
    let kurtosis = (!constant && m2 > 0.0)
        .then(|| m4 / (m2 * m2))
        .filter(|k| k.is_finite());
    let fishers_g2 = kurtosis
        .filter(|_| n >= 4)
        .map(|b2| (nf - 1.0) / ((nf - 2.0) * (nf - 3.0)) * ((nf + 1.0) * (b2 - 3.0) + 6.0));
    let coefficient_of_variation = (mean != 0.0).then(|| standard_deviation / mean.abs());
    let coefficient_of_dispersion = (median != 0.0)
        .then(|| values.iter().map(|v| (v - median).abs()).sum::<f64>() / nf / median.abs());
    Ok(Descriptive {
        mean,
        standard_deviation,
        standard_error: standard_deviation / nf.sqrt(),
        median,
        geometric_mean,
        harmonic_mean,
        kurtosis,
        fishers_g2,
        coefficient_of_variation,
        coefficient_of_dispersion,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_worked_sample() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squares 32, sample variance 32/7.
        let s = describe(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert_eq!(s.count, 8);
        assert_eq!(s.mean, 5.0);
        assert!((s.standard_deviation - (32.0f64 / 7.0).sqrt()).abs() < 1e-15);
        assert_eq!((s.min, s.median, s.max), (2.0, 4.5, 9.0));
        assert_eq!(describe(&[]), None);
        assert_eq!(describe(&[3.0]).unwrap().standard_deviation, 0.0);
    }

    #[test]
    fn ten_statistics_hand_worked() {
        // 1, 2, 3, 4: mean 2.5, median 2.5, sum of squares 5, m2 = 1.25, m4 = (2*5.0625 + 2*0.0625)/4
        // = 2.5625, b2 = 1.64, G2 = 3/2 * (5 * (-1.36) + 6) = -1.2.
        let d = descriptive(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!((d.mean, d.median), (2.5, 2.5));
        assert!((d.standard_deviation - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((d.standard_error - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
        assert!((d.kurtosis.unwrap() - 1.64).abs() < 1e-12);
        assert!((d.fishers_g2.unwrap() + 1.2).abs() < 1e-12);
        assert!((d.geometric_mean.unwrap() - 24f64.powf(0.25)).abs() < 1e-12);
        assert!((d.harmonic_mean.unwrap() - 4.0 / (1.0 + 0.5 + 1.0 / 3.0 + 0.25)).abs() < 1e-12);
        assert!((d.coefficient_of_variation.unwrap() - (5.0f64 / 3.0).sqrt() / 2.5).abs() < 1e-15);
        // |x - 2.5| = 1.5, 0.5, 0.5, 1.5: mean 1, over 2.5.
        assert!((d.coefficient_of_dispersion.unwrap() - 0.4).abs() < 1e-15);
        assert_eq!(d.get("fishers_g2"), Some(d.fishers_g2));
        assert_eq!(d.get("nonsense"), None);
        for name in Descriptive::NAMES {
            assert!(d.get(name).is_some(), "{name}");
        }
    }

    #[test]
    fn undefined_statistics_are_none_or_errors() {
        let d = descriptive(&[0.0, 0.0, 0.0]).unwrap();
        assert_eq!((d.mean, d.standard_deviation), (0.0, 0.0));
        assert_eq!(d.geometric_mean, None);
        assert_eq!(d.kurtosis, None);
        assert_eq!(d.coefficient_of_variation, None);
        assert_eq!(d.coefficient_of_dispersion, None);
        // Three values: kurtosis defined, G2 not.
        let d = descriptive(&[1.0, 2.0, 4.0]).unwrap();
        assert!(d.kurtosis.is_some() && d.fishers_g2.is_none());
        assert!(descriptive(&[1.0, -1.0]).unwrap().harmonic_mean.is_none());
        assert_eq!(descriptive(&[]), Err(StatsError::Empty));
        assert!(matches!(
            descriptive(&[1.0]),
            Err(StatsError::TooFew { .. })
        ));
        assert!(matches!(
            descriptive(&[1e300, -1e300]),
            Err(StatsError::Overflow { .. })
        ));
        assert!(matches!(
            descriptive(&[1.0, f64::INFINITY]),
            Err(StatsError::NonFinite { index: 1, .. })
        ));
    }
}
