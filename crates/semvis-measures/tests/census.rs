//! The fast census and measures against independent O(n^3) brute force on random graphs.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_measures::graph::{connected_components, measure};
use semvis_measures::triads::{directed_census, triples, undirected_census_with, NAMES};
use semvis_measures::triangles::{local_triangles, triangle_count_with, Intersection};
use semvis_measures::{Digraph, DirectedAdjacency};
use semvis_visibility::graph::Csr;

/// The MAN type of the triad {a, b, c} straight from the definitions, independent of the
/// Batagelj-Mrvar code table: count mutual/asymmetric/null dyads, then tell the variants apart by
/// in/out degrees within the triad.
fn classify(arc: &dyn Fn(u32, u32) -> bool, t: [u32; 3]) -> &'static str {
    let pairs = [(t[0], t[1]), (t[0], t[2]), (t[1], t[2])];
    let (mut m, mut a) = (0, 0);
    for &(x, y) in &pairs {
        match (arc(x, y), arc(y, x)) {
            (true, true) => m += 1,
            (false, false) => {}
            _ => a += 1,
        }
    }
    // Out- and in-degrees inside the triad, counting only asymmetric arcs.
    let asym_out = |x: u32| {
        t.iter()
            .filter(|&&y| y != x && arc(x, y) && !arc(y, x))
            .count()
    };
    let asym_in = |x: u32| {
        t.iter()
            .filter(|&&y| y != x && arc(y, x) && !arc(x, y))
            .count()
    };
    let mutual_with = |x: u32| {
        t.iter()
            .filter(|&&y| y != x && arc(x, y) && arc(y, x))
            .count()
    };
    match (m, a) {
        (0, 0) => "003",
        (0, 1) => "012",
        (1, 0) => "102",
        (0, 2) => {
            if t.iter().any(|&x| asym_out(x) == 2) {
                "021D"
            } else if t.iter().any(|&x| asym_in(x) == 2) {
                "021U"
            } else {
                "021C"
            }
        }
        (1, 1) => {
            // A<->B<-C (the outsider C sends) is 111D, A<->B->C is 111U.
            let outsider = *t.iter().find(|&&x| mutual_with(x) == 0).unwrap();
            if asym_out(outsider) == 1 {
                "111D"
            } else {
                "111U"
            }
        }
        (0, 3) => {
            if t.iter().any(|&x| asym_out(x) == 2) {
                "030T"
            } else {
                "030C"
            }
        }
        (2, 0) => "201",
        (1, 2) => {
            let outsider = *t.iter().find(|&&x| mutual_with(x) == 0).unwrap();
            match (asym_out(outsider), asym_in(outsider)) {
                (2, 0) => "120D",
                (0, 2) => "120U",
                _ => "120C",
            }
        }
        (2, 1) => "210",
        (3, 0) => "300",
        _ => unreachable!("three dyads"),
    }
}

fn brute_census(n: u32, arc: &dyn Fn(u32, u32) -> bool) -> [u128; 16] {
    let mut c = [0u128; 16];
    for a in 0..n {
        for b in a + 1..n {
            for d in b + 1..n {
                let name = classify(arc, [a, b, d]);
                c[NAMES.iter().position(|&x| x == name).unwrap()] += 1;
            }
        }
    }
    c
}

fn random_digraph(rng: &mut ChaCha8Rng, n: u32, p: f64) -> Vec<(u32, u32)> {
    let mut arcs = Vec::new();
    for u in 0..n {
        for v in 0..n {
            if u != v && rng.gen_bool(p) {
                arcs.push((u, v));
            }
        }
    }
    arcs
}

fn random_graph(rng: &mut ChaCha8Rng, n: u32, p: f64) -> Csr {
    let mut e = Vec::new();
    for u in 0..n {
        for v in u + 1..n {
            if rng.gen_bool(p) {
                e.push((u, v));
            }
        }
    }
    Csr::from_edges(n as usize, &e)
}

#[test]
fn directed_census_equals_brute_force_on_random_digraphs() {
    let mut rng = ChaCha8Rng::seed_from_u64(2018);
    for trial in 0..300 {
        let n = rng.gen_range(0..18);
        let p = rng.gen_range(0.0..1.0);
        let g = Digraph::from_arcs(n as usize, &random_digraph(&mut rng, n, p));
        let arc = |x: u32, y: u32| g.out_neighbours(x).binary_search(&y).is_ok();
        let fast = directed_census(&g);
        assert_eq!(
            fast.counts,
            brute_census(n, &arc),
            "trial {trial}, n {n}, p {p}"
        );
        assert_eq!(fast.total(), triples(n as u64));
    }
}

