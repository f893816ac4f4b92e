//! End-to-end tests of the `semvis` and `semvis-models` executables, one module per subject; the
//! helpers they share (running the programs, JSON, `.npy` writers, data paths) are in `common`.

mod common;

mod analyze;
mod binaries;
mod browser;
mod commands;
mod fractal;
mod fuzz_corpus;
mod image;
mod input_limits;
mod integrity;
mod measures;
mod models;
mod phase;
mod report;
mod shards;
mod tutorial;
mod visibility;
