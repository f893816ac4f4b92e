//! One module per subcommand.

pub mod analyze;
pub mod correlate;
pub mod fractal;
pub mod heightfield;
pub mod hurst;
pub mod network;
pub mod precision;
pub mod predict;
pub mod reproduce;
pub mod stats;
pub mod summary;
pub mod synth;
pub mod train;
pub mod triads;
pub mod vg1d;
