//! Batches that never go silently wrong: folder walks with links, loops and hard links; outputs
//! that cannot be written; full disks; results of another build; run.json; the precedence of
//! typed options over presets; figures' text without system fonts; the toolchain declared.

use crate::analyze::analyze;
use crate::common::{micrograph, run, s, semvis, stderr, tempdir, SEMVIS};
use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records()
        .map(|row| row.unwrap().iter().map(str::to_string).collect())
        .collect()
}

fn first_column(path: &Path) -> Vec<String> {
    csv_rows(path).into_iter().map(|r| r[0].clone()).collect()
}

/// A tree with a link back to its root, a link to a sibling folder and a hard link:
/// `in/a/x.tif`, `in/a/up -> in`, `in/a/twin.tif` (a hard link to `in/c/y.tif`),
/// `in/b/sib -> in/c`, `in/c/y.tif`, `in/c/z.png`.
fn linked_tree(dir: &Path) -> PathBuf {
    let root = dir.join("in");
    for d in ["a", "b", "c"] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    std::fs::copy(
        micrograph("fbm_h030_256x192_8bit_zeissbar.tif"),
        root.join("a/x.tif"),
    )
    .unwrap();
    std::fs::copy(
        micrograph("fbm_h070_256x192_16bit_feibar.tif"),
        root.join("c/y.tif"),
    )
    .unwrap();
    std::fs::copy(
        micrograph("fbm_h050_256x192_8bit.png"),
        root.join("c/z.png"),
    )
    .unwrap();
    symlink(&root, root.join("a/up")).unwrap();
    symlink(root.join("c"), root.join("b/sib")).unwrap();
    std::fs::hard_link(root.join("c/y.tif"), root.join("a/twin.tif")).unwrap();
    root
}

#[test]
fn a_tree_with_a_loop_a_sibling_link_and_a_hard_link_analyses_every_image_once() {
    let tmp = tempdir();
    let root = linked_tree(tmp.path());
    for follow in [false, true] {
        let out = tmp.path().join(format!("out-{follow}"));
        let extra: &[&str] = if follow {
            &["-r", "--follow-links"]
        } else {
            &["-r"]
        };
        let r = analyze(&[&root], &out, extra);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        // Three distinct images, each once, under the first path in walk order: the hard link
        // a/twin.tif before c/y.tif, and with links followed b/sib/ before c/.
        let z = if follow { "b/sib/z.png" } else { "c/z.png" };
        assert_eq!(
            first_column(&out.join("features.csv")),
            ["a/twin.tif", "a/x.tif", z]
        );
        let errors = csv_rows(&out.join("errors.csv"));
        let skipped = |name: &str| {
            errors
                .iter()
                .find(|r| r[0] == name && r[1] == "skipped")
                .map(|r| r[2].clone())
                .unwrap_or_else(|| panic!("{name} not skipped: {errors:?}"))
        };
        let y = if follow { "b/sib/y.tif" } else { "c/y.tif" };
        assert!(skipped(y).contains("same file as"));
        if follow {
            // The loop is named once, with its target; the sibling folder is searched once.
            let up = skipped("a/up");
            assert!(up.contains("a loop") && up.contains(s(&root)), "{up}");
            assert_eq!(errors.iter().filter(|r| r[2].contains("loop")).count(), 1);
            assert!(skipped("c").contains("same folder as"));
        } else {
            assert!(skipped("a/up").contains("not followed"));
            assert!(skipped("b/sib").contains("not followed"));
        }
        assert_eq!(errors.len(), 3, "{errors:?}");
        // No result file of a path through a link.
        let jsons = std::fs::read_dir(&out)
            .unwrap()
            .filter(|e| {
                let n = e.as_ref().unwrap().file_name();
                let n = n.to_string_lossy();
                n.ends_with(".json") && !n.starts_with("run") && !n.contains("protocol")
            })
            .count();
        assert_eq!(jsons, 3);
    }
}

#[test]
fn a_manifest_lists_each_file_once_and_names_the_loop() {
    let tmp = tempdir();
    let root = linked_tree(tmp.path());
    let m = tmp.path().join("m.tsv");
    let r = run(&["manifest", s(&root), "-r", "--follow-links", "--out", s(&m)]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(stderr(&r).contains("a loop"), "{}", stderr(&r));
    let text = std::fs::read_to_string(&m).unwrap();
    let names: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| l.split('\t').next())
        .filter(|n| n.contains('.'))
        .collect();
    assert_eq!(names, ["a/twin.tif", "a/x.tif", "b/sib/z.png"], "{text}");
}

