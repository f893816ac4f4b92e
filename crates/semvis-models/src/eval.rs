//! Training and honest evaluation of all models: in-sample and cross-validated (every fold refits
//! every model, the hybrid's inner cross-validation included, on its training rows only), the
//! article's precision, RMSE, MAE, Kendall's tau and Pearson's r, and jackknife+ / CV+ prediction
//! intervals for the hybrid (Barber, Candès, Ramdas, Tibshirani 2021).

use crate::data::{Dataset, ModelError};
use crate::domain::{Domain, DomainCheck};
use crate::hybrid::{fit_bases, folds, Combination, Hybrid, Settings};
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// Cross-validation scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Cv {
    /// Leave-one-out.
    Loo,
    /// k folds (row i in fold i mod k).
    KFold(usize),
}

impl FromStr for Cv {
    type Err = ModelError;
    /// Parses `loo` or `k=N` (N >= 2).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("loo") {
            return Ok(Cv::Loo);
        }
        match s.strip_prefix("k=").and_then(|k| k.parse::<usize>().ok()) {
            Some(k) if k >= 2 => Ok(Cv::KFold(k)),
            _ => Err(ModelError::Data(format!(
                "cross-validation {s:?}: expected `loo` or `k=N` with N >= 2"
            ))),
        }
    }
}

impl std::fmt::Display for Cv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cv::Loo => write!(f, "loo"),
            Cv::KFold(k) => write!(f, "k={k}"),
        }
    }
}

/// Goodness of predictions against measured values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// The article's precision, 100 (1 - mean |m - p| / |m|), percent.
    pub precision: f64,
    /// Root mean squared error (target units).
    pub rmse: f64,
    /// Mean absolute error (target units).
    pub mae: f64,
    /// Kendall's tau-b of predictions with measurements (None when the predictions are constant).
    pub kendall_tau: Option<f64>,
    /// Pearson's r of predictions with measurements (None when the predictions are constant).
    pub pearson: Option<f64>,
}

