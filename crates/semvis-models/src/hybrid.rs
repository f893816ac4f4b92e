//! The hybrid: a convex combination of MR, NN, GP and the mean predictor.
//!
//! Design. The three learners err differently (MR is linear and misses the curvature, GP and NN are
//! flexible and unstable on 22 rows), so averaging their predictions cancels part of their errors,
//! and giving the training mean a share shrinks the flexible learners' wild held-out predictions
//! towards the middle. `Y = w_mr MR + w_nn NN + w_gp GP + w_mean mean`, w >= 0, sum w = 1.
//!
//! Two ways to choose w ([`Combination`]):
//! - `Equal` (default): w = 1/4 each. On Table 3 (seeds 0, 1, 2) its leave-one-out precision is
//!   80.8, 80.7 and 81.5 % against MR's 79.8 %, the mean's 78.4 % and at most 77.3 % (NN) and
//!   80.1 % (GP) for the other learners.
//! - `Stacked`: w minimising the article's criterion (mean relative absolute error) on
//!   out-of-fold predictions from an inner `inner_folds`-fold cross-validation of the training rows
//!   (the base learners refitted without each inner fold), then the learners refitted on all
//!   training rows. Honest, but with 21 rows the learnt weights are noisy: its leave-one-out
//!   precision on Table 3 was 76.2-77.1 % (3 or 5 inner folds; least-squares weights did no
//!   better), below MR's. Fixed equal weights beating fitted ones on small samples is the
//!   "forecast combination puzzle" (Smith & Wallis 2009).

use crate::data::{Dataset, ModelError};
use crate::gp::{Gp, GpConfig};
use crate::mr::Mr;
use crate::nn::{Nn, NnConfig};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Settings of every model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Network settings.
    pub nn: NnConfig,
    /// Genetic-programming settings.
    pub gp: GpConfig,
    /// How the hybrid weighs its components.
    pub combination: Combination,
    /// Folds of the hybrid's inner cross-validation (out-of-fold predictions for stacked weights;
    /// unused by [`Combination::Equal`]).
    pub inner_folds: usize,
}

/// How the hybrid combines (MR, NN, GP, mean).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Combination {
    /// Fixed weights 1/4 each: the committee of the three learners shrunk towards the mean. The
    /// default, because on Table 3 it beats every component under leave-one-out while weights
    /// learnt from 21 rows do not (the "forecast combination puzzle", Smith & Wallis 2009).
    Equal,
    /// Convex weights minimising the relative absolute error of inner out-of-fold predictions.
    Stacked,
    /// Equal or stacked weights by their relative absolute error on the training rows' inner
    /// folds (the stacked weights refitted without each inner fold and scored on it), stacked
    /// only when clearly smaller ([`AUTO_MARGIN`]): chosen inside each outer fold from its training rows
    /// alone, so the outer cross-validation stays honest. The default of `semvis train`.
    Auto,
}

impl std::str::FromStr for Combination {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "equal" => Ok(Combination::Equal),
            "stacked" => Ok(Combination::Stacked),
            "auto" => Ok(Combination::Auto),
            other => Err(format!("{other:?}: expected auto, equal or stacked")),
        }
    }
}

impl std::fmt::Display for Combination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Combination::Equal => "equal",
            Combination::Stacked => "stacked",
            Combination::Auto => "auto",
        })
    }
}

impl Settings {
    /// The article's settings (Tables 1 and 2) with one seed for the network and GP.
    pub fn with_seed(seed: u64) -> Self {
        Settings {
            nn: NnConfig {
                seed,
                ..NnConfig::default()
            },
            gp: GpConfig {
                seed,
                ..GpConfig::default()
            },
            combination: Combination::Equal,
            inner_folds: 3,
        }
    }
}

/// The three base learners and the mean, fitted on one set of rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bases {
    /// Mean of the training targets (target units).
    pub mean: f64,
    /// Multiple regression.
    pub mr: Mr,
    /// Neural network.
    pub nn: Nn,
    /// Genetic programming.
    pub gp: Gp,
}

