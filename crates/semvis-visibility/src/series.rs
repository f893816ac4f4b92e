//! 1D visibility graphs of a series: natural (NVG, Lacasa et al. 2008) and horizontal (HVG, Luque et
//! al. 2009).
//!
//! Definitions, for a series `y_0..y_{n-1}` at times `0..n-1` (node id = index in the series):
//! - NVG: `i < j` are joined iff every `k` strictly between has
//!   `y_k < y_j + (y_i - y_j)(j - k)/(j - i)` (strict: a point on the line blocks).
//! - HVG: `i < j` are joined iff every `k` strictly between has `y_k < min(y_i, y_j)`.
//!
//! Consecutive points are always joined. Every comparison is exact (see the crate's exactness notes):
//! the NVG test is multiplied through by `j - i`; the HVG needs no arithmetic.
//!
//! Algorithms: the NVG by divide and conquer on the maximum (the maximum of an interval blocks every
//! pair across it; its visible points are found by one outward scan keeping the steepest "horizon"),
//! O(n log n) on typical series, O(n^2) on monotone ones; the HVG by a stack in O(n).

use crate::exact::{plain_is_exact, Cmp, Plain, Robust};
use crate::graph::{Counts, Csr};
use crate::VisibilityError;

/// Which visibility criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Criterion {
    /// Natural visibility: the straight line between the two points passes strictly above every
    /// point between.
    Natural,
    /// Horizontal visibility: every point between is strictly below both points.
    Horizontal,
}

impl Criterion {
    /// `"natural"` or `"horizontal"`, as in the CLI's JSON.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Natural => "natural",
            Criterion::Horizontal => "horizontal",
        }
    }
}

/// Values beyond this magnitude are refused: the exact arithmetic needs headroom against overflow.
const MAX_ABS: f64 = 1e270;

fn check_series(y: &[f64]) -> Result<(), VisibilityError> {
    if y.len() > u32::MAX as usize {
        return Err(VisibilityError::TooLarge {
            rows: 1,
            cols: y.len(),
        });
    }
    match y.iter().position(|v| !v.is_finite() || v.abs() > MAX_ABS) {
        Some(index) => Err(VisibilityError::NonFinite {
            what: "series",
            index,
        }),
        None => Ok(()),
    }
}

/// Calls `sink(i, j)` (with `i < j`) once for every edge of the visibility graph of `y`. The caller
/// has validated `y` (finite, < 2^32 points).
pub(crate) fn for_each_edge(y: &[f64], criterion: Criterion, sink: &mut impl FnMut(u32, u32)) {
    match criterion {
        Criterion::Horizontal => hvg(y, sink),
        Criterion::Natural => {
            if plain_is_exact(y.iter().copied(), y.len() as u64) {
                nvg::<Plain>(y, sink)
            } else {
                nvg::<Robust>(y, sink)
            }
        }
    }
}

/// Same as [`for_each_edge`] with the arithmetic strategy chosen by the caller.
pub(crate) fn for_each_edge_with<C: Cmp>(
    y: &[f64],
    criterion: Criterion,
    sink: &mut impl FnMut(u32, u32),
) {
    match criterion {
        Criterion::Horizontal => hvg(y, sink),
        Criterion::Natural => nvg::<C>(y, sink),
    }
}

fn hvg(y: &[f64], sink: &mut impl FnMut(u32, u32)) {
    // The stack holds the points still visible from the right, strictly decreasing bottom to top.
    let mut stack: Vec<u32> = Vec::new();
    for (j, &yj) in y.iter().enumerate() {
        let j = j as u32;
        while let Some(&t) = stack.last() {
            sink(t, j);
            let yt = y[t as usize];
            if yt > yj {
                break;
            }
            stack.pop();
            if yt == yj {
                // An equal point blocks everything behind it.
                break;
            }
        }
        stack.push(j);
    }
}

fn nvg<C: Cmp>(y: &[f64], sink: &mut impl FnMut(u32, u32)) {
    let n = y.len();
    if n < 2 {
        return;
    }
    // Explicit stack of inclusive intervals: recursion depth would be n on a monotone series.
    let mut todo: Vec<(usize, usize)> = vec![(0, n - 1)];
    while let Some((l, r)) = todo.pop() {
        if r <= l {
            continue;
        }
        let mut k = l;
        for i in l + 1..=r {
            if y[i] > y[k] {
                k = i;
            }
        }
        let yk = y[k];
        if k > l {
            sink((k - 1) as u32, k as u32);
            let mut m = k - 1; // horizon: the steepest point seen so far from k
            for j in (l..k - 1).rev() {
                // j sees k iff the horizon m lies strictly below the line j-k:
                // NOT y_m (k - j) >= y_j (k - m) + y_k (m - j).
                if !C::ge(
                    y[m],
                    (k - j) as f64,
                    0.0,
                    0.0,
                    y[j],
                    (k - m) as f64,
                    yk,
                    (m - j) as f64,
                ) {
                    sink(j as u32, k as u32);
                    m = j;
                }
            }
            todo.push((l, k - 1));
        }
        if k < r {
            sink(k as u32, (k + 1) as u32);
            let mut m = k + 1;
            for j in k + 2..=r {
                if !C::ge(
                    y[m],
                    (j - k) as f64,
                    0.0,
                    0.0,
                    yk,
                    (j - m) as f64,
                    y[j],
                    (m - k) as f64,
                ) {
                    sink(k as u32, j as u32);
                    m = j;
                }
            }
            todo.push((k + 1, r));
        }
    }
}