/// Computes [`Metrics`] with semvis-stats' precision and correlations.
pub fn metrics(measured: &[f64], predicted: &[f64]) -> Result<Metrics, ModelError> {
    if predicted.iter().any(|p| !p.is_finite()) {
        return Err(ModelError::Numerical(
            "a model predicted a non-finite value".into(),
        ));
    }
    let precision = semvis_stats::article_precision(measured, predicted)
        .map_err(|e| ModelError::Stats(e.to_string()))?;
    let n = measured.len() as f64;
    let rmse = (measured
        .iter()
        .zip(predicted)
        .map(|(m, p)| (m - p).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let mae = measured
        .iter()
        .zip(predicted)
        .map(|(m, p)| (m - p).abs())
        .sum::<f64>()
        / n;
    Ok(Metrics {
        precision,
        rmse,
        mae,
        kendall_tau: semvis_stats::kendall_tau(measured, predicted)
            .ok()
            .map(|k| k.tau),
        pearson: semvis_stats::pearson(measured, predicted).ok(),
    })
}

/// Training rows and held-out rows of one fold.
type Fold = (Vec<usize>, Vec<usize>);

/// Names of the models, in report order.
pub const MODEL_NAMES: [&str; 5] = ["mr", "nn", "gp", "hybrid", "mean"];

/// Everything training produces: the final models, the fold models for intervals, predictions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trained {
    /// Feature names (columns the models read, in order).
    pub features: Vec<String>,
    /// Target name.
    pub target: String,
    /// Settings used.
    pub settings: Settings,
    /// Cross-validation scheme used.
    pub cv: Cv,
    /// Nominal miscoverage of the intervals (0.1 for 90 %).
    pub alpha: f64,
    /// The hybrid fitted on all rows (its bases are the final MR, NN, GP and mean).
    pub hybrid: Hybrid,
    /// The hybrid refitted without each fold, for CV+ intervals.
    pub fold_hybrids: Vec<Hybrid>,
    /// Fold of each training row.
    pub fold_of_row: Vec<usize>,
    /// |y_i - hybrid without i's fold (x_i)|, target units.
    pub residuals: Vec<f64>,
    /// Measured training targets.
    pub measured: Vec<f64>,
    /// Training feature rows (raw units).
    pub x: Vec<Vec<f64>>,
    /// Specimen identifiers of the training rows, when known.
    pub ids: Option<Vec<String>>,
    /// In-sample predictions per model, in [`MODEL_NAMES`] order.
    pub in_sample: Vec<Vec<f64>>,
    /// Cross-validated predictions per model, in [`MODEL_NAMES`] order.
    pub cross_validated: Vec<Vec<f64>>,
    /// The training features' applicability domain (ranges, leverage); absent in model files
    /// written before it was stored, where [`Trained::domain`] rebuilds it from `x`.
    #[serde(default)]
    pub domain: Option<Domain>,
    /// The measurement protocol of the training features (`article`, `default`, `custom-...`),
    /// when known: `predict` refuses features of another protocol.
    #[serde(default)]
    pub protocol: Option<String>,
    /// The held-out coverage of the hybrid's intervals ([`interval_coverage`]), when measured.
    #[serde(default)]
    pub coverage: Option<Coverage>,
}

/// One model's prediction for one row.
pub fn predict_named(h: &Hybrid, name: &str, row: &[f64]) -> f64 {
    let p = h.bases.predict_row(row);
    match name {
        "mr" => p[0],
        "nn" => p[1],
        "gp" => p[2],
        "mean" => p[3],
        _ => h.predict_row(row),
    }
}

/// Fits all models on `data` and cross-validates them with `cv`; intervals at level 1 - `alpha`.
pub fn train(
    data: &Dataset,
    settings: &Settings,
    cv: Cv,
    alpha: f64,
) -> Result<Trained, ModelError> {
    let n = data.len();
    if !(0.0..1.0).contains(&alpha) || alpha == 0.0 {
        return Err(ModelError::Data(format!(
            "interval miscoverage {alpha} is not in (0, 1)"
        )));
    }
    let k = match cv {
        Cv::Loo => n,
        Cv::KFold(k) => k,
    };
    if n < 4 || k > n {
        return Err(ModelError::Data(format!(
            "{n} rows are too few for {cv} cross-validation"
        )));
    }
    let all: Vec<usize> = (0..n).collect();
    let outer = folds(&all, k);
    // Every fit the evaluation needs, in one batch: the full data, its inner folds, each outer
    // training set and each outer training set's inner folds.
    let inner = |rows: &[usize]| match settings.combination {
        Combination::Equal => Vec::new(),
        Combination::Stacked | Combination::Auto => folds(rows, settings.inner_folds),
    };
    let mut groups: Vec<(Vec<usize>, Vec<Fold>)> = vec![(all.clone(), inner(&all))];
    for (train_rows, _) in &outer {
        groups.push((train_rows.clone(), inner(train_rows)));
    }
    let mut subsets = Vec::new();
    for (rows, inner) in &groups {
        subsets.push(rows.clone());
        subsets.extend(inner.iter().map(|(t, _)| t.clone()));
    }
    let mut bases = fit_bases(data, &subsets, settings)?.into_iter();
    let mut hybrids = Vec::with_capacity(groups.len());
    for (rows, inner) in &groups {
        let full = bases.next().expect("one fit per subset");
        let mut oof = vec![[0.0; 4]; n];
        for (_, held) in inner {
            let b = bases.next().expect("one fit per subset");
            for &r in held {
                oof[r] = b.predict_row(&data.x[r]);
            }
        }
        let p: Vec<[f64; 4]> = rows.iter().map(|&r| oof[r]).collect();
        let y: Vec<f64> = rows.iter().map(|&r| data.y[r]).collect();
        hybrids.push(match settings.combination {
            Combination::Equal => Hybrid::equal(full),
            Combination::Stacked => Hybrid::from_parts(full, &p, &y)?,
            Combination::Auto => {
                let mut fold_of = vec![0; n];
                for (f, (_, held)) in inner.iter().enumerate() {
                    for &r in held {
                        fold_of[r] = f;
                    }
                }
                let fold: Vec<usize> = rows.iter().map(|&r| fold_of[r]).collect();
                Hybrid::auto(full, &p, &y, &fold)?
            }
        });
    }
    let hybrid = hybrids.remove(0);
    let mut fold_of_row = vec![0; n];
    let mut cross_validated = vec![vec![0.0; n]; MODEL_NAMES.len()];
    for (f, (_, held)) in outer.iter().enumerate() {
        for &r in held {
            fold_of_row[r] = f;
            for (m, name) in MODEL_NAMES.iter().enumerate() {
                cross_validated[m][r] = predict_named(&hybrids[f], name, &data.x[r]);
            }
        }
    }
    let in_sample: Vec<Vec<f64>> = MODEL_NAMES
        .iter()
        .map(|name| {
            data.x
                .iter()
                .map(|r| predict_named(&hybrid, name, r))
                .collect()
        })
        .collect();
    let residuals = (0..n)
        .map(|r| (data.y[r] - cross_validated[3][r]).abs())
        .collect();
    Ok(Trained {
        features: data.features.clone(),
        target: data.target.clone(),
        settings: settings.clone(),
        cv,
        alpha,
        hybrid,
        fold_hybrids: hybrids,
        fold_of_row,
        residuals,
        measured: data.y.clone(),
        x: data.x.clone(),
        ids: data.ids.clone(),
        in_sample,
        cross_validated,
        domain: Some(Domain::fit(&data.features, &data.x)),
        protocol: None,
        coverage: None,
    })
}

/// How often the hybrid's intervals hold held-out targets, by nested cross-validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// Nominal level of the intervals (0.9 for 90 %).
    pub level: f64,
    /// Rows whose measured target fell inside the interval built without them.
    pub covered: usize,
    /// Rows evaluated (all of them).
    pub rows: usize,
    /// Per row: (lower, upper) of the interval built without the row's outer fold.
    pub intervals: Vec<(f64, f64)>,
}

