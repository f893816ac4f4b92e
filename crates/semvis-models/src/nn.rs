//! Feed-forward neural network trained with libtorch (CPU) by classic online backpropagation.
//!
//! Four layers as in the article's Table 1 (input, two hidden, output), logistic activations,
//! inputs and target scaled to [0, 1] on the training range, per-sample SGD with learning rate 0.6
//! and momentum 0.5, stopping when every training error is within the learning-set tolerance 0.03
//! of the scaled range (or at `max_epochs`). Training runs through tch autograd in f64; the trained
//! weights are kept as f64 and prediction is an explicit forward pass over them, so a model saved as
//! JSON reloads and predicts the same numbers to the last bit.

use crate::data::{Dataset, MinMax, ModelError};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::nn::{self, OptimizerConfig};
use tch::{Device, Kind, Tensor};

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
            max_epochs: 20_000,
            seed: 0,
            activation: Activation::Logistic,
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
        if data.len() < 2 {
            return Err(ModelError::Data("the network needs at least 2 rows".into()));
        }
        if config.hidden.contains(&0) {
            return Err(ModelError::Data(
                "hidden layers need at least one unit".into(),
            ));
        }
        // Single-threaded libtorch: bit-exact results whatever the machine, and tiny tensors
        // gain nothing from intra-op threads.
        tch::set_num_threads(1);
        let x_scale = MinMax::fit(&data.x);
        let y_min = data.y.iter().copied().fold(f64::INFINITY, f64::min);
        let y_max = data.y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let y_range = if y_max > y_min { y_max - y_min } else { 1.0 };
        let n_in = data.features.len();
        let sizes = [n_in, config.hidden[0], config.hidden[1], 1];
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        // Weights from our own seeded generator (not libtorch's global one), so parallel fits
        // (cross-validation folds) are independent and reproducible.
        let mut store = nn::VarStore::new(Device::Cpu);
        store.set_kind(Kind::Double);
        let root = store.root();
        let mut params = Vec::new();
        for k in 0..3 {
            let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
            let bound = 1.0 / (fan_in as f64).sqrt();
            let w: Vec<f64> = (0..fan_in * fan_out)
                .map(|_| rng.gen_range(-bound..bound))
                .collect();
            let b: Vec<f64> = (0..fan_out).map(|_| rng.gen_range(-bound..bound)).collect();
            let w = Tensor::from_slice(&w).reshape([fan_out as i64, fan_in as i64]);
            let b = Tensor::from_slice(&b).reshape([1, fan_out as i64]);
            params.push(root.var_copy(&format!("w{k}"), &w));
            params.push(root.var_copy(&format!("b{k}"), &b));
        }
        // libtorch's own SGD (one call per step): v <- momentum v + g; p <- p - lr v.
        let mut optimizer = nn::Sgd {
            momentum: config.momentum,
            ..Default::default()
        }
        .build(&store, config.learning_rate)?;
        let xs: Vec<Tensor> = data
            .x
            .iter()
            .map(|r| Tensor::from_slice(&x_scale.scale(r)).reshape([1, n_in as i64]))
            .collect();
        let scaled_y: Vec<f64> = data.y.iter().map(|v| (v - y_min) / y_range).collect();
        let ys: Vec<Tensor> = scaled_y
            .iter()
            .map(|v| Tensor::from_slice(&[*v]).reshape([1, 1]))
            .collect();
        let x_all = Tensor::cat(&xs, 0);
        let y_all = Tensor::from_slice(&scaled_y).reshape([data.len() as i64, 1]);
        let mut order: Vec<usize> = (0..data.len()).collect();
        let mut epochs = 0;
        let mut max_err = f64::INFINITY;
        let act = config.activation;
        while epochs < config.max_epochs {
            max_err = tch::no_grad(|| {
                (forward(&params, &x_all, act) - &y_all)
                    .abs()
                    .max()
                    .double_value(&[])
            });
            if !max_err.is_finite() {
                return Err(ModelError::Numerical("network training diverged".into()));
            }
            if max_err <= config.tolerance {
                break;
            }
            order.shuffle(&mut rng);
            for &i in &order {
                let loss = (forward(&params, &xs[i], act) - &ys[i])
                    .square()
                    .sum(Kind::Double)
                    * 0.5;
                optimizer.backward_step(&loss);
            }
            epochs += 1;
        }
        if epochs == config.max_epochs {
            max_err = tch::no_grad(|| {
                (forward(&params, &x_all, act) - &y_all)
                    .abs()
                    .max()
                    .double_value(&[])
            });
        }
        let mut layers = Vec::new();
        for k in 0..3 {
            let w = Vec::<f64>::try_from(params[2 * k].detach().flatten(0, -1))?;
            let b = Vec::<f64>::try_from(params[2 * k + 1].detach().flatten(0, -1))?;
            let fan_in = sizes[k];
            layers.push(Layer {
                w: w.chunks(fan_in).map(<[f64]>::to_vec).collect(),
                b,
            });
        }
        Ok(Nn {
            features: data.features.clone(),
            config: config.clone(),
            x_scale,
            y_min,
            y_range,
            layers,
            epochs,
            converged: max_err <= config.tolerance,
            max_scaled_error: max_err,
        })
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
            "feed-forward network {}-{}-{}-1, logistic units, inputs and target scaled to [0, 1]; \
             online SGD lr {} momentum {}; {} epochs, max training error {:.4} of range ({})",
            self.features.len(),
            self.config.hidden[0],
            self.config.hidden[1],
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

/// Forward pass on libtorch: weights `[out, in]`, biases `[1, out]`; the output unit is logistic.
fn forward(params: &[Tensor], x: &Tensor, act: Activation) -> Tensor {
    let mut a = x.shallow_clone();
    for k in 0..3 {
        let z = params[2 * k + 1].addmm(&a, &params[2 * k].tr());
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

#[cfg(test)]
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
