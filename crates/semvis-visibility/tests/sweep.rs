//! The per-source sweep against the pairwise walk (the oracle, itself checked against a brute force
//! in tests/network.rs): identical edge sets on every kind of field, node set and criterion, on the
//! real micrographs pair by pair, and on 1, 2 and 4 threads.

use ndarray::Array2;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::graph::Csr;
use semvis_visibility::network::{Algorithm, Terrain};
use semvis_visibility::nodes::{self, Node};
use semvis_visibility::Criterion::{self, Horizontal, Natural};
use std::path::PathBuf;

/// The kinds of height field the sweep must agree on.
#[derive(Debug, Clone, Copy)]
enum FieldKind {
    /// i.i.d. 8-bit values.
    Iid8,
    /// i.i.d. values 0..4: terraces, plateaus and many exact ties.
    Terraced,
    /// i.i.d. 16-bit values.
    Iid16,
    /// Non-integer floats of mixed magnitude (the filtered exact arithmetic).
    Float,
    /// A fractional Brownian surface, H = 0.7 (smooth, long sight lines).
    Fbm,
}

fn field(kind: FieldKind, rows: usize, cols: usize, seed: u64) -> Array2<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    match kind {
        FieldKind::Iid8 => Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..256) as f32),
        FieldKind::Terraced => Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..4) as f32),
        FieldKind::Iid16 => Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..65536) as f32),
        FieldKind::Float => Array2::from_shape_fn((rows, cols), |_| {
            rng.gen_range(-1.0f32..1.0) * 10f32.powi(rng.gen_range(-3..2))
        }),
        FieldKind::Fbm => {
            let z = semvis_image::synth::fbm_surface(rows.max(2), cols.max(2), 0.7, seed);
            z.slice(ndarray::s![..rows, ..cols]).to_owned()
        }
    }
}

/// The node sets: every kind `NodeSpec` builds, plus the border and a plateau.
fn node_set(which: u8, z: &Array2<f32>, seed: u64) -> Vec<Node> {
    let (rows, cols) = z.dim();
    match which % 6 {
        0 => nodes::all(rows, cols).unwrap(),
        1 => nodes::random(rows, cols, (rows * cols / 3).max(2).min(rows * cols), seed).unwrap(),
        2 => nodes::lattice(rows, cols, rows.min(3) as u32, cols.min(4) as u32).unwrap(),
        3 => nodes::extrema(z),
        4 => {
            // The border, clockwise.
            let mut v: Vec<Node> = Vec::new();
            for r in 0..rows as u32 {
                for c in 0..cols as u32 {
                    if r == 0 || c == 0 || r + 1 == rows as u32 || c + 1 == cols as u32 {
                        v.push((r, c));
                    }
                }
            }
            v
        }
        _ => {
            // Every cell of the most common height (a plateau on terraced fields) and a few others.
            let mut v: Vec<Node> = Vec::new();
            let h = z[[rows / 2, cols / 2]];
            for r in 0..rows as u32 {
                for c in 0..cols as u32 {
                    if z[[r as usize, c as usize]] == h || (r + c) % 5 == 0 {
                        v.push((r, c));
                    }
                }
            }
            v
        }
    }
}

fn assert_same(z: &Array2<f32>, n: &[Node], c: Criterion) {
    let t = Terrain::new(z).unwrap();
    let (pair, pstats) = t.network_with(n, c, Algorithm::Pairwise).unwrap();
    let (sweep, sstats) = t.network_with(n, c, Algorithm::Sweep).unwrap();
    assert_eq!(pstats.algorithm, Algorithm::Pairwise);
    assert_eq!(sstats.algorithm, Algorithm::Sweep);
    assert_eq!(pstats.pairs, sstats.pairs);
    assert_eq!(sstats.pairs_certified + sstats.pairs_walked, sstats.pairs);
    if pair != sweep {
        let p: Vec<_> = pair.edges().collect();
        let s: Vec<_> = sweep.edges().collect();
        let missing: Vec<_> = p.iter().filter(|e| !s.contains(e)).take(5).collect();
        let extra: Vec<_> = s.iter().filter(|e| !p.contains(e)).take(5).collect();
        panic!(
            "{:?} field, {} nodes, {c:?}: sweep misses {missing:?} and adds {extra:?}",
            z.dim(),
            n.len()
        );
    }
    let (counts, _) = t.counts_with(n, c, Algorithm::Sweep).unwrap();
    assert_eq!(counts, pair.counts());
}

fn kind_strategy() -> impl Strategy<Value = FieldKind> {
    prop_oneof![
        Just(FieldKind::Iid8),
        Just(FieldKind::Terraced),
        Just(FieldKind::Iid16),
        Just(FieldKind::Float),
        Just(FieldKind::Fbm),
    ]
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
fn auto_sweeps_dense_node_sets_and_walks_sparse_ones() {
    let z = field(FieldKind::Iid8, 100, 100, 1);
    let t = Terrain::new(&z).unwrap();
    let dense = nodes::all(100, 100).unwrap();
    let sparse = nodes::random(100, 100, 50, 1).unwrap();
    assert_eq!(
        t.counts_with(&dense, Natural, Algorithm::Auto)
            .unwrap()
            .1
            .algorithm,
        Algorithm::Sweep
    );
    assert_eq!(
        t.counts_with(&sparse, Natural, Algorithm::Auto)
            .unwrap()
            .1
            .algorithm,
        Algorithm::Pairwise
    );
    assert_eq!("sweep".parse::<Algorithm>().unwrap(), Algorithm::Sweep);
    assert!("fast".parse::<Algorithm>().is_err());
}

/// The folder of the real SEM files: `SEMVIS_SEM_DIR` if set, else `../shared/data/sem` beside the
/// repository (this crate's manifest folder is `crates/semvis-visibility`).
fn sem(name: &str) -> Option<PathBuf> {
    let dir = match std::env::var_os("SEMVIS_SEM_DIR") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sem"),
    };
    let p = dir.join(name);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is absent (real SEM files live in ../shared/data/sem, or where \
             SEMVIS_SEM_DIR says)",
            p.display()
        );
        None
    }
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
            for u in 0..pick.len() as u32 {
                for v in u + 1..pick.len() as u32 {
                    assert_eq!(
                        g.has_edge(u, v),
                        t.line_of_sight(pick[u as usize], pick[v as usize], c),
                        "{name} {c:?}: nodes {:?} and {:?}",
                        pick[u as usize],
                        pick[v as usize]
                    );
                }
            }
        }
    }
}