impl Coverage {
    /// covered / rows.
    pub fn fraction(&self) -> f64 {
        self.covered as f64 / self.rows.max(1) as f64
    }
}

/// The held-out coverage of the hybrid's CV+ intervals: for every outer fold of `cv`, the whole
/// of [`train`] (fits, the hybrid's choices and the intervals, with the same scheme on the
/// remaining rows) is run on the other rows only, and each held-out row's interval is checked
/// against its measured target. Nothing of a held-out row reaches its own interval. Costs one
/// training per outer fold.
pub fn interval_coverage(
    data: &Dataset,
    settings: &Settings,
    cv: Cv,
    alpha: f64,
) -> Result<Coverage, ModelError> {
    let n = data.len();
    let k = match cv {
        Cv::Loo => n,
        Cv::KFold(k) => k,
    };
    let all: Vec<usize> = (0..n).collect();
    let mut intervals = vec![(f64::NAN, f64::NAN); n];
    let mut covered = 0;
    for (train_rows, held) in folds(&all, k) {
        let inner_cv = match cv {
            Cv::Loo => Cv::Loo,
            Cv::KFold(k) => Cv::KFold(k.min(train_rows.len())),
        };
        let t = train(&data.subset(&train_rows), settings, inner_cv, alpha)?;
        for r in held {
            let p = t.predict_row(&data.x[r])?;
            intervals[r] = (p.lower, p.upper);
            if p.lower <= data.y[r] && data.y[r] <= p.upper {
                covered += 1;
            }
        }
    }
    Ok(Coverage {
        level: 1.0 - alpha,
        covered,
        rows: n,
        intervals,
    })
}

