//! Feed-forward neural network trained with libtorch (CPU) by classic online backpropagation.
//!
//! Four layers as in the article's Table 1 (input, two hidden, output); tanh hidden units by default
//! (logistic available; with lr 0.6 tanh reaches the tolerance on Table 3 in about 800 epochs where
//! logistic needs 4000 or more) and a logistic output unit; inputs and target scaled to [0, 1] on
//! the training range, per-sample SGD with learning rate 0.6
//! and momentum 0.5, stopping when every training error is within the learning-set tolerance 0.03
//! of the scaled range (or at `max_epochs`). Training runs through tch autograd in f64; the trained
//! weights are kept as f64 and prediction is an explicit forward pass over them, so a model saved as
//! JSON reloads and predicts the same numbers to the last bit.

use crate::data::{Dataset, MinMax, ModelError};
use serde::{Deserialize, Serialize};

/// Settings of [`Nn::fit`]; the defaults are the article's Table 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NnConfig {
    /// Widths of the two hidden layers.
    pub hidden: [usize; 2],
    /// SGD learning rate ("learning speed", 0.6).
    pub learning_rate: f64,
    /// SGD momentum ("inertial coefficient", 0.5).
    pub momentum: f64,
    /// Stop when every |prediction - target| on the scaled [0, 1] target is at most this (0.03).
    pub tolerance: f64,
    /// Maximum number of epochs (one epoch = one update per training row).
    pub max_epochs: usize,
    /// Seed of the initial weights and of the per-epoch row order.
    pub seed: u64,
    /// Activation of the hidden units (the output unit is logistic).
    pub activation: Activation,
}

impl Default for NnConfig {
    fn default() -> Self {
        NnConfig {
            hidden: [8, 8],
            learning_rate: 0.6,
            momentum: 0.5,
            tolerance: 0.03,
            max_epochs: 5_000,
            seed: 0,
            activation: Activation::Tanh,
        }
    }
}

/// One dense layer: `out = act(W in + b)`, `w[o][i]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    /// Weights, one row per output unit.
    pub w: Vec<Vec<f64>>,
    /// Biases, one per output unit.
    pub b: Vec<f64>,
}

/// A trained network with its scalers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nn {
    /// Feature names the network was trained on.
    pub features: Vec<String>,
    /// The settings it was trained with.
    pub config: NnConfig,
    /// Input scaler (raw units to [0, 1]).
    pub x_scale: MinMax,
    /// Target minimum (target units).
    pub y_min: f64,
    /// Target range (target units).
    pub y_range: f64,
    /// Hidden and output layers.
    pub layers: Vec<Layer>,
    /// Epochs run.
    pub epochs: usize,
    /// Whether every training error reached the tolerance.
    pub converged: bool,
    /// Largest |error| on the scaled target after the last epoch.
    pub max_scaled_error: f64,
}

fn sigmoid(v: f64) -> f64 {
    1.0 / (1.0 + (-v).exp())
}

impl Nn {
    /// Trains the network on `data`.
    pub fn fit(data: &Dataset, config: &NnConfig) -> Result<Nn, ModelError> {
        let all: Vec<usize> = (0..data.len()).collect();
        Ok(Nn::fit_many(data, &[all], config)?.remove(0))
    }

    /// Trains one network per row subset of `data` (cross-validation folds) in a single batched
    /// libtorch run. Each network sees only its own rows, has its own scalers, and follows exactly
    /// the updates it would get if trained alone: same initial weights and row orders from the
    /// seed, per-sample steps masked so that a network with fewer rows or one that has already
    /// reached the tolerance is left untouched. Batching only saves libtorch's per-call overhead.
    pub fn fit_many(
        data: &Dataset,
        subsets: &[Vec<usize>],
        config: &NnConfig,
    ) -> Result<Vec<Nn>, ModelError> {
        if config.hidden.contains(&0) {
            return Err(ModelError::Data(
                "hidden layers need at least one unit".into(),
            ));
        }
        if subsets.is_empty() {
            return Ok(Vec::new());
        }
        if let Some(s) = subsets.iter().find(|s| s.len() < 2) {
            return Err(ModelError::Data(format!(
                "the network needs at least 2 rows, got {}",
                s.len()
            )));
        }
        fit_many_torch(data, subsets, config)
    }

