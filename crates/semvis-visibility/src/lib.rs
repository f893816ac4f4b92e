//! Stage 2 of semvis: visibility networks of series and height fields.
//!
//! - [`nodes`]: node sets (all grid points, lattices, random points, strict local extrema).
//! - [`series`]: 1D natural and horizontal visibility graphs (NVG, HVG).
//! - [`ivg`]: image visibility graphs IVG/IHVG with 4 or 8 directions.
//! - [`network`]: the exact 3D visibility network of a height field (definition there).
//! - [`export`]: edge lists and GraphML.
//! - [`input`]: reading series and node lists (.npy, text).
//! - [`graph`]: the results: [`graph::Csr`] adjacency (u32 ids), its orientation
//!   [`graph::DirectedCsr`], and [`graph::Counts`] (degrees and edge count only).

pub mod export;
pub mod graph;
pub mod input;
pub mod ivg;
pub mod network;
pub mod nodes;
pub mod series;

mod exact;

mod error;
pub use error::VisibilityError;

pub use series::Criterion;

/// Which network the `network` command builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// The exact 3D visibility network ([`network`]).
    ThreeD,
    /// Image visibility graph with row, column and both diagonals ([`ivg`]).
    Ivg8,
    /// Image visibility graph with row and column only ([`ivg`]).
    Ivg4,
}

impl Kind {
    /// `"3d"`, `"ivg8"` or `"ivg4"`, as in the CLI.
    pub fn name(self) -> &'static str {
        match self {
            Kind::ThreeD => "3d",
            Kind::Ivg8 => "ivg8",
            Kind::Ivg4 => "ivg4",
        }
    }
}

impl std::str::FromStr for Kind {
    type Err = String;

    /// Parses `3d`, `ivg8` or `ivg4`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "3d" => Ok(Kind::ThreeD),
            "ivg8" => Ok(Kind::Ivg8),
            "ivg4" => Ok(Kind::Ivg4),
            other => Err(format!(
                "unknown network kind {other:?} (expected 3d, ivg8 or ivg4)"
            )),
        }
    }
}
