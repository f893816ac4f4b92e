//! The two executables: `semvis` runs without libtorch and hands the models commands to
//! `semvis-models`, which sits beside it.

use std::path::Path;
use std::process::Command;

const SEMVIS: &str = env!("CARGO_BIN_EXE_semvis");
const SEMVIS_MODELS: &str = env!("CARGO_BIN_EXE_semvis-models");
const TABLE3: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/table3.csv");

/// A copy of `semvis` alone in a fresh folder, where its rpath to the project's libtorch does not
/// resolve: if it needed libtorch, the dynamic loader would refuse to start it.
fn lone_copy(dir: &Path) -> std::path::PathBuf {
    let lone = dir.join("a").join("b").join("semvis");
    std::fs::create_dir_all(lone.parent().unwrap()).unwrap();
    std::fs::copy(SEMVIS, &lone).unwrap();
    lone
}

#[test]
fn semvis_starts_without_libtorch_and_names_the_missing_models_binary() {
    let tmp = tempfile::tempdir().unwrap();
    let lone = lone_copy(tmp.path());
    let out = Command::new(&lone)
        .args(["summary", TABLE3])
        .env_remove("LD_LIBRARY_PATH")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "semvis alone could not run `summary`: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("y_carbide_content"));

    let out = Command::new(&lone)
        .args(["reproduce", "--no-models", "--data", "data"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("semvis-models") && err.contains("missing"),
        "unexpected message: {err}"
    );
}

#[test]
fn models_commands_run_the_same_through_either_executable() {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/data");
    let via_semvis = Command::new(SEMVIS)
        .args(["reproduce", "--no-models", "--json", "--data", data])
        .output()
        .unwrap();
    let direct = Command::new(SEMVIS_MODELS)
        .args(["reproduce", "--no-models", "--json", "--data", data])
        .output()
        .unwrap();
    assert!(via_semvis.status.success() && direct.status.success());
    assert_eq!(via_semvis.stdout, direct.stdout);
    assert!(String::from_utf8_lossy(&direct.stdout).contains("\"matches\": true"));

    // A usage error is reported by the parse in `semvis` itself, with its exit code.
    let bad = Command::new(SEMVIS)
        .args(["train", "--no-such-flag"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
}
