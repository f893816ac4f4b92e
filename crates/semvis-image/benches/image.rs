//! Criterion benchmarks of the image stage: reading + lifting a 2048x1536 micrograph (decode,
//! calibrate, databar detection/crop, optional resampling and levelling).
//! Run with `cargo bench -p semvis-image --bench image`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use semvis_image::micrograph::{
    encode_micrograph, BitDepth, FileFormat, MicrographSpec, SurfaceKind,
};
use semvis_image::{read_height_field, ReadOptions};
use std::path::PathBuf;

fn read_and_lift(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut inputs: Vec<(String, PathBuf)> = Vec::new();
    for (bits, format, ext) in [
        (BitDepth::Eight, FileFormat::Tiff, "tif"),
        (BitDepth::Sixteen, FileFormat::Tiff, "tif"),
        (BitDepth::Sixteen, FileFormat::Png, "png"),
    ] {
        // 1472 scanned rows + a 64-row fake databar = 2048x1536 stored pixels.
        let spec = MicrographSpec {
            rows: 1472,
            cols: 2048,
            hurst: 0.6,
            seed: 7,
            surface: SurfaceKind::Spectral,
            bits,
            databar_rows: 64,
            pixel_size_m: Some(1e-8),
            ..Default::default()
        };
        let (bytes, grey) = encode_micrograph(&spec, format).unwrap();
        assert_eq!(grey.dim(), (1536, 2048));
        let p = dir.path().join(format!("bench_{bits:?}.{ext}"));
        std::fs::write(&p, bytes).unwrap();
        inputs.push((format!("{bits:?} {format:?}"), p));
    }
    let zeiss = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/sem/ZEISS_SEM_multipage.tif");
    if zeiss.is_file() {
        inputs.push(("Zeiss palette TIFF page 1".into(), zeiss));
    } else {
        eprintln!(
            "note: {} absent; the real-file benchmark is skipped",
            zeiss.display()
        );
    }
    let mut g = c.benchmark_group("image: read + lift 2048x1536");
    g.sample_size(10);
    for (name, path) in &inputs {
        g.bench_function(name.as_str(), |b| {
            b.iter(|| read_height_field(black_box(path), &ReadOptions::default()).unwrap())
        });
    }
    let (name, path) = &inputs[0];
    let opts = ReadOptions {
        resample: Some(256),
        level: true,
        ..Default::default()
    };
    g.bench_function(format!("{name} + resample 256 + level"), |b| {
        b.iter(|| read_height_field(black_box(path), &opts).unwrap())
    });
    g.finish();
}

criterion_group!(benches, read_and_lift);
criterion_main!(benches);
