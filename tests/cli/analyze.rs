//! End-to-end tests of `semvis analyze` (and `semvis synth`) through the binary.

use crate::common::{
    data, json_file, lcg, root, run, s, sem_dir, semvis, stderr, tempdir, write_npy_f64,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

/// Writes the synthetic set (8-bit Zeiss-bar TIFF, 16-bit FEI-bar TIFF, palette TIFF, 8- and 16-bit
/// PNG) of `cols x rows` into `dir`; returns the file names.
pub(crate) fn synth(dir: &Path, cols: usize, rows: usize) -> Vec<String> {
    let out = run(&[
        "synth",
        s(dir),
        "--cols",
        &cols.to_string(),
        "--rows",
        &rows.to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            Path::new(l)
                .file_name()
                .unwrap()
                .to_str()
                .unwrap()
                .to_string()
        })
        .collect()
}

/// features.csv as (file -> column -> cell).
fn features(out: &Path) -> (Vec<String>, BTreeMap<String, BTreeMap<String, String>>) {
    let text = std::fs::read_to_string(out.join("features.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut rows = BTreeMap::new();
    let mut order = Vec::new();
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), header.len(), "ragged row {l}");
        order.push(cells[0].to_string());
        rows.insert(
            cells[0].to_string(),
            header
                .iter()
                .cloned()
                .zip(cells.iter().map(|c| c.to_string()))
                .collect(),
        );
    }
    (order, rows)
}

fn num(row: &BTreeMap<String, String>, col: &str) -> f64 {
    row[col]
        .parse()
        .unwrap_or_else(|_| panic!("{col} = {:?}", row[col]))
}

pub(crate) fn analyze(inputs: &[&Path], out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["analyze"];
    args.extend(inputs.iter().map(|p| s(p)));
    args.extend(["--out", s(out), "--nodes", "random:150", "--quiet"]);
    args.extend(extra);
    run(&args)
}

/// `semvis analyze INPUT --out OUT --preset article -q`.
fn analyze_article(input: &Path, out: &Path) -> Output {
    run(&[
        "analyze",
        s(input),
        "--out",
        s(out),
        "--preset",
        "article",
        "-q",
    ])
}

/// The files of an output folder and their bytes, but `run.json`, which every run rewrites (its
/// times and counts).
fn files_in(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name() != "run.json")
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_str().unwrap().to_string(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect()
}

/// A mixed input folder: five good micrographs of four kinds, a truncated TIFF, a text file, a
/// text file named .tif, and a subfolder with one more micrograph.
pub(crate) fn mixed_folder(root: &Path) -> (PathBuf, Vec<String>) {
    let dir = root.join("in");
    let mut good = synth(&dir, 64, 48);
    let tif = std::fs::read(dir.join(&good[0])).unwrap();
    std::fs::write(dir.join("corrupt.tif"), &tif[..300]).unwrap();
    std::fs::write(dir.join("notes.txt"), "specimen S1, polished\n").unwrap();
    std::fs::write(dir.join("text_named.tif"), "not an image\n").unwrap();
    let sub = dir.join("sub");
    std::fs::create_dir(&sub).unwrap();
    std::fs::copy(dir.join(&good[2]), sub.join("again.png")).unwrap();
    good.push("sub/again.png".into());
    good.sort();
    (dir, good)
}

