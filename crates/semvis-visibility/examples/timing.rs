//! Quick wall-clock timings of the 3D network (criterion benches are in this crate's
//! benches/visibility.rs). Run: cargo run -p semvis-visibility --release --example timing [which]
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::network::{Algorithm, Terrain};
use semvis_visibility::nodes;
use semvis_visibility::Criterion;
use std::time::Instant;

fn iid(rows: usize, cols: usize, seed: u64) -> Array2<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..256) as f32)
}

/// Times each algorithm of SEMVIS_ALGORITHMS (default "pairwise,sweep") and checks that they agree.
fn run(name: &str, z: &Array2<f32>, ns: &[(u32, u32)]) {
    let t = Terrain::new(z).unwrap();
    let list = std::env::var("SEMVIS_ALGORITHMS").unwrap_or_else(|_| "pairwise,sweep".into());
    let mut first: Option<Vec<u32>> = None;
    for alg in list.split(',') {
        let alg: Algorithm = alg.parse().unwrap();
        let start = Instant::now();
        let (c, stats) = t.counts_with(ns, Criterion::Natural, alg).unwrap();
        let s = start.elapsed().as_secs_f64();
        println!(
            "{name} [{}]: n={} m={} {:.3} s, walked {:.2} % of {} pairs",
            stats.algorithm,
            ns.len(),
            c.edges,
            s,
            100.0 * stats.pairs_walked as f64 / stats.pairs.max(1) as f64,
            stats.pairs,
        );
        match &first {
            None => first = Some(c.degrees),
            Some(d) => assert_eq!(d, &c.degrees, "algorithms disagree"),
        }
    }
}

fn main() {
    let which = std::env::args().nth(1).unwrap_or_default();
    if which.is_empty() || which == "small" {
        let z = iid(128, 128, 1);
        run("all 128x128 iid", &z, &nodes::all(128, 128).unwrap());
    }
    if which.is_empty() || which == "random" {
        let z = iid(960, 1280, 2);
        run(
            "random 6000 over 1280x960 iid",
            &z,
            &nodes::random(960, 1280, 6000, 1).unwrap(),
        );
    }
    if which.is_empty() || which == "lattice" {
        let z = iid(768, 1024, 3);
        run(
            "lattice 64x64 over 1024x768 iid",
            &z,
            &nodes::lattice(768, 1024, 64, 64).unwrap(),
        );
    }
    if which == "zeiss" || which == "extrema" {
        // The shared real micrographs: SEMVIS_SEM_DIR, else ../shared/data/sem beside the checkout.
        let dir = std::env::var_os("SEMVIS_SEM_DIR")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| {
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sem")
            });
        let path = &dir.join("test_tiff_Zeiss_SEM_1k.tif");
        let f =
            semvis_image::read_height_field(path, &semvis_image::ReadOptions::default()).unwrap();
        let z = if let Some(file) = std::env::var_os("SEMVIS_FILE") {
            let resample = std::env::var("SEMVIS_RESAMPLE")
                .ok()
                .and_then(|v| v.parse().ok());
            let opts = semvis_image::ReadOptions {
                resample,
                ..Default::default()
            };
            semvis_image::read_height_field(std::path::Path::new(&file), &opts)
                .unwrap()
                .heights
        } else if std::env::var_os("SEMVIS_SMALL").is_some() {
            let f = semvis_image::read_height_field(
                &dir.join("test_tiff_Zeiss_SEM_512pix.tif"),
                &semvis_image::ReadOptions::default(),
            )
            .unwrap();
            f.heights
        } else {
            f.heights
        };
        let (rows, cols) = z.dim();
        if which == "zeiss" {
            run(
                "random 6000 over Zeiss 1k",
                &z,
                &nodes::random(rows, cols, 6000, 1).unwrap(),
            );
        } else {
            run("extrema of Zeiss 1k", &z, &nodes::extrema(&z));
        }
    }
    if which == "big" {
        let z = iid(256, 256, 4);
        run("all 256x256 iid", &z, &nodes::all(256, 256).unwrap());
    }
}