/// The prediction of one row of a table, with its specimen and its domain check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RowPrediction {
    /// The row's `specimen` cell, when the table has that column.
    pub specimen: Option<String>,
    /// Every model's prediction and the hybrid's interval.
    pub prediction: Prediction,
    /// Whether the row lies in the training features' domain, and what lies outside.
    pub domain: DomainCheck,
}

/// Predictions of a trained bundle for one row of raw features.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prediction {
    /// The hybrid's prediction (target units).
    pub hybrid: f64,
    /// Lower end of the hybrid's interval.
    pub lower: f64,
    /// Upper end of the hybrid's interval.
    pub upper: f64,
    /// Multiple regression.
    pub mr: f64,
    /// Neural network.
    pub nn: f64,
    /// Genetic programming.
    pub gp: f64,
}

impl Trained {
    /// Predicts one row with every model and the hybrid's CV+ interval: lower = the
    /// floor(alpha (n+1))-th smallest of hybrid_-f(i)(x) - R_i, upper = the
    /// ceil((1-alpha)(n+1))-th smallest of hybrid_-f(i)(x) + R_i (clamped to [1, n]; with n < 1/alpha
    /// - 1 the clamp makes the interval narrower than its nominal level).
    pub fn predict_row(&self, row: &[f64]) -> Result<Prediction, ModelError> {
        let fold_pred: Vec<f64> = self
            .fold_hybrids
            .iter()
            .map(|h| h.predict_row(row))
            .collect();
        let mut lo: Vec<f64> = self
            .fold_of_row
            .iter()
            .zip(&self.residuals)
            .map(|(&f, r)| fold_pred[f] - r)
            .collect();
        let mut hi: Vec<f64> = self
            .fold_of_row
            .iter()
            .zip(&self.residuals)
            .map(|(&f, r)| fold_pred[f] + r)
            .collect();
        let n = lo.len();
        lo.sort_by(f64::total_cmp);
        hi.sort_by(f64::total_cmp);
        let k_lo = ((self.alpha * (n + 1) as f64).floor() as usize).clamp(1, n);
        let k_hi = (((1.0 - self.alpha) * (n + 1) as f64).ceil() as usize).clamp(1, n);
        let b = self.hybrid.bases.predict_row(row);
        let p = Prediction {
            hybrid: self.hybrid.predict_row(row),
            lower: lo[k_lo - 1],
            upper: hi[k_hi - 1],
            mr: b[0],
            nn: b[1],
            gp: b[2],
        };
        if [p.hybrid, p.lower, p.upper, p.mr, p.nn, p.gp]
            .iter()
            .all(|v| v.is_finite())
        {
            Ok(p)
        } else {
            Err(ModelError::Numerical(
                "a model predicted a non-finite value for this row".into(),
            ))
        }
    }

    /// Predicts every row of `table` (which must hold the training feature columns; others are
    /// ignored), each with its domain check. Errors name the table and the row.
    pub fn predict_table(
        &self,
        table: &semvis_stats::Table,
    ) -> Result<Vec<RowPrediction>, ModelError> {
        let rows = crate::data::feature_rows(table, &self.features)?;
        let ids = crate::data::specimen_ids(table);
        let domain = self.domain();
        rows.iter()
            .enumerate()
            .map(|(r, row)| {
                let prediction = self.predict_row(row).map_err(|e| {
                    ModelError::Data(format!("{}: row {}: {e}", table.source.display(), r + 1))
                })?;
                Ok(RowPrediction {
                    specimen: ids.as_ref().map(|ids| ids[r].clone()),
                    prediction,
                    domain: domain.check(row),
                })
            })
            .collect()
    }

    /// The applicability domain of the training features (stored, or rebuilt from the training
    /// rows for model files that lack it).
    pub fn domain(&self) -> Domain {
        self.domain
            .clone()
            .unwrap_or_else(|| Domain::fit(&self.features, &self.x))
    }

    /// The training feature rows.
    pub fn hybrid_rows(&self) -> &[Vec<f64>] {
        &self.x
    }

