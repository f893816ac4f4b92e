//! End-to-end checks of review defects: input size limits and error messages. Every crafted file
//! is tiny; before the fixes these commands aborted on a huge allocation or printed things twice.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn semvis() -> Command {
    Command::new(env!("CARGO_BIN_EXE_semvis"))
}

/// A version-1 `.npy` file: a hand-written header dict, padded as NumPy pads it, then `data`.
fn npy(dict: &str, data: &[u8]) -> Vec<u8> {
    let mut h = dict.to_string();
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    out.extend_from_slice(data);
    out
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A 16x16 '<f8' field with distinct heights (a valid surface).
fn ok_npy(dir: &Path) -> PathBuf {
    let data: Vec<u8> = (0..256u32)
        .flat_map(|i| (((i * 37) % 251) as f64).to_le_bytes())
        .collect();
    let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (16, 16), }";
    write(dir, "ok.npy", &npy(dict, &data))
}

fn run(args: &[&std::ffi::OsStr]) -> (Output, String) {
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
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let big = write(
        d,
        "big.npy",
        &npy(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000), }",
            &[0; 16],
        ),
    );
    let big1d = write(
        d,
        "big1d.npy",
        &npy(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (20000000000,), }",
            &[0; 16],
        ),
    );
    let bignodes = write(
        d,
        "bignodes.npy",
        &npy(
            "{'descr': '<i8', 'fortran_order': False, 'shape': (10000000000, 2), }",
            &[0; 16],
        ),
    );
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
        let (out, err) = run(&args);
        assert_clean_failure(&out, &err);
        assert!(
            err.contains(name) && err.contains("the file has 16"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn implicit_huge_node_ids_are_refused_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let e = write(dir.path(), "hugeid.txt", b"0 1\n0 4000000000\n");
    let (out, err) = run(&["triads".as_ref(), "--edges".as_ref(), e.as_os_str()]);
    assert_clean_failure(&out, &err);
    assert!(
        err.contains("hugeid.txt: line 2") && err.contains("--nodes"),
        "{err}"
    );
}

#[test]
fn os_errors_and_paths_are_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.npy");
    for cmd in ["hurst", "fractal"] {
        let (out, err) = run(&[cmd.as_ref(), missing.as_os_str()]);
        assert_clean_failure(&out, &err);
        assert_eq!(err.matches("os error 2").count(), 1, "{cmd}: {err}");
    }
    let edges = dir.path().join("missing.edges");
    let (out, err) = run(&["triads".as_ref(), "--edges".as_ref(), edges.as_os_str()]);
    assert_clean_failure(&out, &err);
    assert_eq!(err.matches("os error 2").count(), 1, "triads: {err}");
    let csv = dir.path().join("missing.csv");
    let args = [
        "--csv".as_ref(),
        csv.as_os_str(),
        "--target".as_ref(),
        "y".as_ref(),
    ];
    let (out, err) = run(&[
        &["train".as_ref()],
        &args[..],
        &["--features".as_ref(), "a".as_ref()],
    ]
    .concat());
    assert_clean_failure(&out, &err);
    assert_eq!(err.matches("os error 2").count(), 1, "train: {err}");
    // A dataset error (zero target) names the file once, not "X: reading the training data: X: ...".
    let t = write(dir.path(), "zero_target.csv", b"a,y\n1,0\n2,1\n3,2\n");
    let (out, err) = run(&[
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
    let dir = tempfile::tempdir().unwrap();
    let ok = ok_npy(dir.path());
    for cmd in ["network", "hurst", "fractal"] {
        let (out, err) = run(&[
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
        let (out, err) = run(&[
            cmd.as_ref(),
            ok.as_os_str(),
            "--max-pixels".as_ref(),
            "256".as_ref(),
        ]);
        assert!(out.status.success(), "{cmd} within the limit: {err}");
    }
    let out_dir = dir.path().join("out");
    let (out, err) = run(&[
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
    let dir = tempfile::tempdir().unwrap();
    let z = write(dir.path(), "zero.npy", b"");
    let (out, err) = run(&["vg1d".as_ref(), z.as_os_str()]);
    assert_clean_failure(&out, &err);
    assert!(err.contains("zero.npy") && err.contains("empty"), "{err}");
    assert!(!err.contains("fill whole buffer"), "{err}");
    let inputs = dir.path().join("in");
    std::fs::create_dir(&inputs).unwrap();
    write(&inputs, "zero.tif", b"");
    write(&inputs, "notes.txt", b"");
    let out_dir = dir.path().join("out");
    let (out, err) = run(&[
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
