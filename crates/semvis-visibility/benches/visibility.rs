//! Criterion benchmarks of the visibility stage. Run with
//! `cargo bench -p semvis-visibility --bench visibility`.
//!
//! - 1D NVG and HVG of 10^6 points (uniform noise and a random walk), counts only and with edges;
//! - the exact 3D network: 4096 nodes (64x64 lattice) over a 1024x768 terrain, counts only and with
//!   edges; 6000 random nodes over 1280x960; all nodes of 128x128 and 256x256 i.i.d. fields (the
//!   work of a viewshed from every cell); 6000 random nodes over a real Zeiss micrograph when
//!   ../shared/data/sem is present.
//!
//! Terrains are 8-bit grey levels (integers 0..255, i.i.d. uniform), built outside the timed loop;
//! the terrain preparation (transpose and pyramids) is timed with the network, as a user sees it.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::network::Terrain;
use semvis_visibility::nodes;
use semvis_visibility::series::{visibility_counts, visibility_graph};
use semvis_visibility::Criterion as Vis;
use std::time::Duration;

fn iid_field(rows: usize, cols: usize, seed: u64) -> Array2<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..256) as f32)
}

fn series_1d(c: &mut Criterion) {
    let n = 1_000_000;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let noise: Vec<f64> = (0..n).map(|_| rng.gen()).collect();
    let mut walk = Vec::with_capacity(n);
    let mut y = 0.0f64;
    for _ in 0..n {
        y += rng.gen::<f64>() - 0.5;
        walk.push(y);
    }
    let mut g = c.benchmark_group("visibility 1d (1e6 points)");
    g.sample_size(10);
    for (name, s) in [("uniform noise", &noise), ("random walk", &walk)] {
        for crit in [Vis::Natural, Vis::Horizontal] {
            g.bench_function(format!("{} {name}, counts", crit.name()), |b| {
                b.iter(|| visibility_counts(black_box(s), crit).unwrap().edges)
            });
            g.bench_function(format!("{} {name}, edges", crit.name()), |b| {
                b.iter(|| visibility_graph(black_box(s), crit).unwrap().edge_count())
            });
        }
    }
    g.finish();
}

fn network_3d(c: &mut Criterion) {
    let mut g = c.benchmark_group("visibility 3d");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(20));

    let z = iid_field(768, 1024, 3);
    let lattice = nodes::lattice(768, 1024, 64, 64).unwrap();
    g.bench_function("64x64 lattice over 1024x768 iid, counts", |b| {
        b.iter(|| {
            Terrain::new(&z)
                .unwrap()
                .counts(&lattice, Vis::Natural)
                .unwrap()
                .edges
        })
    });
    g.bench_function("64x64 lattice over 1024x768 iid, edges", |b| {
        b.iter(|| {
            Terrain::new(&z)
                .unwrap()
                .network(&lattice, Vis::Natural)
                .unwrap()
                .edge_count()
        })
    });

    let z = iid_field(960, 1280, 2);
    let random = nodes::random(960, 1280, 6000, 1).unwrap();
    g.bench_function("6000 random over 1280x960 iid, counts", |b| {
        b.iter(|| {
            Terrain::new(&z)
                .unwrap()
                .counts(&random, Vis::Natural)
                .unwrap()
                .edges
        })
    });

    let zeiss = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/sem/test_tiff_Zeiss_SEM_1k.tif");
    match semvis_image::read_height_field(&zeiss, &semvis_image::ReadOptions::default()) {
        Ok(f) => {
            let (rows, cols) = f.heights.dim();
            let random = nodes::random(rows, cols, 6000, 1).unwrap();
            g.bench_function("6000 random over the Zeiss 1k micrograph, counts", |b| {
                b.iter(|| {
                    Terrain::new(&f.heights)
                        .unwrap()
                        .counts(&random, Vis::Natural)
                        .unwrap()
                        .edges
                })
            });
        }
        Err(e) => eprintln!("skipping the micrograph benchmark: {e}"),
    }

    for n in [128usize, 256] {
        let z = iid_field(n, n, 4);
        let all = nodes::all(n, n).unwrap();
        g.bench_function(format!("all nodes of {n}x{n} iid, counts"), |b| {
            b.iter(|| {
                Terrain::new(&z)
                    .unwrap()
                    .counts(&all, Vis::Natural)
                    .unwrap()
                    .edges
            })
        });
    }
    g.finish();
}

/// The lean lane-parallel walk at each dispatch level beside the pairwise walk and the sweep, in
/// the same run: i.i.d. random nodes, and the strict extrema of a micrograph's corner.
fn network_algorithms(c: &mut Criterion) {
    use semvis_visibility::network::{Algorithm, Simd};
    let mut g = c.benchmark_group("visibility 3d algorithms");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(20));
    let mut cases = vec![(
        "6000 random over 1280x960 iid".to_string(),
        iid_field(960, 1280, 2),
        None,
    )];
    let zeiss = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/sem/test_tiff_Zeiss_SEM_512pix.tif");
    match semvis_image::read_height_field(&zeiss, &semvis_image::ReadOptions::default()) {
        Ok(f) => {
            let corner = f.heights.slice(ndarray::s![..256, ..256]).to_owned();
            cases.push((
                "strict extrema of the Zeiss 512 micrograph's 256x256 corner".into(),
                corner,
                Some(()),
            ));
        }
        Err(e) => eprintln!("skipping the micrograph case: {e}"),
    }
    let mut levels = vec![(Algorithm::Pairwise, None), (Algorithm::Sweep, None)];
    if Simd::detect() == Simd::Avx2 {
        levels.push((Algorithm::Lanes, Some(Simd::Avx2)));
    }
    levels.push((Algorithm::Lanes, Some(Simd::Scalar)));
    for (name, z, extrema) in &cases {
        let (rows, cols) = z.dim();
        let n = match extrema {
            Some(()) => nodes::extrema(z),
            None => nodes::random(rows, cols, 6000, 1).unwrap(),
        };
        let t = Terrain::new(z).unwrap();
        for (algorithm, simd) in &levels {
            let label = match simd {
                Some(s) => format!("{name}, {algorithm} ({})", s.name()),
                None => format!("{name}, {algorithm}"),
            };
            g.bench_function(label, |b| {
                b.iter(|| {
                    t.counts_with_simd(&n, Vis::Natural, *algorithm, *simd)
                        .unwrap()
                        .0
                        .edges
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, series_1d, network_3d, network_algorithms);
criterion_main!(benches);
