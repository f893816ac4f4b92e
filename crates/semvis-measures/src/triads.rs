//! The triadic census: how many of the C(n, 3) node triples form each of the 16 isomorphism classes
//! of directed triads, in the standard MAN order (Holland & Leinhardt; M mutual, A asymmetric,
//! N null dyads, then D/U/C/T letters).
//!
//! Undirected graphs (every edge a mutual dyad) only have 003, 102, 201 and 300, which follow from
//! the triangle count T, the edge count m and the degrees: 300 = T, 201 = sum C(d, 2) - 3T,
//! 102 = m (n - 2) - 2 * 201 - 3T, 003 = C(n, 3) minus the rest. Directed graphs use the
//! O(m * max degree) algorithm of Batagelj & Mrvar (2001), parallel over nodes. Counts are u128:
//! C(n, 3) exceeds 2^64 from n of about 4.8 million.

use crate::digraph::DirectedAdjacency;
use crate::triangles::{triangle_count_with, Intersection};
use rayon::prelude::*;
use semvis_visibility::graph::Csr;

/// The 16 triad types in the standard order; `TriadCensus::counts[i]` counts `NAMES[i]`.
pub const NAMES: [&str; 16] = [
    "003", "012", "102", "021D", "021U", "021C", "111D", "111U", "030T", "030C", "201", "120D",
    "120U", "120C", "210", "300",
];

/// Counts of the 16 triad types, indexed as [`NAMES`]; they sum to C(n, 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TriadCensus {
    /// `counts[i]` is the number of triads of type `NAMES[i]`.
    pub counts: [u128; 16],
}

impl TriadCensus {
    /// The count of the type called `name` (e.g. "300"); `None` for an unknown name.
    pub fn get(&self, name: &str) -> Option<u128> {
        NAMES
            .iter()
            .position(|&n| n == name)
            .map(|i| self.counts[i])
    }

    /// Sum of all 16 counts (C(n, 3) for a census of n nodes).
    pub fn total(&self) -> u128 {
        self.counts.iter().sum()
    }

    /// (name, count) pairs in the standard order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, u128)> + '_ {
        NAMES.iter().copied().zip(self.counts.iter().copied())
    }
}

/// Serialised as an object from type name to count, in the standard order.
impl serde::Serialize for TriadCensus {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(16))?;
        for (name, count) in self.iter() {
            m.serialize_entry(name, &count)?;
        }
        m.end()
    }
}

/// C(n, 3), the number of node triples.
pub fn triples(n: u64) -> u128 {
    let n = n as u128;
    if n < 3 {
        0
    } else {
        n * (n - 1) * (n - 2) / 6
    }
}

/// Census of an undirected graph from its triangle count (computed with `how`), edges and degrees.
pub fn undirected_census_with(g: &Csr, how: Intersection) -> TriadCensus {
    undirected_census_from_triangles(g, triangle_count_with(g, how))
}

/// Census of an undirected graph whose triangle count `triangles` is already known (it must be
/// that of `g`): the remaining types follow from the edge count and the degrees in O(n).
pub fn undirected_census_from_triangles(g: &Csr, triangles: u64) -> TriadCensus {
    let n = g.node_count() as u128;
    let m = g.edge_count() as u128;
    let t = triangles as u128;
    // Connected triples (paths of length 2, closed or not): sum over nodes of C(d, 2).
    let wedges: u128 = (0..g.node_count() as u32)
        .into_par_iter()
        .map(|v| {
            let d = g.degree(v) as u128;
            d * d.saturating_sub(1) / 2
        })
        .sum();
    let three = t;
    let two = wedges - 3 * t;
    let one = if n >= 2 { m * (n - 2) } else { 0 } - 2 * two - 3 * three;
    let zero = triples(n as u64) - one - two - three;
    let mut counts = [0u128; 16];
    counts[0] = zero;
    counts[2] = one;
    counts[10] = two;
    counts[15] = three;
    TriadCensus { counts }
}

/// Census of an undirected graph (each edge a mutual dyad), intersection method chosen
/// automatically.
pub fn undirected_census(g: &Csr) -> TriadCensus {
    undirected_census_with(g, Intersection::Auto)
}

