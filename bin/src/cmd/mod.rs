//! One module per subcommand.

pub mod analyze;
pub mod completions;
pub mod correlate;
pub mod fractal;
pub mod heightfield;
pub mod hurst;
pub mod manifest;
pub mod merge;
pub mod network;
pub mod phase;
pub mod precision;
pub mod report;
// Run only in `semvis-models` (libtorch); `semvis` parses it and hands it over.
#[allow(dead_code)]
pub mod predict;
// Run only in `semvis-models` (libtorch); `semvis` parses it and hands it over.
#[allow(dead_code)]
pub mod reproduce;
pub mod stats;
pub mod summary;
pub mod synth;
// Run only in `semvis-models` (libtorch); `semvis` parses it and hands it over.
#[allow(dead_code)]
pub mod train;
pub mod triads;
// Run only in `semvis-models` (libtorch); `semvis` parses it and hands it over.
#[allow(dead_code)]
pub mod validate;
pub mod vg1d;