    /// Predicts one row of raw features (target units).
    pub fn predict_row(&self, row: &[f64]) -> f64 {
        let mut a = self.x_scale.scale(row);
        for (k, layer) in self.layers.iter().enumerate() {
            let f = if k < 2 && self.config.activation == Activation::Tanh {
                f64::tanh
            } else {
                sigmoid
            };
            a = layer
                .w
                .iter()
                .zip(&layer.b)
                .map(|(w, b)| f(w.iter().zip(&a).map(|(wi, ai)| wi * ai).sum::<f64>() + b))
                .collect();
        }
        self.y_min + self.y_range * a[0]
    }

    /// The architecture and training outcome in words.
    pub fn description(&self) -> String {
        format!(
            "feed-forward network {}-{}-{}-1, {:?} hidden units, logistic output, inputs and target scaled to [0, 1]; \
             online SGD lr {} momentum {}; {} epochs, max training error {:.4} of range ({})",
            self.features.len(),
            self.config.hidden[0],
            self.config.hidden[1],
            self.config.activation,
            self.config.learning_rate,
            self.config.momentum,
            self.epochs,
            self.max_scaled_error,
            if self.converged {
                "within tolerance"
            } else {
                "tolerance not reached"
            }
        )
    }
}

/// The batched training of [`Nn::fit_many`] (checked arguments) on libtorch.
#[cfg(feature = "torch")]
fn fit_many_torch(
    data: &Dataset,
    subsets: &[Vec<usize>],
    config: &NnConfig,
) -> Result<Vec<Nn>, ModelError> {
    use rand::seq::SliceRandom;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use tch::{Kind, Tensor};
    // Single-threaded libtorch: bit-exact results whatever the machine; the tensors are tiny.
    tch::set_num_threads(1);
    let n = data.len();
    let kn = subsets.len();
    let n_in = data.features.len();
    let sizes = [n_in, config.hidden[0], config.hidden[1], 1];
    let act = config.activation;
    let mut scalers = Vec::with_capacity(kn);
    let mut xs_flat = Vec::with_capacity(kn * n * n_in);
    let mut ys_flat = Vec::with_capacity(kn * n);
    let mut member = vec![0.0f64; kn * n];
    for (k, rows) in subsets.iter().enumerate() {
        let sub = data.subset(rows);
        let x_scale = MinMax::fit(&sub.x);
        let y_min = sub.y.iter().copied().fold(f64::INFINITY, f64::min);
        let y_max = sub.y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let y_range = if y_max > y_min { y_max - y_min } else { 1.0 };
        for r in 0..n {
            xs_flat.extend(x_scale.scale(&data.x[r]));
            ys_flat.push((data.y[r] - y_min) / y_range);
        }
        for &r in rows {
            member[k * n + r] = 1.0;
        }
        scalers.push((x_scale, y_min, y_range));
    }
    let xs = Tensor::from_slice(&xs_flat).reshape([kn as i64, n as i64, n_in as i64]);
    let ys = Tensor::from_slice(&ys_flat).reshape([kn as i64, n as i64, 1]);
    let member = Tensor::from_slice(&member).reshape([kn as i64, n as i64, 1]);
    let xs_rows = xs.reshape([(kn * n) as i64, 1, n_in as i64]);
    let ys_rows = ys.reshape([(kn * n) as i64, 1, 1]);
    // Initial weights from our own seeded generator (not libtorch's global one): every network
    // starts as a lone fit with this seed would, whichever batch it is in.
    let mut rngs: Vec<ChaCha8Rng> = (0..kn)
        .map(|_| ChaCha8Rng::seed_from_u64(config.seed))
        .collect();
    let mut blocks: Vec<(Vec<f64>, usize)> = Vec::new();
    for layer in 0..3 {
        let (fan_in, fan_out) = (sizes[layer], sizes[layer + 1]);
        let bound = 1.0 / (fan_in as f64).sqrt();
        let mut w = vec![0.0; kn * fan_in * fan_out];
        let mut b = vec![0.0; kn * fan_out];
        for (k, rng) in rngs.iter_mut().enumerate() {
            // Drawn as w[out][in], stored transposed ([in, out]) for batched matmul.
            for o in 0..fan_out {
                for i in 0..fan_in {
                    w[k * fan_in * fan_out + i * fan_out + o] = rng.gen_range(-bound..bound);
                }
            }
            for o in 0..fan_out {
                b[k * fan_out + o] = rng.gen_range(-bound..bound);
            }
        }
        blocks.push((w, fan_in * fan_out));
        blocks.push((b, fan_out));
    }
    // All parameters of network k in one row of a leaf tensor [K, total]: one optimiser update
    // per step instead of six, which matters since libtorch's per-call overhead dominates.
    let total: usize = blocks.iter().map(|b| b.1).sum();
    let mut flat_init = Vec::with_capacity(kn * total);
    for k in 0..kn {
        for (values, len) in &blocks {
            flat_init.extend_from_slice(&values[k * len..(k + 1) * len]);
        }
    }
    let mut flat = Tensor::from_slice(&flat_init)
        .reshape([kn as i64, total as i64])
        .set_requires_grad(true);
    let views = |flat: &Tensor| -> Vec<Tensor> {
        let mut offset = 0i64;
        let mut out = Vec::with_capacity(6);
        for layer in 0..3 {
            let (fan_in, fan_out) = (sizes[layer] as i64, sizes[layer + 1] as i64);
            out.push(
                flat.narrow(1, offset, fan_in * fan_out)
                    .reshape([kn as i64, fan_in, fan_out]),
            );
            offset += fan_in * fan_out;
            out.push(
                flat.narrow(1, offset, fan_out)
                    .reshape([kn as i64, 1, fan_out]),
            );
            offset += fan_out;
        }
        out
    };
    let mut velocity = flat.zeros_like();
    let mut active = vec![true; kn];
    let mut epochs = vec![0usize; kn];
    let mut max_err = vec![f64::INFINITY; kn];
    let mut orders: Vec<Vec<usize>> = subsets.to_vec();
    let steps = subsets.iter().map(Vec::len).max().unwrap_or(0);
    for epoch in 0..=config.max_epochs {
        let err = tch::no_grad(|| {
            ((forward(&views(&flat), &xs, act) - &ys).abs() * &member).amax([1, 2], false)
        });
        let err = Vec::<f64>::try_from(err)?;
        for k in 0..kn {
            if !active[k] {
                continue;
            }
            if !err[k].is_finite() {
                return Err(ModelError::Numerical("network training diverged".into()));
            }
            max_err[k] = err[k];
            epochs[k] = epoch;
            if err[k] <= config.tolerance || epoch == config.max_epochs {
                active[k] = false;
            }
        }
        if !active.contains(&true) {
            break;
        }
        for k in 0..kn {
            if active[k] {
                orders[k].shuffle(&mut rngs[k]);
            }
        }
        for t in 0..steps {
            let mut index = vec![0i64; kn];
            let mut mask = vec![0.0f64; kn];
            for k in 0..kn {
                if active[k] && t < orders[k].len() {
                    index[k] = (k * n + orders[k][t]) as i64;
                    mask[k] = 1.0;
                }
            }
            let index = Tensor::from_slice(&index);
            let mask = Tensor::from_slice(&mask).reshape([kn as i64, 1, 1]);
            let x = xs_rows.index_select(0, &index);
            let y = ys_rows.index_select(0, &index);
            let loss =
                ((forward(&views(&flat), &x, act) - y).square() * &mask).sum(Kind::Double) * 0.5;
            loss.backward();
            let mask = mask.reshape([kn as i64, 1]);
            tch::no_grad(|| {
                let g = flat.grad();
                // PyTorch SGD, v <- momentum v + g; p <- p - lr v, on unmasked networks only.
                velocity += (&velocity * (config.momentum - 1.0) + &g) * &mask;
                flat -= &velocity * &mask * config.learning_rate;
                flat.zero_grad();
            });
        }
    }
    let params = views(&flat.detach());
    let mut nets = Vec::with_capacity(kn);
    for (k, (x_scale, y_min, y_range)) in scalers.into_iter().enumerate() {
        let mut layers = Vec::new();
        for layer in 0..3 {
            let (fan_in, fan_out) = (sizes[layer], sizes[layer + 1]);
            let w = Vec::<f64>::try_from(params[2 * layer].get(k as i64).detach().flatten(0, -1))?;
            let b =
                Vec::<f64>::try_from(params[2 * layer + 1].get(k as i64).detach().flatten(0, -1))?;
            layers.push(Layer {
                w: (0..fan_out)
                    .map(|o| (0..fan_in).map(|i| w[i * fan_out + o]).collect())
                    .collect(),
                b,
            });
        }
        nets.push(Nn {
            features: data.features.clone(),
            config: config.clone(),
            x_scale,
            y_min,
            y_range,
            layers,
            epochs: epochs[k],
            converged: max_err[k] <= config.tolerance,
            max_scaled_error: max_err[k],
        });
    }
    Ok(nets)
}

