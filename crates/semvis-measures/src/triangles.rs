//! Triangle counting on undirected CSR graphs by degree ordering (Chiba-Nishizeki / "forward"
//! algorithm), with either sorted-merge or bitset intersections, in parallel with rayon.
//!
//! Every node gets a rank by (degree, id); each edge is kept once, in the list of its lower-ranked
//! end ("forward" lists). Each triangle is then found exactly once, from its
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

/// The degree-ordered forward adjacency of a graph. Nodes are ranked by (degree, id); each edge is
/// kept in the list of its lower-ranked end. Lists are indexed either by rank, holding ranks
/// ([`Forward::by_rank`], for bitset rows whose bits then all lie above the row's own rank), or by
/// node id, holding node ids ([`Forward::by_id`], no relabelling, the neighbour lists stay sorted).
pub struct Forward {
    /// `rank_of[v]`: rank of node `v` (0 = smallest degree).
    pub rank_of: Vec<u32>,
    /// `node_of[r]`: node of rank `r`.
    pub node_of: Vec<u32>,
    /// Whether list indices and entries are ranks (true) or node ids (false).
    pub by_rank: bool,
    /// CSR offsets of the forward lists.
    pub offsets: Vec<u64>,
    /// Concatenated forward lists, each ascending.
    pub targets: Vec<u32>,
}

impl Forward {
    /// Forward lists in rank space: list r holds the ranks > r adjacent to rank r.
    pub fn by_rank(g: &Csr) -> Self {
        Self::build(g, true)
    }

    /// Forward lists in node-id space: list v holds the neighbours of v ranked above v.
    pub fn by_id(g: &Csr) -> Self {
        Self::build(g, false)
    }

    fn build(g: &Csr, by_rank: bool) -> Self {
        let n = g.node_count();
        let mut node_of: Vec<u32> = (0..n as u32).collect();
        node_of.par_sort_unstable_by_key(|&v| (g.degree(v), v));
        let mut rank_of = vec![0u32; n];
        for (r, &v) in node_of.iter().enumerate() {
            rank_of[v as usize] = r as u32;
        }
        let node_at = |i: usize| if by_rank { node_of[i] } else { i as u32 };
        let counts: Vec<u64> = (0..n)
            .into_par_iter()
            .map(|i| {
                let v = node_at(i);
                let rv = rank_of[v as usize];
                g.neighbours(v)
                    .iter()
                    .filter(|&&w| rank_of[w as usize] > rv)
                    .count() as u64
            })
            .collect();
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0u64);
        for c in &counts {
            offsets.push(offsets.last().unwrap() + c);
        }
        let mut targets = vec![0u32; *offsets.last().unwrap() as usize];
        // Hand each list its own slice of `targets`, then fill them in parallel.
        let mut chunks: Vec<&mut [u32]> = Vec::with_capacity(n);
        let mut rest = targets.as_mut_slice();
        for c in &counts {
            let (head, tail) = rest.split_at_mut(*c as usize);
            chunks.push(head);
            rest = tail;
        }
        chunks.into_par_iter().enumerate().for_each(|(i, out)| {
            let v = node_at(i);
            let rv = rank_of[v as usize];
            let kept = g
                .neighbours(v)
                .iter()
                .filter(|&&w| rank_of[w as usize] > rv);
            if by_rank {
                for (o, &w) in out.iter_mut().zip(kept) {
                    *o = rank_of[w as usize];
                }
                out.sort_unstable();
            } else {
                // A subsequence of a sorted list: already ascending.
                for (o, &w) in out.iter_mut().zip(kept) {
                    *o = w;
                }
            }
        });
        Forward {
            rank_of,
            node_of,
            by_rank,
            offsets,
            targets,
        }
    }

    /// Number of lists (nodes).
    pub fn len(&self) -> usize {
        self.node_of.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.node_of.is_empty()
    }

    /// Forward list `r` (of rank `r`, or of node `r` when indexed by id).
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

    /// Estimated work of the bitset method: words ANDed over all forward edges (in rank space a
    /// row of rank s only needs the words from s / 64 on).
    fn bitset_cost(&self) -> u64 {
        let words = self.len().div_ceil(64) as u64;
        self.targets
            .par_iter()
            .map(|&s| {
                let s = if self.by_rank {
                    s
                } else {
                    self.rank_of[s as usize]
                };
                words - s as u64 / 64
            })
            .sum()
    }

    /// The method `Auto` picks: the bitset when it fits in [`MAX_BITSET_BYTES`] and costs less than
    /// a quarter of the merge steps (a word op is several times cheaper than a branchy merge step).
    pub fn choose(&self) -> Intersection {
        let n = self.len() as u64;
        let bytes = n * n.div_ceil(64) * 8;
        // The memory test first: it spares large sparse graphs the cost estimates.
        if bytes <= MAX_BITSET_BYTES && self.bitset_cost() * 4 < self.merge_cost() {
            Intersection::Bitset
        } else {
            Intersection::Merge
        }
    }

    /// Bit rows: row r has bit s set for every s in fwd(r). Needs rank space.
    fn bitset_rows(&self) -> Vec<u64> {
        assert!(self.by_rank, "bitset rows are built in rank space");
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
    let by_id = match how {
        Intersection::Bitset => None,
        _ => Some(Forward::by_id(g)),
    };
    let how = match (&by_id, how) {
        (Some(f), Intersection::Auto) => f.choose(),
        (_, h) => h,
    };
    match (how, by_id) {
        (Intersection::Merge, Some(f)) => (0..f.len() as u32)
            .into_par_iter()
            .map(|r| {
                let fr = f.fwd(r);
                fr.iter().map(|&s| merge_count(fr, f.fwd(s))).sum::<u64>()
            })
            .sum(),
        _ => {
            let f = Forward::by_rank(g);
            let words = f.len().div_ceil(64);
            let bits = f.bitset_rows();
            (0..f.len() as u32)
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
    }
}

/// Number of triangles of `g` (method chosen automatically).
pub fn triangle_count(g: &Csr) -> u64 {
    triangle_count_with(g, Intersection::Auto)
}

/// The number of triangles through each node, `t[v]` (node ids of `g`); their sum is 3x the
/// triangle count. Uses merge intersections.
pub fn local_triangles(g: &Csr) -> Vec<u64> {
    let f = Forward::by_id(g);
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
    counts.into_iter().map(AtomicU64::into_inner).collect()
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
        assert_eq!(
            Forward::by_id(&complete(300)).choose(),
            Intersection::Bitset
        );
        assert_eq!(
            Forward::by_rank(&complete(300)).choose(),
            Intersection::Bitset
        );
        let path: Vec<_> = (0..999u32).map(|u| (u, u + 1)).collect();
        assert_eq!(
            Forward::by_id(&Csr::from_edges(1000, &path)).choose(),
            Intersection::Merge
        );
    }
}