    /// Metrics of model `m` (index in [`MODEL_NAMES`]) in-sample and cross-validated.
    pub fn metrics_of(&self, m: usize) -> Result<(Metrics, Metrics), ModelError> {
        Ok((
            metrics(&self.measured, &self.in_sample[m])?,
            metrics(&self.measured, &self.cross_validated[m])?,
        ))
    }

    /// Writes the bundle as `model.json` in `dir` (created if needed).
    pub fn save(&self, dir: &std::path::Path) -> Result<(), ModelError> {
        let file_err = |path: &std::path::Path, e: &dyn std::fmt::Display| ModelError::File {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        std::fs::create_dir_all(dir).map_err(|e| file_err(dir, &e))?;
        let path = dir.join("model.json");
        let text = serde_json::to_string(self).map_err(|e| file_err(&path, &e))?;
        let tmp = dir.join(".model.json.tmp");
        std::fs::write(&tmp, text).map_err(|e| file_err(&tmp, &e))?;
        std::fs::rename(&tmp, &path).map_err(|e| file_err(&path, &e))
    }

    /// Reads a bundle written by [`Trained::save`] from `dir` (or from the file `dir` itself).
    pub fn load(dir: &std::path::Path) -> Result<Trained, ModelError> {
        let path = if dir.is_dir() {
            dir.join("model.json")
        } else {
            dir.to_path_buf()
        };
        let text = std::fs::read_to_string(&path).map_err(|e| ModelError::File {
            path: path.clone(),
            message: format!("cannot read model: {e}"),
        })?;
        serde_json::from_str(&text).map_err(|e| ModelError::File {
            path,
            message: format!("not a semvis model: {e}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hybrid::Combination;

    #[test]
    fn parses_cross_validation_schemes() {
        assert_eq!("loo".parse::<Cv>().unwrap(), Cv::Loo);
        assert_eq!("k=5".parse::<Cv>().unwrap(), Cv::KFold(5));
        assert!("k=1".parse::<Cv>().is_err() && "five".parse::<Cv>().is_err());
    }

    /// Small settings: the point is the bookkeeping of the folds, not the fits.
    fn quick(combination: Combination) -> Settings {
        let mut s = Settings::with_seed(1);
        s.combination = combination;
        s.gp.population = 40;
        s.gp.generations = 3;
        s.nn.max_epochs = 30;
        s
    }

    /// Noisy data on which the stacked weights differ between folds.
    fn noisy() -> Dataset {
        let x: Vec<Vec<f64>> = (0..12)
            .map(|i| vec![i as f64, ((i * 7) % 5) as f64])
            .collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, r)| {
                20.0 + r[0] + 2.0 * r[1] + [3.0, -2.0, 4.0, -5.0, 1.0][i % 5] * r[0].sqrt()
            })
            .collect();
        Dataset::new(vec!["a".into(), "b".into()], "y", x, y).unwrap()
    }

    #[test]
    #[cfg_attr(
        not(feature = "torch"),
        ignore = "trains the network: needs --features torch"
    )]
    fn nested_loo_of_the_stacked_hybrid_equals_a_loop_refitting_it_without_each_row() {
        let d = noisy();
        let s = quick(Combination::Stacked);
        let t = train(&d, &s, Cv::Loo, 0.1).unwrap();
        let mut weights = Vec::new();
        for i in 0..d.len() {
            // Brute force: the stacked hybrid chosen on the other rows only, its own inner
            // folds over them, then asked for row i.
            let rows: Vec<usize> = (0..d.len()).filter(|&r| r != i).collect();
            let sub = d.subset(&rows);
            let positions: Vec<usize> = (0..sub.len()).collect();
            let inner = folds(&positions, s.inner_folds);
            let mut subsets = vec![positions.clone()];
            subsets.extend(inner.iter().map(|(tr, _)| tr.clone()));
            let mut fits = fit_bases(&sub, &subsets, &s).unwrap().into_iter();
            let full = fits.next().unwrap();
            let mut oof = vec![[0.0; 4]; sub.len()];
            for ((_, held), b) in inner.iter().zip(fits) {
                for &r in held {
                    oof[r] = b.predict_row(&sub.x[r]);
                }
            }
            let h = Hybrid::from_parts(full, &oof, &sub.y).unwrap();
            let g = &t.fold_hybrids[i];
            assert_eq!(h.bases.mr, g.bases.mr, "mr {i}");
            assert_eq!(h.bases.gp, g.bases.gp, "gp {i}");
            // libtorch's batched kernels (all folds' networks in one batch there, one fold's
            // here) may round differently in the last bits.
            for r in &d.x {
                assert!((h.bases.nn.predict_row(r) - g.bases.nn.predict_row(r)).abs() < 1e-9);
            }
            assert_eq!(h.weights, g.weights, "weights {i}");
            assert!(
                (h.predict_row(&d.x[i]) - t.cross_validated[3][i]).abs() < 1e-9,
                "row {i}"
            );
            weights.push(h.weights);
        }
        // The inner selection matters here: the folds choose different weights.
        assert!(weights.iter().any(|w| *w != weights[0]), "{weights:?}");
    }

    #[test]
    #[cfg_attr(
        not(feature = "torch"),
        ignore = "trains the network: needs --features torch"
    )]
    fn interval_coverage_counts_rows_inside_intervals_built_without_them() {
        let d = noisy();
        let s = quick(Combination::Equal);
        let c = interval_coverage(&d, &s, Cv::KFold(2), 0.2).unwrap();
        assert_eq!(c.rows, 12);
        // By hand: fold f of 2 holds rows i with i % 2 == f; train on the others, intervals
        // from a 2-fold CV+ there.
        let mut covered = 0;
        for f in 0..2 {
            let rows: Vec<usize> = (0..12).filter(|i| i % 2 != f).collect();
            let t = train(&d.subset(&rows), &s, Cv::KFold(2), 0.2).unwrap();
            for i in (0..12).filter(|i| i % 2 == f) {
                let p = t.predict_row(&d.x[i]).unwrap();
                assert_eq!(c.intervals[i], (p.lower, p.upper));
                covered += usize::from(p.lower <= d.y[i] && d.y[i] <= p.upper);
            }
        }
        assert_eq!(c.covered, covered);
        assert_eq!(c.fraction(), covered as f64 / 12.0);
    }

    #[test]
    #[cfg_attr(
        not(feature = "torch"),
        ignore = "trains the network: needs --features torch"
    )]
    fn stacking_puts_all_weight_on_an_exact_learner() {
        // Noiseless linear data: MR's out-of-fold predictions are exact, so the stacked weights
        // are (1, 0, 0, 0) in every fold and the hybrid's CV predictions are MR's.
        let x: Vec<Vec<f64>> = (0..12)
            .map(|i| vec![i as f64, ((i * 7) % 5) as f64])
            .collect();
        let y: Vec<f64> = x.iter().map(|r| 10.0 + r[0] + 2.0 * r[1]).collect();
        let d = Dataset::new(vec!["a".into(), "b".into()], "y", x, y).unwrap();
        let mut s = Settings::with_seed(1);
        s.combination = Combination::Stacked;
        s.gp.population = 40;
        s.gp.generations = 3;
        s.nn.max_epochs = 30;
        let t = train(&d, &s, Cv::KFold(4), 0.1).unwrap();
        assert_eq!(t.hybrid.weights, [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(t.fold_hybrids.len(), 4);
        for h in &t.fold_hybrids {
            assert_eq!(h.weights, [1.0, 0.0, 0.0, 0.0]);
        }
        for i in 0..12 {
            assert!((t.cross_validated[3][i] - t.cross_validated[0][i]).abs() < 1e-9);
            assert!((t.cross_validated[0][i] - d.y[i]).abs() < 1e-9);
        }
        let m = metrics(&d.y, &t.cross_validated[3]).unwrap();
        assert!(m.precision > 99.999_999 && m.rmse < 1e-9);
    }
}
