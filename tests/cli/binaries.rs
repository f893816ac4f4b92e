//! The two executables: `semvis` runs without libtorch and hands the models commands to
//! `semvis-models`, which sits beside it.

use crate::common::{data, root, semvis, semvis_models, tempdir, SEMVIS};
use std::path::Path;
use std::process::Command;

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
    let tmp = tempdir();
    let lone = lone_copy(tmp.path());
    let out = Command::new(&lone)
        .arg("summary")
        .arg(data("table3.csv"))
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
    let data = root().join("data");
    let via_semvis = semvis()
        .args(["reproduce", "--no-models", "--json", "--data"])
        .arg(&data)
        .output()
        .unwrap();
    let direct = semvis_models()
        .args(["reproduce", "--no-models", "--json", "--data"])
        .arg(&data)
        .output()
        .unwrap();
    assert!(via_semvis.status.success() && direct.status.success());
    assert_eq!(via_semvis.stdout, direct.stdout);
    assert!(String::from_utf8_lossy(&direct.stdout).contains("\"matches\": true"));

    // A usage error is reported by the parse in `semvis` itself, with its exit code.
    let bad = semvis().args(["train", "--no-such-flag"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(1));
}