#[test]
fn an_image_whose_outputs_cannot_be_written_fails_at_stage_write_and_the_batch_goes_on() {
    let tmp = tempdir();
    let input = tmp.path().join("in");
    // A folder name that makes the result file's name (`<folder>__<file>.json`) longer than the
    // 255 bytes a file name may have; the file itself is fine where it is.
    let deep = input.join("d".repeat(200));
    std::fs::create_dir_all(&deep).unwrap();
    let src = micrograph("fbm_h030_256x192_8bit_zeissbar.tif");
    std::fs::copy(&src, deep.join(format!("{}.tif", "f".repeat(60)))).unwrap();
    // And one whose result file fits but whose figures' names (`.surface.png`) do not.
    std::fs::copy(&src, input.join(format!("{}.tif", "g".repeat(246)))).unwrap();
    std::fs::copy(&src, input.join("ok.tif")).unwrap();
    let out = tmp.path().join("out");
    let r = analyze(&[&input], &out, &["-r", "--figures"]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert_eq!(first_column(&out.join("features.csv")), ["ok.tif"]);
    let errors = csv_rows(&out.join("errors.csv"));
    assert_eq!(errors.len(), 2, "{errors:?}");
    for e in &errors {
        assert_eq!(e[1], "write", "{e:?}");
        assert!(e[2].contains("File name too long"), "{e:?}");
    }
    // Nothing half-written: no temporaries, and the long-named image's record says why.
    for e in std::fs::read_dir(&out).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.ends_with(".tmp"), "{n} left behind");
    }
    let g = out.join(format!("{}.tif.json", "g".repeat(246)));
    let rec: serde_json::Value = serde_json::from_slice(&std::fs::read(g).unwrap()).unwrap();
    assert_eq!(rec["error"]["stage"], "write");
}

/// Every file in `out` is whole: PNGs decode, JSONs and CSVs parse; no temporaries.
fn assert_all_whole(out: &Path) {
    for e in std::fs::read_dir(out).unwrap() {
        let p = e.unwrap().path();
        let n = p.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!n.ends_with(".tmp"), "{n} left behind");
        let bytes = std::fs::read(&p).unwrap();
        if n.ends_with(".png") {
            image::load_from_memory(&bytes).unwrap_or_else(|e| panic!("{n}: {e}"));
        } else if n.ends_with(".json") {
            serde_json::from_slice::<serde_json::Value>(&bytes)
                .unwrap_or_else(|e| panic!("{n}: {e}"));
        }
    }
}

/// A folder of six micrographs.
fn six_images(dir: &Path) -> PathBuf {
    let input = dir.join("in");
    std::fs::create_dir_all(&input).unwrap();
    for i in 0..6 {
        std::fs::copy(
            micrograph("fbm_h030_256x192_8bit_zeissbar.tif"),
            input.join(format!("img{i}.tif")),
        )
        .unwrap();
    }
    input
}

fn assert_stopped_for_a_full_disk(r: &std::process::Output, out: &Path) {
    let err = stderr(r);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("file system is full"), "{err}");
    assert!(err.contains(s(out)), "names the output folder: {err}");
    assert_all_whole(out);
}

/// The full-disk case by an injected ENOSPC at the output layer (runs everywhere).
#[test]
fn a_full_disk_stops_the_batch_and_leaves_every_file_whole_injected() {
    let tmp = tempdir();
    let input = six_images(tmp.path());
    let out = tmp.path().join("out");
    let r = semvis()
        .args(["analyze", s(&input), "--out", s(&out), "--figures", "-q"])
        .args(["--nodes", "random:100", "--jobs", "1"])
        .env("SEMVIS_FAULT_STORAGE_FULL_AFTER_BYTES", "400000")
        .output()
        .unwrap();
    assert_stopped_for_a_full_disk(&r, &out);
    // Stopped at once: not every image was started, and no tables claim a finished batch.
    assert!(!out.join("features.csv").exists());
    let records = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "json")
        })
        .count();
    assert!(records < 6, "{records} records: the batch went on");
    // With space again, the rerun finishes and reuses what was whole.
    let r = semvis()
        .args(["analyze", s(&input), "--out", s(&out), "--figures", "-q"])
        .args(["--nodes", "random:100", "--jobs", "1"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert_eq!(first_column(&out.join("features.csv")).len(), 6);
}

/// Unmounts a test mount when dropped.
struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

/// The full-disk case on a real 1 MiB tmpfs, where this process may mount one (root with
/// CAP_SYS_ADMIN: CI's container allows it); skipped with a message otherwise.
#[test]
fn a_full_disk_stops_the_batch_and_leaves_every_file_whole_on_a_small_tmpfs() {
    let tmp = tempdir();
    let input = six_images(tmp.path());
    let out = tmp.path().join("small");
    std::fs::create_dir_all(&out).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs", s(&out)])
        .output();
    if !mounted.as_ref().is_ok_and(|m| m.status.success()) {
        eprintln!("skipped: cannot mount a tmpfs here (the injected case runs instead)");
        return;
    }
    let _guard = Mount(out.clone());
    let r = semvis()
        .args(["analyze", s(&input), "--out", s(&out), "--figures", "-q"])
        .args(["--nodes", "random:100", "--jobs", "1"])
        .output()
        .unwrap();
    assert_stopped_for_a_full_disk(&r, &out);
}

fn records_in(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.ends_with(".tif.json") || n.ends_with(".png.json")
        })
        .collect();
    v.sort();
    v
}

