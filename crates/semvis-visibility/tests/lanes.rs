//! The lean, lane-parallel walk against the pairwise walk (the oracle): identical edge sets,
//! counts and pair statistics on every kind of field, node set and criterion, at every vector
//! level the machine has (the portable path always), at the `i32` bound and past it, on thin and
//! tiny fields, on 1, 2 and 4 threads, and on the real micrographs pair by pair.

mod common;

use common::{
    assert_pairs_by_line_of_sight, assert_same_edges, field, kind_strategy, node_set, sem,
    FieldKind,
};
use ndarray::Array2;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::network::{Algorithm, Simd, Terrain, NEAR_MIN_NODES};
use semvis_visibility::nodes::{self, Node};
use semvis_visibility::Criterion::{self, Horizontal, Natural};

/// The vector levels this machine can run: the portable path, and AVX2 where the CPU has it.
fn levels() -> Vec<Simd> {
    let mut v = vec![Simd::Scalar];
    if Simd::detect() == Simd::Avx2 {
        v.push(Simd::Avx2);
    }
    v
}

/// Whether some `(z - min) 2^k`, `k <= 16`, makes every height an integer in `0..=65535` (the
/// lanes' rule for fields that are not already 8/16-bit).
fn liftable(z: &Array2<f32>) -> bool {
    let lo = z.iter().fold(f64::MAX, |a, &v| a.min(v as f64));
    let hi = z.iter().fold(f64::MIN, |a, &v| a.max(v as f64));
    (0..=16).any(|k| {
        let s = (1u32 << k) as f64;
        (hi - lo) * s <= 65535.0 && z.iter().all(|&v| ((v as f64 - lo) * s).fract() == 0.0)
    })
}

/// Lanes at every level equal the pairwise walk: edges, counts, pairs walked. Returns the levels
/// the lanes reported.
fn assert_same(z: &Array2<f32>, n: &[Node], c: Criterion) -> Vec<Option<Simd>> {
    let t = Terrain::new(z).unwrap();
    let (pair, pstats) = t.network_with(n, c, Algorithm::Pairwise).unwrap();
    let mut reported = Vec::new();
    for simd in levels() {
        let (g, s) = t
            .network_with_simd(n, c, Algorithm::Lanes, Some(simd))
            .unwrap();
        // The lanes, or on other heights the pairwise walk, said so.
        let expected = if s.simd.is_some() {
            Algorithm::Lanes
        } else {
            Algorithm::Pairwise
        };
        assert_eq!(s.algorithm, expected);
        assert_eq!(s.pairs, pstats.pairs);
        // The same prefilter: the same pairs walked; large node sets also have the near-end
        // horizons, which settle more.
        if n.len() < NEAR_MIN_NODES || s.simd.is_none() {
            assert_eq!(s.pairs_walked, pstats.pairs_walked, "{simd:?}");
        } else {
            assert!(s.pairs_walked < pstats.pairs_walked, "{simd:?}");
        }
        let what = format!(
            "{:?} field, {} nodes, {c:?}, {simd:?}: lanes",
            z.dim(),
            n.len()
        );
        assert_same_edges(&pair, &g, &what);
        let (counts, _) = t
            .counts_with_simd(n, c, Algorithm::Lanes, Some(simd))
            .unwrap();
        assert_eq!(counts, pair.counts());
        reported.push(s.simd);
    }
    reported
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    #[test]
    fn lanes_equal_pairwise(
        kind in kind_strategy(),
        rows in 1usize..16,
        cols in 1usize..16,
        which in 0u8..6,
        horizontal in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let z = field(kind, rows, cols, seed);
        let n = node_set(which, &z, seed);
        let c = if horizontal { Horizontal } else { Natural };
        let reported = assert_same(&z, &n, c);
        // Integer fields (and any whose heights lift to 16-bit integers) run the lanes; the
        // others the pairwise walk (no level).
        let integer = !matches!(kind, FieldKind::Float | FieldKind::Fbm) || liftable(&z);
        for r in reported {
            prop_assert_eq!(r.is_some(), integer);
        }
    }
}

#[test]
fn larger_and_thin_fields_agree() {
    for (rows, cols) in [
        (1, 60),
        (60, 1),
        (2, 2),
        (1, 2),
        (2, 1),
        (1, 1),
        (2, 37),
        (37, 2),
    ] {
        for kind in [FieldKind::Iid8, FieldKind::Terraced, FieldKind::Iid16] {
            for c in [Natural, Horizontal] {
                let z = field(kind, rows, cols, (rows * 100 + cols) as u64);
                assert_same(&z, &nodes::all(rows, cols).unwrap(), c);
            }
        }
    }
    for (i, kind) in [FieldKind::Iid8, FieldKind::Terraced, FieldKind::Iid16]
        .into_iter()
        .enumerate()
    {
        let z = field(kind, 48, 70, 7 + i as u64);
        for c in [Natural, Horizontal] {
            assert_same(&z, &nodes::all(48, 70).unwrap(), c);
            assert_same(&z, &nodes::extrema(&z), c);
        }
    }
    // Integer-valued fBm: smooth terrain, long sight lines (the float fBm is walked pairwise).
    let z = field(FieldKind::Fbm, 50, 64, 5).mapv(|v| (v * 40.0 + 1000.0).round());
    for c in [Natural, Horizontal] {
        assert_same(&z, &nodes::all(50, 64).unwrap(), c);
    }
}

