//! Measures of undirected graphs: size, density (article eq. 1), degrees, triangles, clustering and
//! connected components.

use crate::triangles::{local_triangles, triangle_count};
use rayon::prelude::*;
use semvis_visibility::graph::Csr;

/// Density of an undirected simple graph with `nodes` vertices and `edges` edges, the article's
/// eq. (1): q = 2m / (n(n - 1)). `None` for fewer than two nodes, where it is undefined.
pub fn density(nodes: u64, edges: u64) -> Option<f64> {
    (nodes >= 2).then(|| 2.0 * edges as f64 / (nodes as f64 * (nodes as f64 - 1.0)))
}

/// `histogram[d]` is the number of nodes of degree `d` (length max degree + 1; empty for no nodes).
pub fn degree_histogram(g: &Csr) -> Vec<u64> {
    let degrees = g.degrees();
    let max = degrees.iter().copied().max();
    let mut h = vec![0u64; max.map_or(0, |m| m as usize + 1)];
    for d in degrees {
        h[d as usize] += 1;
    }
    h
}

/// Connected components: a label per node (0-based, in order of each component's smallest node)
/// and the size of each component.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Components {
    /// `labels[v]` is the component of node `v`.
    pub labels: Vec<u32>,
    /// `sizes[c]` is the number of nodes in component `c`.
    pub sizes: Vec<u64>,
}

impl Components {
    /// Number of components (isolated nodes count, one each).
    pub fn count(&self) -> usize {
        self.sizes.len()
    }

    /// Size of the largest component (0 for an empty graph).
    pub fn largest(&self) -> u64 {
        self.sizes.iter().copied().max().unwrap_or(0)
    }
}

/// The connected components of `g`, by iterative breadth-first search (no recursion, so no stack
/// overflow on long paths).
pub fn connected_components(g: &Csr) -> Components {
    let n = g.node_count();
    let mut labels = vec![u32::MAX; n];
    let mut sizes = Vec::new();
    let mut queue = Vec::new();
    for s in 0..n {
        if labels[s] != u32::MAX {
            continue;
        }
        let c = sizes.len() as u32;
        labels[s] = c;
        queue.clear();
        queue.push(s as u32);
        let mut head = 0;
        while head < queue.len() {
            let v = queue[head];
            head += 1;
            for &w in g.neighbours(v) {
                if labels[w as usize] == u32::MAX {
                    labels[w as usize] = c;
                    queue.push(w);
                }
            }
        }
        sizes.push(queue.len() as u64);
    }
    Components { labels, sizes }
}

/// Summary measures of an undirected graph.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct GraphMeasures {
    /// Number of nodes n.
    pub nodes: u64,
    /// Number of edges m.
    pub edges: u64,
    /// Density 2m / (n(n-1)) (eq. 1); `None` for n < 2.
    pub density: Option<f64>,
    /// Mean degree 2m / n; `None` for n = 0.
    pub mean_degree: Option<f64>,
    /// Smallest degree (0 for n = 0).
    pub min_degree: u64,
    /// Largest degree (0 for n = 0).
    pub max_degree: u64,
    /// Number of triangles.
    pub triangles: u64,
    /// Connected triples (paths of two edges, closed or open): sum over nodes of C(d, 2).
    /// Result files written before this count was stored lack it; it reads back as 0 there.
    #[serde(default, deserialize_with = "count_from_json")]
    pub connected_triples: u128,
    /// Global clustering (transitivity) 3 * triangles / connected triples; `None` without any
    /// connected triple.
    pub global_clustering: Option<f64>,
    /// Mean local clustering (Watts-Strogatz) over all nodes, t(v) / C(d(v), 2), with nodes of
    /// degree < 2 counted as 0 (networkx's convention); `None` for n = 0.
    pub mean_local_clustering: Option<f64>,
    /// Number of connected components (isolated nodes count).
    pub components: u64,
    /// Size of the largest component, in nodes.
    pub largest_component: u64,
}

