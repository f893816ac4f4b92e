//! Stage 5 of semvis: regressors that predict carbide content. The only crate linking libtorch.

pub mod mlp;
