//! Benchmarks of the pipeline's library calls. Run with `cargo bench --bench pipeline`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use semvis::stats::describe;

fn summary_of_a_large_sample(c: &mut Criterion) {
    // A deterministic, unsorted sample: a Weyl sequence.
    let values: Vec<f64> = (0..100_000u64)
        .map(|i| ((i as f64) * 0.618_033_988_75).fract())
        .collect();
    c.bench_function("describe 1e5 values", |b| {
        b.iter(|| describe(black_box(&values)))
    });
}

criterion_group!(benches, summary_of_a_large_sample);
criterion_main!(benches);