#[test]
fn results_of_another_build_are_recomputed_and_counted_and_run_json_says_what_ran() {
    let tmp = tempdir();
    let input = six_images(tmp.path());
    let out = tmp.path().join("out");
    let r = analyze(&[&input], &out, &[]);
    assert!(r.status.success(), "{}", stderr(&r));
    let features = std::fs::read(out.join("features.csv")).unwrap();
    let recs = records_in(&out);
    assert_eq!(recs.len(), 6);
    let rec: serde_json::Value = serde_json::from_slice(&std::fs::read(&recs[0]).unwrap()).unwrap();
    let commit = rec["semvis_commit"].as_str().unwrap().to_string();
    assert!(
        commit == "unknown"
            || (commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit())),
        "{commit}"
    );
    assert_eq!(rec["stage_versions"]["measures"], 2);
    // The same build reuses everything.
    let r = analyze(&[&input], &out, &[]);
    assert!(
        stderr(&r).contains("0 analysed, 6 up to date"),
        "{}",
        stderr(&r)
    );
    // Two records as another build wrote them: another commit, an older measures stage.
    let edit = |p: &Path, f: &dyn Fn(&mut serde_json::Value)| {
        let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
        f(&mut v);
        std::fs::write(p, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    };
    edit(&recs[0], &|v| {
        v["semvis_commit"] = "0123456789abcdef".into()
    });
    edit(&recs[1], &|v| v["stage_versions"]["measures"] = 1.into());
    let r = analyze(&[&input], &out, &[]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("2 analysed (2 recomputed: written by another build), 4 up to date"),
        "{}",
        stderr(&r)
    );
    assert_eq!(std::fs::read(out.join("features.csv")).unwrap(), features);
    let run: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["counts"]["images"], 6);
    assert_eq!(run["counts"]["analysed"], 2);
    assert_eq!(run["counts"]["recomputed"], 2);
    assert_eq!(run["counts"]["reused"], 4);
    assert_eq!(run["counts"]["failed"], 0);
    assert_eq!(run["semvis_commit"], commit.as_str());
    assert_eq!(run["options"]["nodes"], "random:150");
    let cmd: Vec<&str> = run["command_line"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert_eq!(&cmd[1..3], ["analyze", s(&input)]);
    // UTC times, second resolution, start not after end (ISO 8601 strings order as times).
    let (a, b) = (
        run["started_utc"].as_str().unwrap(),
        run["finished_utc"].as_str().unwrap(),
    );
    for t in [a, b] {
        assert_eq!(t.len(), 20, "{t}");
        assert!(t.ends_with('Z') && &t[10..11] == "T", "{t}");
    }
    assert!(a <= b);
    assert!(run["threads"].as_u64().unwrap() >= 1);
    assert!(!run["host"].as_str().unwrap().is_empty());
}