/// Without the `torch` feature the network cannot be trained (prediction needs no libtorch).
#[cfg(not(feature = "torch"))]
fn fit_many_torch(_: &Dataset, _: &[Vec<usize>], _: &NnConfig) -> Result<Vec<Nn>, ModelError> {
    Err(ModelError::NeedsLibtorch)
}

/// Batched forward pass on libtorch: `x` is `[K, rows, in]`, weights `[K, in, out]`, biases
/// `[K, 1, out]`; the output unit is logistic.
#[cfg(feature = "torch")]
fn forward(params: &[tch::Tensor], x: &tch::Tensor, act: Activation) -> tch::Tensor {
    let mut a = x.shallow_clone();
    for k in 0..3 {
        let z = params[2 * k + 1].baddbmm(&a, &params[2 * k], 1.0, 1.0);
        a = if k < 2 && act == Activation::Tanh {
            z.tanh()
        } else {
            z.sigmoid()
        };
    }
    a
}

/// Activation of the hidden units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// 1 / (1 + e^-z), the classic backpropagation unit.
    Logistic,
    /// tanh z.
    Tanh,
}

#[cfg(all(test, feature = "torch"))]
mod tests {
    use super::*;

    fn sin_data() -> Dataset {
        let x: Vec<Vec<f64>> = (0..21)
            .map(|i| vec![std::f64::consts::PI * i as f64 / 20.0])
            .collect();
        let y = x.iter().map(|r| r[0].sin()).collect();
        Dataset::new(vec!["x".into()], "y", x, y).unwrap()
    }

