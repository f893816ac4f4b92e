//! Criterion benchmarks of the fractal stage on a 2048 x 1536 surface (the size of a Zeiss SEM
//! frame). Run with `cargo bench -p semvis-fractal --bench fractal`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use semvis_fractal::{
    box_dimension, differential_box_counting, surface_hurst, BoxOptions, Estimator, HurstOptions,
    Order, SeriesKind,
};
use semvis_image::synth::{fbm_surface, fractional_gaussian_noise};

fn fractal_2048x1536(c: &mut Criterion) {
    let z = fbm_surface(1536, 2048, 0.6, 1);
    let mut g = c.benchmark_group("fractal 2048x1536");
    g.sample_size(10);
    g.bench_function("hurst, rows joined + per-row mean, as path", |b| {
        b.iter(|| {
            surface_hurst(
                black_box(&z),
                SeriesKind::Path,
                Order::Rows,
                Estimator::Rs,
                &HurstOptions::default(),
            )
            .unwrap()
        })
    });
    g.bench_function("box counting, Otsu, ImageJ sizes", |b| {
        b.iter(|| box_dimension(black_box(&z), &BoxOptions::default()).unwrap())
    });
    g.bench_function("differential box counting", |b| {
        b.iter(|| differential_box_counting(black_box(&z), None).unwrap())
    });
    g.bench_function("synth: fBm surface (Davies-Harte, 2^22 embedding)", |b| {
        b.iter(|| fbm_surface(1536, 2048, black_box(0.6), 1))
    });
    g.finish();
    let x = fractional_gaussian_noise(1 << 16, 0.7, 2);
    c.bench_function("hurst: R/S + DFA + variogram of 2^16 fGn", |b| {
        b.iter(|| {
            semvis_fractal::estimate(black_box(&x), SeriesKind::Noise, &HurstOptions::default())
                .unwrap()
        })
    });
}

criterion_group!(benches, fractal_2048x1536);
criterion_main!(benches);
