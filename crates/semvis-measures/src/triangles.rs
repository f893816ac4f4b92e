//! Triangle counting on undirected CSR graphs by degree ordering (Chiba-Nishizeki / "forward"
//! algorithm), with either sorted-merge or bitset intersections, in parallel with rayon.
//!
//! Every node gets a rank by (degree, id); each edge is kept once, in the list of its lower-ranked
//! end ("forward" lists, sorted by rank). Each triangle is then found exactly once, from its
//! lowest-ranked node r and its middle node s, as an element of fwd(r) ∩ fwd(s). Degree ordering
//! bounds every forward list by sqrt(2m), so the work is O(m^1.5) at worst.

use rayon::prelude::*;
use semvis_visibility::graph::Csr;
use std::sync::atomic::{AtomicU64, Ordering};

/// How fwd(r) ∩ fwd(s) is counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Intersection {
    /// Pick the cheaper of the two from the graph's forward-list sizes (and bitset memory).
    #[default]
    Auto,
    /// Two-pointer merge of sorted lists: O(|fwd(r)| + |fwd(s)|) per edge; for sparse graphs.
    Merge,
    /// AND + popcount of n-bit rows: O(n / 64) words per edge; for dense graphs (n^2 / 8 bytes).
    Bitset,
}

/// Largest bitset (n^2 / 8 bytes) the `Auto` choice will allocate, in bytes.
pub const MAX_BITSET_BYTES: u64 = 512 << 20;

/// The degree-ordered forward adjacency of a graph, in rank space.
pub struct Forward {
    /// `rank_of[v]`: rank of node `v` (0 = smallest degree).
    pub rank_of: Vec<u32>,
    /// `node_of[r]`: node of rank `r`.
    pub node_of: Vec<u32>,
    /// CSR offsets of the forward lists, indexed by rank.
    pub offsets: Vec<u64>,
    /// Concatenated forward lists: the ranks > r adjacent to rank r, ascending.
    pub targets: Vec<u32>,
}

impl Forward {
    /// Orients every edge of `g` from its lower- to its higher-ranked end.
    pub fn new(g: &Csr) -> Self {
        let n = g.node_count();
        let mut node_of: Vec<u32> = (0..n as u32).collect();
        node_of.par_sort_unstable_by_key(|&v| (g.degree(v), v));
        let mut rank_of = vec![0u32; n];
        for (r, &v) in node_of.iter().enumerate() {
            rank_of[v as usize] = r as u32;
        }
        let lists: Vec<Vec<u32>> = node_of
            .par_iter()
            .enumerate()
            .map(|(r, &v)| {
                let mut l: Vec<u32> = g
                    .neighbours(v)
                    .iter()
                    .map(|&w| rank_of[w as usize])
                    .filter(|&s| s as usize > r)
                    .collect();
                l.sort_unstable();
                l
            })
            .collect();
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0u64);
        for l in &lists {
            offsets.push(offsets.last().unwrap() + l.len() as u64);
        }
        let targets = lists.concat();
        Forward {
            rank_of,
            node_of,
            offsets,
            targets,
        }
    }

    /// Number of ranks (nodes).
    pub fn len(&self) -> usize {
        self.node_of.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.node_of.is_empty()
    }

    /// Forward list of rank `r`.
    pub fn fwd(&self, r: u32) -> &[u32] {
        &self.targets[self.offsets[r as usize] as usize..self.offsets[r as usize + 1] as usize]
    }

    /// Estimated work of the merge method: sum over forward edges of |fwd(r)| + |fwd(s)|.
    fn merge_cost(&self) -> u64 {
        (0..self.len() as u32)
            .into_par_iter()
            .map(|r| {
                let f = self.fwd(r);
                f.iter()
                    .map(|&s| (f.len() + self.fwd(s).len()) as u64)
                    .sum::<u64>()
            })
            .sum()
    }

    /// Estimated work of the bitset method: words ANDed over all forward edges.
    fn bitset_cost(&self) -> u64 {
        let words = self.len().div_ceil(64) as u64;
        self.targets
            .par_iter()
            .map(|&s| words - s as u64 / 64)
            .sum()
    }

    /// The method `Auto` picks: the bitset when it fits in [`MAX_BITSET_BYTES`] and costs less than
    /// a quarter of the merge steps (a word op is several times cheaper than a branchy merge step).
    pub fn choose(&self) -> Intersection {
        let n = self.len() as u64;
        let bytes = n * n.div_ceil(64) * 8;
        if bytes <= MAX_BITSET_BYTES && self.bitset_cost() * 4 < self.merge_cost() {
            Intersection::Bitset
        } else {
            Intersection::Merge
        }
    }

    /// Bit rows: row r has bit s set for every s in fwd(r).
    fn bitset_rows(&self) -> Vec<u64> {
        let words = self.len().div_ceil(64);
        let mut bits = vec![0u64; self.len() * words];
        bits.par_chunks_mut(words.max(1))
            .enumerate()
            .for_each(|(r, row)| {
                for &s in self.fwd(r as u32) {
                    row[s as usize / 64] |= 1 << (s % 64);
                }
            });
        bits
    }
}

