//! Graph types of the visibility networks: CSR adjacency with u32 node ids, its directed orientation,
//! and counts only (degrees and edge count).

use petgraph::graph::UnGraph;

/// An undirected simple graph in compressed sparse row form. Node ids are `0..node_count()`; every
/// undirected edge `{u, v}` is stored twice (in the lists of `u` and of `v`), and each neighbour list
/// is sorted ascending, without duplicates or self-loops.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Csr {
    /// `offsets[u]..offsets[u + 1]` is the range of `neighbours` holding the neighbours of `u`;
    /// `offsets.len() == node_count() + 1`.
    pub offsets: Vec<u64>,
    /// Concatenated sorted neighbour lists; length `2 * edge_count()`.
    pub neighbours: Vec<u32>,
}

impl Csr {
    /// A graph on `n` nodes with no edges.
    pub fn empty(n: usize) -> Self {
        Csr {
            offsets: vec![0; n + 1],
            neighbours: Vec::new(),
        }
    }

    /// Builds the graph from undirected edges in any order and orientation. Self-loops and
    /// duplicates (in either orientation) are dropped.
    ///
    /// # Panics
    /// If an endpoint is `>= n` (a programming error: callers produce ids from their node lists).
    pub fn from_edges(n: usize, edges: &[(u32, u32)]) -> Self {
        let mut deg = vec![0u64; n + 1];
        for &(u, v) in edges {
            assert!(
                (u as usize) < n && (v as usize) < n,
                "edge ({u}, {v}) outside 0..{n}"
            );
            if u != v {
                deg[u as usize] += 1;
                deg[v as usize] += 1;
            }
        }
        let mut offsets = vec![0u64; n + 1];
        for u in 0..n {
            offsets[u + 1] = offsets[u] + deg[u];
        }
        let mut pos: Vec<u64> = offsets[..n].to_vec();
        let mut nb = vec![0u32; offsets[n] as usize];
        for &(u, v) in edges {
            if u != v {
                nb[pos[u as usize] as usize] = v;
                pos[u as usize] += 1;
                nb[pos[v as usize] as usize] = u;
                pos[v as usize] += 1;
            }
        }
        // Sort and deduplicate each list, then compact.
        let mut out_offsets = vec![0u64; n + 1];
        let mut w = 0usize;
        for u in 0..n {
            let (a, b) = (offsets[u] as usize, offsets[u + 1] as usize);
            nb[a..b].sort_unstable();
            let mut last = None;
            for k in a..b {
                let x = nb[k];
                if last != Some(x) {
                    nb[w] = x;
                    w += 1;
                    last = Some(x);
                }
            }
            out_offsets[u + 1] = w as u64;
        }
        nb.truncate(w);
        Csr {
            offsets: out_offsets,
            neighbours: nb,
        }
    }

