//! End-to-end tests of `semvis phase`.

use crate::common::{json_of, run, s, stderr, tempdir, write_npy_f32};

#[test]
fn phase_of_a_hand_built_field() {
    let dir = tempdir();
    // 40 x 40 of grey 20 with two bright squares (5x5 inside, 3x3 on the left border) and a dark
    // 4x4 square: with three classes the bright phase is the squares of 220.
    let mut z = vec![20.0f32; 1600];
    let mut put = |y0: usize, x0: usize, side: usize, v: f32| {
        for y in y0..y0 + side {
            for x in x0..x0 + side {
                z[y * 40 + x] = v;
            }
        }
    };
    put(10, 10, 5, 220.0);
    put(30, 0, 3, 220.0);
    put(25, 25, 4, 0.0);
    let file = write_npy_f32(dir.path(), "f.npy", &[40, 40], &z);
    let out = run(&[
        "phase",
        s(&file),
        "--threshold",
        "multi-otsu:3",
        "--grid",
        "8x8",
        "--pixel-size",
        "1e-6",
        "--json",
    ]);
    let v = json_of(&out);
    assert_eq!(v["thresholds"], serde_json::json!([0.0, 20.0]));
    assert_eq!(v["area_fraction"], 34.0 / 1600.0);
    assert_eq!(v["class_fractions"][0], 16.0 / 1600.0);
    assert_eq!(v["grid"], serde_json::json!([8, 8]));
    let p = &v["particles"];
    assert_eq!(p["count"], 2);
    assert_eq!(p["touching_border"], 1);
    assert_eq!(p["mean_area_px"], 25.0);
    assert_eq!(p["mean_area_um2"], 25.0);
    assert_eq!(p["per_um2"], 1.0 / 1600.0);
    // Dark phase: the 4x4 square alone.
    let out = run(&[
        "phase",
        s(&file),
        "--threshold",
        "multi-otsu:3",
        "--invert",
        "--json",
    ]);
    let v = json_of(&out);
    assert_eq!(v["area_fraction"], 16.0 / 1600.0);
    assert_eq!(v["particles"]["count"], 1);
    // The default E562 grid for 1 %: 100 points.
    assert_eq!(v["grid"], serde_json::json!([10, 10]));
}

