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
use std::sync::atomic::{AtomicU64, Ordering};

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

impl std::fmt::Display for Criterion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Criterion {
    type Err = String;

    /// Parses `natural` or `horizontal`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "natural" => Ok(Criterion::Natural),
            "horizontal" => Ok(Criterion::Horizontal),
            other => Err(format!(
                "{other:?} is not a criterion (natural or horizontal)"
            )),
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

/// The HVG of `y` straight into CSR form, without an edge vector or any sort: one stack pass counts
/// the degrees, a second writes every list in place. At step `j` the stack yields the left
/// neighbours of `j` nearest first (they are reversed into ascending order), and each node's right
/// neighbours arrive in ascending order of `j`, so every list comes out sorted.
fn hvg_csr(y: &[f64]) -> Csr {
    let n = y.len();
    // An HVG has at most 2n - 3 edges (n >= 2), so the neighbour array can be allocated before
    // the degrees are known: its pages are touched on another thread while pass 1 runs (fresh
    // pages cost as much as the passes themselves here).
    let cap = 2 * (2 * n).saturating_sub(3);
    let (mut offsets, mut nb) = rayon::join(
        || {
            // Pass 1: the degree of u in offsets[u + 1].
            let mut offsets = vec![0u64; n + 1];
            hvg(y, &mut |t, j| {
                offsets[t as usize + 1] += 1;
                offsets[j as usize + 1] += 1;
            });
            offsets
        },
        || {
            let mut nb = vec![0u32; cap];
            // One store per 4 KiB page faults it in; black_box keeps the store of a zero into
            // zeroed memory from being optimised away.
            for page in nb.chunks_mut(1024) {
                page[0] = std::hint::black_box(0);
            }
            nb
        },
    );
    // Pass 2. `start` is where the list of the current node begins; once its left neighbours are
    // written, offsets[j + 1] becomes the write cursor of its right neighbours, which has
    // advanced to the end of the list (the final offsets[j + 1]) when the pass is over.
    let mut start = 0u64;
    let mut lefts: Vec<u32> = Vec::new();
    let mut step = 0u32;
    let mut flush = |j: u32, lefts: &mut Vec<u32>, offsets: &mut [u64], nb: &mut [u32]| {
        let s = start as usize;
        for (slot, &t) in nb[s..s + lefts.len()].iter_mut().zip(lefts.iter().rev()) {
            *slot = t;
        }
        let degree = offsets[j as usize + 1];
        offsets[j as usize + 1] = start + lefts.len() as u64;
        start += degree;
        lefts.clear();
    };
    hvg(y, &mut |t, j| {
        while step < j {
            flush(step, &mut lefts, &mut offsets, &mut nb);
            step += 1;
        }
        lefts.push(t);
        let c = &mut offsets[t as usize + 1];
        nb[*c as usize] = j;
        *c += 1;
    });
    while (step as usize) < n {
        flush(step, &mut lefts, &mut offsets, &mut nb);
        step += 1;
    }
    nb.truncate(start as usize);
    Csr {
        offsets,
        neighbours: nb,
    }
}

/// Maxima of aligned blocks: `levels[s - 1][b]` is the index of the (leftmost) maximum of
/// `y[b 2^s .. (b + 1) 2^s]` (clipped to the series).
struct MaxPyramid {
    levels: Vec<Vec<u32>>,
}

impl MaxPyramid {
    fn new(y: &[f64]) -> MaxPyramid {
        let mut levels: Vec<Vec<u32>> = Vec::new();
        let mut prev: Vec<u32> = (0..y.len() as u32).collect();
        while prev.len() > 1 {
            let next: Vec<u32> = prev
                .chunks(2)
                .map(|c| match c {
                    [a, b] if y[*b as usize] > y[*a as usize] => *b,
                    [a, ..] => *a,
                    [] => unreachable!("chunks are never empty"),
                })
                .collect();
            levels.push(next.clone());
            prev = next;
        }
        MaxPyramid { levels }
    }