    /// Builds the graph from neighbour lists in which every undirected edge `{u, v}` appears once:
    /// as `v` in `lists[u]` or as `u` in `lists[v]`, in any order (the all-pairs network and the
    /// sweep produce them so). Each adjacency list is sorted in parallel.
    ///
    /// # Panics
    /// If an id is `>= lists.len()` (a programming error).
    pub fn from_neighbour_lists(lists: &[Vec<u32>]) -> Self {
        use rayon::prelude::*;
        let n = lists.len();
        let mut deg = vec![0u64; n];
        for (u, list) in lists.iter().enumerate() {
            deg[u] += list.len() as u64;
            for &v in list {
                deg[v as usize] += 1;
            }
        }
        let mut offsets = vec![0u64; n + 1];
        for u in 0..n {
            offsets[u + 1] = offsets[u] + deg[u];
        }
        let mut pos: Vec<u64> = offsets[..n].to_vec();
        let mut nb = vec![0u32; offsets[n] as usize];
        for (u, list) in lists.iter().enumerate() {
            for &v in list {
                debug_assert_ne!(u, v as usize);
                nb[pos[u] as usize] = v;
                pos[u] += 1;
                nb[pos[v as usize] as usize] = u as u32;
                pos[v as usize] += 1;
            }
        }
        let mut slices: Vec<&mut [u32]> = Vec::with_capacity(n);
        let mut rest = &mut nb[..];
        for &d in &deg {
            let (head, tail) = rest.split_at_mut(d as usize);
            slices.push(head);
            rest = tail;
        }
        slices.par_iter_mut().for_each(|s| s.sort_unstable());
        Csr {
            offsets,
            neighbours: nb,
        }
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> u64 {
        self.neighbours.len() as u64 / 2
    }

    /// The neighbours of `u`, ascending.
    pub fn neighbours(&self, u: u32) -> &[u32] {
        let u = u as usize;
        &self.neighbours[self.offsets[u] as usize..self.offsets[u + 1] as usize]
    }

    /// The degree of `u`.
    pub fn degree(&self, u: u32) -> usize {
        let u = u as usize;
        (self.offsets[u + 1] - self.offsets[u]) as usize
    }

    /// Degrees of all nodes.
    pub fn degrees(&self) -> Vec<u32> {
        self.offsets
            .windows(2)
            .map(|w| (w[1] - w[0]) as u32)
            .collect()
    }

    /// Whether `u` and `v` are adjacent (binary search in the list of `u`).
    pub fn has_edge(&self, u: u32, v: u32) -> bool {
        self.neighbours(u).binary_search(&v).is_ok()
    }

    /// Every edge once, as `(u, v)` with `u < v`, ascending by `u` then `v`.
    pub fn edges(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (0..self.node_count() as u32).flat_map(move |u| {
            let nb = self.neighbours(u);
            let start = nb.partition_point(|&v| v <= u);
            nb[start..].iter().map(move |&v| (u, v))
        })
    }

    /// The degrees and edge count alone.
    pub fn counts(&self) -> Counts {
        Counts {
            degrees: self.degrees(),
            edges: self.edge_count(),
        }
    }

    /// The same graph as a petgraph `UnGraph` (node index = node id, each edge once).
    pub fn to_petgraph(&self) -> UnGraph<(), ()> {
        let mut g = UnGraph::with_capacity(self.node_count(), self.edge_count() as usize);
        for _ in 0..self.node_count() {
            g.add_node(());
        }
        for (u, v) in self.edges() {
            g.add_edge(u.into(), v.into(), ());
        }
        g
    }

    /// The orientation of every edge from the lower to the higher node (see [`DirectedCsr`]).
    /// `height[u]` is the height of node `u` (e.g. Z at its grid point).
    pub fn orient_by_height(&self, height: &[f32]) -> DirectedCsr {
        assert_eq!(height.len(), self.node_count(), "one height per node");
        let n = self.node_count();
        let mut out_lists: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut in_lists: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (u, v) in self.edges() {
            let (from, to) = if lower(height, u, v) { (u, v) } else { (v, u) };
            out_lists[from as usize].push(to);
            in_lists[to as usize].push(from);
        }
        for l in out_lists.iter_mut().chain(in_lists.iter_mut()) {
            l.sort_unstable();
        }
        DirectedCsr {
            out: pack(&out_lists),
            inc: pack(&in_lists),
        }
    }
}

/// Whether node `u` is "lower" than node `v`: lower height, ties broken by the smaller node id.
fn lower(height: &[f32], u: u32, v: u32) -> bool {
    let (hu, hv) = (height[u as usize], height[v as usize]);
    hu < hv || (hu == hv && u < v)
}

fn pack(lists: &[Vec<u32>]) -> (Vec<u64>, Vec<u32>) {
    let mut offsets = Vec::with_capacity(lists.len() + 1);
    offsets.push(0u64);
    let mut nb = Vec::with_capacity(lists.iter().map(Vec::len).sum());
    for l in lists {
        nb.extend_from_slice(l);
        offsets.push(nb.len() as u64);
    }
    (offsets, nb)
}

/// A directed graph: each undirected edge of a visibility network oriented from its lower to its
/// higher node (lower height; equal heights ordered by node id), for the directed triad census.
/// Both out- and in-neighbour lists are kept, each sorted ascending.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DirectedCsr {
    /// (offsets, targets) of the out-lists.
    out: (Vec<u64>, Vec<u32>),
    /// (offsets, sources) of the in-lists.
    inc: (Vec<u64>, Vec<u32>),
}

