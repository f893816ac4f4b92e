//! A small feed-forward network on libtorch (CPU), trained by SGD with momentum.

use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

/// Settings of [`train_mlp`].
#[derive(Debug, Clone)]
pub struct MlpConfig {
    /// Widths of the hidden layers (tanh activations).
    pub hidden: Vec<usize>,
    /// SGD learning rate (the article's Table 1: 0.6).
    pub learning_rate: f64,
    /// SGD momentum (the article's "inertial coefficient": 0.5).
    pub momentum: f64,
    /// Full-batch epochs.
    pub epochs: usize,
    /// Seed of libtorch's generator, for the initial weights.
    pub seed: i64,
}

impl Default for MlpConfig {
    fn default() -> Self {
        MlpConfig {
            hidden: vec![8, 8],
            learning_rate: 0.6,
            momentum: 0.5,
            epochs: 2000,
            seed: 0,
        }
    }
}

/// A trained network and the mean squared error of its last epoch on the training data.
pub struct TrainedMlp {
    // Kept alive: the layers' parameters live in the store.
    _store: nn::VarStore,
    net: nn::Sequential,
    /// Mean squared training error after the last epoch, in the units of the targets squared.
    pub final_mse: f64,
}

impl TrainedMlp {
    /// Predicts one output per row of `inputs` (rows of equal length, as in training).
    pub fn predict(&self, inputs: &[Vec<f64>]) -> Vec<f64> {
        let x = to_tensor(inputs);
        let y = tch::no_grad(|| self.net.forward(&x));
        Vec::<f64>::try_from(y.to_kind(Kind::Double).flatten(0, -1))
            .expect("network output converts to f64")
    }
}

fn to_tensor(rows: &[Vec<f64>]) -> Tensor {
    let width = rows.first().map_or(0, Vec::len);
    let flat: Vec<f32> = rows.iter().flatten().map(|&v| v as f32).collect();
    Tensor::from_slice(&flat).reshape([rows.len() as i64, width as i64])
}

/// Trains a network with tanh hidden layers and a linear output on `(inputs, targets)` by
/// full-batch SGD with momentum, minimising the mean squared error.
pub fn train_mlp(inputs: &[Vec<f64>], targets: &[f64], config: &MlpConfig) -> TrainedMlp {
    assert_eq!(inputs.len(), targets.len(), "one target per input row");
    tch::manual_seed(config.seed);
    let store = nn::VarStore::new(Device::Cpu);
    let root = store.root();
    let mut net = nn::seq();
    let mut width = inputs.first().map_or(0, Vec::len) as i64;
    for (layer, &h) in config.hidden.iter().enumerate() {
        net = net
            .add(nn::linear(
                &root / layer,
                width,
                h as i64,
                Default::default(),
            ))
            .add_fn(|x| x.tanh());
        width = h as i64;
    }
    net = net.add(nn::linear(
        &root / config.hidden.len(),
        width,
        1,
        Default::default(),
    ));
    let mut optimizer = nn::Sgd {
        momentum: config.momentum,
        ..Default::default()
    }
    .build(&store, config.learning_rate)
    .expect("SGD optimizer builds");
    let x = to_tensor(inputs);
    let y = Tensor::from_slice(&targets.iter().map(|&v| v as f32).collect::<Vec<_>>())
        .reshape([targets.len() as i64, 1]);
    let mut final_mse = f64::INFINITY;
    for _ in 0..config.epochs {
        let loss = net.forward(&x).mse_loss(&y, tch::Reduction::Mean);
        optimizer.backward_step(&loss);
        final_mse = loss.double_value(&[]);
    }
    TrainedMlp {
        _store: store,
        net,
        final_mse,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learns_a_smooth_function_through_libtorch() {
        // y = sin(pi x) on [0, 1]: variance of y is about 0.095, so an MSE below 1e-3 means the
        // network has learnt the curve, not just its mean.
        let xs: Vec<Vec<f64>> = (0..41).map(|i| vec![i as f64 / 40.0]).collect();
        let ys: Vec<f64> = xs
            .iter()
            .map(|x| (std::f64::consts::PI * x[0]).sin())
            .collect();
        let config = MlpConfig {
            hidden: vec![10, 10],
            learning_rate: 0.1,
            momentum: 0.5,
            epochs: 4000,
            seed: 7,
        };
        let trained = train_mlp(&xs, &ys, &config);
        assert!(trained.final_mse < 1e-3, "mse {}", trained.final_mse);
        let at_half = trained.predict(&[vec![0.5]])[0];
        assert!((at_half - 1.0).abs() < 0.1, "prediction at 0.5: {at_half}");
    }
}