/// Batagelj-Mrvar code -> type index. The code of an ordered triple (v, u, w) has bit 1 for the arc
/// v->u, 2 u->v, 4 v->w, 8 w->v, 16 u->w, 32 w->u; the table gives the type (1-based) per code.
const TRICODES: [u8; 64] = [
    1, 2, 2, 3, 2, 4, 6, 8, 2, 6, 5, 7, 3, 8, 7, 11, 2, 6, 4, 8, 5, 9, 9, 13, 6, 10, 9, 14, 7, 14,
    12, 15, 2, 5, 6, 7, 6, 9, 10, 14, 4, 9, 9, 12, 8, 13, 14, 15, 3, 7, 8, 11, 7, 12, 14, 15, 8,
    14, 13, 15, 11, 15, 15, 16,
];

/// Census of a directed graph (loops ignored) by Batagelj & Mrvar's algorithm: every connected
/// triad is classified once from its smallest node and one neighbour, dyadic triads (012, 102)
/// are counted per adjacent pair by a formula, and 003 is the remainder of C(n, 3).
///
/// Each node's undirected neighbourhood N(v) = out(v) ∪ in(v) is stored with two direction bits
/// per neighbour, so the merge of N(v) and N(u) yields every arc of the triad without any lookup:
/// the work is the sum over adjacent pairs of |N(v)| + |N(u)|.
pub fn directed_census<G: DirectedAdjacency + Sync>(g: &G) -> TriadCensus {
    let n = g.node_count();
    let und = Neighbourhoods::new(g);
    let partial = (0..n as u32)
        .into_par_iter()
        .fold(
            || [0u128; 16],
            |mut acc, v| {
                let (nv, fv) = und.get(v);
                for (k, &u) in nv.iter().enumerate() {
                    if u <= v {
                        continue;
                    }
                    let (nu, fu) = und.get(u);
                    // Bit 0: v -> u, bit 1: u -> v (the flag of u in N(v)).
                    let base = fv[k] as usize;
                    let (mut i, mut j, mut size) = (0, 0, 0u128);
                    loop {
                        // Next w of N(v) ∪ N(u) with its direction bits towards v and u.
                        let (w, bits_v, bits_u) = match (nv.get(i), nu.get(j)) {
                            (Some(&a), Some(&b)) if a == b => {
                                i += 1;
                                j += 1;
                                (a, fv[i - 1], fu[j - 1])
                            }
                            (Some(&a), Some(&b)) if a < b => {
                                i += 1;
                                (a, fv[i - 1], 0)
                            }
                            (Some(&a), None) => {
                                i += 1;
                                (a, fv[i - 1], 0)
                            }
                            (_, Some(&b)) => {
                                j += 1;
                                (b, 0, fu[j - 1])
                            }
                            (None, None) => break,
                        };
                        if w == u || w == v {
                            continue;
                        }
                        size += 1;
                        // Counted here unless the triad's pair (v, w) comes later (w in N(v),
                        // v < w < u) or its smallest node is w (w < v).
                        let in_v = bits_v != 0;
                        if u < w || (v < w && w < u && !in_v) {
                            // Bits 2, 3: v -> w, w -> v; bits 4, 5: u -> w, w -> u.
                            let code = base | (bits_v as usize) << 2 | (bits_u as usize) << 4;
                            acc[TRICODES[code] as usize - 1] += 1;
                        }
                    }
                    // Triads of the dyad {v, u} and a node adjacent to neither.
                    let dyadic = n as u128 - size - 2;
                    acc[if base == 3 { 2 } else { 1 }] += dyadic;
                }
                acc
            },
        )
        .reduce(
            || [0u128; 16],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        );
    let mut counts = partial;
    counts[0] = triples(n as u64) - partial[1..].iter().sum::<u128>();
    TriadCensus { counts }
}

/// Undirected neighbourhoods of a directed graph with direction bits: for neighbour w of v,
/// bit 0 is set for the arc v -> w and bit 1 for w -> v.
struct Neighbourhoods {
    offsets: Vec<u64>,
    nodes: Vec<u32>,
    bits: Vec<u8>,
}