impl DirectedCsr {
    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.out.0.len().saturating_sub(1)
    }

    /// Number of arcs (= undirected edges of the source graph).
    pub fn arc_count(&self) -> u64 {
        self.out.1.len() as u64
    }

    /// The nodes `v` with an arc `u -> v`, ascending.
    pub fn out_neighbours(&self, u: u32) -> &[u32] {
        let u = u as usize;
        &self.out.1[self.out.0[u] as usize..self.out.0[u + 1] as usize]
    }

    /// The nodes `w` with an arc `w -> u`, ascending.
    pub fn in_neighbours(&self, u: u32) -> &[u32] {
        let u = u as usize;
        &self.inc.1[self.inc.0[u] as usize..self.inc.0[u + 1] as usize]
    }

    /// Every arc `(from, to)`, ascending by `from` then `to`.
    pub fn arcs(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (0..self.node_count() as u32)
            .flat_map(move |u| self.out_neighbours(u).iter().map(move |&v| (u, v)))
    }
}

/// The counts-only result of a network: degree of every node and the number of edges, in O(n)
/// memory (no edge is stored).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Counts {
    /// `degrees[u]` is the degree of node `u`.
    pub degrees: Vec<u32>,
    /// Number of undirected edges (half the degree sum).
    pub edges: u64,
}

impl Counts {
    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.degrees.len()
    }

    /// Density `2 m / (n (n - 1))`; `None` for fewer than 2 nodes.
    pub fn density(&self) -> Option<f64> {
        let n = self.degrees.len() as f64;
        (self.degrees.len() >= 2).then(|| 2.0 * self.edges as f64 / (n * (n - 1.0)))
    }

    /// Mean degree `2 m / n`; `None` for an empty graph.
    pub fn mean_degree(&self) -> Option<f64> {
        (!self.degrees.is_empty()).then(|| 2.0 * self.edges as f64 / self.degrees.len() as f64)
    }

    /// Largest degree (0 for an empty graph).
    pub fn max_degree(&self) -> u32 {
        self.degrees.iter().copied().max().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csr_from_edges_sorts_dedups_and_round_trips() {
        let g = Csr::from_edges(5, &[(3, 1), (0, 1), (1, 3), (4, 0), (2, 2), (1, 0)]);
        assert_eq!(g.node_count(), 5);
        assert_eq!(g.edge_count(), 3);
        assert_eq!(g.neighbours(1), &[0, 3]);
        assert_eq!(g.neighbours(0), &[1, 4]);
        assert_eq!(g.degree(2), 0);
        assert_eq!(g.edges().collect::<Vec<_>>(), vec![(0, 1), (0, 4), (1, 3)]);
        let upper = vec![vec![1, 4], vec![3], vec![], vec![], vec![]];
        assert_eq!(Csr::from_neighbour_lists(&upper), g);
        // Each edge once, in either list and any order (as the sweep gives them).
        let mixed = vec![vec![4], vec![0], vec![], vec![1], vec![]];
        assert_eq!(Csr::from_neighbour_lists(&mixed), g);
        let p = g.to_petgraph();
        assert_eq!((p.node_count(), p.edge_count()), (5, 3));
        assert!(p.contains_edge(3.into(), 1.into()));
        let c = g.counts();
        assert_eq!(c.degrees, vec![2, 2, 0, 1, 1]);
        assert_eq!(c.density(), Some(0.3));
        assert_eq!(c.max_degree(), 2);
    }

    #[test]
    fn orientation_lower_to_higher_ties_by_id() {
        let g = Csr::from_edges(3, &[(0, 1), (1, 2), (0, 2)]);
        let d = g.orient_by_height(&[5.0, 5.0, 1.0]);
        assert_eq!(d.arcs().collect::<Vec<_>>(), vec![(0, 1), (2, 0), (2, 1)]);
        assert_eq!(d.in_neighbours(1), &[0, 2]);
        assert_eq!(d.out_neighbours(2), &[0, 1]);
        assert_eq!(d.arc_count(), 3);
    }
}
