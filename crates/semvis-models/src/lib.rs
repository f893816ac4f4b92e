//! Stage 5 of semvis: regressors that predict carbide content from specimen attributes. The only
//! crate linking libtorch.
//!
//! Four models share one interface ([`model::Model`]): multiple regression ([`mr`]), a feed-forward
//! neural network trained with libtorch ([`nn`]), Koza-style genetic programming ([`gp`]) and a
//! hybrid that stacks the three ([`hybrid`]). Every model takes raw feature columns (any scaling
//! happens inside it), predicts, describes itself and serialises to JSON.

pub mod data;
pub mod gp;
pub mod mr;
pub mod nn;

pub use data::{Dataset, ModelError};
pub mod eval;
pub mod hybrid;
pub mod report;
