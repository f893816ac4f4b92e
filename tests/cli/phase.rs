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