    /// Index of the maximum of the aligned block of `2^s` points starting at `start`.
    #[inline(always)]
    fn block(&self, s: u32, start: usize) -> usize {
        if s == 0 {
            start
        } else {
            self.levels[s as usize - 1][start >> s] as usize
        }
    }

    /// Largest level usable for a block starting at `start` (aligned) and fitting in `len` points.
    #[inline(always)]
    fn fit(&self, start: usize, len: usize) -> u32 {
        let align = if start == 0 {
            63
        } else {
            start.trailing_zeros()
        };
        let size = usize::BITS - 1 - len.leading_zeros();
        align.min(size).min(self.levels.len() as u32)
    }

    /// Index of the leftmost maximum of `y[l..=r]`, in O(log n).
    fn argmax(&self, y: &[f64], l: usize, r: usize) -> usize {
        let mut best = l;
        let mut lo = l;
        while lo <= r {
            let s = self.fit(lo, r + 1 - lo);
            let i = self.block(s, lo);
            if y[i] > y[best] {
                best = i;
            }
            lo += 1 << s;
        }
        best
    }
}

fn nvg<C: Cmp>(y: &[f64], sink: &mut impl FnMut(u32, u32)) {
    let n = y.len();
    if n < 2 {
        return;
    }
    let pyr = MaxPyramid::new(y);
    nvg_interval::<C>(y, &pyr, 0, n - 1, sink);
}

/// Every NVG edge with both ends in `y[l..=r]`, sequentially.
fn nvg_interval<C: Cmp>(
    y: &[f64],
    pyr: &MaxPyramid,
    l: usize,
    r: usize,
    sink: &mut impl FnMut(u32, u32),
) {
    // Explicit stack of inclusive intervals: recursion depth would be n on a monotone series.
    let mut todo: Vec<(usize, usize)> = vec![(l, r)];
    while let Some((l, r)) = todo.pop() {
        if r <= l {
            continue;
        }
        let k = pyr.argmax(y, l, r);
        sweep::<C>(y, pyr, l, r, k, sink);
        if k > l {
            todo.push((l, k - 1));
        }
        if k < r {
            todo.push((k + 1, r));
        }
    }
}

/// Intervals shorter than this are done on one thread (a rayon task costs about a microsecond).
const PAR_MIN: usize = 1 << 13;

/// NVG degrees and edge count of `y[l..=r]` into `deg` (the degrees of `l..=r`), on all threads:
/// after the sweep of an interval's maximum, the smaller side is spawned as a task (or done here
/// if short) and the loop goes on with the larger, so every task writes only its own part of
/// `deg`, the stack depth stays O(log n) and counts do not depend on the number of threads.
fn nvg_counts_par<'s, C: Cmp>(
    scope: &rayon::Scope<'s>,
    ctx: NvgShared<'s>,
    mut l: usize,
    mut r: usize,
    mut deg: &'s mut [u32],
) {
    let NvgShared { y, pyr, .. } = ctx;
    let mut edges = 0u64;
    let seq = |l: usize, r: usize, deg: &mut [u32], edges: &mut u64| {
        nvg_interval::<C>(y, pyr, l, r, &mut |i, j| {
            deg[i as usize - l] += 1;
            deg[j as usize - l] += 1;
            *edges += 1;
        });
    };
    loop {
        debug_assert_eq!(deg.len(), r + 1 - l);
        if r + 1 - l < 2 * ctx.par_min {
            seq(l, r, deg, &mut edges);
            break;
        }
        let k = pyr.argmax(y, l, r);
        sweep::<C>(y, pyr, l, r, k, &mut |i, j| {
            deg[i as usize - l] += 1;
            deg[j as usize - l] += 1;
            edges += 1;
        });
        let (left, rest) = std::mem::take(&mut deg).split_at_mut(k - l);
        let right = &mut rest[1..];
        // Small side: (first, last, degrees); the loop continues on the large side.
        let small = if k - l <= r - k {
            let s = (l, k.wrapping_sub(1), left);
            (l, deg) = (k + 1, right);
            s
        } else {
            let s = (k + 1, r, right);
            (r, deg) = (k - 1, left);
            s
        };
        let (sl, sr, sdeg) = small;
        if sdeg.len() >= ctx.par_min {
            scope.spawn(move |sc| nvg_counts_par::<C>(sc, ctx, sl, sr, sdeg));
        } else if !sdeg.is_empty() {
            seq(sl, sr, sdeg, &mut edges);
        }
    }
    ctx.total.fetch_add(edges, Ordering::Relaxed);
}

