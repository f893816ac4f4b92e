//! Multiple regression: ordinary least squares with intercept (through linfa-linear), with the
//! classical standard errors, t statistics and two-sided p-values of the coefficients.

use crate::data::{Dataset, ModelError};
use linfa::prelude::*;
use linfa_linear::LinearRegression;
use ndarray::{Array1, Array2};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// A fitted multiple regression `y = intercept + sum_j coefficients[j] * x_j` (raw units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mr {
    /// Feature names, in the order of `coefficients`.
    pub features: Vec<String>,
    /// Intercept (target units).
    pub intercept: f64,
    /// Slope of each feature (target units per feature unit).
    pub coefficients: Vec<f64>,
    /// Standard errors: intercept first, then one per feature (same units as the estimates).
    /// NaN-free: `None` when the residual degrees of freedom are zero.
    pub std_errors: Option<Vec<f64>>,
    /// Two-sided p-values of t tests that each estimate is zero, intercept first.
    pub p_values: Option<Vec<f64>>,
    /// Coefficient of determination on the training data.
    pub r_squared: f64,
    /// R^2 adjusted for the number of features, `1 - (1 - R^2)(n - 1)/(n - p - 1)`.
    pub adj_r_squared: Option<f64>,
}

/// The article's equation (2), in the order x1..x6 of Table 3: intercept, then slopes.
pub const ARTICLE_EQ2: [f64; 7] = [
    -99.0509, -0.0178, -3.25717, 46.65489, 38.06208, -63.3748, 0.165097,
];

/// Evaluates the article's equation (2) on one row of Table 3's x1..x6 (carbide content, %).
pub fn article_eq2(row: &[f64]) -> f64 {
    ARTICLE_EQ2[0]
        + ARTICLE_EQ2[1..]
            .iter()
            .zip(row)
            .map(|(b, x)| b * x)
            .sum::<f64>()
}

impl Mr {
    /// Fits ordinary least squares with intercept; needs more rows than features.
    pub fn fit(data: &Dataset) -> Result<Mr, ModelError> {
        let n = data.len();
        let p = data.features.len();
        if n < p + 1 {
            return Err(ModelError::Data(format!(
                "multiple regression needs at least {} rows for {p} features, got {n}",
                p + 1
            )));
        }
        let x = Array2::from_shape_fn((n, p), |(r, j)| data.x[r][j]);
        let y = Array1::from(data.y.clone());
        let fitted = LinearRegression::new()
            .fit(&linfa::Dataset::new(x, y))
            .map_err(|e| {
                ModelError::Numerical(format!(
                    "least squares on {}: {e} (a column is constant or a linear combination of others)",
                    data.features.join(", ")
                ))
            })?;
        let intercept = fitted.intercept();
        let coefficients = fitted.params().to_vec();
        let predict = |row: &[f64]| {
            intercept
                + coefficients
                    .iter()
                    .zip(row)
                    .map(|(b, v)| b * v)
                    .sum::<f64>()
        };
        let mean = data.y.iter().sum::<f64>() / n as f64;
        let sse: f64 = data
            .x
            .iter()
            .zip(&data.y)
            .map(|(r, y)| (y - predict(r)).powi(2))
            .sum();
        let sst: f64 = data.y.iter().map(|y| (y - mean).powi(2)).sum();
        let r_squared = if sst > 0.0 { 1.0 - sse / sst } else { 1.0 };
        let dof = n - p - 1;
        let (std_errors, p_values, adj_r_squared) = if dof == 0 {
            (None, None, None)
        } else {
            let sigma2 = sse / dof as f64;
            // (X'X)^-1 of the design matrix with a leading column of ones.
            let design: Vec<Vec<f64>> = data
                .x
                .iter()
                .map(|r| std::iter::once(1.0).chain(r.iter().copied()).collect())
                .collect();
            let xtx = gram(&design);
            let inv = invert(&xtx).ok_or_else(|| {
                ModelError::Numerical(format!(
                    "the features {} are collinear (X'X is singular): one is a linear \
                     combination of the others",
                    data.features.join(", ")
                ))
            })?;
            let se: Vec<f64> = (0..=p)
                .map(|k| (sigma2 * inv[k][k]).max(0.0).sqrt())
                .collect();
            let t = StudentsT::new(0.0, 1.0, dof as f64)
                .map_err(|e| ModelError::Numerical(format!("Student t: {e}")))?;
            let estimates: Vec<f64> = std::iter::once(intercept)
                .chain(coefficients.iter().copied())
                .collect();
            let pv = estimates
                .iter()
                .zip(&se)
                .map(|(b, s)| {
                    if *s > 0.0 {
                        2.0 * (1.0 - t.cdf((b / s).abs()))
                    } else {
                        0.0
                    }
                })
                .collect();
            let adj = 1.0 - (1.0 - r_squared) * (n - 1) as f64 / dof as f64;
            (Some(se), Some(pv), Some(adj))
        };
        Ok(Mr {
            features: data.features.clone(),
            intercept,
            coefficients,
            std_errors,
            p_values,
            r_squared,
            adj_r_squared,
        })
    }

