//! The applicability domain of a trained model: where its training features lie, so that a
//! prediction for a row outside them is flagged as an extrapolation.
//!
//! Two checks per row: each feature inside its training range `[min, max]`, and the row's leverage
//! `h = x0' (X'X)^-1 x0` against the training rows (with an intercept column) at most `3p/n`, `p`
//! the number of regression parameters (features + 1) and `n` the training rows: the usual
//! warning limit for a new observation far from the training data in the features' joint
//! distribution, even when each feature alone is in range.

use crate::data::{column_bounds, MinMax};
use serde::{Deserialize, Serialize};

/// The training features' ranges and what the leverage needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// Feature names, in column order.
    pub features: Vec<String>,
    /// Smallest training value of each feature (raw units).
    pub min: Vec<f64>,
    /// Largest training value of each feature (raw units).
    pub max: Vec<f64>,
    /// Training rows.
    pub rows: usize,
    /// Scaling of the features to [0, 1] before the leverage (for a well-conditioned X'X).
    pub scaler: MinMax,
    /// `(X'X)^-1` of the scaled training rows with a leading intercept column; `None` when X'X is
    /// singular (fewer rows than parameters, or collinear features).
    pub xtx_inverse: Option<Vec<Vec<f64>>>,
}

/// A feature of a row outside its training range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outside {
    /// The feature.
    pub feature: String,
    /// Its value in the row (raw units).
    pub value: f64,
    /// Training minimum.
    pub min: f64,
    /// Training maximum.
    pub max: f64,
}

/// The domain check of one row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DomainCheck {
    /// Every feature in range and the leverage at most its limit.
    pub in_domain: bool,
    /// The features outside their training range.
    pub outside: Vec<Outside>,
    /// The row's leverage (`None` when X'X of the training rows is singular).
    pub leverage: Option<f64>,
    /// The leverage limit `3p/n`.
    pub leverage_limit: f64,
}

impl DomainCheck {
    /// What is outside, in words (empty when in domain): `x5=0.03 not in [0.19, 0.29]` per feature
    /// and `leverage 1.2 > 0.82`.
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = self
            .outside
            .iter()
            .map(|o| format!("{}={} not in [{}, {}]", o.feature, o.value, o.min, o.max))
            .collect();
        if let Some(h) = self.leverage {
            if h > self.leverage_limit {
                parts.push(format!("leverage {h:.4} > {:.4}", self.leverage_limit));
            }
        }
        parts.join("; ")
    }
}

impl Domain {
    /// The domain of training rows `x` (raw units) with feature names `features`.
    pub fn fit(features: &[String], x: &[Vec<f64>]) -> Domain {
        let width = features.len();
        let (mut min, mut max) = column_bounds(x);
        // No rows: nothing is in range.
        min.resize(width, f64::INFINITY);
        max.resize(width, f64::NEG_INFINITY);
        let scaler = MinMax::fit(x);
        let p = width + 1;
        let mut xtx = vec![vec![0.0; p]; p];
        for row in x {
            let z = design_row(&scaler, row);
            for a in 0..p {
                for b in 0..p {
                    xtx[a][b] += z[a] * z[b];
                }
            }
        }
        Domain {
            features: features.to_vec(),
            min,
            max,
            rows: x.len(),
            scaler,
            xtx_inverse: invert(xtx),
        }
    }

    /// The leverage limit `3p/n` (p = features + 1, n = training rows).
    pub fn leverage_limit(&self) -> f64 {
        3.0 * (self.features.len() + 1) as f64 / self.rows.max(1) as f64
    }

    /// The leverage of a row of raw features.
    pub fn leverage(&self, row: &[f64]) -> Option<f64> {
        let inv = self.xtx_inverse.as_ref()?;
        let z = design_row(&self.scaler, row);
        let mut h = 0.0;
        for a in 0..z.len() {
            for b in 0..z.len() {
                h += z[a] * inv[a][b] * z[b];
            }
        }
        Some(h)
    }

    /// Checks one row of raw features (one value per feature, in order).
    pub fn check(&self, row: &[f64]) -> DomainCheck {
        let outside: Vec<Outside> = self
            .features
            .iter()
            .enumerate()
            .filter(|&(j, _)| !(row[j] >= self.min[j] && row[j] <= self.max[j]))
            .map(|(j, f)| Outside {
                feature: f.clone(),
                value: row[j],
                min: self.min[j],
                max: self.max[j],
            })
            .collect();
        let leverage = self.leverage(row);
        let limit = self.leverage_limit();
        DomainCheck {
            in_domain: outside.is_empty() && leverage.is_none_or(|h| h <= limit),
            outside,
            leverage,
            leverage_limit: limit,
        }
    }
}