#[test]
fn folder_with_good_and_bad_files_then_a_second_run_does_no_work() {
    let tmp = tempdir();
    let (dir, good) = mixed_folder(tmp.path());
    let out = tmp.path().join("out");
    let run = analyze(&[&dir], &out, &["--recursive", "--jobs", "2"]);
    assert_eq!(
        run.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (order, rows) = features(&out);
    assert_eq!(order, good, "one row per good image, sorted by file");
    for (name, row) in &rows {
        // The databar rows are gone: every scanned area is 64 x 48.
        assert_eq!(
            (num(row, "width"), num(row, "height")),
            (64.0, 48.0),
            "{name}"
        );
        assert_eq!(num(row, "nodes"), 150.0);
        let (n, m) = (num(row, "nodes"), num(row, "edges"));
        assert!((num(row, "density") - 2.0 * m / (n * (n - 1.0))).abs() < 1e-12);
        assert!((num(row, "d3") - (3.0 - num(row, "hurst_rs"))).abs() < 1e-12);
        // The census of n nodes sums to C(n, 3); type 300 counts triangles.
        let census: f64 = ["triads_003", "triads_102", "triads_201", "triads_300"]
            .iter()
            .map(|c| num(row, c))
            .sum();
        assert_eq!(census, n * (n - 1.0) * (n - 2.0) / 6.0);
        assert_eq!(
            num(row, "extreme_number"),
            num(row, "extrema_maxima") + num(row, "extrema_minima")
        );
        let d2 = num(row, "d2_box");
        assert!((1.0..=2.0).contains(&d2), "{name}: d2_box {d2}");
    }
    // TIFF resolution tags give 10 nm on the two plain TIFFs, nothing on the PNGs.
    assert_eq!(
        num(&rows["fbm_h030_64x48_8bit_zeissbar.tif"], "pixel_size_m"),
        1e-8
    );
    assert_eq!(rows["fbm_h050_64x48_8bit.png"]["pixel_size_m"], "");
    // A copy of an image under another name has the same content-derived numbers except the
    // seeded node sample: width, height, extrema and fractal columns agree.
    let (a, b) = (&rows["fbm_h050_64x48_8bit.png"], &rows["sub/again.png"]);
    for c in ["extreme_number", "hurst_rs", "hurst_dfa", "d2_box"] {
        assert_eq!(a[c], b[c], "{c}");
    }
    let errors = std::fs::read_to_string(out.join("errors.csv")).unwrap();
    let lines: Vec<&str> = errors.lines().collect();
    assert_eq!(lines[0], "file,stage,message");
    assert_eq!(lines.len(), 4, "{errors}");
    assert!(lines[1].starts_with("corrupt.tif,read,"), "{errors}");
    assert!(
        lines[1].contains("corrupt.tif:"),
        "the message names the file: {errors}"
    );
    assert!(lines[2].starts_with("notes.txt,skipped,"), "{errors}");
    assert!(lines[3].starts_with("text_named.tif,skipped,"), "{errors}");

    // Per-image JSON: parameters, their hash, calibration, crop, timings, version.
    let json: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.join("fbm_h070_64x48_16bit_feibar.tif.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(json["status"], "ok");
    assert_eq!(json["semvis_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(json["parameters"]["nodes"], "random:150");
    assert_eq!(json["parameters"]["resample"], 256);
    assert_eq!(json["parameter_hash"].as_str().unwrap().len(), 64);
    let r = &json["result"];
    assert_eq!(r["image"]["crop_removed_bottom_rows"], 8);
    assert_eq!(r["image"]["original_height"], 56);
    assert_eq!(r["image"]["calibration_source"], "tiff-resolution");
    assert!(r["timings"]["total_s"].as_f64().unwrap() >= 0.0);
    assert_eq!(
        r["network"]["triad_census"]["300"].as_u64().unwrap(),
        r["network"]["triangles"].as_u64().unwrap()
    );
    let sub_json = out.join("sub__again.png.json");
    assert!(sub_json.exists());
    let failed: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("corrupt.tif.json")).unwrap()).unwrap();
    assert_eq!(failed["status"], "failed");
    assert_eq!(failed["error"]["stage"], "read");

    // Second run: nothing recomputed, every file byte-identical (JSONs not rewritten).
    let before = files_in(&out);
    let again = analyze(&[&dir], &out, &["--recursive", "--jobs", "2"]);
    assert_eq!(again.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&again.stderr);
    assert!(msg.contains(" 0 analysed, 6 up to date, 1 failed"), "{msg}");
    assert_eq!(files_in(&out), before);

    // --force recomputes all, with the same features.
    let forced = analyze(&[&dir], &out, &["--recursive", "--force"]);
    assert!(String::from_utf8_lossy(&forced.stderr).contains(" 6 analysed, 0 up to date, 1 failed"));
    assert_eq!(
        std::fs::read(out.join("features.csv")).unwrap(),
        before["features.csv"]
    );

    // Results do not depend on --jobs.
    let out1 = tmp.path().join("out1");
    analyze(&[&dir], &out1, &["--recursive", "--jobs", "1"]);
    assert_eq!(
        std::fs::read(out1.join("features.csv")).unwrap(),
        before["features.csv"]
    );
    assert_eq!(
        std::fs::read(out1.join("errors.csv")).unwrap(),
        before["errors.csv"]
    );

    // Without --recursive the subfolder is skipped with a note.
    let flat = tmp.path().join("flat");
    let run = crate::common::run(&[
        "analyze",
        s(&dir),
        "--out",
        s(&flat),
        "--nodes",
        "random:150",
    ]);
    assert!(String::from_utf8_lossy(&run.stderr)
        .contains("a folder, skipped (subfolders are searched only when recursive)"));
    assert!(!features(&flat).1.contains_key("sub/again.png"));
    assert_eq!(features(&flat).1.len(), 5);
}

#[test]
fn a_killed_batch_resumes_to_the_uninterrupted_result() {
    let tmp = tempdir();
    let dir = tmp.path().join("in");
    let mut names = synth(&dir, 96, 72);
    names.extend(synth(&dir, 80, 64));
    let total = names.len();
    let extra = ["--nodes", "random:2000", "--resample", "0", "--quiet"];

    let reference = tmp.path().join("ref");
    let mut args = vec!["analyze", s(&dir), "--out", s(&reference), "--jobs", "2"];
    args.extend(extra);
    assert!(run(&args).status.success());

    let out = tmp.path().join("out");
    let mut args = vec!["analyze", s(&dir), "--out", s(&out), "--jobs", "1"];
    args.extend(extra);
    let mut child = semvis().args(&args).stderr(Stdio::null()).spawn().unwrap();
    let jsons = |d: &Path| -> usize {
        std::fs::read_dir(d)
            .map(|r| {
                r.filter(|e| {
                    let n = e.as_ref().unwrap().file_name();
                    let n = n.to_str().unwrap();
                    n.ends_with(".json") && !n.starts_with('.')
                })
                .count()
            })
            .unwrap_or(0)
    };
    while jsons(&out) == 0 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before any result appeared"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert!(!status.success(), "the batch was interrupted");
    let done = jsons(&out);
    assert!(done < total, "killed mid-batch: {done} of {total} written");
    assert!(!out.join("features.csv").exists());
    // Every JSON written is complete.
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "json")
            && !p.file_name().unwrap().to_str().unwrap().starts_with('.')
        {
            let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
            assert_eq!(v["status"], "ok");
        }
    }

    let mut args = vec!["analyze", s(&dir), "--out", s(&out), "--jobs", "1"];
    args.extend(["--nodes", "random:2000", "--resample", "0"]);
    let rerun = run(&args);
    assert!(rerun.status.success());
    let msg = String::from_utf8_lossy(&rerun.stderr);
    assert!(
        msg.contains(&format!(
            " {} analysed, {done} up to date, 0 failed",
            total - done
        )),
        "{msg}"
    );
    assert_eq!(
        std::fs::read(out.join("features.csv")).unwrap(),
        std::fs::read(reference.join("features.csv")).unwrap()
    );
    assert_eq!(features(&out).0.len(), total);
}

#[test]
fn figures_and_edge_lists_are_written_and_listed() {
    let tmp = tempdir();
    let dir = tmp.path().join("in");
    let names = synth(&dir, 64, 48);
    let one = dir.join(&names[3]);
    let out = tmp.path().join("out");
    let run = analyze(
        &[&one],
        &out,
        &["--figures", "--edges", "--figure-lattice", "5"],
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join(format!("{}.json", names[3]))).unwrap())
            .unwrap();
    let figs: Vec<String> = json["result"]["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    // Surface, network, Hurst fits, the phase overlay and the texture's PSD.
    let kinds: Vec<&str> = figs.iter().map(|f| f.rsplit('.').nth(1).unwrap()).collect();
    assert_eq!(kinds, ["surface", "network", "hurst", "phase", "psd"]);
    for f in &figs {
        let b = std::fs::read(out.join(f)).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{f}");
    }
    // The edge list holds exactly the network's edges, each once, ids below the node count.
    let edges = std::fs::read_to_string(out.join(format!("{}.edges", names[3]))).unwrap();
    let pairs: Vec<(u32, u32)> = edges
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let (a, b) = l.split_once(' ').unwrap();
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    let r = &json["result"]["network"];
    assert_eq!(pairs.len() as u64, r["edges"].as_u64().unwrap());
    let set: std::collections::BTreeSet<_> =
        pairs.iter().map(|&(a, b)| (a.min(b), a.max(b))).collect();
    assert_eq!(set.len(), pairs.len());
    assert!(pairs.iter().all(|&(a, b)| a != b && a.max(b) < 150));
}

