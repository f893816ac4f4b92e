//! End-to-end checks of input size limits and error messages. Every crafted file is tiny: the
//! commands must refuse it with a clean error before any huge allocation, and print each OS error
//! and path once.

use crate::common::{semvis, tempdir, write_file, write_npy, write_npy_f64};
use std::path::{Path, PathBuf};
use std::process::Output;

/// A 16x16 '<f8' field with distinct heights (a valid surface).
fn ok_npy(dir: &Path) -> PathBuf {
    let values: Vec<f64> = (0..256u32).map(|i| ((i * 37) % 251) as f64).collect();
    write_npy_f64(dir, "ok.npy", &[16, 16], &values)
}

fn run_os(args: &[&std::ffi::OsStr]) -> (Output, String) {
    let out = semvis().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    (out, err)
}

/// A clean failure: exit code 1 (not an abort by signal or a panic's 101), message on stderr.
fn assert_clean_failure(out: &Output, err: &str) {
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert!(err.starts_with("semvis: error: "), "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "{err}"
    );
}

#[test]
fn crafted_npy_shapes_are_refused_before_allocation() {
    let dir = tempdir();
    let d = dir.path();
    // The headers claim 10^10, 2 x 10^10 and 2 x 10^10 values; 16 bytes follow.
    let big = write_npy(d, "big.npy", "<f8", &[100000, 100000], &[0; 16]);
    let big1d = write_npy(d, "big1d.npy", "<f8", &[20000000000], &[0; 16]);
    let bignodes = write_npy(d, "bignodes.npy", "<i8", &[10000000000, 2], &[0; 16]);
    let ok = ok_npy(d);
    let cases: Vec<(Vec<&std::ffi::OsStr>, &str)> = vec![
        (vec!["hurst".as_ref(), big.as_os_str()], "big.npy"),
        (vec!["fractal".as_ref(), big.as_os_str()], "big.npy"),
        (vec!["hurst".as_ref(), big1d.as_os_str()], "big1d.npy"),
        (vec!["vg1d".as_ref(), big1d.as_os_str()], "big1d.npy"),
        (
            vec![
                "network".as_ref(),
                ok.as_os_str(),
                "--nodes-npy".as_ref(),
                bignodes.as_os_str(),
            ],
            "bignodes.npy",
        ),
    ];
    for (args, name) in cases {
        let (out, err) = run_os(&args);
        assert_clean_failure(&out, &err);
        assert!(
            err.contains(name) && err.contains("the file has 16"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn implicit_huge_node_ids_are_refused_with_file_and_line() {
    let dir = tempdir();
    let e = write_file(dir.path(), "hugeid.txt", b"0 1\n0 4000000000\n");
    let (out, err) = run_os(&["triads".as_ref(), "--edges".as_ref(), e.as_os_str()]);
    assert_clean_failure(&out, &err);
    assert!(
        err.contains("hugeid.txt: line 2") && err.contains("--nodes"),
        "{err}"
    );
}

#[test]
fn os_errors_and_paths_are_printed_once() {
    let dir = tempdir();
    let missing = dir.path().join("missing.npy");
    for cmd in ["hurst", "fractal"] {
        let (out, err) = run_os(&[cmd.as_ref(), missing.as_os_str()]);
        assert_clean_failure(&out, &err);
        assert_eq!(err.matches("os error 2").count(), 1, "{cmd}: {err}");
    }
    let edges = dir.path().join("missing.edges");
    let (out, err) = run_os(&["triads".as_ref(), "--edges".as_ref(), edges.as_os_str()]);
    assert_clean_failure(&out, &err);
    assert_eq!(err.matches("os error 2").count(), 1, "triads: {err}");
    let csv = dir.path().join("missing.csv");
    let args = [
        "--csv".as_ref(),
        csv.as_os_str(),
        "--target".as_ref(),
        "y".as_ref(),
    ];
    let (out, err) = run_os(
        &[
            &["train".as_ref()],
            &args[..],
            &["--features".as_ref(), "a".as_ref()],
        ]
        .concat(),
    );
    assert_clean_failure(&out, &err);
    assert_eq!(err.matches("os error 2").count(), 1, "train: {err}");
    // A dataset error (zero target) names the file once, not "X: reading the training data: X: ...".
    let t = write_file(dir.path(), "zero_target.csv", b"a,y\n1,0\n2,1\n3,2\n");
    let (out, err) = run_os(&[
        "train".as_ref(),
        "--csv".as_ref(),
        t.as_os_str(),
        "--target".as_ref(),
        "y".as_ref(),
        "--features".as_ref(),
        "a".as_ref(),
    ]);
    assert_clean_failure(&out, &err);
    assert_eq!(err.matches("zero_target.csv").count(), 1, "train: {err}");
}

#[test]
fn max_pixels_is_an_option_of_the_commands_that_read_images() {
    let dir = tempdir();
    let ok = ok_npy(dir.path());
    for cmd in ["network", "hurst", "fractal"] {
        let (out, err) = run_os(&[
            cmd.as_ref(),
            ok.as_os_str(),
            "--max-pixels".as_ref(),
            "100".as_ref(),
        ]);
        assert_clean_failure(&out, &err);
        assert!(
            err.contains("256 pixels") && err.contains("limit of 100"),
            "{cmd}: {err}"
        );
        let (out, err) = run_os(&[
            cmd.as_ref(),
            ok.as_os_str(),
            "--max-pixels".as_ref(),
            "256".as_ref(),
        ]);
        assert!(out.status.success(), "{cmd} within the limit: {err}");
    }
    let out_dir = dir.path().join("out");
    let (out, err) = run_os(&[
        "analyze".as_ref(),
        ok.as_os_str(),
        "--out".as_ref(),
        out_dir.as_os_str(),
        "--quiet".as_ref(),
        "--max-pixels".as_ref(),
        "100".as_ref(),
    ]);
    assert!(out.status.code().is_some(), "{err}");
    let errors = std::fs::read_to_string(out_dir.join("errors.csv")).unwrap();
    assert!(
        errors.contains("ok.npy,read,") && errors.contains("limit of 100"),
        "{errors}"
    );
}

#[test]
fn empty_files_are_named_as_empty() {
    let dir = tempdir();
    let z = write_file(dir.path(), "zero.npy", b"");
    let (out, err) = run_os(&["vg1d".as_ref(), z.as_os_str()]);
    assert_clean_failure(&out, &err);
    assert!(err.contains("zero.npy") && err.contains("empty"), "{err}");
    assert!(!err.contains("fill whole buffer"), "{err}");
    let inputs = dir.path().join("in");
    std::fs::create_dir(&inputs).unwrap();
    write_file(&inputs, "zero.tif", b"");
    write_file(&inputs, "notes.txt", b"");
    let out_dir = dir.path().join("out");
    let (out, err) = run_os(&[
        "analyze".as_ref(),
        inputs.as_os_str(),
        "--out".as_ref(),
        out_dir.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert!(out.status.code().is_some(), "{err}");
    let errors = std::fs::read_to_string(out_dir.join("errors.csv")).unwrap();
    let zero_line = errors
        .lines()
        .find(|l| l.starts_with("zero.tif,"))
        .unwrap_or("");
    assert!(
        zero_line.starts_with("zero.tif,read,") && zero_line.contains("empty"),
        "{errors}"
    );
    // A zero-byte file without an image extension is still skipped as not a micrograph.
    assert!(errors.contains("notes.txt,skipped,"), "{errors}");
}