fn design_row(scaler: &MinMax, row: &[f64]) -> Vec<f64> {
    std::iter::once(1.0).chain(scaler.scale(row)).collect()
}

/// Gauss-Jordan inverse with partial pivoting; `None` when a pivot is negligible.
fn invert(mut a: Vec<Vec<f64>>) -> Option<Vec<Vec<f64>>> {
    let n = a.len();
    let scale = a
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let mut inv: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(c, p);
        inv.swap(c, p);
        let d = a[c][c];
        for j in 0..n {
            a[c][j] /= d;
            inv[c][j] /= d;
        }
        for i in 0..n {
            if i != c {
                let f = a[i][c];
                if f != 0.0 {
                    for j in 0..n {
                        a[i][j] -= f * a[c][j];
                        inv[i][j] -= f * inv[c][j];
                    }
                }
            }
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leverage_of_one_feature_is_the_textbook_hat_value() {
        // Simple regression: h(x0) = 1/n + (x0 - mean)^2 / sum (x_i - mean)^2.
        let xs = [1.0, 2.0, 4.0, 7.0, 11.0];
        let x: Vec<Vec<f64>> = xs.iter().map(|&v| vec![v]).collect();
        let d = Domain::fit(&["a".to_string()], &x);
        let mean = xs.iter().sum::<f64>() / 5.0;
        let sxx: f64 = xs.iter().map(|v| (v - mean).powi(2)).sum();
        for x0 in [1.0, 5.0, 11.0, 20.0, -3.0] {
            let expected = 0.2 + (x0 - mean).powi(2) / sxx;
            let h = d.leverage(&[x0]).unwrap();
            assert!((h - expected).abs() < 1e-12, "{x0}: {h} vs {expected}");
        }
        // The hat values of the training rows sum to p = 2.
        let sum: f64 = xs.iter().map(|&v| d.leverage(&[v]).unwrap()).sum();
        assert!((sum - 2.0).abs() < 1e-12);
        assert_eq!(d.leverage_limit(), 3.0 * 2.0 / 5.0);
    }

    #[test]
    fn rows_outside_the_ranges_are_flagged_and_inside_rows_are_not() {
        let x: Vec<Vec<f64>> = (0..10)
            .map(|i| vec![i as f64, ((i * 3) % 7) as f64 + 0.5 * i as f64])
            .collect();
        let names = vec!["a".to_string(), "b".to_string()];
        let d = Domain::fit(&names, &x);
        for row in &x {
            let c = d.check(row);
            assert!(c.outside.is_empty(), "{c:?}");
        }
        let inside = d.check(&[4.5, 4.0]);
        assert!(inside.in_domain, "{inside:?}");
        assert_eq!(inside.describe(), "");
        let out = d.check(&[12.0, 4.0]);
        assert!(!out.in_domain);
        assert_eq!(out.outside.len(), 1);
        assert_eq!(out.outside[0].feature, "a");
        assert_eq!((out.outside[0].min, out.outside[0].max), (0.0, 9.0));
        assert!(
            out.describe().starts_with("a=12 not in [0, 9]"),
            "{}",
            out.describe()
        );
        // NaN is never in range.
        assert!(!d.check(&[f64::NAN, 4.0]).in_domain);
    }

    #[test]
    fn in_range_but_far_from_the_training_rows_has_high_leverage() {
        // Training rows on the diagonal a = b (with a little spread): the corner (9, 0.5) is inside
        // both ranges but far from every row jointly.
        let x: Vec<Vec<f64>> = (0..10)
            .map(|i| vec![i as f64, i as f64 + if i % 2 == 0 { 0.3 } else { -0.3 }])
            .collect();
        let d = Domain::fit(&["a".to_string(), "b".to_string()], &x);
        let corner = d.check(&[9.0, 0.5]);
        assert!(corner.outside.is_empty());
        assert!(!corner.in_domain, "{corner:?}");
        assert!(
            corner.describe().starts_with("leverage "),
            "{}",
            corner.describe()
        );
        assert!(d.check(&[4.5, 4.5]).in_domain);
    }

    #[test]
    fn singular_training_features_give_no_leverage() {
        let x = vec![vec![1.0, 2.0], vec![2.0, 4.0], vec![3.0, 6.0]];
        let d = Domain::fit(&["a".to_string(), "b".to_string()], &x);
        assert!(d.xtx_inverse.is_none());
        assert!(d.check(&[2.0, 4.0]).in_domain);
    }
}
