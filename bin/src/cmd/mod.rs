//! One module per subcommand.

pub mod summary;
pub mod correlate;
pub mod heightfield;
pub mod precision;
pub mod reproduce;
pub mod stats;
pub mod triads;
pub mod fractal;
pub mod hurst;
pub mod network;
pub mod vg1d;
pub mod analyze;
pub mod synth;
pub mod train;
pub mod predict;