impl Bases {
    /// Predictions of (MR, NN, GP, mean) for one row of raw features.
    pub fn predict_row(&self, row: &[f64]) -> [f64; 4] {
        [
            self.mr.predict_row(row),
            self.nn.predict_row(row),
            self.gp.predict_row(row),
            self.mean,
        ]
    }
}

/// Fits the base learners on each subset of rows of `data`: the networks in one batched libtorch
/// run, the GP runs in parallel (each deterministic from the seed, so the order does not matter).
pub fn fit_bases(
    data: &Dataset,
    subsets: &[Vec<usize>],
    settings: &Settings,
) -> Result<Vec<Bases>, ModelError> {
    let nns = Nn::fit_many(data, subsets, &settings.nn)?;
    let gps: Vec<Gp> = subsets
        .par_iter()
        .map(|rows| Gp::fit(&data.subset(rows), &settings.gp))
        .collect::<Result<_, _>>()?;
    subsets
        .iter()
        .zip(nns.into_iter().zip(gps))
        .map(|(rows, (nn, gp))| {
            let sub = data.subset(rows);
            Ok(Bases {
                mean: sub.y.iter().sum::<f64>() / sub.len() as f64,
                mr: Mr::fit(&sub)?,
                nn,
                gp,
            })
        })
        .collect()
}

/// Folds of `rows`: row `rows[i]` goes to fold `i % k` (k is clamped to [2, rows.len()]). Returns,
/// per fold, (training rows, held-out rows).
pub fn folds(rows: &[usize], k: usize) -> Vec<(Vec<usize>, Vec<usize>)> {
    let k = k.clamp(2, rows.len().max(2));
    (0..k)
        .map(|f| {
            let (mut train, mut test) = (Vec::new(), Vec::new());
            for (i, &r) in rows.iter().enumerate() {
                if i % k == f {
                    test.push(r)
                } else {
                    train.push(r)
                }
            }
            (train, test)
        })
        .filter(|(_, test)| !test.is_empty())
        .collect()
}

/// The stacked model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hybrid {
    /// Base learners fitted on all training rows.
    pub bases: Bases,
    /// Weights of (MR, NN, GP, mean): non-negative, summing to 1.
    pub weights: [f64; 4],
    /// How [`Combination::Auto`] chose them, in words (`None` for a fixed combination).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chosen: Option<String>,
}

impl Hybrid {
    /// Combines base learners fitted on the training rows with their out-of-fold predictions
    /// (`oof[i]` = predictions of (MR, NN, GP, mean) for training target `y[i]` by fits without it).
    pub fn from_parts(bases: Bases, oof: &[[f64; 4]], y: &[f64]) -> Result<Hybrid, ModelError> {
        Ok(Hybrid {
            bases,
            weights: convex_relative_l1(oof, y)?,
            chosen: None,
        })
    }

    /// Combines base learners with the fixed weights 1/4 each.
    pub fn equal(bases: Bases) -> Hybrid {
        Hybrid {
            bases,
            weights: [0.25; 4],
            chosen: None,
        }
    }

    /// [`Combination::Auto`]: equal or stacked weights by the inner cross-validation of the
    /// weights themselves. `oof[i]` are out-of-fold predictions for target `y[i]` and `fold[i]`
    /// the inner fold that held row `i` out.
    pub fn auto(
        bases: Bases,
        oof: &[[f64; 4]],
        y: &[f64],
        fold: &[usize],
    ) -> Result<Hybrid, ModelError> {
        let (equal, stacked) = auto_errors(oof, y, fold)?;
        let stacked_wins = stacked < AUTO_MARGIN * equal;
        let mut h = if stacked_wins {
            Hybrid::from_parts(bases, oof, y)?
        } else {
            Hybrid::equal(bases)
        };
        h.chosen = Some(format!(
            "auto chose {} weights (inner cross-validation: mean relative error {:.4} equal, \
             {:.4} stacked)",
            if stacked_wins { "stacked" } else { "equal" },
            equal,
            stacked
        ));
        Ok(h)
    }