impl Neighbourhoods {
    fn new<G: DirectedAdjacency + Sync>(g: &G) -> Self {
        let lists: Vec<Vec<(u32, u8)>> = (0..g.node_count() as u32)
            .into_par_iter()
            .map(|v| {
                let (out, inc) = (g.out_neighbours(v), g.in_neighbours(v));
                let mut l = Vec::with_capacity(out.len() + inc.len());
                let (mut i, mut j) = (0, 0);
                while i < out.len() || j < inc.len() {
                    let e = match (out.get(i), inc.get(j)) {
                        (Some(&a), Some(&b)) if a == b => {
                            i += 1;
                            j += 1;
                            (a, 3)
                        }
                        (Some(&a), Some(&b)) if a < b => {
                            i += 1;
                            (a, 1)
                        }
                        (Some(&a), None) => {
                            i += 1;
                            (a, 1)
                        }
                        (_, Some(&b)) => {
                            j += 1;
                            (b, 2)
                        }
                        (None, None) => unreachable!("loop condition"),
                    };
                    if e.0 != v {
                        l.push(e);
                    }
                }
                l
            })
            .collect();
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        offsets.push(0u64);
        let total: usize = lists.iter().map(Vec::len).sum();
        let (mut nodes, mut bits) = (Vec::with_capacity(total), Vec::with_capacity(total));
        for l in lists {
            for (w, b) in l {
                nodes.push(w);
                bits.push(b);
            }
            offsets.push(nodes.len() as u64);
        }
        Neighbourhoods {
            offsets,
            nodes,
            bits,
        }
    }

    fn get(&self, v: u32) -> (&[u32], &[u8]) {
        let r = self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize;
        (&self.nodes[r.clone()], &self.bits[r])
    }
}

/// What `semvis triads` reports about a graph read from an edge list.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CensusReport {
    /// Number of nodes n (isolated ones included).
    pub nodes: u64,
    /// Number of edges (undirected) or arcs (directed), loops and repeats dropped.
    pub edges: u64,
    /// Undirected: 2m / (n(n-1)) (eq. 1); directed: arcs / (n(n-1)). `None` for n < 2.
    pub density: Option<f64>,
    /// Triangles of the graph (of the underlying undirected graph when directed).
    pub triangles: u64,
    /// The 16 counts by type name.
    pub triad_census: TriadCensus,
}

/// Error for graphs whose node ids do not fit the u32 ids of the CSR types.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{nodes} nodes do not fit u32 node ids (at most 4294967296 nodes)")]
pub struct TooManyNodes {
    /// The node count asked for.
    pub nodes: usize,
}

