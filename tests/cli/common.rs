//! Helpers shared by the end-to-end tests: running the two executables, reading their JSON,
//! writing text and `.npy` inputs, temporary folders, and the paths of the shipped data and of the
//! real SEM micrographs.

use semvis::fractal::ndarray;
use semvis::image::export::to_npy_bytes;
use semvis::image::HeightField;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `semvis` executable built for these tests.
pub const SEMVIS: &str = env!("CARGO_BIN_EXE_semvis");

/// The `semvis-models` executable (`train`, `predict`, `reproduce`; linked with libtorch).
pub const SEMVIS_MODELS: &str = env!("CARGO_BIN_EXE_semvis-models");

// ------------------------------------------------------------------------------- running

/// A command for `semvis`, to be given arguments.
pub fn semvis() -> Command {
    Command::new(SEMVIS)
}

/// A command for `semvis-models`, to be given arguments.
pub fn semvis_models() -> Command {
    Command::new(SEMVIS_MODELS)
}

/// Runs `semvis args...` in the current folder and waits for it.
pub fn run(args: &[&str]) -> Output {
    semvis().args(args).output().expect("run semvis")
}

/// Runs `semvis args...` from the repository root, so that `data/...` arguments resolve.
pub fn run_in_root(args: &[&str]) -> Output {
    semvis()
        .current_dir(root())
        .args(args)
        .output()
        .expect("run semvis")
}

/// The standard error of a finished run, as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The one JSON object a successful run printed on stdout; fails the test, showing stderr, if the
/// run failed.
pub fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// A JSON file read back.
pub fn json_file(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

// --------------------------------------------------------------------------------- paths

/// The repository root (the `semvis` package).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A file of the shipped `data/` folder.
pub fn data(name: &str) -> PathBuf {
    root().join("data").join(name)
}

/// A shipped synthetic micrograph of `data/micrographs/`.
pub fn micrograph(name: &str) -> PathBuf {
    root().join("data/micrographs").join(name)
}

/// The name of the running test, for skip messages.
fn test_name() -> String {
    std::thread::current().name().unwrap_or("a test").to_owned()
}

/// The folder of the real SEM micrographs: `SEMVIS_SEM_DIR` if set, else `../shared/data/sem`
/// beside the repository. None, with a message naming the skipped test, when the folder is absent
/// (as in a fresh clone): the caller then returns early.
pub fn sem_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SEMVIS_SEM_DIR") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => root().join("../shared/data/sem"),
    };
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "{}: skipping the real SEM micrographs: {} is absent (set SEMVIS_SEM_DIR)",
            test_name(),
            dir.display()
        );
        None
    }
}

/// One real SEM micrograph of [`sem_dir`]; None, with a message, when it or its folder is absent.
pub fn sem_file(name: &str) -> Option<PathBuf> {
    let p = sem_dir()?.join(name);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "{}: skipping {}: the file is absent",
            test_name(),
            p.display()
        );
        None
    }
}

// ------------------------------------------------------------------------ writing inputs

/// A fresh temporary folder, removed when dropped.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Writes `contents` to `dir/name`; returns the path.
pub fn write_file(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, contents).unwrap();
    p
}

/// A series as text, one value a line.
pub fn write_lines(dir: &Path, name: &str, x: &[f64]) -> PathBuf {
    let text: String = x.iter().map(|v| format!("{v}\n")).collect();
    write_file(dir, name, text)
}

/// A little-endian NumPy version-1.0 file, C order: the header dict for `descr` (such as "<f4")
/// and `shape`, padded as NumPy pads it, then `data` as given (which may be shorter than the
/// shape says, for crafted files).
pub fn npy_bytes(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    use semvis::image::export::{npy_dict, npy_v1_bytes};
    npy_v1_bytes(&npy_dict(descr, shape), data)
}

/// Writes [`npy_bytes`] to `dir/name`; returns the path.
pub fn write_npy(dir: &Path, name: &str, descr: &str, shape: &[usize], data: &[u8]) -> PathBuf {
    write_file(dir, name, npy_bytes(descr, shape, data))
}

/// An '<f8' `.npy` of `shape` (1D or 2D).
pub fn write_npy_f64(dir: &Path, name: &str, shape: &[usize], values: &[f64]) -> PathBuf {
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    write_npy(dir, name, "<f8", shape, &data)
}

/// An '<f4' `.npy` of `shape`.
pub fn write_npy_f32(dir: &Path, name: &str, shape: &[usize], values: &[f32]) -> PathBuf {
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    write_npy(dir, name, "<f4", shape, &data)
}

/// An '<i8' `.npy` of `shape` (such as a node list of `(row, col)` pairs).
pub fn write_npy_i64(dir: &Path, name: &str, shape: &[usize], values: &[i64]) -> PathBuf {
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    write_npy(dir, name, "<i8", shape, &data)
}

/// A 2D field written by the library's own `.npy` export.
pub fn write_height_field(dir: &Path, name: &str, z: ndarray::Array2<f32>) -> PathBuf {
    write_file(dir, name, to_npy_bytes(&HeightField::new(z)).unwrap())
}

/// Deterministic pseudo-random values in [0, 1) (64-bit LCG, top 53 bits).
pub fn lcg(n: usize, seed: u64) -> Vec<f64> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}
