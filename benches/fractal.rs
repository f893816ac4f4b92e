//! Criterion benchmarks of the fractal stage. Run with `cargo bench --bench fractal`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn density_of_counts(c: &mut Criterion) {
    // Wiring check until this stage has its own benchmarks.
    c.bench_function("fractal: density of 1e3 graphs", |b| {
        b.iter(|| {
            (2..1002u64)
                .filter_map(|n| semvis::measures::density(black_box(n), n))
                .sum::<f64>()
        })
    });
}

criterion_group!(benches, density_of_counts);
criterion_main!(benches);