#[test]
fn phase_refuses_a_constant_image_and_a_bad_grid() {
    let dir = tempdir();
    let flat = write_npy_f32(dir.path(), "flat.npy", &[8, 8], &[3.0; 64]);
    let out = run(&["phase", s(&flat)]);
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(e.contains("flat.npy") && e.contains("constant"), "{e}");
    // Said once (not once more as the error's cause).
    assert_eq!(e.matches("constant").count(), 1, "{e}");
    let out = run(&["phase", s(&flat), "--grid", "0x3"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("RxC"), "{}", stderr(&out));
    let z: Vec<f32> = (0..64).map(|i| (i % 2) as f32).collect();
    let board = write_npy_f32(dir.path(), "b.npy", &[8, 8], &z);
    let out = run(&["phase", s(&board), "--grid", "20x20"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("does not fit"), "{}", stderr(&out));
}

#[test]
fn phase_recovers_the_area_fraction_of_synthetic_carbide_micrographs() {
    let dir = tempdir();
    for (fraction, seed) in [("0.05", "3"), ("0.25", "4"), ("0.4", "5")] {
        let out = run(&[
            "synth",
            s(dir.path()),
            "--carbides",
            fraction,
            "--seed",
            seed,
            "--cols",
            "256",
            "--rows",
            "192",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let stem = format!("carbides_{fraction}_s{seed}");
        let truth = std::fs::read_to_string(dir.path().join(format!("{stem}.truth.csv"))).unwrap();
        let row: Vec<&str> = truth.lines().nth(1).unwrap().split(',').collect();
        let exact: f64 = row[1].parse().unwrap();
        // Exact in the noiseless image: round(f N) / N.
        let f: f64 = fraction.parse().unwrap();
        assert_eq!(exact, (f * 256.0 * 192.0).round() / (256.0 * 192.0));
        let image = dir.path().join(format!("{stem}.tif"));
        let v = json_of(&run(&["phase", s(&image), "--json"]));
        let measured = v["area_fraction"].as_f64().unwrap();
        // Blur and shot noise at the defaults: within 1 percentage point.
        assert!(
            (measured - exact).abs() < 0.01,
            "{fraction}: {measured} vs {exact}"
        );
        // The pixel size of the FEI metadata: 20 nm; the databar below the 192 scanned rows
        // (24 rows) is cropped by the metadata's ResolutionY.
        assert!((v["pixel_size_m"].as_f64().unwrap() - 20e-9).abs() < 1e-15);
        assert_eq!(v["height"].as_u64(), Some(192));
        let h = json_of(&run(&["heightfield", s(&image), "--json"]));
        assert_eq!(h["original_height"].as_u64(), Some(192 + 24), "{h}");
        assert_eq!(h["crop_method"].as_str(), Some("metadata"));
        assert_eq!(h["calibration_source"].as_str(), Some("fei-metadata"));
        assert_eq!(h["beam_voltage_v"].as_f64(), Some(15000.0));
    }
}

#[test]
fn analyze_summarises_each_specimens_fields_as_e562_asks() {
    let dir = tempdir();
    let images = dir.path().join("in");
    // Specimen A: three fields of 20 %; specimen B: one field of 10 %.
    for (fraction, seed, name) in [
        ("0.2", "1", "A_1"),
        ("0.2", "2", "A_2"),
        ("0.2", "3", "A_3"),
        ("0.1", "4", "B_1"),
    ] {
        let out = run(&[
            "synth",
            s(&images),
            "--carbides",
            fraction,
            "--seed",
            seed,
            "--cols",
            "128",
            "--rows",
            "96",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let stem = format!("carbides_{fraction}_s{seed}");
        std::fs::rename(
            images.join(format!("{stem}.tif")),
            images.join(format!("{name}.tif")),
        )
        .unwrap();
        std::fs::remove_file(images.join(format!("{stem}.truth.csv"))).unwrap();
    }
    let out_dir = dir.path().join("out");
    let out = run(&["analyze", s(&images), "--out", s(&out_dir), "-q"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let features = std::fs::read_to_string(out_dir.join("features.csv")).unwrap();
    let mut rd = csv::Reader::from_reader(features.as_bytes());
    let h = rd.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (pf, af) = (col("point_fraction"), col("area_fraction"));
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    let pp: Vec<f64> = rows[..3].iter().map(|r| r[pf].parse().unwrap()).collect();
    let aa: Vec<f64> = rows[..3].iter().map(|r| r[af].parse().unwrap()).collect();
    let text = std::fs::read_to_string(out_dir.join("specimens.csv")).unwrap();
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let sh = rd.headers().unwrap().clone();
    let sc = |n: &str| sh.iter().position(|c| c == n).unwrap();
    let spec: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(spec.len(), 2);
    assert_eq!((&spec[0][0], &spec[0][sc("fields")]), ("A", "3"));
    let num = |r: &csv::StringRecord, c: &str| r[sc(c)].parse::<f64>().unwrap();
    // E562: mean, sample sd, t(0.975, 2) = 4.302653 times s / sqrt(3).
    let mean = pp.iter().sum::<f64>() / 3.0;
    let sd = (pp.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    assert!((num(&spec[0], "point_fraction_mean") - mean).abs() < 1e-12);
    assert!((num(&spec[0], "point_fraction_sd") - sd).abs() < 1e-12);
    let ci = 4.302653 * sd / 3f64.sqrt();
    assert!((num(&spec[0], "point_fraction_ci95") - ci).abs() < 1e-6);
    assert!((num(&spec[0], "point_fraction_ci95_high") - (mean + ci)).abs() < 1e-6);
    assert!((num(&spec[0], "area_fraction_mean") - aa.iter().sum::<f64>() / 3.0).abs() < 1e-12);
    // One field: a mean, no interval.
    assert_eq!((&spec[1][0], &spec[1][sc("fields")]), ("B", "1"));
    assert_eq!(&spec[1][sc("point_fraction_ci95")], "");
}

#[test]
fn validate_scores_a_small_study_against_its_truth() {
    let dir = tempdir();
    let doc = dir.path().join("docs").join("validation.md");
    let out = run(&[
        "validate",
        "--out",
        s(&dir.path().join("work")),
        "--doc",
        s(&doc),
        "--specimens",
        "14",
        "--fields",
        "1",
        "--cols",
        "96",
        "--rows",
        "72",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let md = std::fs::read_to_string(&doc).unwrap();
    assert!(
        md.contains("--specimens 14 --fields 1 --cols 96 --rows 72"),
        "{md}"
    );
    for png in [
        "validation_models_article_features.png",
        "validation_models_area_fraction.png",
        "validation_area_fraction.png",
    ] {
        let bytes = std::fs::read(dir.path().join("docs").join(png)).unwrap();
        assert_eq!(&bytes[..4], b"\x89PNG", "{png}");
    }
    // Fourteen images, each with its truth; the joined table has the fourteen specimens.
    let truth = std::fs::read_to_string(dir.path().join("work/micrographs/truth.csv")).unwrap();
    assert_eq!(truth.lines().count(), 15);
    let joined = std::fs::read_to_string(dir.path().join("work/joined.csv")).unwrap();
    assert_eq!(joined.lines().count(), 15);
    assert!(joined.lines().next().unwrap().ends_with(",area_fraction"));
    // The area-fraction goal holds here too (the figure is the one on every image).
    let line = md
        .lines()
        .find(|l| l.starts_with("| area fraction within"))
        .unwrap();
    assert!(line.ends_with("| yes |"), "{line}");
}

fn csv_table(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

#[test]
fn the_particle_list_and_the_overlay_show_what_was_counted() {
    let dir = tempdir();
    let out = run(&["synth", s(dir.path()), "--carbides", "0.12", "--seed", "5"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let image = dir.path().join("carbides_0.12_s5.tif");
    let (csv, png) = (dir.path().join("p.csv"), dir.path().join("o.png"));
    let out = run(&[
        "phase",
        s(&image),
        "--json",
        "--particles",
        s(&csv),
        "--overlay",
        s(&png),
    ]);
    let v = json_of(&out);
    // A clean synthetic micrograph: nothing fragile about it.
    assert_eq!(v["warnings"], serde_json::json!([]), "{}", stderr(&out));
    let (header, rows) = csv_table(&csv);
    let col = |c: &str| header.iter().position(|h| h == c).unwrap();
    // One row per particle, ids 1..n; the areas add up to the phase's pixels exactly.
    assert_eq!(rows.len() as u64, v["particles"]["count"].as_u64().unwrap());
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[col("id")], (i + 1).to_string());
    }
    let area: u64 = rows
        .iter()
        .map(|r| r[col("area_px")].parse::<u64>().unwrap())
        .sum();
    let (w, h) = (v["width"].as_u64().unwrap(), v["height"].as_u64().unwrap());
    let fraction = v["area_fraction"].as_f64().unwrap();
    assert_eq!(area, (fraction * (w * h) as f64).round() as u64);
    let border = rows
        .iter()
        .filter(|r| r[col("touching_border")] == "true")
        .count();
    assert_eq!(
        border as u64,
        v["particles"]["touching_border"].as_u64().unwrap()
    );
    // Calibrated (the synthetic file states its pixel size): µm columns are the px ones scaled.
    let um = v["pixel_size_m"].as_f64().unwrap() * 1e6;
    for r in &rows {
        let (px, m) = (
            r[col("equivalent_diameter_px")].parse::<f64>().unwrap(),
            r[col("equivalent_diameter_um")].parse::<f64>().unwrap(),
        );
        assert!((px * um - m).abs() < 1e-12 * m.max(1.0));
        let a = r[col("area_px")].parse::<f64>().unwrap();
        assert!((px - (4.0 * a / std::f64::consts::PI).sqrt()).abs() < 1e-12);
    }
    // The overlay: the field enlarged to at least 640 pixels wide under a title band, with red
    // outlines inside and blue ones at the border, as many as there are particles of each kind.
    let img = image::open(&png).unwrap().to_rgb8();
    let k = 640u32.div_ceil(w as u32).clamp(1, 8);
    assert_eq!(img.dimensions(), (w as u32 * k, h as u32 * k + 46));
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    assert!(count([230, 30, 30]) > 0);
    assert_eq!(count([0, 160, 255]) > 0, border > 0);
    let title_ink = (0..46)
        .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0[0] < 128)
        .count();
    assert!(
        title_ink > 300,
        "the title's glyphs: {title_ink} dark pixels"
    );
}

#[test]
fn analyze_lists_every_particle_of_every_image_and_draws_the_phase() {
    let dir = tempdir();
    let input = dir.path().join("in");
    for seed in ["1", "2"] {
        let out = run(&["synth", s(&input), "--carbides", "0.1", "--seed", seed]);
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let out_dir = dir.path().join("out");
    let out = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out_dir),
        "--figures",
        "--nodes",
        "random:50",
        "-q",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, all) = csv_table(&out_dir.join("particles.csv"));
    let mut expected = Vec::new();
    for name in ["carbides_0.1_s1.tif", "carbides_0.1_s2.tif"] {
        assert!(out_dir.join(format!("{name}.phase.png")).is_file());
        // Each image's table is what `phase --particles` lists for it.
        let single = dir.path().join(format!("{name}.csv"));
        let p = run(&["phase", s(&input.join(name)), "--particles", s(&single)]);
        assert!(p.status.success(), "{}", stderr(&p));
        let (h, mut rows) = csv_table(&single);
        assert_eq!(h, header);
        for r in &mut rows {
            r[0] = name.to_string(); // phase names the path as given, analyze the batch's name
        }
        let rec: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out_dir.join(format!("{name}.json"))).unwrap())
                .unwrap();
        assert_eq!(
            rows.len() as u64,
            rec["result"]["phase"]["particles"]["count"]
                .as_u64()
                .unwrap()
        );
        expected.extend(rows);
    }
    assert_eq!(all, expected);
    // The report draws the specimen's diameter distribution.
    let r = run(&["report", s(&out_dir)]);
    assert!(r.status.success(), "{}", stderr(&r));
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    let section = html
        .split("id=\"particles\"")
        .nth(1)
        .expect("a particles section");
    assert!(section.contains("carbides: "), "one specimen, named");
    // specimens.csv pools the interior particles of the specimen's two fields.
    let (sh, specimens) = csv_table(&out_dir.join("specimens.csv"));
    let scol = |c: &str| sh.iter().position(|h| h == c).unwrap();
    assert_eq!(specimens.len(), 1, "{specimens:?}");
    let border = header.iter().position(|h| h == "touching_border").unwrap();
    let interior = all.iter().filter(|r| r[border] == "false").count();
    assert_eq!(specimens[0][scol("particles")], interior.to_string());
    assert_eq!(specimens[0][scol("equivalent_diameter_unit")], "um");
    let median: f64 = specimens[0][scol("equivalent_diameter_p50")]
        .parse()
        .unwrap();
    let d = header
        .iter()
        .position(|h| h == "equivalent_diameter_um")
        .unwrap();
    let mut ds: Vec<f64> = all
        .iter()
        .filter(|r| r[border] == "false")
        .map(|r| r[d].parse().unwrap())
        .collect();
    ds.sort_by(f64::total_cmp);
    let n = ds.len();
    let mid = if n % 2 == 1 {
        ds[n / 2]
    } else {
        (ds[n / 2 - 1] + ds[n / 2]) / 2.0
    };
    assert!((median - mid).abs() < 1e-12, "{median} vs {mid}");
}

/// `synth --carbides 0.03 --seed 2 --noise 0.2` into `dir`: 3 % carbides, 24 particles, under shot
/// noise of a fifth of full scale; returns the micrograph (its truth CSV beside it).
fn noisy_carbides(dir: &std::path::Path) -> std::path::PathBuf {
    let args = ["--carbides", "0.03", "--seed", "2", "--noise", "0.2"];
    let out = run(&[&["synth", s(dir)][..], &args].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    dir.join("carbides_0.03_s2.tif")
}

#[test]
fn denoising_and_a_background_fit_recover_a_noisy_micrograph_the_plain_threshold_misses() {
    let dir = tempdir();
    let image = noisy_carbides(dir.path());
    let truth = std::fs::read_to_string(dir.path().join("carbides_0.03_s2.truth.csv")).unwrap();
    let cells: Vec<&str> = truth.lines().nth(1).unwrap().split(',').collect();
    let (fraction, particles): (f64, u64) = (cells[1].parse().unwrap(), cells[2].parse().unwrap());
    let plain = json_of(&run(&["phase", s(&image), "--json"]));
    // The global threshold splits the noisy matrix: tens of points off, thousands of specks,
    // and a warning says so.
    assert!((plain["area_fraction"].as_f64().unwrap() - fraction).abs() > 0.1);
    assert!(plain["particles"]["count"].as_u64().unwrap() > 10 * particles);
    assert!(!plain["warnings"].as_array().unwrap().is_empty());
    let recipe = json_of(&run(&[
        "phase",
        s(&image),
        "--json",
        "--background",
        "poly:2",
        "--denoise",
        "gaussian:1",
        "--fill-holes",
        "--min-area",
        "3",
    ]));
    let got = recipe["area_fraction"].as_f64().unwrap();
    assert!((got - fraction).abs() < 0.005, "{got} vs {fraction}");
    assert_eq!(recipe["particles"]["count"].as_u64().unwrap(), particles);
    assert_eq!(recipe["warnings"], serde_json::json!([]));
    assert_eq!(
        recipe["preprocess"],
        serde_json::json!(["poly:2", "gaussian:1", "fill-holes", "min-area:3"])
    );
    // Bad specifications are refused by name.
    let bad = run(&["phase", s(&image), "--denoise", "gaussian:0"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(stderr(&bad).contains("gaussian:SIGMA"), "{}", stderr(&bad));
}

#[test]
fn the_carbide_preset_is_the_recipe_in_phase_and_analyze_and_typed_flags_beat_it() {
    let dir = tempdir();
    let input = dir.path().join("in");
    let image = noisy_carbides(&input);
    let flags = [
        "--background",
        "poly:2",
        "--denoise",
        "gaussian:auto",
        "--fill-holes",
        "--min-area",
        "3",
        "--split",
        "watershed",
    ];
    let mut explicit = vec!["phase", s(&image), "--json"];
    explicit.extend(flags);
    let by_flags = json_of(&run(&explicit));
    let by_preset = json_of(&run(&["phase", s(&image), "--json", "--preset", "carbide"]));
    assert_eq!(by_preset, by_flags);
    // analyze: the same phase, recorded as the carbide protocol.
    let out_dir = dir.path().join("out");
    let args = [
        "analyze",
        s(&input),
        "--out",
        s(&out_dir),
        "--preset",
        "carbide",
    ];
    // (The network's default options: any other is another protocol.)
    let r = run(&[&args[..], &["-q"]].concat());
    assert!(r.status.success(), "{}", stderr(&r));
    let rec: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("carbides_0.03_s2.tif.json")).unwrap())
            .unwrap();
    let p = &rec["parameters"];
    assert_eq!(
        (
            &p["background"],
            &p["denoise"],
            &p["fill_holes"],
            &p["min_area"],
            &p["split"]
        ),
        (
            &serde_json::json!("poly:2"),
            &serde_json::json!("gaussian:auto"),
            &serde_json::json!(true),
            &serde_json::json!(3),
            &serde_json::json!("watershed")
        )
    );
    let phase = &rec["result"]["phase"];
    assert_eq!(phase["area_fraction"], by_flags["area_fraction"]);
    assert_eq!(phase["particles"], by_flags["particles"]);
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("features.csv.protocol.json")).unwrap())
            .unwrap();
    assert_eq!(sidecar["protocol"], "carbide");
    // A filter typed at its default beats the preset: no minimum area, another protocol.
    let out2 = dir.path().join("out2");
    let r = run(&[
        "analyze",
        s(&input),
        "--out",
        s(&out2),
        "--preset",
        "carbide",
        "--min-area",
        "0",
        "-q",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let rec: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out2.join("carbides_0.03_s2.tif.json")).unwrap())
            .unwrap();
    assert!(
        rec["parameters"].get("min_area").is_none(),
        "{}",
        rec["parameters"]
    );
    assert_eq!(rec["parameters"]["background"], "poly:2");
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out2.join("features.csv.protocol.json")).unwrap())
            .unwrap();
    assert!(sidecar["protocol"].as_str().unwrap().starts_with("custom-"));
}