/// Reads a 128-bit count from any integer serde hands over: structs flattened into another are
/// buffered by serde without 128-bit integers, so there the count arrives as a u64 (exact up to
/// 1.8e19).
fn count_from_json<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u128, D::Error> {
    struct Count;
    impl serde::de::Visitor<'_> for Count {
        type Value = u128;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a non-negative integer")
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<u128, E> {
            Ok(v as u128)
        }
        fn visit_u128<E: serde::de::Error>(self, v: u128) -> Result<u128, E> {
            Ok(v)
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<u128, E> {
            u128::try_from(v).map_err(|_| E::custom(format!("count {v} is negative")))
        }
    }
    d.deserialize_any(Count)
}

/// All the measures of `g`.
pub fn measure(g: &Csr) -> GraphMeasures {
    let n = g.node_count() as u64;
    let m = g.edge_count();
    let degrees = g.degrees();
    let local = local_triangles(g);
    let triangles = local.iter().sum::<u64>() / 3;
    debug_assert_eq!(triangles, triangle_count(g));
    let connected_triples: u128 = degrees
        .par_iter()
        .map(|&d| d as u128 * (d as u128).saturating_sub(1) / 2)
        .sum();
    let local_sum: f64 = degrees
        .par_iter()
        .zip(&local)
        .map(|(&d, &t)| {
            if d < 2 {
                0.0
            } else {
                t as f64 / (d as f64 * (d as f64 - 1.0) / 2.0)
            }
        })
        .sum();
    let comps = connected_components(g);
    GraphMeasures {
        nodes: n,
        edges: m,
        density: density(n, m),
        mean_degree: (n > 0).then(|| 2.0 * m as f64 / n as f64),
        min_degree: degrees.iter().copied().min().unwrap_or(0) as u64,
        max_degree: degrees.iter().copied().max().unwrap_or(0) as u64,
        triangles,
        connected_triples,
        global_clustering: (connected_triples > 0)
            .then(|| 3.0 * triangles as f64 / connected_triples as f64),
        mean_local_clustering: (n > 0).then(|| local_sum / n as f64),
        components: comps.count() as u64,
        largest_component: comps.largest(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn density_of_complete_and_empty_graphs() {
        assert_eq!(density(5, 10), Some(1.0));
        assert_eq!(density(5, 0), Some(0.0));
        assert_eq!(density(4, 3), Some(0.5));
        assert_eq!(density(1, 0), None);
    }

    #[test]
    fn hand_worked_measures() {
        // Triangle 0-1-2, edge 2-3, isolated 4: degrees 2, 2, 3, 1, 0.
        let g = Csr::from_edges(5, &[(0, 1), (1, 2), (0, 2), (2, 3)]);
        let m = measure(&g);
        assert_eq!((m.nodes, m.edges, m.triangles), (5, 4, 1));
        assert_eq!(m.density, Some(0.4));
        assert_eq!(m.mean_degree, Some(1.6));
        assert_eq!((m.min_degree, m.max_degree), (0, 3));
        // Connected triples 1 + 1 + 3 = 5; transitivity 3/5.
        assert_eq!(m.connected_triples, 5);
        assert!((m.global_clustering.unwrap() - 0.6).abs() < 1e-15);
        // Local: 1, 1, 1/3, 0, 0 -> mean (7/3)/5.
        assert!((m.mean_local_clustering.unwrap() - 7.0 / 15.0).abs() < 1e-15);
        assert_eq!((m.components, m.largest_component), (2, 4));
        assert_eq!(degree_histogram(&g), vec![1, 1, 2, 1]);
        let c = connected_components(&g);
        assert_eq!(c.labels, vec![0, 0, 0, 0, 1]);
        let e = measure(&Csr::empty(0));
        assert_eq!(
            (e.density, e.mean_degree, e.global_clustering),
            (None, None, None)
        );
        assert!(degree_histogram(&Csr::empty(0)).is_empty());
    }
}
