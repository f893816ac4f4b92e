//! Directed graphs for the directed triad census: a trait over out/in adjacency lists, implemented
//! by the visibility stage's oriented networks and by [`Digraph`] (built from any arc list).

use semvis_visibility::graph::DirectedCsr;

/// Read access to a directed graph with node ids `0..node_count()` and sorted, duplicate-free
/// out- and in-neighbour lists.
pub trait DirectedAdjacency {
    /// Number of nodes.
    fn node_count(&self) -> usize;
    /// The targets of arcs leaving `u`, ascending.
    fn out_neighbours(&self, u: u32) -> &[u32];
    /// The sources of arcs entering `u`, ascending.
    fn in_neighbours(&self, u: u32) -> &[u32];
}

impl DirectedAdjacency for DirectedCsr {
    fn node_count(&self) -> usize {
        DirectedCsr::node_count(self)
    }
    fn out_neighbours(&self, u: u32) -> &[u32] {
        DirectedCsr::out_neighbours(self, u)
    }
    fn in_neighbours(&self, u: u32) -> &[u32] {
        DirectedCsr::in_neighbours(self, u)
    }
}

/// A directed simple graph in CSR form (out- and in-lists), built from arbitrary arcs.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Digraph {
    out_offsets: Vec<u64>,
    out_targets: Vec<u32>,
    in_offsets: Vec<u64>,
    in_sources: Vec<u32>,
}

fn pack(n: usize, mut pairs: Vec<(u32, u32)>) -> (Vec<u64>, Vec<u32>) {
    pairs.sort_unstable();
    pairs.dedup();
    let mut offsets = vec![0u64; n + 1];
    for &(a, _) in &pairs {
        offsets[a as usize + 1] += 1;
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    (offsets, pairs.into_iter().map(|(_, b)| b).collect())
}

impl Digraph {
    /// Builds the graph on `n` nodes from arcs `(from, to)`; loops and repeated arcs are dropped.
    /// An arc and its reverse together form a mutual dyad.
    ///
    /// # Panics
    /// If an endpoint is `>= n` (callers validate ids, e.g. the edge-list reader).
    pub fn from_arcs(n: usize, arcs: &[(u32, u32)]) -> Self {
        assert!(
            arcs.iter()
                .all(|&(a, b)| (a as usize) < n && (b as usize) < n),
            "arc endpoint outside 0..{n}"
        );
        let kept: Vec<(u32, u32)> = arcs.iter().copied().filter(|(a, b)| a != b).collect();
        let (out_offsets, out_targets) = pack(n, kept.clone());
        let (in_offsets, in_sources) = pack(n, kept.into_iter().map(|(a, b)| (b, a)).collect());
        Digraph {
            out_offsets,
            out_targets,
            in_offsets,
            in_sources,
        }
    }

    /// Number of arcs.
    pub fn arc_count(&self) -> u64 {
        self.out_targets.len() as u64
    }

    /// Number of mutual dyads (pairs with arcs both ways).
    pub fn mutual_dyads(&self) -> u64 {
        (0..self.node_count() as u32)
            .map(|u| {
                self.out_neighbours(u)
                    .iter()
                    .filter(|&&v| v > u && self.out_neighbours(v).binary_search(&u).is_ok())
                    .count() as u64
            })
            .sum()
    }

    /// Every arc `(from, to)`, ascending.
    pub fn arcs(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (0..self.node_count() as u32)
            .flat_map(move |u| self.out_neighbours(u).iter().map(move |&v| (u, v)))
    }
}

impl DirectedAdjacency for Digraph {
    fn node_count(&self) -> usize {
        self.out_offsets.len().saturating_sub(1)
    }
    fn out_neighbours(&self, u: u32) -> &[u32] {
        let u = u as usize;
        &self.out_targets[self.out_offsets[u] as usize..self.out_offsets[u + 1] as usize]
    }
    fn in_neighbours(&self, u: u32) -> &[u32] {
        let u = u as usize;
        &self.in_sources[self.in_offsets[u] as usize..self.in_offsets[u + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_sorted_lists_without_loops_or_repeats() {
        let g = Digraph::from_arcs(4, &[(2, 0), (0, 1), (0, 1), (1, 0), (3, 3), (0, 3)]);
        assert_eq!(g.node_count(), 4);
        assert_eq!(g.arc_count(), 4);
        assert_eq!(g.out_neighbours(0), &[1, 3]);
        assert_eq!(g.in_neighbours(0), &[1, 2]);
        assert_eq!(g.in_neighbours(3), &[0]);
        assert_eq!(g.mutual_dyads(), 1);
        assert_eq!(
            g.arcs().collect::<Vec<_>>(),
            vec![(0, 1), (0, 3), (1, 0), (2, 0)]
        );
    }
}
