//! Stage 2 of semvis: visibility networks of series and height fields.
//!
//! - [`series`]: 1D natural and horizontal visibility graphs (NVG, HVG) of a series.
//! - [`ivg`]: image visibility graphs IVG/IHVG with 4 or 8 directions (Lacasa & Iacovacci 2017).
//! - [`network`]: the exact 3D visibility network of a height field; its definition (segment above
//!   the linearly interpolated terrain at every grid-line crossing strictly between the ends, ties
//!   block) and the argument for its exactness are in that module's docs.
//! - [`nodes`]: node sets (all grid points, lattices, random points, strict local extrema).
//! - [`graph`]: the results: [`graph::Csr`] adjacency (u32 ids), its orientation
//!   [`graph::DirectedCsr`], and [`graph::Counts`] (degrees and edge count only, O(n) memory).
//! - [`export`]: edge lists and GraphML; [`input`]: reading series and node lists (.npy, text).
//!
//! Every visibility decision is exact: each test is a comparison of integer-weighted sums of
//! heights, decided by plain f64 arithmetic where the data provably leave no room for rounding
//! (all 8- and 16-bit micrographs) and by filtered exact expansion arithmetic otherwise. Node ids
//! are positions in the node list (row-major for all grid points; the series index in 1D).
//!
//! # Example
//! The series 3, 1, 2, 4. Naturally every pair sees each other (the lines 3-2, 1-4 and 3-4 pass
//! above the points between), so the NVG is the complete graph on 4 nodes; horizontally 1 and 4 do
//! not (2 is not below min(1, 4)), so the HVG has 5 edges.
//! ```
//! use semvis_visibility::series::visibility_graph;
//! use semvis_visibility::Criterion;
//!
//! let y = [3.0, 1.0, 2.0, 4.0];
//! let nvg = visibility_graph(&y, Criterion::Natural)?;
//! assert_eq!(nvg.edge_count(), 6);
//! let hvg = visibility_graph(&y, Criterion::Horizontal)?;
//! assert_eq!(hvg.edge_count(), 5);
//! assert!(!hvg.has_edge(1, 3));
//! assert_eq!(hvg.degrees(), vec![3, 2, 3, 2]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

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