/// What every task of [`nvg_counts_par`] shares.
#[derive(Clone, Copy)]
struct NvgShared<'s> {
    y: &'s [f64],
    pyr: &'s MaxPyramid,
    /// Edges found by all tasks.
    total: &'s AtomicU64,
    /// Intervals shorter than this are not split into tasks.
    par_min: usize,
}

/// NVG degrees (into `degrees`, zeroed, one per point) and edge count of `y`, on all threads;
/// intervals shorter than `par_min` points are not split into tasks.
fn nvg_counts<C: Cmp>(y: &[f64], degrees: &mut [u32], par_min: usize) -> u64 {
    let n = y.len();
    if n < 2 {
        return 0;
    }
    let pyr = MaxPyramid::new(y);
    let total = AtomicU64::new(0);
    let ctx = NvgShared {
        y,
        pyr: &pyr,
        total: &total,
        par_min: par_min.max(1),
    };
    rayon::scope(|s| nvg_counts_par::<C>(s, ctx, 0, n - 1, degrees));
    total.into_inner()
}

/// The edges of the maximum `k` of `y[l..=r]` to the points of `l..=r` that see it. The maximum
/// blocks every pair across it, so the rest of the interval's edges lie in `l..k` and `k+1..=r`.
#[inline]
fn sweep<C: Cmp>(
    y: &[f64],
    pyr: &MaxPyramid,
    l: usize,
    r: usize,
    k: usize,
    sink: &mut impl FnMut(u32, u32),
) {
    let yk = y[k];
    if k > l {
        sink((k - 1) as u32, k as u32);
        // Scan left from k keeping the horizon m, the steepest point seen so far. Point j sees
        // k iff NOT y_m (k - j) >= y_j (k - m) + y_k (m - j). A block whose maximum Y fails
        // at its leftmost point p0 fails everywhere (the test is monotone in j since y_m <= y_k)
        // and is skipped whole.
        let mut m = k - 1;
        let mut j = m; // next candidate is j - 1
        while j > l {
            let p = j - 1;
            // Largest aligned block ending at p and starting at or after l.
            let mut sz = pyr.fit(0, p + 1 - l).min((p + 1).trailing_zeros());
            let mut skipped = false;
            while sz > 0 {
                let p0 = p + 1 - (1 << sz);
                let big = y[pyr.block(sz, p0)];
                if C::ge(
                    y[m],
                    (k - p0) as f64,
                    0.0,
                    0.0,
                    big,
                    (k - m) as f64,
                    yk,
                    (m - p0) as f64,
                ) {
                    j = p0;
                    skipped = true;
                    break;
                }
                sz -= 1;
            }
            if skipped {
                continue;
            }
            if !C::ge(
                y[m],
                (k - p) as f64,
                0.0,
                0.0,
                y[p],
                (k - m) as f64,
                yk,
                (m - p) as f64,
            ) {
                sink(p as u32, k as u32);
                m = p;
            }
            j = p;
        }
    }
    if k < r {
        sink(k as u32, (k + 1) as u32);
        // Mirror image: j > m sees k iff NOT y_m (j - k) >= y_k (j - m) + y_j (m - k); a block
        // is tested at its rightmost point p1.
        let mut m = k + 1;
        let mut p = m + 1; // next candidate
        while p <= r {
            let mut sz = pyr.fit(p, r + 1 - p);
            let mut skipped = false;
            while sz > 0 {
                let p1 = p + (1 << sz) - 1;
                let big = y[pyr.block(sz, p)];
                if C::ge(
                    y[m],
                    (p1 - k) as f64,
                    0.0,
                    0.0,
                    yk,
                    (p1 - m) as f64,
                    big,
                    (m - k) as f64,
                ) {
                    p = p1 + 1;
                    skipped = true;
                    break;
                }
                sz -= 1;
            }
            if skipped {
                continue;
            }
            if !C::ge(
                y[m],
                (p - k) as f64,
                0.0,
                0.0,
                yk,
                (p - m) as f64,
                y[p],
                (m - k) as f64,
            ) {
                sink(k as u32, p as u32);
                m = p;
            }
            p += 1;
        }
    }
}

