//! Benchmarks of the whole per-image pipeline (`semvis analyze` on one micrograph) and of its
//! default options against the article's node set. Run with `cargo bench --bench pipeline`.

use criterion::{criterion_group, criterion_main, Criterion};
use semvis::pipeline::{analyze_image, write_synthetic_set, AnalyzeOptions};

fn analyze_one_micrograph(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary folder");
    // Synthetic fBm micrographs with databars, as `semvis synth` writes them.
    let files = write_synthetic_set(dir.path(), 256, 192).expect("synthetic micrographs");
    let image = files
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "tif"))
        .expect("a TIFF among the synthetic set")
        .clone();
    let mut group = c.benchmark_group("analyze 256x192 micrograph");
    group.sample_size(10);
    let defaults = AnalyzeOptions::default();
    group.bench_function("default options", |b| {
        b.iter(|| analyze_image(&image, &defaults).expect("analysis succeeds"))
    });
    let extrema = AnalyzeOptions {
        nodes: semvis::visibility::nodes::NodeSpec::Extrema,
        ..AnalyzeOptions::default()
    };
    group.bench_function("extrema as nodes", |b| {
        b.iter(|| analyze_image(&image, &extrema).expect("analysis succeeds"))
    });
    group.finish();
}

criterion_group!(benches, analyze_one_micrograph);
criterion_main!(benches);
