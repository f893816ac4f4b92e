//! Criterion benchmarks of the measures stage. Run with
//! `cargo bench -p semvis-measures --bench measures`.
//!
//! The triad census at the article's two possible scales: dense, G(n = 6000,
//! p = 0.2) with about 3.6 million edges, and sparse, n = 10^6 nodes with m = 5 * 10^6 random edges.
//! Graph generation is outside the timed loop.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_measures::triads::{directed_census, undirected_census};
use semvis_visibility::graph::Csr;

/// Erdős-Rényi G(n, p), seeded.
fn gnp(n: u32, p: f64, seed: u64) -> Csr {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut edges = Vec::new();
    for u in 0..n {
        for v in u + 1..n {
            if rng.gen_bool(p) {
                edges.push((u, v));
            }
        }
    }
    Csr::from_edges(n as usize, &edges)
}

/// `m` uniformly random node pairs on `n` nodes (loops and repeats dropped: about m edges).
fn gnm(n: u32, m: usize, seed: u64) -> Csr {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let edges: Vec<(u32, u32)> = (0..m)
        .map(|_| (rng.gen_range(0..n), rng.gen_range(0..n)))
        .collect();
    Csr::from_edges(n as usize, &edges)
}

fn census(c: &mut Criterion) {
    let mut group = c.benchmark_group("triad census");
    group.sample_size(10);

    let dense = gnp(6000, 0.2, 1);
    eprintln!(
        "dense: n = {}, m = {}",
        dense.node_count(),
        dense.edge_count()
    );
    group.bench_function("undirected G(6000, 0.2), auto (bitset)", |b| {
        b.iter(|| undirected_census(black_box(&dense)))
    });
    // (Forcing merge intersections on this graph took 13.3 s per census on the 2-core box: the
    // bitset is why `Auto` picks it for dense graphs.)
    drop(dense);

    let sparse = gnm(1_000_000, 5_000_000, 2);
    eprintln!(
        "sparse: n = {}, m = {}",
        sparse.node_count(),
        sparse.edge_count()
    );
    group.bench_function("undirected n = 1e6, m = 5e6, auto (merge)", |b| {
        b.iter(|| undirected_census(black_box(&sparse)))
    });
    // The directed algorithm on the same graph oriented by random heights.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let heights: Vec<f32> = (0..sparse.node_count()).map(|_| rng.gen()).collect();
    let oriented = sparse.orient_by_height(&heights);
    group.bench_function("directed (Batagelj-Mrvar) n = 1e6, m = 5e6", |b| {
        b.iter(|| directed_census(black_box(&oriented)))
    });
    group.finish();
}

/// Phase analysis of a 2048 x 1536 field of fBm-like grey levels (about the size of a Zeiss
/// micrograph), beside a baseline in the same run: one pass counting the pixels above a fixed
/// grey level (the least any area fraction costs).
fn phase(c: &mut Criterion) {
    use semvis_measures::phase::{phase_analysis, PhaseOptions};
    let spec = semvis_image::micrograph::MicrographSpec {
        rows: 1536,
        cols: 2048,
        hurst: 0.6,
        seed: 7,
        ..Default::default()
    };
    let grey = semvis_image::micrograph::micrograph_grey(&spec).unwrap();
    let z = grey.mapv(|v| v as f32);
    let mut g = c.benchmark_group("phase 2048x1536");
    g.sample_size(20);
    g.bench_function("baseline: pixels above a grey level", |b| {
        b.iter(|| black_box(z.iter().filter(|&&v| v > 128.0).count()))
    });
    g.bench_function("phase_analysis (otsu, E562 grid, particles)", |b| {
        b.iter(|| black_box(phase_analysis(&z, Some(1e-8), &PhaseOptions::default()).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, census, phase);
criterion_main!(benches);
