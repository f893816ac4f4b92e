//! Sharded batches without Slurm (the array task's variables set by the test): `semvis manifest`,
//! `semvis analyze --manifest --shard`, `semvis merge`.

use crate::analyze::{analyze, mixed_folder};
use crate::common::{s, semvis, stderr, tempdir};
use std::path::Path;
use std::process::Output;

/// `semvis analyze` as Slurm array task `k` of `n` (task ids from 10, as `--array=10-13` gives).
fn array_task(manifest: &Path, out: &Path, k: usize, n: usize) -> Output {
    semvis()
        .args(["analyze", "--manifest", s(manifest), "--out", s(out)])
        .args(["--nodes", "random:150", "--quiet"])
        .env("SLURM_ARRAY_TASK_ID", (10 + k).to_string())
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_COUNT", n.to_string())
        .env("SLURM_CPUS_PER_TASK", "1")
        .output()
        .unwrap()
}

/// `semvis analyze --manifest --shard K/N` with other options than the array tasks (100 nodes).
fn shard(manifest: &Path, out: &Path, spec: &str) -> Output {
    semvis()
        .args([
            "analyze",
            "--manifest",
            s(manifest),
            "--shard",
            spec,
            "--out",
            s(out),
        ])
        .args(["--nodes", "random:100", "--quiet"])
        .output()
        .unwrap()
}