/// The visibility graph of the series `y` (node `i` = `y[i]`).
pub fn visibility_graph(y: &[f64], criterion: Criterion) -> Result<Csr, VisibilityError> {
    check_series(y)?;
    if criterion == Criterion::Horizontal {
        return Ok(hvg_csr(y));
    }
    let mut edges = Vec::with_capacity(y.len() * 3);
    for_each_edge(y, criterion, &mut |i, j| edges.push((i, j)));
    Ok(Csr::from_edges(y.len(), &edges))
}

/// Degrees and edge count of the visibility graph of `y`, storing no edge.
pub fn visibility_counts(y: &[f64], criterion: Criterion) -> Result<Counts, VisibilityError> {
    check_series(y)?;
    let mut degrees = vec![0u32; y.len()];
    if criterion == Criterion::Natural {
        let edges = if plain_is_exact(y.iter().copied(), y.len() as u64) {
            nvg_counts::<Plain>(y, &mut degrees, PAR_MIN)
        } else {
            nvg_counts::<Robust>(y, &mut degrees, PAR_MIN)
        };
        return Ok(Counts { degrees, edges });
    }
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
    fn long_random_walks_match_the_definition() {
        // Long walks make the block skipping work over many levels.
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for trial in 0..6 {
            let n = 150 + 50 * trial;
            let mut v = 0i64;
            let y: Vec<f64> = (0..n)
                .map(|_| {
                    v += rng.gen_range(-3..=3);
                    v as f64
                })
                .collect();
            for c in [Criterion::Natural, Criterion::Horizontal] {
                let g = visibility_graph(&y, c).unwrap();
                assert!(g.edges().collect::<Vec<_>>() == brute(&y, c), "{c:?} n={n}");
            }
        }
    }

    #[test]
    fn direct_hvg_csr_equals_the_sorted_edge_list_build() {
        // Against the generic build (edge vector, per-node sort, dedup) on short series, long
        // walks with plateaus and ties, i.i.d. noise, and monotone runs (one long stack).
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut cases: Vec<Vec<f64>> = vec![
            vec![],
            vec![1.0],
            vec![1.0, 1.0],
            vec![2.0, 1.0, 2.0],
            vec![1.0, 2.0, 3.0],
            vec![3.0, 3.0, 3.0, 3.0],
            (0..500).map(|i| -(i as f64)).collect(),
            (0..500).map(|i| (i / 7) as f64).collect(),
        ];
        for trial in 0..40 {
            let n = rng.gen_range(2..3000);
            let mut v = 0i64;
            cases.push(
                (0..n)
                    .map(|_| {
                        if trial % 2 == 0 {
                            v += rng.gen_range(-2..=2);
                            v as f64
                        } else {
                            rng.gen::<f64>()
                        }
                    })
                    .collect(),
            );
        }
        for y in &cases {
            let mut edges = Vec::new();
            for_each_edge(y, Criterion::Horizontal, &mut |i, j| edges.push((i, j)));
            let want = Csr::from_edges(y.len(), &edges);
            let got = hvg_csr(y);
            assert_eq!(got, want, "n = {}", y.len());
            assert_eq!(visibility_graph(y, Criterion::Horizontal).unwrap(), want);
        }
    }

    /// NVG degrees and edge count by the sequential driver (one explicit stack).
    fn sequential_counts(y: &[f64]) -> (Vec<u32>, u64) {
        let mut deg = vec![0u32; y.len()];
        let mut e = 0u64;
        for_each_edge(y, Criterion::Natural, &mut |i, j| {
            deg[i as usize] += 1;
            deg[j as usize] += 1;
            e += 1;
        });
        (deg, e)
    }

    fn parallel_counts(y: &[f64], par_min: usize, threads: usize) -> (Vec<u32>, u64) {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut deg = vec![0u32; y.len()];
                let e = if plain_is_exact(y.iter().copied(), y.len() as u64) {
                    nvg_counts::<Plain>(y, &mut deg, par_min)
                } else {
                    nvg_counts::<Robust>(y, &mut deg, par_min)
                };
                (deg, e)
            })
    }

    #[test]
    fn parallel_nvg_counts_match_the_definition_and_the_sequential_driver() {
        // Tiny task sizes split every interval into tasks, so the split bookkeeping (which side is
        // spawned, slices of the degrees) is exercised on series small enough for brute force.
        let mut rng = ChaCha8Rng::seed_from_u64(33);
        let mut cases: Vec<Vec<f64>> = vec![
            vec![],
            vec![1.0],
            vec![1.0, 2.0],
            vec![2.0, 1.0, 2.0],
            (0..90).map(|i| i as f64).collect(),
            (0..90).map(|i| -(i as f64) * 0.5).collect(),
            vec![4.0; 70],
            (0..120).map(|i| ((i as f64) * 0.7).sin()).collect(),
        ];
        for trial in 0..30 {
            let n = rng.gen_range(2..160);
            let mut v = 0i64;
            cases.push(
                (0..n)
                    .map(|_| match trial % 3 {
                        0 => {
                            v += rng.gen_range(-3..=3);
                            v as f64
                        }
                        1 => rng.gen_range(0..5) as f64,
                        _ => rng.gen::<f64>(),
                    })
                    .collect(),
            );
        }
        for y in &cases {
            let mut want = vec![0u32; y.len()];
            let b = brute(y, Criterion::Natural);
            for &(i, j) in &b {
                want[i as usize] += 1;
                want[j as usize] += 1;
            }
            for (par_min, threads) in [(1, 1), (1, 3), (2, 2), (5, 2), (64, 2)] {
                let (deg, e) = parallel_counts(y, par_min, threads);
                assert_eq!(e, b.len() as u64, "n = {} par_min {par_min}", y.len());
                assert_eq!(deg, want, "n = {} par_min {par_min}", y.len());
            }
        }
        // Long series with the production task size, on 1, 2 and 4 threads.
        let mut v = 0.0f64;
        let walk: Vec<f64> = (0..60_000)
            .map(|_| {
                v += rng.gen::<f64>() - 0.5;
                v
            })
            .collect();
        let noise: Vec<f64> = (0..60_000).map(|_| rng.gen_range(0..1000) as f64).collect();
        for y in [&walk, &noise] {
            let want = sequential_counts(y);
            for threads in [1, 2, 4] {
                assert!(
                    parallel_counts(y, PAR_MIN, threads) == want,
                    "{threads} threads"
                );
            }
            assert_eq!(
                visibility_counts(y, Criterion::Natural).unwrap().edges,
                want.1
            );
        }
    }

    #[test]
    fn argmax_by_pyramid() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let y: Vec<f64> = (0..100).map(|_| rng.gen_range(0..20) as f64).collect();
        let p = MaxPyramid::new(&y);
        for l in 0..100 {
            for r in l..100 {
                let mut best = l;
                for i in l..=r {
                    if y[i] > y[best] {
                        best = i;
                    }
                }
                assert_eq!(p.argmax(&y, l, r), best);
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
