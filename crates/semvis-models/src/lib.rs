//! Stage 5 of semvis: regressors that predict carbide content from specimen attributes. The only
//! crate linking libtorch.
//!
//! - [`mr`]: multiple regression (OLS through linfa-linear) with standard errors and p-values, and
//!   the article's equation (2) for comparison.
//! - [`nn`]: a 4-layer feed-forward network trained by online backpropagation on libtorch.
//! - [`gp`]: Koza-style genetic programming with the article's Table 2 settings.
//! - [`hybrid`]: the convex combination of the three and the mean predictor.
//! - [`eval`]: fitting all of them, in-sample and cross-validated metrics, CV+ intervals, and the
//!   saved bundle (`model.json`, bit-exact on reload).
//! - [`report`]: the `train --json` object and the rows of `semvis reproduce`'s models section.
//!
//! Every model takes raw feature columns (any scaling happens inside it).

pub mod data;
pub mod eval;
pub mod gp;
pub mod hybrid;
pub mod mr;
pub mod nn;
pub mod report;

pub use data::{Dataset, ModelError};