fn merge(out: &Path, manifest: &Path) -> Output {
    semvis()
        .args(["merge", s(out), "--manifest", s(manifest)])
        .output()
        .unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The first column of a shard's tables: the images of that shard.
fn shard_images(out: &Path, tag: &str) -> Vec<String> {
    let mut names = Vec::new();
    for table in [format!("features.{tag}.csv"), format!("errors.{tag}.csv")] {
        for line in read(&out.join(table)).lines().skip(1) {
            names.push(line.split(',').next().unwrap().to_string());
        }
    }
    names
}

#[test]
fn four_shards_and_a_merge_equal_one_run_and_a_lost_shard_is_named() {
    let tmp = tempdir();
    let (input, good) = mixed_folder(tmp.path());
    // One process over the folder: the reference.
    let single = tmp.path().join("single");
    let out = analyze(&[&input], &single, &["-r"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out)); // the corrupt TIFF fails
                                                                // The manifest: every file, micrographs first-class, the text files as skipped.
    let manifest = tmp.path().join("m.tsv");
    let out = semvis()
        .args(["manifest", s(&input), "-r", "--out", s(&manifest)])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = read(&manifest);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "# semvis manifest 1");
    assert_eq!(lines[1], "name\tkind\tsize_bytes\tsha256\tpath");
    assert_eq!(lines.len(), 2 + good.len() + 3); // + corrupt.tif, notes.txt, text_named.tif
    assert!(text.contains("notes.txt\tskipped\t"));
    assert!(text.contains("sub/again.png\tmicrograph\t"));
    // Four array tasks into one folder; each writes its own tables.
    let sharded = tmp.path().join("sharded");
    let mut seen = Vec::new();
    for k in 0..4 {
        let out = array_task(&manifest, &sharded, k, 4);
        assert!(matches!(out.status.code(), Some(0 | 2)), "{}", stderr(&out));
        seen.extend(shard_images(&sharded, &format!("{k}-of-4")));
    }
    seen.sort();
    let mut micrographs = good.clone();
    micrographs.push("corrupt.tif".into());
    micrographs.sort();
    assert_eq!(seen, micrographs, "every micrograph in exactly one shard");
    // A lost shard: merge names its images and the task, and writes nothing.
    let lost = shard_images(&sharded, "1-of-4");
    assert!(!lost.is_empty());
    for name in &lost {
        std::fs::remove_file(sharded.join(format!("{}.json", name.replace('/', "__")))).unwrap();
    }
    let out = merge(&sharded, &manifest);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    for name in &lost {
        assert!(
            err.contains(&format!("{name} (shard 1): no result")),
            "{err}"
        );
    }
    assert!(!sharded.join("features.csv").exists());
    // Rerunning that task completes the merge; the tables equal the single run's byte for byte.
    let out = array_task(&manifest, &sharded, 1, 4);
    assert!(matches!(out.status.code(), Some(0 | 2)), "{}", stderr(&out));
    let out = merge(&sharded, &manifest);
    assert!(out.status.success(), "{}", stderr(&out));
    for table in [
        "features.csv",
        "errors.csv",
        "features.csv.protocol.json",
        "particles.csv",
    ] {
        assert_eq!(
            read(&sharded.join(table)),
            read(&single.join(table)),
            "{table}"
        );
    }
    // Each task left its run record, and the merge one for the merged run, counting every image.
    for k in 0..4 {
        assert!(
            sharded.join(format!("run.{k}-of-4.json")).is_file(),
            "task {k}"
        );
    }
    let run: serde_json::Value = serde_json::from_str(&read(&sharded.join("run.json"))).unwrap();
    let single_run: serde_json::Value =
        serde_json::from_str(&read(&single.join("run.json"))).unwrap();
    assert_eq!(run["counts"]["images"], single_run["counts"]["images"]);
    assert_eq!(run["counts"]["failed"], single_run["counts"]["failed"]);
    assert_eq!(run["parameter_hash"], single_run["parameter_hash"]);
    assert_eq!(run["command_line"][1], "merge");
    // A finished task rerun does no work.
    let out = array_task(&manifest, &sharded, 2, 4);
    let err = stderr(&out);
    assert!(
        err.contains(" 0 analysed,") && err.contains("up to date"),
        "{err}"
    );
    // Results made with other parameters are inconsistent, named with their shard.
    let out = shard(&manifest, &sharded, "3/4");
    assert!(matches!(out.status.code(), Some(0 | 2)), "{}", stderr(&out));
    let out = merge(&sharded, &manifest);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("(shard 3): made with other parameters"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_file_changed_since_the_manifest_fails_in_its_shard() {
    let tmp = tempdir();
    let (input, good) = mixed_folder(tmp.path());
    let manifest = tmp.path().join("m.tsv");
    let out = semvis()
        .args(["manifest", s(&input), "--out", s(&manifest)])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    // The file changes after the manifest (one byte appended).
    let changed = input.join(&good[0]);
    let mut bytes = std::fs::read(&changed).unwrap();
    bytes.push(0);
    std::fs::write(&changed, bytes).unwrap();
    let out_dir = tmp.path().join("out");
    let out = shard(&manifest, &out_dir, "0/1");
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let errors = read(&out_dir.join("errors.0-of-1.csv"));
    assert!(
        errors.contains(&format!("{},read,", good[0]))
            && errors.contains("changed since the manifest"),
        "{errors}"
    );
    // It is a result (failed), so the merge completes and lists it.
    let out = merge(&out_dir, &manifest);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(read(&out_dir.join("errors.csv")).contains("changed since the manifest"));
}

#[test]
fn bad_manifests_and_shards_are_usage_errors() {
    let tmp = tempdir();
    let manifest = tmp.path().join("m.tsv");
    std::fs::write(&manifest, "name,kind\n").unwrap();
    let out = semvis()
        .args([
            "analyze",
            "--manifest",
            s(&manifest),
            "--out",
            s(tmp.path()),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("m.tsv, line 1: not a semvis manifest"),
        "{}",
        stderr(&out)
    );
    std::fs::write(
        &manifest,
        "# semvis manifest 1\nname\tkind\tsize_bytes\tsha256\tpath\n",
    )
    .unwrap();
    for shard in ["4/4", "1-4", "0/0"] {
        let out = semvis()
            .args(["analyze", "--manifest", s(&manifest), "--shard", shard])
            .args(["--out", s(tmp.path())])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{shard}");
        assert!(stderr(&out).contains("shard"), "{}", stderr(&out));
    }
    let out = merge(tmp.path(), &tmp.path().join("absent.tsv"));
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("absent.tsv"));
    // --shard needs a manifest, and inputs and a manifest exclude each other.
    let out = semvis()
        .args(["analyze", "--shard", "0/2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let out = semvis()
        .args(["analyze", s(tmp.path()), "--manifest", s(&manifest)])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}
