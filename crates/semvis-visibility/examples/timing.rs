//! Quick wall-clock timings of the 3D network (criterion benches are in this crate's
//! benches/visibility.rs). Run: cargo run -p semvis-visibility --release --example timing [which]
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::network::Terrain;
use semvis_visibility::nodes;
use semvis_visibility::Criterion;
use std::time::Instant;

fn iid(rows: usize, cols: usize, seed: u64) -> Array2<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..256) as f32)
}

fn run(name: &str, z: &Array2<f32>, ns: &[(u32, u32)]) {
    let t = Terrain::new(z).unwrap();
    let start = Instant::now();
    let c = t.counts(ns, Criterion::Natural).unwrap();
    let s = start.elapsed().as_secs_f64();
    let n = ns.len() as f64;
    let pairs = n * (n - 1.0) / 2.0;
    println!(
        "{name}: n={} m={} {:.3} s, {:.3e} line-of-sight tests/s",
        ns.len(),
        c.edges,
        s,
        pairs / s
    );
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
        let z = f.heights;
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
