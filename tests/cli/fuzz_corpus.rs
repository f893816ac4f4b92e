//! The committed fuzz inputs replayed through the fuzz targets' own entry points
//! (`fuzz/src/lib.rs`, included here, so the normal suite needs neither nightly nor libFuzzer):
//! every seed of `fuzz/corpus/<target>/` and every crash found and fixed, kept in
//! `fuzz/regressions/<target>/`, must run without a panic.

#[path = "../../fuzz/src/lib.rs"]
mod entries;

use crate::common::root;
use std::path::{Path, PathBuf};

/// A fuzz target's entry point: the fuzzer's bytes in, a panic only for a broken promise.
type Entry = fn(&[u8]);

/// The fuzz targets by name (the folders of `fuzz/corpus/`) and their entry points.
const TARGETS: [(&str, Entry); 5] = [
    ("micrograph", entries::micrograph),
    ("vendor_text", entries::vendor_text),
    ("npy", entries::npy),
    ("edge_list", entries::edge_list),
    ("csv_table", entries::csv_table),
];

/// The files of `fuzz/<kind>/<target>/`, sorted (none when the folder does not exist).
fn inputs(kind: &str, target: &str) -> Vec<PathBuf> {
    let dir = root().join("fuzz").join(kind).join(target);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .map(|e| e.expect("folder entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_fuzz_corpus_and_regression_input_replays_without_a_panic() {
    let mut panicked = Vec::new();
    for (target, entry) in TARGETS {
        let seeds = inputs("corpus", target);
        assert!(!seeds.is_empty(), "fuzz/corpus/{target}/ has no seeds");
        for path in seeds.iter().chain(&inputs("regressions", target)) {
            let data = read(path);
            if std::panic::catch_unwind(|| entry(&data)).is_err() {
                panicked.push(path.display().to_string());
            }
        }
    }
    assert!(panicked.is_empty(), "inputs that panic: {panicked:#?}");
}

#[test]
fn the_micrograph_seeds_are_readable_images() {
    // Seeds that read fuzz the reader from valid files; a seed that stopped reading would quietly
    // narrow the fuzzing.
    for path in inputs("corpus", "micrograph") {
        let data = read(&path);
        let (file, options) = entries::split_micrograph_input(&data);
        if let Err(e) = semvis_image::height_field_from_bytes(&path, file, &options) {
            panic!("{e}");
        }
    }
}

/// Each crash the fuzzers found (or review found, then checked with the fuzz target), kept in
/// `fuzz/regressions/<target>/`, and a part of the error it gives since its fix: `micrograph`
/// inputs through [`semvis_image::height_field_from_bytes`], `npy` ones through
/// [`semvis_image::npy_header_check`], the gate of every `.npy` reader.
const REGRESSIONS: [(&str, &str, &str); 6] = [
    (
        "micrograph",
        "crop_rect_width_overflows.tif",
        "does not fit inside the 32x32 image",
    ),
    (
        "micrograph",
        "float32_tiff_nan.tif",
        "the heights contain a non-finite value (NaN)",
    ),
    (
        "micrograph",
        "palette_duplicate_bits_per_sample.tif",
        "palette index 65535 is outside the 256-entry ColorMap",
    ),
    (
        "npy",
        "datetime_dtype_huge_shape.npy",
        "declares shape [144115188075855872] of '<M8[ns]'",
    ),
    (
        "npy",
        "descr_hides_a_second_shape.npy",
        "declares shape [144115188075855872, 1]",
    ),
    (
        "npy",
        "shape_not_a_char_boundary.npy",
        "'shape' is not a tuple of whole numbers",
    ),
];

#[test]
fn each_fuzz_regression_gives_its_clear_error() {
    for (target, name, expected) in REGRESSIONS {
        let path = root().join("fuzz/regressions").join(target).join(name);
        let data = read(&path);
        let err = match target {
            "micrograph" => {
                let (file, options) = entries::split_micrograph_input(&data);
                semvis_image::height_field_from_bytes(&path, file, &options).map(drop)
            }
            _ => semvis_image::npy_header_check(&path, &data).map(drop),
        }
        .expect_err(name)
        .to_string();
        assert!(
            err.starts_with(&format!("{}: ", path.display())) && err.contains(expected),
            "{target}/{name}: {err}"
        );
    }
    // Every kept crash has its known answer above.
    for (target, _) in TARGETS {
        for path in inputs("regressions", target) {
            let name = path.file_name().unwrap().to_string_lossy();
            assert!(
                REGRESSIONS
                    .iter()
                    .any(|&(t, n, _)| t == target && n == name),
                "fuzz/regressions/{target}/{name} has no entry in REGRESSIONS"
            );
        }
    }
}