/// Number of common elements of two ascending lists.
pub fn merge_count(a: &[u32], b: &[u32]) -> u64 {
    let (mut i, mut j, mut c) = (0, 0, 0u64);
    while i < a.len() && j < b.len() {
        let (x, y) = (a[i], b[j]);
        c += (x == y) as u64;
        i += (x <= y) as usize;
        j += (y <= x) as usize;
    }
    c
}

/// Number of triangles of `g`, with the intersection method `how`.
pub fn triangle_count_with(g: &Csr, how: Intersection) -> u64 {
    let f = Forward::new(g);
    let how = match how {
        Intersection::Auto => f.choose(),
        h => h,
    };
    let n = f.len() as u32;
    match how {
        Intersection::Bitset => {
            let words = f.len().div_ceil(64);
            let bits = f.bitset_rows();
            (0..n)
                .into_par_iter()
                .map(|r| {
                    let row_r = &bits[r as usize * words..(r as usize + 1) * words];
                    f.fwd(r)
                        .iter()
                        .map(|&s| {
                            // Row s only has bits > s: start at its word.
                            let from = s as usize / 64;
                            let row_s = &bits[s as usize * words + from..(s as usize + 1) * words];
                            row_r[from..]
                                .iter()
                                .zip(row_s)
                                .map(|(a, b)| (a & b).count_ones() as u64)
                                .sum::<u64>()
                        })
                        .sum::<u64>()
                })
                .sum()
        }
        _ => (0..n)
            .into_par_iter()
            .map(|r| {
                let fr = f.fwd(r);
                fr.iter().map(|&s| merge_count(fr, f.fwd(s))).sum::<u64>()
            })
            .sum(),
    }
}

/// Number of triangles of `g` (method chosen automatically).
pub fn triangle_count(g: &Csr) -> u64 {
    triangle_count_with(g, Intersection::Auto)
}

/// The number of triangles through each node, `t[v]` (node ids of `g`); their sum is 3x the
/// triangle count. Uses merge intersections.
pub fn local_triangles(g: &Csr) -> Vec<u64> {
    let f = Forward::new(g);
    let counts: Vec<AtomicU64> = (0..f.len()).map(|_| AtomicU64::new(0)).collect();
    (0..f.len() as u32).into_par_iter().for_each(|r| {
        let fr = f.fwd(r);
        let mut own = 0u64;
        for &s in fr {
            let fs = f.fwd(s);
            let (mut i, mut j, mut here) = (0, 0, 0u64);
            while i < fr.len() && j < fs.len() {
                let (x, y) = (fr[i], fs[j]);
                if x == y {
                    here += 1;
                    counts[x as usize].fetch_add(1, Ordering::Relaxed);
                }
                i += (x <= y) as usize;
                j += (y <= x) as usize;
            }
            own += here;
            counts[s as usize].fetch_add(here, Ordering::Relaxed);
        }
        counts[r as usize].fetch_add(own, Ordering::Relaxed);
    });
    // Back from ranks to node ids.
    let by_rank: Vec<u64> = counts.into_iter().map(AtomicU64::into_inner).collect();
    f.rank_of.iter().map(|&r| by_rank[r as usize]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn complete(n: u32) -> Csr {
        let e: Vec<_> = (0..n)
            .flat_map(|u| (u + 1..n).map(move |v| (u, v)))
            .collect();
        Csr::from_edges(n as usize, &e)
    }

    #[test]
    fn hand_worked_triangles() {
        // K5 has C(5,3) = 10 triangles, 6 through each node; K100 has 161700.
        for how in [
            Intersection::Merge,
            Intersection::Bitset,
            Intersection::Auto,
        ] {
            assert_eq!(triangle_count_with(&complete(5), how), 10);
            assert_eq!(triangle_count_with(&complete(100), how), 161_700);
            assert_eq!(triangle_count_with(&Csr::empty(0), how), 0);
        }
        assert_eq!(local_triangles(&complete(5)), vec![6; 5]);
        // Two triangles sharing edge 1-2 (a diamond) plus a pendant node 4.
        let g = Csr::from_edges(5, &[(0, 1), (0, 2), (1, 2), (1, 3), (2, 3), (3, 4)]);
        assert_eq!(triangle_count(&g), 2);
        assert_eq!(local_triangles(&g), vec![1, 2, 2, 1, 0]);
        assert_eq!(merge_count(&[1, 3, 5, 7], &[2, 3, 4, 7, 9]), 2);
    }

    #[test]
    fn auto_picks_bitset_for_dense_and_merge_for_sparse() {
        assert_eq!(Forward::new(&complete(300)).choose(), Intersection::Bitset);
        let path: Vec<_> = (0..999u32).map(|u| (u, u + 1)).collect();
        assert_eq!(
            Forward::new(&Csr::from_edges(1000, &path)).choose(),
            Intersection::Merge
        );
    }
}
