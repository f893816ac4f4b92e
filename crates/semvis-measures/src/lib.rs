//! Stage 3 of semvis: measures of visibility networks.
//!
//! - [`graph`]: size, density (the article's eq. 1), degrees, clustering, components.
//! - [`triangles`]: degree-ordered triangle counting (merge or bitset intersections, rayon).
//! - [`triads`]: the 16-type triadic census, undirected (from triangles) and directed
//!   (Batagelj-Mrvar), in u128.
//! - [`digraph`]: directed graphs for the directed census.
//! - [`extrema`]: the "extreme number" (strict local extrema of the height field).
//! - [`edgelist`]: reading "u v" edge lists.
//!
//! # Example
//! A triangle 0-1-2 with a pendant edge 2-3. Of its C(4, 3) = 4 triples, {0, 1, 2} is the
//! triangle (type 300), {0, 2, 3} and {1, 2, 3} are paths of two edges (201) and {0, 1, 3} holds
//! the single edge 0-1 (102).
//! ```
//! use semvis_measures::{density, triangle_count, undirected_census};
//! use semvis_visibility::graph::Csr;
//!
//! let g = Csr::from_edges(4, &[(0, 1), (1, 2), (0, 2), (2, 3)]);
//! assert_eq!(triangle_count(&g), 1);
//! assert_eq!(density(4, g.edge_count()), Some(2.0 / 3.0)); // 2m / (n (n - 1))
//! let census = undirected_census(&g);
//! assert_eq!(census.get("300"), Some(1));
//! assert_eq!(census.get("201"), Some(2));
//! assert_eq!(census.get("102"), Some(1));
//! assert_eq!(census.get("003"), Some(0));
//! assert_eq!(census.total(), 4);
//! ```

pub mod digraph;
pub mod edgelist;
pub mod extrema;
pub mod graph;
pub mod particles;
pub mod phase;
pub mod split;
pub mod triads;
pub mod triangles;

pub use digraph::{Digraph, DirectedAdjacency};
pub use extrema::{extreme_number, ExtremeNumber};
pub use graph::{connected_components, degree_histogram, density, measure, GraphMeasures};
pub use triads::{census_report, directed_census, undirected_census, CensusReport, TriadCensus};
pub use triangles::{triangle_count, Intersection};