    #[test]
    fn learns_sin_on_zero_pi_through_libtorch() {
        let d = sin_data();
        let config = NnConfig {
            hidden: [6, 6],
            seed: 3,
            max_epochs: 20_000,
            ..NnConfig::default()
        };
        let nn = Nn::fit(&d, &config).unwrap();
        assert!(nn.converged, "{}", nn.description());
        // Converged means every training error is within 0.03 of the target range (1.0).
        for (r, y) in d.x.iter().zip(&d.y) {
            assert!((nn.predict_row(r) - y).abs() <= 0.03 + 1e-9);
        }
        // Between the training points too: sin(pi/2 + pi/40) = cos(pi/40).
        let mid = nn.predict_row(&[std::f64::consts::PI * 0.525]);
        assert!(
            (mid - (std::f64::consts::PI / 40.0).cos()).abs() < 0.05,
            "{mid}"
        );
    }

    #[test]
    fn batched_fit_equals_lone_fits() {
        let d = sin_data();
        let config = NnConfig {
            hidden: [4, 4],
            seed: 11,
            max_epochs: 300,
            ..NnConfig::default()
        };
        let a: Vec<usize> = (0..21).filter(|i| i % 3 != 0).collect();
        let b: Vec<usize> = (0..21).filter(|i| i % 2 == 0).collect();
        let batch = Nn::fit_many(&d, &[a.clone(), b.clone()], &config).unwrap();
        let lone_a = Nn::fit(&d.subset(&a), &config).unwrap();
        let lone_b = Nn::fit(&d.subset(&b), &config).unwrap();
        for (batched, lone) in batch.iter().zip([&lone_a, &lone_b]) {
            assert_eq!(batched.epochs, lone.epochs);
            for r in &d.x {
                // Same updates; only libtorch's batched kernels may round differently.
                assert!((batched.predict_row(r) - lone.predict_row(r)).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn same_seed_same_weights() {
        let d = sin_data();
        let config = NnConfig {
            hidden: [4, 4],
            seed: 11,
            max_epochs: 200,
            ..NnConfig::default()
        };
        let a = Nn::fit(&d, &config).unwrap();
        let b = Nn::fit(&d, &config).unwrap();
        assert_eq!(a, b);
    }
}