#[test]
fn undirected_census_equals_brute_force_both_methods() {
    let mut rng = ChaCha8Rng::seed_from_u64(64);
    for trial in 0..300 {
        let n = rng.gen_range(0..25);
        let p = rng.gen_range(0.0..1.0);
        let g = random_graph(&mut rng, n, p);
        let arc = |x: u32, y: u32| g.has_edge(x, y);
        let brute = brute_census(n, &arc);
        for how in [
            Intersection::Merge,
            Intersection::Bitset,
            Intersection::Auto,
        ] {
            let c = undirected_census_with(&g, how);
            assert_eq!(c.counts, brute, "trial {trial}, {how:?}");
        }
        // Only the four mutual types occur.
        for (i, name) in NAMES.iter().enumerate() {
            if !["003", "102", "201", "300"].contains(name) {
                assert_eq!(brute[i], 0);
            }
        }
    }
}

#[test]
fn triangles_clustering_and_components_against_brute_force_and_petgraph() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..200 {
        let n = rng.gen_range(1..40);
        // Sparse enough to leave several components.
        let p = rng.gen_range(0.0..0.25);
        let g = random_graph(&mut rng, n, p);
        let mut local = vec![0u64; n as usize];
        let mut total = 0u64;
        for a in 0..n {
            for b in a + 1..n {
                for c in b + 1..n {
                    if g.has_edge(a, b) && g.has_edge(b, c) && g.has_edge(a, c) {
                        total += 1;
                        for x in [a, b, c] {
                            local[x as usize] += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(triangle_count_with(&g, Intersection::Merge), total);
        assert_eq!(triangle_count_with(&g, Intersection::Bitset), total);
        assert_eq!(local_triangles(&g), local);
        let m = measure(&g);
        assert_eq!(m.triangles, total);
        let brute_cc: f64 = (0..n)
            .map(|v| {
                let d = g.degree(v) as f64;
                if d < 2.0 {
                    0.0
                } else {
                    local[v as usize] as f64 / (d * (d - 1.0) / 2.0)
                }
            })
            .sum::<f64>()
            / n as f64;
        assert!((m.mean_local_clustering.unwrap() - brute_cc).abs() < 1e-12);
        let pg = g.to_petgraph();
        let comps = connected_components(&g);
        assert_eq!(comps.count(), petgraph::algo::connected_components(&pg));
        assert_eq!(m.components as usize, comps.count());
        // Same partition as petgraph's union-find: two nodes share a label iff they share a root.
        let mut uf = petgraph::unionfind::UnionFind::<u32>::new(n as usize);
        for (u, v) in g.edges() {
            uf.union(u, v);
        }
        for a in 0..n {
            for b in 0..n {
                assert_eq!(
                    comps.labels[a as usize] == comps.labels[b as usize],
                    uf.equiv(a, b)
                );
            }
        }
        assert_eq!(comps.sizes.iter().sum::<u64>(), n as u64);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn census_of_arbitrary_arc_sets(
        n in 0u32..14,
        raw in proptest::collection::vec((0u32..14, 0u32..14), 0..120),
    ) {
        let arcs: Vec<_> = raw.into_iter().filter(|&(a, b)| a < n && b < n).collect();
        let g = Digraph::from_arcs(n as usize, &arcs);
        let arc = |x: u32, y: u32| g.out_neighbours(x).binary_search(&y).is_ok();
        let fast = directed_census(&g);
        prop_assert_eq!(fast.counts, brute_census(n, &arc));
        prop_assert_eq!(fast.total(), triples(n as u64));
    }
}

#[test]
fn oriented_visibility_networks_are_acyclic_triads() {
    // Orienting edges from lower to higher node gives no cycles and no mutual dyads.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..50 {
        let n = rng.gen_range(3..20);
        let g = random_graph(&mut rng, n, 0.5);
        let heights: Vec<f32> = (0..n).map(|_| rng.gen_range(0..4) as f32).collect();
        let d = g.orient_by_height(&heights);
        let arc = |x: u32, y: u32| d.out_neighbours(x).binary_search(&y).is_ok();
        let c = directed_census(&d);
        assert_eq!(c.counts, brute_census(n, &arc));
        assert_eq!(c.get("030C"), Some(0));
        assert_eq!(c.get("102"), Some(0));
        // Each triangle becomes one 030T.
        assert_eq!(
            c.get("030T"),
            Some(triangle_count_with(&g, Intersection::Auto) as u128)
        );
    }
}