/// Census and size of the graph on `nodes` nodes with the given pairs (arcs when `directed`);
/// loops and repeated pairs are dropped. Every id must be below `nodes`.
pub fn census_report(
    nodes: usize,
    pairs: &[(u32, u32)],
    directed: bool,
) -> Result<CensusReport, TooManyNodes> {
    if nodes as u64 > 1 << 32 {
        return Err(TooManyNodes { nodes });
    }
    let undirected = Csr::from_edges(nodes, pairs);
    let triangles = crate::triangles::triangle_count(&undirected);
    let n = nodes as u64;
    if directed {
        let g = crate::digraph::Digraph::from_arcs(nodes, pairs);
        let arcs = g.arc_count();
        Ok(CensusReport {
            nodes: n,
            edges: arcs,
            density: (n >= 2).then(|| arcs as f64 / (n as f64 * (n as f64 - 1.0))),
            triangles,
            triad_census: directed_census(&g),
        })
    } else {
        Ok(CensusReport {
            nodes: n,
            edges: undirected.edge_count(),
            density: crate::graph::density(n, undirected.edge_count()),
            triangles,
            // The triangles are counted once: the census needs only them, edges and degrees.
            triad_census: undirected_census_from_triangles(&undirected, triangles),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::digraph::Digraph;

    fn census_map(c: &TriadCensus) -> Vec<(&'static str, u128)> {
        c.iter().filter(|&(_, k)| k > 0).collect()
    }

    #[test]
    fn each_directed_triad_type_by_hand() {
        // One triple per type, drawn from the standard pictures (a = 0, b = 1, c = 2).
        let cases: [(&str, &[(u32, u32)]); 16] = [
            ("003", &[]),
            ("012", &[(0, 1)]),
            ("102", &[(0, 1), (1, 0)]),
            ("021D", &[(1, 0), (1, 2)]),
            ("021U", &[(0, 1), (2, 1)]),
            ("021C", &[(0, 1), (1, 2)]),
            ("111D", &[(0, 1), (1, 0), (2, 1)]),
            ("111U", &[(0, 1), (1, 0), (1, 2)]),
            ("030T", &[(0, 1), (2, 1), (0, 2)]),
            ("030C", &[(0, 1), (1, 2), (2, 0)]),
            ("201", &[(0, 1), (1, 0), (1, 2), (2, 1)]),
            ("120D", &[(1, 0), (1, 2), (0, 2), (2, 0)]),
            ("120U", &[(0, 1), (2, 1), (0, 2), (2, 0)]),
            ("120C", &[(0, 1), (1, 2), (0, 2), (2, 0)]),
            ("210", &[(0, 1), (1, 2), (2, 1), (0, 2), (2, 0)]),
            ("300", &[(0, 1), (1, 0), (1, 2), (2, 1), (0, 2), (2, 0)]),
        ];
        for (name, arcs) in cases {
            // Relabel the three nodes in all 6 ways: the type must not depend on the labels.
            for p in [
                [0, 1, 2],
                [0, 2, 1],
                [1, 0, 2],
                [1, 2, 0],
                [2, 0, 1],
                [2, 1, 0],
            ] {
                let a: Vec<_> = arcs
                    .iter()
                    .map(|&(x, y)| (p[x as usize], p[y as usize]))
                    .collect();
                let c = directed_census(&Digraph::from_arcs(3, &a));
                assert_eq!(census_map(&c), vec![(name, 1)], "{name} relabelled {p:?}");
            }
        }
    }

    #[test]
    fn undirected_hand_worked() {
        // A triangle 0-1-2 plus the edge 2-3 on 5 nodes (node 4 isolated): C(5,3) = 10 triples.
        // 300: {0,1,2}. 201: paths 0-2-3, 1-2-3. 102: triples with exactly one edge: edges 0-1,
        // 0-2, 1-2 with node 4 (3), edge 2-3 with 4 (1), 0-1 with 3 (1): 5. 003: {0,3,4}... the rest, 2.
        let g = Csr::from_edges(5, &[(0, 1), (1, 2), (0, 2), (2, 3)]);
        let c = undirected_census(&g);
        assert_eq!(
            census_map(&c),
            vec![("003", 2), ("102", 5), ("201", 2), ("300", 1)]
        );
        assert_eq!(c.get("300"), Some(1));
        assert_eq!(c.get("999"), None);
        assert_eq!(c.total(), 10);
        // The directed algorithm on the symmetric graph agrees.
        let sym: Vec<_> = g.edges().flat_map(|(u, v)| [(u, v), (v, u)]).collect();
        assert_eq!(directed_census(&Digraph::from_arcs(5, &sym)), c);
    }

    #[test]
    fn counts_beyond_u64() {
        // 10^7 isolated nodes: C(n,3) = 166666616666670000000 > 2^64 = 18446744073709551616.
        let c = undirected_census(&Csr::empty(10_000_000));
        assert_eq!(c.counts[0], 166_666_616_666_670_000_000);
        assert!(c.counts[0] > u64::MAX as u128);
        assert_eq!(triples(2), 0);
    }

    #[test]
    fn serialises_as_a_name_map_in_order() {
        let c = undirected_census(&Csr::from_edges(3, &[(0, 1)]));
        let json = serde_json::to_string(&c).unwrap();
        assert!(
            json.starts_with("{\"003\":0,\"012\":0,\"102\":1,"),
            "{json}"
        );
        assert!(json.ends_with("\"210\":0,\"300\":0}"), "{json}");
    }

    #[test]
    fn reports_of_edge_lists() {
        // A directed 3-cycle: 3 arcs, density 3/6, one triangle, one 030C.
        let r = census_report(3, &[(0, 1), (1, 2), (2, 0)], true).unwrap();
        assert_eq!((r.nodes, r.edges, r.triangles), (3, 3, 1));
        assert_eq!(r.density, Some(0.5));
        assert_eq!(r.triad_census.get("030C"), Some(1));
        // Undirected, with a repeat and a loop dropped and an isolated node 3.
        let r = census_report(4, &[(0, 1), (1, 0), (2, 2), (1, 2)], false).unwrap();
        assert_eq!((r.edges, r.triangles), (2, 0));
        assert_eq!(r.density, Some(4.0 / 12.0));
        assert_eq!(r.triad_census.get("201"), Some(1));
        assert_eq!(r.triad_census.total(), 4);
        // K4 plus a pendant node 4 on node 0: 4 triangles; the report (triangles counted once)
        // gives the census computed from scratch, and 300 = triangles.
        let k4: Vec<(u32, u32)> = vec![(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3), (0, 4)];
        let r = census_report(5, &k4, false).unwrap();
        assert_eq!(r.triangles, 4);
        let scratch = undirected_census(&Csr::from_edges(5, &k4));
        assert_eq!(census_map(&r.triad_census), census_map(&scratch));
        // 5 nodes: C(5,3) = 10 triads; 4 closed (K4), the 3 with 4 and two of 1..3 have one
        // edge, the 3 with 0, 4 and one of 1..3 are paths.
        assert_eq!(
            census_map(&r.triad_census),
            vec![("102", 3), ("201", 3), ("300", 4)]
        );
    }
}