    /// Predicts one row of raw features (target units).
    pub fn predict_row(&self, row: &[f64]) -> f64 {
        let p = self.bases.predict_row(row);
        (0..4).map(|j| self.weights[j] * p[j]).sum()
    }

    /// The combination in words.
    pub fn description(&self) -> String {
        let w = self.weights;
        let mut text = format!(
            "Y = {:.4} MR + {:.4} NN + {:.4} GP + {:.4} × {:.4} (training mean); convex weights",
            w[0], w[1], w[2], w[3], self.bases.mean
        );
        if let Some(c) = &self.chosen {
            text.push_str("; ");
            text.push_str(c);
        }
        text
    }
}

/// [`Combination::Auto`] takes the stacked weights only when their inner cross-validated error is
/// below this share of the equal weights': fitted weights carry estimation error that the inner
/// folds of a small table measure only roughly, so a small apparent gain is not taken (on the
/// article's 22 rows the fold-to-fold differences are a few percent either way; on the
/// ground-truth study's 40 the stacked weights' error is a fraction of the equal ones').
pub const AUTO_MARGIN: f64 = 0.9;

/// The mean relative absolute errors, on the rows' inner folds, of equal weights (on the
/// out-of-fold predictions as they are) and of stacked weights (fitted without each inner fold,
/// scored on it).
pub fn auto_errors(oof: &[[f64; 4]], y: &[f64], fold: &[usize]) -> Result<(f64, f64), ModelError> {
    let n = y.len();
    let combined = |w: &[f64; 4], p: &[f64; 4]| (0..4).map(|j| w[j] * p[j]).sum::<f64>();
    let relative = |i: usize, w: &[f64; 4]| (y[i] - combined(w, &oof[i])).abs() / y[i].abs();
    let equal = (0..n).map(|i| relative(i, &[0.25; 4])).sum::<f64>() / n as f64;
    let folds = fold.iter().copied().max().map_or(0, |m| m + 1);
    let mut stacked = 0.0;
    for f in 0..folds {
        let train: Vec<usize> = (0..n).filter(|&i| fold[i] != f).collect();
        if train.is_empty() || train.len() == n {
            continue;
        }
        let p: Vec<[f64; 4]> = train.iter().map(|&i| oof[i]).collect();
        let t: Vec<f64> = train.iter().map(|&i| y[i]).collect();
        let w = convex_relative_l1(&p, &t)?;
        stacked += (0..n)
            .filter(|&i| fold[i] == f)
            .map(|i| relative(i, &w))
            .sum::<f64>();
    }
    Ok((equal, stacked / n as f64))
}

/// Grid steps per unit of [`convex_relative_l1`]'s simplex search.
pub const WEIGHT_GRID: usize = 100;

