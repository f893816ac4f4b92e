//! semvis: SEM micrographs to height fields, 3D visibility networks, network and fractal measures,
//! statistics and regressors for the carbide content of laser-hardened steel.
//!
//! This crate is a facade: each pipeline stage lives in a crate of its own, re-exported here under a
//! short name, in pipeline order.

pub use semvis_fractal as fractal;
pub use semvis_image as image;
pub use semvis_measures as measures;
pub use semvis_models as models;
pub use semvis_stats as stats;
pub use semvis_visibility as visibility;

pub mod artefacts;
pub mod demo;
pub mod figures;
pub mod output;
pub mod pipeline;
pub mod report;
pub mod validation;

/// The version of semvis, as written into result files.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit this build was made from (`build.rs`; `unknown` outside a git checkout), as
/// written into result files and printed by `semvis --version`.
pub const COMMIT: &str = env!("SEMVIS_GIT_COMMIT");

/// `VERSION (commit COMMIT)`: the build, in words (`semvis --version`).
pub const BUILD_ID: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (commit ",
    env!("SEMVIS_GIT_COMMIT"),
    ")"
);