/// The visibility graph of the series `y` (node `i` = `y[i]`).
pub fn visibility_graph(y: &[f64], criterion: Criterion) -> Result<Csr, VisibilityError> {
    check_series(y)?;
    let mut edges = Vec::with_capacity(y.len() * 3);
    for_each_edge(y, criterion, &mut |i, j| edges.push((i, j)));
    Ok(Csr::from_edges(y.len(), &edges))
}

/// Degrees and edge count of the visibility graph of `y`, storing no edge.
pub fn visibility_counts(y: &[f64], criterion: Criterion) -> Result<Counts, VisibilityError> {
    check_series(y)?;
    let mut degrees = vec![0u32; y.len()];
    let mut edges = 0u64;
    for_each_edge(y, criterion, &mut |i, j| {
        degrees[i as usize] += 1;
        degrees[j as usize] += 1;
        edges += 1;
    });
    Ok(Counts { degrees, edges })
}

/// Whether `i < j` see each other, by the direct O(j - i) test of the definition, exactly. A
/// reference for the fast algorithms; `y` must be finite.
pub fn visible(y: &[f64], i: usize, j: usize, criterion: Criterion) -> bool {
    assert!(i < j && j < y.len(), "need i < j < len");
    match criterion {
        Criterion::Horizontal => {
            let lo = y[i].min(y[j]);
            (i + 1..j).all(|k| y[k] < lo)
        }
        Criterion::Natural => (i + 1..j).all(|k| {
            // y_k (j - i) < y_i (j - k) + y_j (k - i)
            !Robust::ge(
                y[k],
                (j - i) as f64,
                0.0,
                0.0,
                y[i],
                (j - k) as f64,
                y[j],
                (k - i) as f64,
            )
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(y: &[f64], c: Criterion) -> Vec<(u32, u32)> {
        let mut e = Vec::new();
        for i in 0..y.len() {
            for j in i + 1..y.len() {
                if visible(y, i, j, c) {
                    e.push((i as u32, j as u32));
                }
            }
        }
        e
    }

    #[test]
    fn hand_worked_series() {
        // 3 1 2 4 1: NVG: 0-2 over the valley (line 2.5 > 1), 1-3 over 2 (line 2.5 > 2), the 4
        // blocks everything across it. HVG: 1-3 is blocked (2 is not below min(1, 4)).
        let y = [3.0, 1.0, 2.0, 4.0, 1.0];
        let g = visibility_graph(&y, Criterion::Natural).unwrap();
        assert_eq!(
            g.edges().collect::<Vec<_>>(),
            vec![(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3), (3, 4)]
        );
        let h = visibility_graph(&y, Criterion::Horizontal).unwrap();
        assert_eq!(
            h.edges().collect::<Vec<_>>(),
            vec![(0, 1), (0, 2), (0, 3), (1, 2), (2, 3), (3, 4)]
        );
        // Collinear points block; equal heights block horizontally.
        let line = visibility_graph(&[1.0, 2.0, 3.0], Criterion::Natural).unwrap();
        assert_eq!(line.edge_count(), 2);
        let flat = visibility_graph(&[2.0, 2.0, 2.0], Criterion::Horizontal).unwrap();
        assert_eq!(flat.edge_count(), 2);
    }

    #[test]
    fn fast_algorithms_match_the_definition() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..300 {
            let n = rng.gen_range(1..40);
            // Few distinct integer levels (many ties), or continuous values.
            let y: Vec<f64> = (0..n)
                .map(|_| {
                    if trial % 2 == 0 {
                        rng.gen_range(0..4) as f64
                    } else {
                        rng.gen::<f64>() * 1e-3 + 0.1
                    }
                })
                .collect();
            for c in [Criterion::Natural, Criterion::Horizontal] {
                let g = visibility_graph(&y, c).unwrap();
                assert_eq!(g.edges().collect::<Vec<_>>(), brute(&y, c), "{y:?} {c:?}");
                let counts = visibility_counts(&y, c).unwrap();
                assert_eq!(counts, g.counts());
                // Plain and robust arithmetic agree on exactly representable data.
                if trial % 2 == 0 {
                    let mut a = Vec::new();
                    for_each_edge_with::<Robust>(&y, c, &mut |i, j| a.push((i, j)));
                    assert_eq!(Csr::from_edges(y.len(), &a), g);
                }
            }
        }
    }

    #[test]
    fn bad_values_are_refused() {
        assert_eq!(
            visibility_graph(&[1.0, f64::NAN], Criterion::Natural),
            Err(VisibilityError::NonFinite {
                what: "series",
                index: 1
            })
        );
        assert!(visibility_counts(&[f64::INFINITY], Criterion::Horizontal).is_err());
    }
}