    /// Predicts one row of raw features (target units).
    pub fn predict_row(&self, row: &[f64]) -> f64 {
        self.intercept
            + self
                .coefficients
                .iter()
                .zip(row)
                .map(|(b, v)| b * v)
                .sum::<f64>()
    }

    /// The fitted equation, written like the article's equation (2).
    pub fn formula(&self) -> String {
        let mut s = format!("Y = {:.6}", self.intercept);
        for (b, name) in self.coefficients.iter().zip(&self.features) {
            let sign = if *b < 0.0 { '-' } else { '+' };
            s.push_str(&format!(" {sign} {:.6} × {name}", b.abs()));
        }
        s
    }
}

/// X'X of a design matrix given as rows.
fn gram(rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let k = rows.first().map_or(0, Vec::len);
    let mut g = vec![vec![0.0; k]; k];
    for r in rows {
        for i in 0..k {
            for j in 0..k {
                g[i][j] += r[i] * r[j];
            }
        }
    }
    g
}

/// Inverse of a symmetric positive-definite matrix by Gauss-Jordan with partial pivoting, after
/// scaling rows and columns by the diagonal so that raw units (x1 ~ 1e3, x5 ~ 0.2) do not matter.
#[allow(clippy::needless_range_loop)] // index form mirrors the algebra
fn invert(a: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let k = a.len();
    let d: Vec<f64> = (0..k).map(|i| a[i][i].sqrt()).collect();
    if d.iter().any(|v| *v <= 0.0 || !v.is_finite()) {
        return None;
    }
    let mut m: Vec<Vec<f64>> = (0..k)
        .map(|i| {
            let mut row: Vec<f64> = (0..k).map(|j| a[i][j] / (d[i] * d[j])).collect();
            row.extend((0..k).map(|j| if i == j { 1.0 } else { 0.0 }));
            row
        })
        .collect();
    for c in 0..k {
        let pivot = (c..k).max_by(|&x, &y| m[x][c].abs().total_cmp(&m[y][c].abs()))?;
        if m[pivot][c].abs() < 1e-13 {
            return None;
        }
        m.swap(c, pivot);
        let pv = m[c][c];
        for v in m[c].iter_mut() {
            *v /= pv;
        }
        for r in 0..k {
            if r != c {
                let f = m[r][c];
                if f != 0.0 {
                    for j in 0..2 * k {
                        m[r][j] -= f * m[c][j];
                    }
                }
            }
        }
    }
    Some(
        (0..k)
            .map(|i| (0..k).map(|j| m[i][k + j] / (d[i] * d[j])).collect())
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_has_zero_residuals_and_unit_r2() {
        let x: Vec<Vec<f64>> = (0..6).map(|i| vec![i as f64, (i * i) as f64]).collect();
        let y: Vec<f64> = x.iter().map(|r| 2.0 + 3.0 * r[0] - 0.5 * r[1]).collect();
        let d = Dataset::new(vec!["a".into(), "b".into()], "y", x, y).unwrap();
        let m = Mr::fit(&d).unwrap();
        assert!((m.intercept - 2.0).abs() < 1e-9);
        assert!((m.coefficients[0] - 3.0).abs() < 1e-9);
        assert!((m.coefficients[1] + 0.5).abs() < 1e-9);
        assert!((m.r_squared - 1.0).abs() < 1e-12);
    }

    #[test]
    fn simple_regression_standard_error_matches_textbook_formula() {
        // y on one x: se(slope) = sqrt(s^2 / Sxx), s^2 = SSE / (n - 2).
        let xs = [1.0, 2.0, 3.0, 4.0, 5.0];
        let ys = [1.2, 1.9, 3.2, 3.8, 5.1];
        let d = Dataset::new(
            vec!["x".into()],
            "y",
            xs.iter().map(|v| vec![*v]).collect(),
            ys.to_vec(),
        )
        .unwrap();
        let m = Mr::fit(&d).unwrap();
        let xm = 3.0;
        let ym = ys.iter().sum::<f64>() / 5.0;
        let sxx: f64 = xs.iter().map(|x| (x - xm) * (x - xm)).sum();
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - xm) * (y - ym)).sum();
        let b = sxy / sxx;
        let a = ym - b * xm;
        let sse: f64 = xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| (y - a - b * x).powi(2))
            .sum();
        let se_b = (sse / 3.0 / sxx).sqrt();
        let se_a = (sse / 3.0 * (1.0 / 5.0 + xm * xm / sxx)).sqrt();
        let se = m.std_errors.as_ref().unwrap();
        assert!((m.coefficients[0] - b).abs() < 1e-10);
        assert!((se[1] - se_b).abs() < 1e-10, "{} vs {se_b}", se[1]);
        assert!((se[0] - se_a).abs() < 1e-10);
        // t = b / se_b is large here, so the p-value is tiny but positive.
        let p = m.p_values.as_ref().unwrap()[1];
        assert!(p > 0.0 && p < 1e-3, "p = {p}");
    }

    #[test]
    fn too_few_rows_is_an_error() {
        let d = Dataset::new(
            vec!["a".into(), "b".into()],
            "y",
            vec![vec![1.0, 2.0], vec![2.0, 1.0]],
            vec![1.0, 2.0],
        )
        .unwrap();
        assert!(Mr::fit(&d).is_err());
    }
}
