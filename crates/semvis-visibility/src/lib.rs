//! Stage 2 of semvis: visibility networks of series and height fields.
//!
//! - [`nodes`]: node sets (all grid points, lattices, random points, strict local extrema).
//! - [`series`]: 1D natural and horizontal visibility graphs (NVG, HVG).
//! - [`ivg`]: image visibility graphs IVG/IHVG with 4 or 8 directions.
//! - [`network`]: the exact 3D visibility network of a height field (definition there).
//! - [`graph`]: the results: [`graph::Csr`] adjacency (u32 ids), its orientation
//!   [`graph::DirectedCsr`], and [`graph::Counts`] (degrees and edge count only).

pub mod graph;
pub mod ivg;
pub mod network;
pub mod nodes;
pub mod series;

mod exact;

mod error;
pub use error::VisibilityError;

pub use series::Criterion;