/// Node sets large enough for the near-end horizons, on fields wide enough for them (segments of
/// more than 32 steps): the same edges, counts and fewer pairs walked, both criteria, every level.
#[test]
fn near_end_horizons_keep_the_edges() {
    for (kind, rows, cols, seed) in [
        (FieldKind::Iid8, 64, 130, 1),
        (FieldKind::Fbm, 70, 120, 2),
        (FieldKind::Iid16, 40, 210, 3),
        (FieldKind::Terraced, 90, 92, 4),
    ] {
        let mut z = field(kind, rows, cols, seed);
        if let FieldKind::Fbm = kind {
            // Quantised to 8 bits, as a micrograph: the lanes need integer heights.
            let (lo, hi) = z
                .iter()
                .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
            z.mapv_inplace(|v| ((v - lo) / (hi - lo) * 255.0).round());
        }
        let n = nodes::all(rows, cols).unwrap();
        assert!(n.len() >= NEAR_MIN_NODES);
        for c in [Natural, Horizontal] {
            assert!(assert_same(&z, &n, c).iter().all(Option::is_some));
        }
    }
}

/// Heights that are not 8/16-bit integers but lift to them exactly: negative, and in steps of
/// 1/64 (what a 2048-pixel side block-averaged to 1280 gives). The lanes run on the lifted copy
/// and give the pairwise walk's edges; a step of 1/3 does not lift (the pairwise walk runs).
#[test]
fn lifted_heights_run_the_lanes() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let z = Array2::from_shape_fn((40, 48), |_| rng.gen_range(-6400i32..9000) as f32 / 64.0);
    let n = nodes::random(40, 48, 600, 2).unwrap();
    for c in [Natural, Horizontal] {
        assert!(assert_same(&z, &n, c).iter().all(Option::is_some));
    }
    let thirds = z.mapv(|v| (v * 64.0).round() / 3.0);
    assert!(!liftable(&thirds));
    assert!(assert_same(&thirds, &n, Natural)
        .iter()
        .all(Option::is_none));
}

#[test]
fn the_i32_bound_holds_and_past_it_the_portable_path_takes_over() {
    // 16-bit heights: i32 is exact while 2 * 65535 * span < 2^31, i.e. span <= 16384.
    for (cols, avx2_allowed) in [(16_384usize, true), (16_385, false)] {
        let mut rng = ChaCha8Rng::seed_from_u64(cols as u64);
        // Mostly low terrain with the extremes at the ends, so long pairs are walked to the end.
        let z = Array2::from_shape_fn((1, cols), |(_, c)| {
            if c == 0 || c + 1 == cols {
                65535.0
            } else {
                rng.gen_range(0..30_000) as f32
            }
        });
        let mut n: Vec<Node> = nodes::random(1, cols, 120, 3).unwrap();
        n.extend([(0, 0), (0, cols as u32 - 1)]);
        n.sort();
        n.dedup();
        let reported = assert_same(&z, &n, Natural);
        for r in reported {
            let r = r.expect("integer field: lanes");
            if !avx2_allowed {
                assert_eq!(r, Simd::Scalar, "past the bound");
            }
        }
        let t = Terrain::new(&z).unwrap();
        let g = t.network_with(&n, Natural, Algorithm::Lanes).unwrap().0;
        let (a, b) = (0u32, n.len() as u32 - 1);
        assert!(
            g.has_edge(a, b),
            "the two 65535 ends see each other over the lower terrain"
        );
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let z = field(FieldKind::Iid8, 40, 56, 3);
    let n = nodes::all(40, 56).unwrap();
    let t = Terrain::new(&z).unwrap();
    let runs: Vec<_> = [1, 2, 4]
        .into_iter()
        .map(|threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| t.network_with(&n, Natural, Algorithm::Lanes).unwrap())
        })
        .collect();
    assert_eq!(runs[0], runs[1]);
    assert_eq!(runs[0], runs[2]);
    assert_eq!("lanes".parse::<Algorithm>().unwrap(), Algorithm::Lanes);
    assert_eq!(Algorithm::Lanes.to_string(), "lanes");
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
        let all = nodes::extrema(&z);
        let mut rng = ChaCha8Rng::seed_from_u64(name.len() as u64 + 1);
        let pick: Vec<Node> = all
            .iter()
            .copied()
            .filter(|_| rng.gen_bool(share))
            .collect();
        for c in [Natural, Horizontal] {
            for simd in levels() {
                let (g, stats) = t
                    .network_with_simd(&pick, c, Algorithm::Lanes, Some(simd))
                    .unwrap();
                assert_eq!(stats.simd, Some(simd), "an 8-bit micrograph runs the lanes");
                assert_pairs_by_line_of_sight(&g, &t, &pick, c, &format!("{name} {simd:?}"));
            }
        }
    }
}

/// Every extremum of the Zeiss 512 micrograph (23,801 nodes: the near-end horizons are on): the
/// lanes' edges equal the pairwise walk's, at the best level and the portable one.
#[test]
fn all_extrema_of_a_micrograph_agree_with_the_pairwise_walk() {
    let Some(path) = sem("test_tiff_Zeiss_SEM_512pix.tif") else {
        return;
    };
    let f = semvis_image::read_height_field(&path, &semvis_image::ReadOptions::default()).unwrap();
    let t = Terrain::new(&f.heights).unwrap();
    let n = nodes::extrema(&f.heights);
    assert!(n.len() >= NEAR_MIN_NODES);
    let (pair, _) = t.network_with(&n, Natural, Algorithm::Pairwise).unwrap();
    for simd in levels() {
        let (g, s) = t
            .network_with_simd(&n, Natural, Algorithm::Lanes, Some(simd))
            .unwrap();
        assert_eq!(s.simd, Some(simd));
        assert_same_edges(&pair, &g, &format!("Zeiss 512 extrema, {simd:?}"));
    }
}
