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
        // The pixel size of the resolution tags: 20 nm.
        assert!((v["pixel_size_m"].as_f64().unwrap() - 20e-9).abs() < 1e-15);
    }
}