/// Weights w >= 0 with sum 1 minimising the article's criterion on the given predictions, the mean
/// relative absolute error sum_i |y_i - sum_j w_j p_ij| / |y_i|, over the simplex grid of step
/// 1/[`WEIGHT_GRID`] (exhaustive, so the optimum on the grid is exact and deterministic; ties go to
/// the first point in lexicographic order).
pub fn convex_relative_l1(p: &[[f64; 4]], y: &[f64]) -> Result<[f64; 4], ModelError> {
    if let Some(i) = y.iter().position(|v| *v == 0.0) {
        return Err(ModelError::Data(format!(
            "target {} is zero: relative errors are undefined",
            i + 1
        )));
    }
    let g = WEIGHT_GRID;
    let inv: Vec<f64> = y.iter().map(|v| 1.0 / v.abs()).collect();
    let mut best = (f64::INFINITY, [0.0; 4]);
    for a in 0..=g {
        for b in 0..=g - a {
            for c in 0..=g - a - b {
                let w = [a, b, c, g - a - b - c].map(|v| v as f64 / g as f64);
                let mut loss = 0.0;
                for ((r, y), iy) in p.iter().zip(y).zip(&inv) {
                    loss +=
                        (y - (w[0] * r[0] + w[1] * r[1] + w[2] * r[2] + w[3] * r[3])).abs() * iy;
                    if loss >= best.0 {
                        break;
                    }
                }
                if loss < best.0 {
                    best = (loss, w);
                }
            }
        }
    }
    if best.0.is_finite() {
        Ok(best.1)
    } else {
        Err(ModelError::Numerical("no finite stacking weights".into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_scores_equal_weights_as_they_are_and_stacked_weights_out_of_fold() {
        // Component 1 is the target exactly: stacked weights (all on it, learnt on the other
        // folds) have no error on every fold; equal weights' error is worked out by hand.
        let p: Vec<[f64; 4]> = (1..=6)
            .map(|i| [i as f64 + 1.0, 10.0 * i as f64, 2.0 * i as f64, 5.0])
            .collect();
        let y: Vec<f64> = p.iter().map(|r| r[1]).collect();
        let fold = [0, 1, 2, 0, 1, 2];
        let (equal, stacked) = auto_errors(&p, &y, &fold).unwrap();
        let by_hand = (1..=6)
            .map(|i| {
                let i = i as f64;
                let mean = (i + 1.0 + 10.0 * i + 2.0 * i + 5.0) / 4.0;
                (10.0 * i - mean).abs() / (10.0 * i)
            })
            .sum::<f64>()
            / 6.0;
        assert!((equal - by_hand).abs() < 1e-12, "{equal} vs {by_hand}");
        assert!(stacked < 1e-12, "{stacked}");
        // Targets that are the components' mean: equal weights are exact; stacked weights,
        // learnt without each fold, can only match them.
        let y: Vec<f64> = p.iter().map(|r| r.iter().sum::<f64>() / 4.0).collect();
        let (equal, stacked) = auto_errors(&p, &y, &fold).unwrap();
        assert!(equal < 1e-12 && stacked >= equal, "{equal} {stacked}");
        assert!(stacked >= AUTO_MARGIN * equal);
    }

    #[test]
    fn convex_weights_by_hand() {
        // y equals component 1 exactly: all weight on it, zero loss.
        let p: Vec<[f64; 4]> = (1..7)
            .map(|i| [i as f64, 2.0 * i as f64, 7.0 + i as f64, 1.0])
            .collect();
        let y: Vec<f64> = p.iter().map(|r| r[1]).collect();
        assert_eq!(convex_relative_l1(&p, &y).unwrap(), [0.0, 1.0, 0.0, 0.0]);
        // y = 0.3 p0 + 0.7 p2 on every row: a grid point, found exactly.
        let y: Vec<f64> = p.iter().map(|r| 0.3 * r[0] + 0.7 * r[2]).collect();
        let w = convex_relative_l1(&p, &y).unwrap();
        assert!(
            (w[0] - 0.3).abs() < 1e-12 && (w[2] - 0.7).abs() < 1e-12,
            "{w:?}"
        );
        // A zero target makes relative errors undefined: an error, not a NaN.
        assert!(convex_relative_l1(&p[..1], &[0.0]).is_err());
    }

    #[test]
    fn folds_partition_the_rows() {
        let rows: Vec<usize> = (10..17).collect();
        let f = folds(&rows, 3);
        assert_eq!(f.len(), 3);
        let mut held: Vec<usize> = f.iter().flat_map(|(_, t)| t.clone()).collect();
        held.sort();
        assert_eq!(held, rows);
        for (train, test) in &f {
            assert_eq!(train.len() + test.len(), 7);
            assert!(test.iter().all(|r| !train.contains(r)));
        }
    }
}
