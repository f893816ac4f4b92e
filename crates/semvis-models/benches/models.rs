//! Criterion benchmarks of the models stage. Run with
//! `cargo bench -p semvis-models --bench models`.
//!
//! One genetic-programming run with the article's Table 2 settings (population 500, 100
//! generations) on Table 3, and the network's training on Table 3 (Table 1 settings, 6-8-8-1,
//! until every training error is within 0.03 of the range), alone and as 22 leave-one-out fits
//! batched in one libtorch run.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use semvis_models::gp::{Gp, GpConfig};
use semvis_models::nn::{Nn, NnConfig};
use semvis_models::report::{TABLE3_FEATURES, TABLE3_TARGET};
use semvis_models::Dataset;
use std::path::PathBuf;

fn table3() -> Dataset {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/table3.csv");
    let table = semvis_stats::Table::read(path).expect("data/table3.csv");
    let features: Vec<String> = TABLE3_FEATURES.iter().map(|s| s.to_string()).collect();
    Dataset::from_table(&table, &features, TABLE3_TARGET).expect("Table 3 columns")
}

fn gp_table2(c: &mut Criterion) {
    let d = table3();
    let mut g = c.benchmark_group("models");
    g.sample_size(10);
    g.bench_function("gp: Table 2 settings on Table 3 (500 x 100)", |b| {
        b.iter(|| Gp::fit(black_box(&d), &GpConfig::default()).expect("GP run"))
    });
    g.bench_function("nn: train 6-8-8-1 on Table 3 to tolerance 0.03", |b| {
        b.iter(|| Nn::fit(black_box(&d), &NnConfig::default()).expect("NN fit"))
    });
    let loo: Vec<Vec<usize>> = (0..d.len())
        .map(|i| (0..d.len()).filter(|&j| j != i).collect())
        .collect();
    g.bench_function("nn: 22 leave-one-out fits in one batched run", |b| {
        b.iter(|| Nn::fit_many(black_box(&d), &loo, &NnConfig::default()).expect("NN fits"))
    });
    g.finish();
}

criterion_group!(benches, gp_table2);
criterion_main!(benches);
