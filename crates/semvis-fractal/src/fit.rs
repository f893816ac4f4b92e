//! Least-squares straight lines through log-log points, the last step of every estimator here.

use serde::Serialize;

/// A straight line `y = intercept + slope * x` fitted by ordinary least squares to the points of a
/// log-log plot (natural logarithms), with the points kept so a plot can show them.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct LogLogFit {
    /// Natural log of the scale (window size, box size, lag) of each point.
    pub log_scale: Vec<f64>,
    /// Natural log of the statistic at that scale.
    pub log_value: Vec<f64>,
    /// Slope of the fitted line.
    pub slope: f64,
    /// Intercept of the fitted line.
    pub intercept: f64,
    /// Coefficient of determination of the fit, in [0, 1]; 1 when the points lie on a line
    /// (including a horizontal one).
    pub r2: f64,
}

impl LogLogFit {
    /// How much the points bend away from the line: the coefficient `c` of the least-squares
    /// parabola `y = a + b x + c x^2` through them (per squared unit of ln scale). For a power law
    /// it is 0; points that steepen with scale give c > 0, a plateau c < 0. `None` below 3 points.
    pub fn curvature(&self) -> Option<f64> {
        let n = self.log_scale.len();
        if n < 3 {
            return None;
        }
        let mx = self.log_scale.iter().sum::<f64>() / n as f64;
        let my = self.log_value.iter().sum::<f64>() / n as f64;
        // Centred x: the normal equations of (1, x, x^2) in moments about the mean.
        let (mut s2, mut s3, mut s4, mut sy1, mut sy2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (x, y) in self.log_scale.iter().zip(&self.log_value) {
            let (d, e) = (x - mx, y - my);
            s2 += d * d;
            s3 += d * d * d;
            s4 += d * d * d * d;
            sy1 += d * e;
            sy2 += d * d * e;
        }
        let nf = n as f64;
        // Solve [[n, 0, s2], [0, s2, s3], [s2, s3, s4]] (a', b, c) = (0, sy1, sy2).
        let det = nf * (s2 * s4 - s3 * s3) - s2 * s2 * s2;
        if det.abs() <= 1e-12 * (nf * s2 * s4).abs().max(f64::MIN_POSITIVE) {
            return None;
        }
        let c = (nf * (s2 * sy2 - s3 * sy1)) / det;
        c.is_finite().then_some(c)
    }

    /// Fits a line through `(x[i], y[i])`; needs at least two points with distinct `x` (callers check
    /// that, so this returns `None` only on degenerate input).
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Option<Self> {
        let n = x.len();
        if n < 2 || n != y.len() {
            return None;
        }
        let mx = x.iter().sum::<f64>() / n as f64;
        let my = y.iter().sum::<f64>() / n as f64;
        let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
        if sxx <= 0.0 || !sxx.is_finite() || !syy.is_finite() {
            return None;
        }
        let slope = sxy / sxx;
        let intercept = my - slope * mx;
        let ss_res: f64 = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (b - intercept - slope * a).powi(2))
            .sum();
        // A horizontal line through identical values is a perfect fit, not 0/0.
        let r2 = if syy > 0.0 {
            (1.0 - ss_res / syy).clamp(0.0, 1.0)
        } else {
            1.0
        };
        Some(LogLogFit {
            log_scale: x,
            log_value: y,
            slope,
            intercept,
            r2,
        })
    }
}

/// Ordinary least-squares slope of `y` on `x` (no checks; `x` not all equal).
pub(crate) fn ols_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curvature_is_the_parabola_coefficient() {
        let x: Vec<f64> = (0..7).map(|i| 1.0 + 0.7 * i as f64).collect();
        let bent: Vec<f64> = x.iter().map(|v| 1.0 + 2.0 * v + 0.5 * v * v).collect();
        let f = LogLogFit::new(x.clone(), bent).unwrap();
        assert!((f.curvature().unwrap() - 0.5).abs() < 1e-10);
        let line: Vec<f64> = x.iter().map(|v| 3.0 - v).collect();
        assert!(
            LogLogFit::new(x.clone(), line)
                .unwrap()
                .curvature()
                .unwrap()
                .abs()
                < 1e-12
        );
        let plateau: Vec<f64> = x.iter().map(|v| -(v - 3.0) * (v - 3.0)).collect();
        assert!((LogLogFit::new(x, plateau).unwrap().curvature().unwrap() + 1.0).abs() < 1e-10);
        let two = LogLogFit::new(vec![0.0, 1.0], vec![0.0, 1.0]).unwrap();
        assert_eq!(two.curvature(), None);
    }

    #[test]
    fn line_through_points_by_hand() {
        // y = 1 + 2x exactly.
        let f = LogLogFit::new(vec![0.0, 1.0, 2.0], vec![1.0, 3.0, 5.0]).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-12 && (f.intercept - 1.0).abs() < 1e-12);
        assert_eq!(f.r2, 1.0);
        // (0,0), (1,1), (2,0): slope 0, mean 1/3, ss_tot = 2/3, ss_res = 2/3 -> r2 = 0.
        let g = LogLogFit::new(vec![0.0, 1.0, 2.0], vec![0.0, 1.0, 0.0]).unwrap();
        assert!(g.slope.abs() < 1e-12 && g.r2.abs() < 1e-12);
        assert!(LogLogFit::new(vec![1.0, 1.0], vec![0.0, 1.0]).is_none());
        assert!(LogLogFit::new(vec![1.0], vec![0.0]).is_none());
    }
}
