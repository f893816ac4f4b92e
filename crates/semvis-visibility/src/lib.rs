//! Stage 2 of semvis: visibility networks of series and height fields.
//!
//! - [`nodes`]: node sets (all grid points, lattices, random points, strict local extrema).
//! - [`graph`]: the results: [`graph::Csr`] adjacency (u32 ids), its orientation
//!   [`graph::DirectedCsr`], and [`graph::Counts`] (degrees and edge count only).

pub mod graph;
pub mod nodes;

mod error;
pub use error::VisibilityError;

/// Whether points `i < j` of the series `y` (at times `i` and `j`) see each other by the natural
/// visibility criterion of Lacasa et al. (2008): every `k` strictly between has
/// `y_k < y_j + (y_i - y_j)(j - k)/(j - i)`. Decided exactly by multiplying through by `j - i`.
///
/// This is the direct O(j - i) test, used as a reference for the fast algorithms.
pub fn naturally_visible(y: &[f64], i: usize, j: usize) -> bool {
    assert!(i < j && j < y.len(), "need i < j < len");
    let span = (j - i) as f64;
    (i + 1..j).all(|k| y[k] * span < y[j] * span + (y[i] - y[j]) * (j - k) as f64)
}