#[test]
fn usage_errors_exit_1() {
    let tmp = tempdir();
    let out = tmp.path().join("o");
    assert_eq!(run(&["analyze"]).status.code(), Some(1));
    assert_eq!(
        run(&["analyze", "--no-such-flag", "x"]).status.code(),
        Some(1)
    );
    let missing = run(&["analyze", s(&tmp.path().join("nope")), "--out", s(&out)]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nope"));
    let bad = run(&[
        "analyze",
        s(tmp.path()),
        "--out",
        s(&out),
        "--nodes",
        "grid:3",
    ]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--nodes"));
    let help = run(&["analyze", "--help"]);
    assert_eq!(help.status.code(), Some(0));
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(text.contains("Exit status: 0 all micrographs succeeded, 2 some failed, 1 usage error"));
}

#[test]
fn the_shipped_and_real_micrographs_analyse() {
    // data/micrographs ships four synthetic files; the real SEM TIFFs are read where present.
    let tmp = tempdir();
    let shipped = root().join("data/micrographs");
    let out = tmp.path().join("shipped");
    let run = analyze(&[&shipped], &out, &[]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(features(&out).1.len(), 4);
    let Some(sem) = sem_dir() else {
        return;
    };
    let out = tmp.path().join("sem");
    let run = analyze(&[&sem], &out, &[]);
    // The three FEI files are blank (all zeros in the scanned area): a clear fractal-stage error.
    assert_eq!(run.status.code(), Some(2));
    let (_, rows) = features(&out);
    let zeiss = &rows["test_tiff_Zeiss_SEM_512pix.tif"];
    assert!((num(zeiss, "pixel_size_m") - 5.965e-6 / 512.0).abs() < 1e-12);
    let errors = std::fs::read_to_string(out.join("errors.csv")).unwrap();
    for l in errors.lines().filter(|l| l.starts_with("FEI")) {
        assert!(l.contains(",fractal,") && l.contains("constant"), "{l}");
    }
}

#[test]
fn predict_fills_x3_x4_x5_from_image_features_averaged_per_specimen() {
    let tmp = tempdir();
    let t = tmp.path();
    let model = t.join("model");
    train_table3(&model);
    // Specimens without image columns; S3 has no image.
    let specimens = t.join("specimens.csv");
    std::fs::write(
        &specimens,
        "specimen,x1_temperature_c,x2_speed_mm_s,x6_carbides\nS1,1000,2,85\nS2,1000,3,85\nS3,1000,4,85\n",
    )
    .unwrap();
    // Two images of S1 (prefix rule, one in a subfolder), one of S2, one of no specimen.
    let features = t.join("features.csv");
    std::fs::write(
        &features,
        "file,width,d2_box,d3,density\nS1_a.tif,64,1.90,2.20,0.18\nsub/S1-b.png,64,1.96,2.36,0.22\nS2_a.tif,64,1.96,2.26,0.224\nZ7_a.tif,64,1,2,0.1\n",
    )
    .unwrap();
    // Measured as the article measured (the model's Table 3 features are), so predict joins them.
    std::fs::write(
        t.join("features.csv.protocol.json"),
        r#"{"protocol": "article"}"#,
    )
    .unwrap();
    // The same rows written out by hand, with the means of S1's two images.
    let by_hand = t.join("by_hand.csv");
    std::fs::write(
        &by_hand,
        "specimen,x1_temperature_c,x2_speed_mm_s,x6_carbides,x3_complexity_2d,x4_complexity_3d,x5_density_3d_vn\nS1,1000,2,85,1.93,2.28,0.2\nS2,1000,3,85,1.96,2.26,0.224\n",
    )
    .unwrap();
    let joined = run(&[
        "predict",
        "--model",
        s(&model),
        "--csv",
        s(&specimens),
        "--features",
        s(&features),
    ]);
    assert!(
        joined.status.success(),
        "{}",
        String::from_utf8_lossy(&joined.stderr)
    );
    let direct = run(&["predict", "--model", s(&model), "--csv", s(&by_hand)]);
    assert!(direct.status.success());
    let (a, b) = (
        String::from_utf8(joined.stdout).unwrap(),
        String::from_utf8(direct.stdout).unwrap(),
    );
    assert_eq!(a.lines().count(), 3, "{a}");
    // Means such as (1.90 + 1.96) / 2 may differ from the typed decimal in the last bit, so
    // compare the predictions to 1e-9.
    for (la, lb) in a.lines().zip(b.lines()).skip(1) {
        let (ca, cb): (Vec<&str>, Vec<&str>) = (la.split(',').collect(), lb.split(',').collect());
        assert_eq!(ca[0], cb[0]);
        // The six numbers; the domain columns after them are compared as text.
        for (x, y) in ca[1..7].iter().zip(&cb[1..7]) {
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{la} vs {lb}");
        }
        assert_eq!(ca[7], cb[7], "in_domain: {la} vs {lb}");
    }
    let notes = String::from_utf8_lossy(&joined.stderr);
    assert!(notes.contains("left out: S3"), "{notes}");
    assert!(notes.contains("Z7_a.tif"), "{notes}");
}

#[test]
fn analyze_random_nodes_beyond_pixel_count_uses_every_pixel() {
    let dir = tempdir();
    let img = write_npy_f64(dir.path(), "small16.npy", &[16, 16], &lcg(256, 7));
    let out = dir.path().join("an16");
    let o = run(&["analyze", s(&img), "--out", s(&out), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json_file(&out.join("small16.npy.json"));
    let net = &v["result"]["network"];
    assert_eq!(net["node_set"], "random:1000");
    assert_eq!(net["nodes"], 256, "{net}");
    // 8 x 8: the network stage does not fail (the series is then too short for R/S).
    let img8 = write_npy_f64(dir.path(), "small8.npy", &[8, 8], &lcg(64, 8));
    let out8 = dir.path().join("an8");
    let _ = run(&["analyze", s(&img8), "--out", s(&out8), "-q"]);
    let v = json_file(&out8.join("small8.npy.json"));
    assert_ne!(v["error"]["stage"], "network", "{v}");
}

/// Runs `semvis args` to its end; returns its exit code and peak resident memory in bytes (the
/// child's own, from wait4, not that of other tests' processes).
// wait4 reaps the child itself (std's wait would not return its rusage).
#[allow(clippy::zombie_processes)]
fn run_measuring_memory(args: &[&str]) -> (i32, u64) {
    let child = semvis()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start semvis");
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value; wait4 writes it for the child we started.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4 failed");
    assert!(libc::WIFEXITED(status), "semvis did not exit normally");
    // Linux reports ru_maxrss in KiB.
    (libc::WEXITSTATUS(status), usage.ru_maxrss as u64 * 1024)
}

#[test]
fn a_huge_file_is_refused_by_its_size_without_being_read() {
    let dir = tempdir();
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    std::fs::copy(
        data("micrographs/fbm_h050_256x192_8bit.png"),
        input.join("real.png"),
    )
    .unwrap();
    // A sparse 6 GiB "TIFF": its blocks are never written, so the test costs no disk.
    let huge = input.join("huge.tif");
    let f = std::fs::File::create(&huge).unwrap();
    use std::io::Write;
    (&f).write_all(b"II*\0").unwrap();
    f.set_len(6 << 30).unwrap();
    drop(f);
    let out = dir.path().join("out");
    let (code, peak) = run_measuring_memory(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--nodes",
        "random:100",
        "--jobs",
        "2",
    ]);
    assert_eq!(code, 2, "one image failed");
    // Reading the file would have taken 6 GiB; the batch stays at the size of one micrograph.
    assert!(peak < 512 << 20, "peak memory {peak} bytes");
    let errors = std::fs::read_to_string(out.join("errors.csv")).unwrap();
    let row = errors
        .lines()
        .find(|l| l.starts_with("huge.tif,"))
        .unwrap_or_else(|| panic!("{errors}"));
    assert!(row.starts_with("huge.tif,read,"), "{row}");
    assert!(
        row.contains("huge.tif") && row.contains("6442450944"),
        "{row}"
    );
    let (order, _) = features(&out);
    assert_eq!(order, ["real.png"]);
    let record = json_file(&out.join("huge.tif.json"));
    assert_eq!(record["input"]["size_bytes"], 6u64 << 30);
    assert!(
        record["input"]["sha256"]
            .as_str()
            .unwrap()
            .starts_with("not read"),
        "{record}"
    );
}

#[test]
fn the_article_preset_writes_the_article_columns_and_its_protocol() {
    let dir = tempdir();
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    let image = input.join("S1_a.png");
    std::fs::copy(data("micrographs/fbm_h050_256x192_8bit.png"), &image).unwrap();
    let out = dir.path().join("article");
    let o = analyze_article(&input, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = features(&out);
    let row = &rows["S1_a.png"];
    // The article's names carry the same numbers as semvis' own columns.
    assert_eq!(row["x3_complexity_2d"], row["d2_box"]);
    assert_eq!(row["x4_complexity_3d"], row["d3"]);
    assert_eq!(row["x5_density_3d_vn"], row["density"]);
    // x5 is the density of the all-node network of the image averaged to a 16-pixel longer side,
    // as `semvis network` builds it on its own: 16 x 12 pixels, 192 nodes.
    let net = run(&[
        "network",
        s(&image),
        "--resample",
        "16",
        "--nodes",
        "all",
        "--json",
    ]);
    let net: serde_json::Value = serde_json::from_slice(&net.stdout).unwrap();
    assert_eq!(net["nodes"], 192);
    assert_eq!(num(row, "nodes"), 192.0);
    assert_eq!(num(row, "edges"), net["edges"].as_f64().unwrap());
    assert_eq!(num(row, "density"), net["density"].as_f64().unwrap());
    let sidecar = json_file(&out.join("features.csv.protocol.json"));
    assert_eq!(sidecar["protocol"], "article");
    let record = json_file(&out.join("S1_a.png.json"));
    assert_eq!(sidecar["parameter_hash"], record["parameter_hash"]);

    // The defaults: no article columns, protocol default; a changed option: a custom protocol.
    let plain = dir.path().join("plain");
    let o = run(&["analyze", s(&input), "--out", s(&plain), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!features(&plain).1["S1_a.png"].contains_key("x5_density_3d_vn"));
    assert_eq!(
        json_file(&plain.join("features.csv.protocol.json"))["protocol"],
        "default"
    );
    let custom = dir.path().join("custom");
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&custom),
        "--preset",
        "article",
        "--resample",
        "24",
        "--figures",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let protocol = json_file(&custom.join("features.csv.protocol.json"))["protocol"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(protocol.starts_with("custom-"), "{protocol}");
    // The preset's other options hold under the override: all nodes of 24 x 18 pixels.
    assert_eq!(num(&features(&custom).1["S1_a.png"], "nodes"), 432.0);
}

#[test]
fn the_article_preset_on_a_field_worked_by_hand() {
    // A 32 x 32 checkerboard of 0 and 2: averaged to a 16-pixel side every 2 x 2 block is 1, a
    // constant field. There every grid-line crossing lies exactly at the segment's height and
    // blocks, so only the 8-neighbours see each other: the king's graph of 16 x 16 nodes.
    let dir = tempdir();
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    let z: Vec<f32> = (0..32 * 32)
        .map(|i| if (i / 32 + i % 32) % 2 == 0 { 0.0 } else { 2.0 })
        .collect();
    crate::common::write_npy_f32(&input, "board.npy", &[32, 32], &z);
    let out = dir.path().join("out");
    let o = analyze_article(&input, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = features(&out);
    let row = &rows["board.npy"];
    // Edges: 16 x 15 along rows, 15 x 16 along columns, 2 x 15 x 15 diagonals.
    let edges = 16 * 15 + 15 * 16 + 2 * 15 * 15;
    assert_eq!(num(row, "nodes"), 256.0);
    assert_eq!(num(row, "edges"), edges as f64);
    let density = 2.0 * edges as f64 / (256.0 * 255.0);
    assert_eq!(num(row, "x5_density_3d_vn"), density);
    // Four triangles in each of the 15 x 15 unit squares; connected triples: 4 corners of
    // degree 3, 56 border nodes of degree 5, 196 inner nodes of degree 8.
    assert_eq!(num(row, "triads_300"), 900.0);
    let wedges = 4 * 3 + 56 * 10 + 196 * 28;
    assert_eq!(num(row, "triads_201"), (wedges - 3 * 900) as f64);
    // Every pixel ties with its diagonal neighbours: no strict extremum.
    assert_eq!(num(row, "extreme_number"), 0.0);
    assert_eq!(row["x3_complexity_2d"], row["d2_box"]);
    assert_eq!(row["x4_complexity_3d"], row["d3"]);
}

/// A zlib stream of `data` in one stored (uncompressed) deflate block.
fn zlib_stored(data: &[u8]) -> Vec<u8> {
    let mut z = vec![0x78, 0x01, 0x01];
    let n = data.len() as u16;
    z.extend(n.to_le_bytes());
    z.extend((!n).to_le_bytes());
    z.extend(data);
    let (mut a, mut b) = (1u32, 0u32);
    for &d in data {
        a = (a + d as u32) % 65521;
        b = (b + a) % 65521;
    }
    z.extend(((b << 16) | a).to_be_bytes());
    z
}

/// A PNG chunk with its CRC.
fn png_chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut crc = 0xffff_ffffu32;
    for &byte in kind.iter().chain(data) {
        crc ^= byte as u32;
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    let mut c = (data.len() as u32).to_be_bytes().to_vec();
    c.extend(kind);
    c.extend(data);
    c.extend((!crc).to_be_bytes());
    c
}

#[test]
fn decompression_bombs_are_refused_before_allocation() {
    // Files of a few hundred bytes whose headers declare 60000 x 60000 pixels (3.6 GB of 8-bit
    // grey once inflated): a PNG and a deflate-compressed TIFF.
    let dir = tempdir();
    let (w, h) = (60_000u32, 60_000u32);
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(png_chunk(b"IHDR", &ihdr));
    png.extend(png_chunk(b"IDAT", &zlib_stored(&[0u8; 256])));
    png.extend(png_chunk(b"IEND", &[]));
    let strip = zlib_stored(&[0u8; 512]);
    let entries: [(u16, u16, u32); 9] = [
        (256, 4, w),
        (257, 4, h),
        (258, 3, 8),
        (259, 3, 8), // Adobe deflate
        (262, 3, 1),
        (273, 4, 8 + 2 + 9 * 12 + 4),
        (277, 3, 1),
        (278, 4, h),
        (279, 4, strip.len() as u32),
    ];
    let mut tif = b"II*\0".to_vec();
    tif.extend(8u32.to_le_bytes());
    tif.extend((entries.len() as u16).to_le_bytes());
    for (tag, typ, value) in entries {
        tif.extend(tag.to_le_bytes());
        tif.extend(typ.to_le_bytes());
        tif.extend(1u32.to_le_bytes());
        tif.extend(value.to_le_bytes());
    }
    tif.extend(0u32.to_le_bytes());
    tif.extend(&strip);
    for (name, bytes) in [("bomb.png", png), ("bomb.tif", tif)] {
        assert!(bytes.len() < 1024, "{name}: {} bytes", bytes.len());
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        let out = semvis().args(["heightfield", s(&p)]).output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains(name) && err.contains("3600000000 pixels") && err.contains("limit"),
            "{err}"
        );
        let (code, peak) = run_measuring_memory(&["heightfield", s(&p)]);
        assert_eq!(code, 1);
        // Refused from the header: nothing near the declared 3.6 GB is allocated.
        assert!(peak < 64 << 20, "{name}: peak memory {peak} bytes");
    }
}

/// `make test-memory` (minutes, not in `make test`): ten 8192 x 8192 16-bit micrographs through
/// `analyze --jobs 2` stay below 4 GiB of peak resident memory.
#[test]
#[ignore = "minutes and 134 MB of disk: run by make test-memory"]
fn ten_8192_square_16_bit_images_with_two_jobs_stay_below_4_gib() {
    use semvis::image::micrograph::{grey_tiff_bytes, BitDepth};
    let dir = tempdir();
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    let n = 8192;
    // A rough surface (an LCG's noise over a ramp): every stage has real work.
    let mut state = 1u64;
    let grey = ndarray::Array2::from_shape_fn((n, n), |(y, x)| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (((x + y) * 3) as u64 % 40000 + (state >> 49) % 25000) as u16
    });
    let bytes = grey_tiff_bytes(&grey, BitDepth::Sixteen, Some(10e-9)).unwrap();
    drop(grey);
    let first = input.join("large_00.tif");
    std::fs::write(&first, bytes).unwrap();
    // Ten names of one file (hard links): ten analyses, one file's disk space.
    for i in 1..10 {
        std::fs::hard_link(&first, input.join(format!("large_{i:02}.tif"))).unwrap();
    }
    let out = dir.path().join("out");
    let (code, peak) =
        run_measuring_memory(&["analyze", s(&input), "--out", s(&out), "--jobs", "2"]);
    assert_eq!(code, 0);
    eprintln!(
        "peak resident memory: {:.2} GiB",
        peak as f64 / (1u64 << 30) as f64
    );
    assert!(peak < 4 << 30, "peak memory {peak} bytes");
    let features = std::fs::read_to_string(out.join("features.csv")).unwrap();
    assert_eq!(features.lines().count(), 11);
}

/// `semvis analyze ARGS --print-options json`, parsed.
fn effective_options(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["analyze"];
    all.extend(args);
    all.extend(["--print-options", "json"]);
    let o = run(&all);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn a_protocol_file_sits_between_the_preset_and_the_command_line() {
    let dir = tempdir();
    let file = dir.path().join("lab.toml");
    std::fs::write(
        &file,
        "# our lab\npreset = \"article\"\nresample = 24\nbackground = \"poly:2\"\nspecimen_from = \"folder\"\n",
    )
    .unwrap();
    let f = s(&file);
    // The file's values beat its preset's (resample 16); what the file leaves out is the
    // preset's (all nodes); the rest the defaults'.
    let o = effective_options(&["--options", f]);
    assert_eq!(o["preset"], "article");
    assert_eq!(o["resample"], 24);
    assert_eq!(o["nodes"], "all");
    assert_eq!(o["background"], "poly:2");
    assert_eq!(o["denoise"], "none");
    // The lab's grouping travels in the file too, below a typed flag.
    assert_eq!(o["specimen_from"], "folder");
    let typed = effective_options(&["--options", f, "--specimen-from", "prefix"]);
    assert_eq!(typed["specimen_from"], "prefix");
    // A flag beats the file, even typed equal to the built-in default (256).
    let o = effective_options(&["--options", f, "--resample", "256", "--denoise", "none"]);
    assert_eq!(o["resample"], 256);
    assert_eq!(o["background"], "poly:2");
    // A typed --preset beats the file's preset, not the file's options.
    let o = effective_options(&["--options", f, "--preset", "default"]);
    assert_eq!(o["preset"], "default");
    assert_eq!(o["nodes"], "random:1000");
    assert_eq!(o["resample"], 24);
    // Without the file, the preset alone.
    let o = effective_options(&["--preset", "article"]);
    assert_eq!(o["resample"], 16);
}

#[test]
fn print_options_round_trips_and_toml_and_json_protocols_give_one_hash() {
    let dir = tempdir();
    let toml = dir.path().join("p.toml");
    let json = dir.path().join("p.json");
    let o = run(&[
        "analyze",
        "--preset",
        "carbide",
        "--nodes",
        "random:150",
        "--resample",
        "0",
        "--print-options",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(&toml, &o.stdout).unwrap();
    let o = run(&["analyze", "--options", s(&toml), "--print-options", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(&json, &o.stdout).unwrap();
    // Printed again from the JSON: the TOML text exactly.
    let again = run(&["analyze", "--options", s(&json), "--print-options"]);
    assert_eq!(again.stdout, std::fs::read(&toml).unwrap());
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["resample"], serde_json::Value::Null);
    assert_eq!(j["split"], "watershed");

    // One micrograph analysed under each file and under the flags: one parameter hash.
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    std::fs::copy(
        data("micrographs/fbm_h050_256x192_8bit.png"),
        input.join("S1_a.png"),
    )
    .unwrap();
    let mut hashes = Vec::new();
    for (name, extra) in [
        ("toml", vec!["--options", s(&toml)]),
        ("json", vec!["--options", s(&json)]),
        (
            "flags",
            vec![
                "--preset",
                "carbide",
                "--nodes",
                "random:150",
                "--resample",
                "0",
            ],
        ),
    ] {
        let out = dir.path().join(name);
        let mut args = vec!["analyze", s(&input), "--out", s(&out), "-q"];
        args.extend(extra);
        let o = run(&args);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        hashes.push(json_file(&out.join("S1_a.png.json"))["parameter_hash"].clone());
        if name != "flags" {
            // The protocol travels with the results.
            let copy = out.join(format!("options.{name}"));
            let original = if name == "toml" { &toml } else { &json };
            assert_eq!(
                std::fs::read(copy).unwrap(),
                std::fs::read(original).unwrap()
            );
        }
    }
    assert_eq!(hashes[0], hashes[1]);
    assert_eq!(hashes[0], hashes[2]);
}

#[test]
fn a_bad_protocol_file_is_refused_naming_the_file_and_the_problem() {
    let dir = tempdir();
    for (name, text, needle) in [
        ("syntax.toml", "nodes = [\n", "line 1"),
        (
            "unknown.toml",
            "colour = 3\n",
            "option colour: unknown option",
        ),
        ("value.toml", "nodes = \"bogus\"\n", "nodes \"bogus\""),
        ("preset.json", "{\"preset\": \"fast\"}", "preset \"fast\""),
        ("list.json", "[1, 2]", "expected a table"),
        (
            "rule.toml",
            "specimen_from = \"regex:^(S\\\\d+)\"\n",
            "named group `specimen`",
        ),
    ] {
        let file = dir.path().join(name);
        std::fs::write(&file, text).unwrap();
        let o = run(&["analyze", "--options", s(&file), "--print-options"]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        let err = stderr(&o);
        assert!(err.contains(s(&file)), "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
    }
}

/// The `file -> specimen` cells of OUT/features.csv.
fn specimen_column(out: &Path) -> BTreeMap<String, String> {
    let (_, rows) = features(out);
    rows.into_iter()
        .map(|(file, row)| (file, row["specimen"].clone()))
        .collect()
}

#[test]
fn each_specimen_rule_groups_a_folder_tree_and_every_table_follows_it() {
    let dir = tempdir();
    let input = dir.path().join("lab");
    for (folder, file) in [
        ("steelA", "s1_f1.png"),
        ("steelA", "s1_f2.png"),
        ("steelB", "s2_f1.png"),
    ] {
        std::fs::create_dir_all(input.join(folder)).unwrap();
        std::fs::copy(
            data("micrographs/fbm_h050_256x192_8bit.png"),
            input.join(folder).join(file),
        )
        .unwrap();
    }
    let map = dir.path().join("map.csv");
    std::fs::write(
        &map,
        "file,specimen\nsteelA/s1_f1.png,X\ns1_f2.png,X\nsteelB/s2_f1.png,Y\n",
    )
    .unwrap();
    let map_rule = format!("map:{}", map.display());
    let files = ["steelA/s1_f1.png", "steelA/s1_f2.png", "steelB/s2_f1.png"];
    for (rule, expected) in [
        ("prefix", ["s1", "s1", "s2"]),
        ("folder", ["steelA", "steelA", "steelB"]),
        (r"regex:^steel(?P<specimen>\w)/", ["A", "A", "B"]),
        (map_rule.as_str(), ["X", "X", "Y"]),
    ] {
        let out = dir.path().join(format!("out-{}", &rule[..3]));
        let o = run(&[
            "analyze",
            s(&input),
            "-r",
            "--out",
            s(&out),
            "--preset",
            "article",
            "--specimen-from",
            rule,
            "--report",
            "-q",
        ]);
        assert!(o.status.success(), "{rule}: {}", stderr(&o));
        let column = specimen_column(&out);
        for (f, e) in files.iter().zip(expected) {
            assert_eq!(column[*f], e, "{rule}: {f}");
        }
        // specimens.csv: one row per specimen, with its number of fields.
        let text = std::fs::read_to_string(out.join("specimens.csv")).unwrap();
        let rows: Vec<(String, String)> = text
            .lines()
            .skip(1)
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                (c[0].to_string(), c[1].to_string())
            })
            .collect();
        let want = vec![
            (expected[0].to_string(), "2".to_string()),
            (expected[2].to_string(), "1".to_string()),
        ];
        assert_eq!(rows, want, "{rule}: {text}");
        // The report's particle distributions are per specimen of the same rule.
        let page = std::fs::read_to_string(out.join("report.html")).unwrap();
        for e in [expected[0], expected[2]] {
            assert!(
                page.contains(&format!("{e}: ")),
                "{rule}: no {e} in the report"
            );
        }
    }
    // predict --features joins by the specimen column, whatever the rule was.
    let model = dir.path().join("model");
    train_table3(&model);
    let table = dir.path().join("specimens.csv");
    std::fs::write(
        &table,
        "specimen,x1_temperature_c,x2_speed_mm_s,x6_carbides\nsteelA,1000,2,85\nsteelB,1000,3,85\n",
    )
    .unwrap();
    let o = run(&[
        "predict",
        "--model",
        s(&model),
        "--csv",
        s(&table),
        "--features",
        s(&dir.path().join("out-fol").join("features.csv")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout.clone()).unwrap();
    let specimens: Vec<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(specimens, ["steelA", "steelB"], "{text}");
    assert!(!stderr(&o).contains("left out"), "{}", stderr(&o));
}

#[test]
fn images_no_rule_places_are_named_in_a_warning() {
    let dir = tempdir();
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    for f in ["steel1_a.png", "other.png"] {
        std::fs::copy(data("micrographs/fbm_h050_256x192_8bit.png"), input.join(f)).unwrap();
    }
    let out = dir.path().join("out");
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--preset",
        "article",
        "--specimen-from",
        r"regex:^(?P<specimen>steel\d+)_",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 images belong to no specimen") && stderr(&o).contains("other.png"),
        "{}",
        stderr(&o)
    );
    let column = specimen_column(&out);
    assert_eq!(column["steel1_a.png"], "steel1");
    assert_eq!(column["other.png"], "");
    let text = std::fs::read_to_string(out.join("specimens.csv")).unwrap();
    assert_eq!(text.lines().count(), 2, "{text}");
    // A bad rule is a usage error naming it.
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--specimen-from",
        "regex:^(S\\d+)",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("named group `specimen`"),
        "{}",
        stderr(&o)
    );
}

/// A folder of three images and one text file named `.tif` (it fails at reading).
fn batch_with_a_failure(dir: &Path) -> PathBuf {
    let input = dir.join("in");
    std::fs::create_dir_all(&input).unwrap();
    for f in ["S1_a.png", "S1_b.png", "S2_a.png"] {
        std::fs::copy(data("micrographs/fbm_h050_256x192_8bit.png"), input.join(f)).unwrap();
    }
    std::fs::write(input.join("S3_bad.tif"), "II*\0 not really a TIFF").unwrap();
    input
}

#[test]
fn a_log_file_gets_plain_progress_lines_and_quiet_gets_none() {
    let dir = tempdir();
    let input = batch_with_a_failure(dir.path());
    let out = dir.path().join("out");
    // stderr is a pipe here, as in a Slurm job's log: lines, not a bar.
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--preset",
        "article",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    let progress: Vec<&str> = err
        .lines()
        .filter(|l| l.contains(" images (") && l.contains("images/s"))
        .collect();
    assert!(!progress.is_empty(), "{err}");
    // The last line says all four, whatever the one-a-second limit left out before it.
    let last = progress.last().unwrap();
    assert!(
        last.starts_with("semvis analyze: 4/4 images (100 %)"),
        "{err}"
    );
    assert!(last.contains("left; last "), "{err}");
    assert!(err.contains("failed: S3_bad.tif"), "{err}");
    assert!(!err.contains('\r'), "no terminal control in a log: {err:?}");
    // --verbose: a line for every image and the wall time.
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--preset",
        "article",
        "-v",
    ]);
    let err = stderr(&o);
    let progress = err.lines().filter(|l| l.contains("images/s")).count();
    assert_eq!(progress, 4, "{err}");
    assert!(err
        .lines()
        .any(|l| l.starts_with("semvis analyze: ") && l.ends_with(" s")));
    // --quiet: no progress line, the summary still.
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--preset",
        "article",
        "-q",
    ]);
    let err = stderr(&o);
    assert!(!err.contains("images/s"), "{err}");
    assert!(
        err.contains("4 micrographs: 0 analysed, 3 up to date, 1 failed"),
        "{err}"
    );
}

#[test]
fn json_log_lines_follow_the_schema() {
    let dir = tempdir();
    let input = batch_with_a_failure(dir.path());
    let out = dir.path().join("out");
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--preset",
        "article",
        "--log-format",
        "json",
        "--report",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let events: Vec<serde_json::Value> = stderr(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect();
    for e in &events {
        assert_eq!(e["schema"], 1, "{e}");
    }
    let kinds: Vec<&str> = events
        .iter()
        .map(|e| e["event"].as_str().unwrap())
        .collect();
    assert_eq!(kinds.first(), Some(&"run_started"));
    assert_eq!(kinds[1], "images_found");
    assert_eq!(events[1]["total"], 4);
    assert_eq!(kinds.iter().filter(|k| **k == "image").count(), 4);
    let failed: Vec<&serde_json::Value> = events
        .iter()
        .filter(|e| e["event"] == "image" && e["outcome"] == "failed")
        .collect();
    assert_eq!(failed.len(), 1);
    assert_eq!(failed[0]["file"], "S3_bad.tif");
    assert_eq!(failed[0]["stage"], "read");
    assert!(failed[0]["error"].as_str().unwrap().contains("S3_bad.tif"));
    let summary = events.iter().find(|e| e["event"] == "summary").unwrap();
    assert_eq!(summary["images"], 4);
    assert_eq!(summary["analysed"], 3);
    assert_eq!(summary["failed"], 1);
    assert_eq!(kinds.last(), Some(&"report"));
    assert_eq!(
        events[0]["parameter_hash"],
        json_file(&out.join("S1_a.png.json"))["parameter_hash"]
    );
}

#[test]
fn a_phase_only_run_leaves_the_other_columns_empty_and_a_full_run_reuses_its_phase() {
    let dir = tempdir();
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    for f in ["S1_a.png", "S2_a.png"] {
        std::fs::copy(data("micrographs/fbm_h050_256x192_8bit.png"), input.join(f)).unwrap();
    }
    let out = dir.path().join("out");
    let analyze = |extra: &[&str]| {
        let mut args = vec![
            "analyze",
            s(&input),
            "--out",
            s(&out),
            "--preset",
            "article",
            "-q",
        ];
        args.extend(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    analyze(&["--stages", "read,phase"]);
    let (_, rows) = features(&out);
    let row = &rows["S1_a.png"];
    for column in [
        "nodes",
        "density",
        "extreme_number",
        "hurst_rs",
        "d3",
        "d2_box",
    ] {
        assert_eq!(row[column], "", "{column} of a phase-only run");
    }
    for column in ["width", "area_fraction", "point_fraction", "particle_count"] {
        assert!(!row[column].is_empty(), "{column}");
    }
    assert_eq!(row["specimen"], "S1");
    let phase_only = json_file(&out.join("S1_a.png.json"));
    assert_eq!(phase_only["parameters"]["stages"], "read,phase");
    assert_eq!(phase_only["result"]["network"], serde_json::Value::Null);
    assert_eq!(phase_only["result"]["fractal"], serde_json::Value::Null);
    let phase = phase_only["result"]["phase"].clone();

    // All stages: another parameter hash, the phase taken from the first run, the rest computed.
    analyze(&[]);
    let full = json_file(&out.join("S1_a.png.json"));
    assert_ne!(full["parameter_hash"], phase_only["parameter_hash"]);
    assert_eq!(
        full["result"]["reused_stages"],
        serde_json::json!(["phase"])
    );
    assert_eq!(full["result"]["phase"], phase);
    let (_, rows) = features(&out);
    assert!(!rows["S1_a.png"]["density"].is_empty());
    // ... and equal to a run of all stages from nothing.
    let fresh = dir.path().join("fresh");
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&fresh),
        "--preset",
        "article",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(out.join("features.csv")).unwrap(),
        std::fs::read(fresh.join("features.csv")).unwrap()
    );
    assert_eq!(
        json_file(&fresh.join("S1_a.png.json"))["parameter_hash"],
        full["parameter_hash"]
    );
    // A set missing what a stage needs is a usage error naming both.
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--stages",
        "read,measures",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("measures needs the network stage"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out),
        "--stages",
        "read,meshes",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown stage"), "{}", stderr(&o));
}

#[test]
fn the_demo_set_is_measured_within_half_a_point_of_its_truth_without_warnings() {
    let dir = tempdir();
    let demo = dir.path().join("demo");
    let o = run(&["synth", s(&demo), "--demo-lab"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("analysis");
    let o = run(&[
        "analyze",
        s(&demo.join("micrographs")),
        "--out",
        s(&out),
        "--options",
        s(&root().join("data/demo/protocol.toml")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    // The protocol: the article's features and the carbide recipe for the phase.
    let sidecar = json_file(&out.join("features.csv.protocol.json"));
    assert_eq!(sidecar["image_protocol"], "article");
    // Two instruments, each file read as its maker writes it: FEI by its INI metadata, Zeiss by
    // its CZ_SEM records (µm in Latin-1) and the data zone found by its frame; 20 nm pixels
    // and the 576 scanned rows of every field.
    let (files, rows) = features(&out);
    assert_eq!(files.len(), 24);
    for (file, row) in &rows {
        let odd = ["L01", "L03", "L05", "L07"]
            .iter()
            .any(|p| file.starts_with(p));
        let maker = if odd { "FEI" } else { "Zeiss" };
        assert_eq!(
            row["instrument"],
            format!("{maker} semvis synthetic"),
            "{file}"
        );
        assert!((num(row, "pixel_size_m") - 20e-9).abs() < 1e-15, "{file}");
        assert_eq!(
            (num(row, "width"), num(row, "height")),
            (768.0, 576.0),
            "{file}"
        );
        assert_eq!(num(row, "beam_voltage_v"), 15e3, "{file}");
    }
    let truth: BTreeMap<String, f64> = std::fs::read_to_string(demo.join("specimens.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[0].to_string(), c[4].parse().unwrap())
        })
        .collect();
    assert_eq!(truth.len(), 8);
    let measured = std::fs::read_to_string(out.join("specimens.csv")).unwrap();
    let mut seen = 0;
    for l in measured.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        let (specimen, fields, mean): (&str, usize, f64) =
            (c[0], c[1].parse().unwrap(), c[2].parse().unwrap());
        assert_eq!(fields, 3, "{l}");
        let error = 100.0 * mean - truth[specimen];
        assert!(error.abs() < 0.5, "{specimen}: {error:+.2} points");
        seen += 1;
    }
    assert_eq!(seen, 8);
    // The truth of a specimen is the mean of its fields' exact area fractions.
    let fields = std::fs::read_to_string(demo.join("truth.csv")).unwrap();
    let l01: Vec<f64> = fields
        .lines()
        .filter(|l| l.contains(",L01,"))
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(l01.len(), 3);
    let mean = 100.0 * l01.iter().sum::<f64>() / 3.0;
    assert!(
        (mean - truth["L01"]).abs() < 1e-3,
        "{mean} vs {}",
        truth["L01"]
    );
}

#[test]
fn a_model_of_image_features_applies_whatever_phase_recipe_the_batch_used() {
    let tmp = tempdir();
    let t = tmp.path();
    let model = t.join("model");
    train_table3(&model);
    let specimens = t.join("specimens.csv");
    std::fs::write(
        &specimens,
        "specimen,x1_temperature_c,x2_speed_mm_s,x6_carbides\nS1,1000,2,85\n",
    )
    .unwrap();
    let features = t.join("features.csv");
    std::fs::write(
        &features,
        "file,d2_box,d3,density\nS1_a.tif,1.90,2.20,0.2\n",
    )
    .unwrap();
    let sidecar = t.join("features.csv.protocol.json");
    let predict = || {
        run(&[
            "predict",
            "--model",
            s(&model),
            "--csv",
            s(&specimens),
            "--features",
            s(&features),
        ])
    };
    // The article's features with another phase recipe: the model (no phase column) applies.
    std::fs::write(
        &sidecar,
        r#"{"protocol": "custom-0123456789ab", "image_protocol": "article"}"#,
    )
    .unwrap();
    let o = predict();
    assert!(o.status.success(), "{}", stderr(&o));
    // Features measured another way altogether are refused.
    std::fs::write(&sidecar, r#"{"protocol": "custom-0123456789ab"}"#).unwrap();
    let o = predict();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("custom-0123456789ab"), "{}", stderr(&o));
}

/// The article's models on Table 3 (x1-x6, 2-fold cross-validation: quick) saved in `model`.
fn train_table3(model: &Path) {
    let train = run(&[
        "train",
        "--csv",
        s(&data("table3.csv")),
        "--target",
        "y_carbide_content",
        "--features",
        "x1_temperature_c,x2_speed_mm_s,x3_complexity_2d,x4_complexity_3d,x5_density_3d_vn,x6_carbides",
        "--cv",
        "k=2",
        "--out",
        s(model),
    ]);
    assert!(train.status.success(), "{}", stderr(&train));
}

/// The texture stage: its columns close features.csv and equal `semvis surface` of the same
/// image and form removal; run alone it leaves the other stages' columns empty, and a later full
/// run takes it from the result files; its form removal is part of the parameter hash.
#[test]
fn the_texture_stage_is_semvis_surface_per_image_and_reused_by_a_later_run() {
    let tmp = tempdir();
    let input = tmp.path().join("in");
    let names = synth(&input, 96, 64);
    let out = tmp.path().join("out");
    let o = analyze(&[&input], &out, &["--stages", "read,texture"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let header = std::fs::read_to_string(out.join("features.csv")).unwrap();
    let header: Vec<&str> = header.lines().next().unwrap().split(',').collect();
    assert_eq!(
        header[header.len() - 14..],
        semvis::pipeline::TEXTURE_COLUMNS
    );
    let (_, rows) = features(&out);
    for name in &names {
        let row = &rows[name];
        assert!(
            row["hurst_rs"].is_empty() && row["area_fraction"].is_empty(),
            "{name}"
        );
        let direct = json_of_run(&["surface", s(&input.join(name)), "--json"]);
        for (column, key) in [("sa", "sa"), ("sq", "sq"), ("sdr", "sdr"), ("sal", "sal")] {
            let want = direct[key].as_f64().unwrap();
            assert_eq!(num(row, column), want, "{name} {column}");
        }
        assert_eq!(
            row["std"],
            direct["std"].as_f64().unwrap().to_string(),
            "{name}"
        );
    }
    // All stages after it: the texture is taken, not measured again; the table is the one a
    // full run from nothing writes.
    let o = analyze(&[&input], &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let record = json_file(&out.join(format!("{}.json", names[0])));
    let reused: Vec<&str> = record["result"]["reused_stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(reused, ["texture"]);
    let fresh = tmp.path().join("fresh");
    assert!(analyze(&[&input], &fresh, &[]).status.success());
    let table = |dir: &Path| std::fs::read_to_string(dir.join("features.csv")).unwrap();
    assert_eq!(table(&out), table(&fresh));
    // Another form removal is another parameter set, and other numbers.
    let none = tmp.path().join("none");
    assert!(analyze(&[&input], &none, &["--texture-level", "none"])
        .status
        .success());
    let hash =
        |dir: &Path| json_file(&dir.join(format!("{}.json", names[0])))["parameter_hash"].clone();
    assert_ne!(hash(&none), hash(&fresh));
    let (_, levelled) = features(&fresh);
    let (_, unlevelled) = features(&none);
    assert!(names
        .iter()
        .any(|n| levelled[n]["sq"] != unlevelled[n]["sq"]));
    assert!(
        analyze(&[&input], &none, &["--texture-level", "cone"])
            .status
            .code()
            == Some(1)
    );
}

fn json_of_run(args: &[&str]) -> serde_json::Value {
    let o = run(args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}