#[test]
fn version_names_the_commit_of_the_build() {
    let r = run(&["--version"]);
    let text = String::from_utf8_lossy(&r.stdout).into_owned();
    let head = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(crate::common::root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let expected = head.unwrap_or_else(|| "unknown".into());
    assert_eq!(
        text.trim(),
        format!("semvis {} (commit {expected})", semvis::VERSION)
    );
}

#[test]
fn options_typed_beat_the_preset_even_when_equal_to_the_default() {
    let tmp = tempdir();
    let one = micrograph("fbm_h030_256x192_8bit_zeissbar.tif");
    let out = tmp.path().join("typed");
    let r = run(&[
        "analyze",
        s(&one),
        "--out",
        s(&out),
        "--preset",
        "article",
        "--resample",
        "256",
        "--nodes",
        "random:1000",
        "-q",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let rec = |dir: &Path| -> serde_json::Value {
        serde_json::from_slice(
            &std::fs::read(dir.join("fbm_h030_256x192_8bit_zeissbar.tif.json")).unwrap(),
        )
        .unwrap()
    };
    let p = rec(&out)["parameters"].clone();
    assert_eq!(
        (p["resample"].clone(), p["nodes"].clone()),
        (256.into(), "random:1000".into())
    );
    // The preset alone: the article's 16 pixels and all nodes.
    let plain = tmp.path().join("plain");
    let r = run(&[
        "analyze",
        s(&one),
        "--out",
        s(&plain),
        "--preset",
        "article",
        "-q",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let p = rec(&plain)["parameters"].clone();
    assert_eq!(
        (p["resample"].clone(), p["nodes"].clone()),
        (16.into(), "all".into())
    );
}

/// Dark pixels (grey below 128) in rows `rows` of an RGB PNG.
fn dark_pixels(png: &Path, rows: std::ops::Range<u32>) -> usize {
    let img = image::open(png).unwrap().to_luma8();
    rows.flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0[0] < 128)
        .count()
}

#[test]
fn figures_draw_their_text_without_system_fonts() {
    let tmp = tempdir();
    let one = micrograph("fbm_h030_256x192_8bit_zeissbar.tif");
    let render = |name: &str, no_fonts: bool| -> PathBuf {
        let out = tmp.path().join(name);
        let mut c = semvis();
        c.args(["analyze", s(&one), "--out", s(&out), "--figures", "-q"]);
        if no_fonts {
            // No font configuration at all, and no font folder to find.
            c.env("FONTCONFIG_FILE", "/dev/null")
                .env("FONTCONFIG_PATH", "/nonexistent")
                .env("XDG_DATA_HOME", "/nonexistent");
        }
        let r = c.output().unwrap();
        assert!(r.status.success(), "{}", stderr(&r));
        out.join("fbm_h030_256x192_8bit_zeissbar.tif.surface.png")
    };
    let reference = render("reference", false);
    let bare = render("bare", true);
    // The same pixels as the reference rendering, and the title band (above the surface, which
    // starts 50 pixels down) holds the title's glyphs.
    assert_eq!(
        std::fs::read(&bare).unwrap(),
        std::fs::read(&reference).unwrap()
    );
    let ink = dark_pixels(&bare, 0..45);
    assert!(ink > 200, "{ink} dark pixels in the title band");
}

#[test]
fn semvis_links_neither_fontconfig_nor_freetype() {
    let Ok(out) = std::process::Command::new("ldd").arg(SEMVIS).output() else {
        eprintln!("skipped: no ldd");
        return;
    };
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("libc.so"), "ldd lists libraries: {text}");
    for lib in ["fontconfig", "freetype", "libtorch"] {
        assert!(!text.contains(lib), "semvis links {lib}: {text}");
    }
}

/// `rust-version` of every workspace member equals the newest that the locked dependencies
/// (for this platform) declare.
#[test]
fn toolchain_declared_is_what_the_locked_dependencies_need() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--locked"])
        .args(["--filter-platform", "x86_64-unknown-linux-gnu"])
        .current_dir(crate::common::root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let members: Vec<&str> = meta["workspace_members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    let version = |v: &str| -> Vec<u32> {
        let mut p: Vec<u32> = v.split('.').map(|x| x.parse().unwrap()).collect();
        p.resize(3, 0);
        p
    };
    let mut newest: Option<(Vec<u32>, String)> = None;
    let mut declared = Vec::new();
    for p in meta["packages"].as_array().unwrap() {
        let Some(rv) = p["rust_version"].as_str() else {
            continue;
        };
        let name = p["name"].as_str().unwrap().to_string();
        if members.contains(&p["id"].as_str().unwrap()) {
            declared.push((name, version(rv)));
        } else if newest.as_ref().is_none_or(|(v, _)| version(rv) > *v) {
            newest = Some((version(rv), name));
        }
    }
    let (need, by) = newest.expect("dependencies declare a rust-version");
    for (name, v) in declared {
        assert_eq!(v, need, "{name}'s rust-version; {by} needs {need:?}");
    }
}
