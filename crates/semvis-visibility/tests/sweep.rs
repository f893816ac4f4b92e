//! The per-source sweep against the pairwise walk (the oracle, itself checked against a brute force
//! in tests/network.rs): identical edge sets on every kind of field, node set and criterion, on the
//! real micrographs pair by pair, and on 1, 2 and 4 threads.

mod common;

use common::{
    assert_pairs_by_line_of_sight, assert_same_edges, field, kind_strategy, node_set, sem,
    FieldKind,
};
use ndarray::Array2;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::graph::Csr;
use semvis_visibility::network::{Algorithm, Terrain};
use semvis_visibility::nodes::{self, Node};
use semvis_visibility::Criterion::{self, Horizontal, Natural};

fn assert_same(z: &Array2<f32>, n: &[Node], c: Criterion) {
    let t = Terrain::new(z).unwrap();
    let (pair, pstats) = t.network_with(n, c, Algorithm::Pairwise).unwrap();
    let (sweep, sstats) = t.network_with(n, c, Algorithm::Sweep).unwrap();
    assert_eq!(pstats.algorithm, Algorithm::Pairwise);
    assert_eq!(sstats.algorithm, Algorithm::Sweep);
    assert_eq!(pstats.pairs, sstats.pairs);
    assert_eq!(sstats.pairs_certified + sstats.pairs_walked, sstats.pairs);
    let what = format!("{:?} field, {} nodes, {c:?}: sweep", z.dim(), n.len());
    assert_same_edges(&pair, &sweep, &what);
    let (counts, _) = t.counts_with(n, c, Algorithm::Sweep).unwrap();
    assert_eq!(counts, pair.counts());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    #[test]
    fn sweep_equals_pairwise(
        kind in kind_strategy(),
        rows in 1usize..14,
        cols in 1usize..14,
        which in 0u8..6,
        horizontal in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let z = field(kind, rows, cols, seed);
        let n = node_set(which, &z, seed);
        let c = if horizontal { Horizontal } else { Natural };
        assert_same(&z, &n, c);
    }
}

#[test]
fn thin_and_tiny_fields_agree() {
    for (rows, cols) in [
        (1, 40),
        (40, 1),
        (2, 2),
        (1, 2),
        (2, 1),
        (1, 1),
        (2, 37),
        (37, 2),
    ] {
        for kind in [FieldKind::Iid8, FieldKind::Terraced, FieldKind::Float] {
            for c in [Natural, Horizontal] {
                let z = field(kind, rows, cols, (rows * 100 + cols) as u64);
                assert_same(&z, &nodes::all(rows, cols).unwrap(), c);
            }
        }
    }
}

#[test]
fn larger_fields_agree() {
    // Sizes where the bins split several times (columns up to 2^6 away).
    for (i, kind) in [
        FieldKind::Iid8,
        FieldKind::Fbm,
        FieldKind::Terraced,
        FieldKind::Float,
    ]
    .into_iter()
    .enumerate()
    {
        let z = field(kind, 48, 70, 7 + i as u64);
        for c in [Natural, Horizontal] {
            assert_same(&z, &nodes::all(48, 70).unwrap(), c);
            assert_same(&z, &nodes::extrema(&z), c);
        }
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let z = field(FieldKind::Fbm, 40, 56, 3);
    let n = nodes::all(40, 56).unwrap();
    let t = Terrain::new(&z).unwrap();
    let runs: Vec<(Csr, u64)> = [1, 2, 4]
        .into_iter()
        .map(|threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (g, s) = t.network_with(&n, Natural, Algorithm::Sweep).unwrap();
                (g, s.pairs_walked)
            })
        })
        .collect();
    assert_eq!(runs[0], runs[1]);
    assert_eq!(runs[0], runs[2]);
}

#[test]
fn auto_runs_the_lanes_on_integer_fields_and_sweeps_dense_float_ones() {
    let algorithm_of = |z: &Array2<f32>, n: &[Node]| {
        let t = Terrain::new(z).unwrap();
        let s = t.counts_with(n, Natural, Algorithm::Auto).unwrap().1;
        (s.algorithm, s.simd.is_some())
    };
    let dense = nodes::all(100, 100).unwrap();
    let sparse = nodes::random(100, 100, 50, 1).unwrap();
    // 8-bit heights: the lanes, whatever the density.
    let z = field(FieldKind::Iid8, 100, 100, 1);
    assert_eq!(algorithm_of(&z, &dense), (Algorithm::Lanes, true));
    assert_eq!(algorithm_of(&z, &sparse), (Algorithm::Lanes, true));
    // Non-integer heights: the sweep for dense node sets, the pairwise walk for sparse ones.
    let float = field(FieldKind::Float, 100, 100, 1);
    assert_eq!(algorithm_of(&float, &dense), (Algorithm::Sweep, false));
    assert_eq!(algorithm_of(&float, &sparse), (Algorithm::Pairwise, false));
    assert_eq!("sweep".parse::<Algorithm>().unwrap(), Algorithm::Sweep);
    assert!("fast".parse::<Algorithm>().is_err());
}

#[test]
fn real_micrographs_agree_pair_by_pair() {
    for (name, share) in [
        ("test_tiff_Zeiss_SEM_512pix.tif", 0.12),
        ("test_tiff_Zeiss_SEM_1k.tif", 0.04),
    ] {
        let Some(path) = sem(name) else { continue };
        let f =
            semvis_image::read_height_field(&path, &semvis_image::ReadOptions::default()).unwrap();
        let z = f.heights;
        let t = Terrain::new(&z).unwrap();
        // A random subset of the extrema, dense enough that its bins close and certify.
        let all = nodes::extrema(&z);
        let mut rng = ChaCha8Rng::seed_from_u64(name.len() as u64);
        let pick: Vec<Node> = all
            .iter()
            .copied()
            .filter(|_| rng.gen_bool(share))
            .collect();
        for c in [Natural, Horizontal] {
            let (g, stats) = t.network_with(&pick, c, Algorithm::Sweep).unwrap();
            assert!(stats.pairs_certified > stats.pairs_walked);
            assert_pairs_by_line_of_sight(&g, &t, &pick, c, name);
        }
    }
}
