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
//!
//! # Example
//! Multiple regression recovers an exact linear law, `y = 1 + 2 x1 - 3 x2`, from five rows.
//! ```
//! use semvis_models::mr::Mr;
//! use semvis_models::Dataset;
//!
//! let x = vec![
//!     vec![0.0, 0.0],
//!     vec![1.0, 0.0],
//!     vec![0.0, 1.0],
//!     vec![1.0, 1.0],
//!     vec![2.0, 1.0],
//! ];
//! let y: Vec<f64> = x.iter().map(|r| 1.0 + 2.0 * r[0] - 3.0 * r[1]).collect();
//! let data = Dataset::new(vec!["x1".to_string(), "x2".to_string()], "y", x, y)?;
//! let mr = Mr::fit(&data)?;
//! assert!((mr.intercept - 1.0).abs() < 1e-9);
//! assert!((mr.coefficients[0] - 2.0).abs() < 1e-9);
//! assert!((mr.coefficients[1] + 3.0).abs() < 1e-9);
//! assert!((mr.r_squared - 1.0).abs() < 1e-9);
//! assert!((mr.predict_row(&[3.0, 2.0]) - 1.0).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod data;
pub mod domain;
pub mod eval;
pub mod gp;
pub mod hybrid;
pub mod mr;
pub mod nn;
pub mod report;

pub use data::{Dataset, ModelError};
