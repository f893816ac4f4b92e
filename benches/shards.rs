//! Scale of the sharded batch's bookkeeping: `Manifest::build` and `merge_results` over 10^5
//! entries (tiny PNG micrographs and their result JSONs), each against a baseline in the same run
//! that does only the file-system work it cannot avoid (listing and reading every file). Run with
//! `cargo bench --bench shards`; `SEMVIS_SHARD_BENCH_FILES` changes the count.

use criterion::{criterion_group, criterion_main, Criterion};
use semvis::pipeline::{
    analyze_batch, json_name, merge_results, BatchOptions, Manifest, ManifestEntry, WalkOptions,
};
use std::path::{Path, PathBuf};

fn count() -> usize {
    std::env::var("SEMVIS_SHARD_BENCH_FILES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000)
}

/// `n` tiny distinct PNGs in `dir/in`, and in `dir/out` their result JSONs (one real result, its
/// name and content hash rewritten per file), with the manifest in memory.
fn fixture(dir: &Path, n: usize) -> (PathBuf, PathBuf, Manifest) {
    let input = dir.join("in");
    let out = dir.join("out");
    std::fs::create_dir_all(&input).unwrap();
    let one = dir.join("one");
    let mut img = image::GrayImage::new(8, 8);
    for (i, p) in img.pixels_mut().enumerate() {
        p.0 = [(i * 37 % 251) as u8];
    }
    std::fs::create_dir_all(&one).unwrap();
    img.save(one.join("x.png")).unwrap();
    let options = semvis::pipeline::AnalyzeOptions {
        nodes: semvis::visibility::nodes::NodeSpec::Random { count: 20 },
        ..Default::default()
    };
    analyze_batch(
        &[one.join("x.png")],
        &out,
        &options,
        &BatchOptions::default(),
        &|_| {},
    )
    .unwrap();
    let template = std::fs::read_to_string(out.join("x.png.json")).unwrap();
    std::fs::remove_file(out.join("x.png.json")).unwrap();
    for i in 0..n {
        let name = format!("m{i:06}.png");
        let mut pixel = img.clone();
        pixel.put_pixel(0, 0, image::Luma([(i % 256) as u8]));
        pixel.put_pixel(1, 0, image::Luma([(i / 256 % 256) as u8]));
        pixel.put_pixel(2, 0, image::Luma([(i / 65536) as u8]));
        pixel.save(input.join(&name)).unwrap();
    }
    let mut notes = Vec::new();
    let manifest = Manifest::build(
        std::slice::from_ref(&input),
        WalkOptions::default(),
        0,
        &mut notes,
    )
    .unwrap();
    let old: serde_json::Value = serde_json::from_str(&template).unwrap();
    for ManifestEntry { name, input, .. } in &manifest.entries {
        let mut rec = old.clone();
        rec["file"] = name.clone().into();
        rec["input"]["size_bytes"] = input.size_bytes.into();
        rec["input"]["sha256"] = input.sha256.clone().into();
        std::fs::write(out.join(json_name(name)), serde_json::to_vec(&rec).unwrap()).unwrap();
    }
    (input, out, manifest)
}

fn shards(c: &mut Criterion) {
    let n = count();
    let dir = tempfile::tempdir().expect("temporary folder");
    let (input, out, manifest) = fixture(dir.path(), n);
    let mut group = c.benchmark_group(format!("{n} files"));
    group.sample_size(10);
    group.bench_function("baseline: list, stat and read every micrograph", |b| {
        b.iter(|| {
            let mut bytes = 0u64;
            for e in std::fs::read_dir(&input).unwrap() {
                let p = e.unwrap().path();
                bytes += std::fs::metadata(&p).unwrap().len();
                bytes += std::fs::read(&p).unwrap().len() as u64;
            }
            bytes
        })
    });
    group.bench_function("manifest (discover, sniff, SHA-256)", |b| {
        b.iter(|| {
            let mut notes = Vec::new();
            Manifest::build(
                std::slice::from_ref(&input),
                WalkOptions::default(),
                0,
                &mut notes,
            )
            .unwrap()
        })
    });
    group.bench_function("baseline: read every result JSON", |b| {
        b.iter(|| {
            manifest
                .entries
                .iter()
                .map(|e| std::fs::read(out.join(json_name(&e.name))).unwrap().len())
                .sum::<usize>()
        })
    });
    group.bench_function("merge (check every result, write both tables)", |b| {
        b.iter(|| merge_results(&out, &manifest, Some(64), &Default::default()).unwrap())
    });
    group.finish();
}

criterion_group!(benches, shards);
criterion_main!(benches);
