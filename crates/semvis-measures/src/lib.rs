//! Stage 3 of semvis: measures of visibility networks.
//!
//! - [`graph`]: size, density (the article's eq. 1), degrees, clustering, components.
//! - [`triangles`]: degree-ordered triangle counting (merge or bitset intersections, rayon).
//! - [`triads`]: the 16-type triadic census, undirected (from triangles) and directed
//!   (Batagelj-Mrvar), in u128.
//! - [`digraph`]: directed graphs for the directed census.
//! - [`extrema`]: the "extreme number" (strict local extrema of the height field).
//! - [`edgelist`]: reading "u v" edge lists.

pub mod digraph;
pub mod edgelist;
pub mod extrema;
pub mod graph;
pub mod triads;
pub mod triangles;

pub use digraph::{Digraph, DirectedAdjacency};
pub use extrema::{extreme_number, ExtremeNumber};
pub use graph::{connected_components, degree_histogram, density, measure, GraphMeasures};
pub use triads::{census_report, directed_census, undirected_census, CensusReport, TriadCensus};
pub use triangles::{triangle_count, Intersection};
