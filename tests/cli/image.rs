//! End-to-end tests of `semvis heightfield`.

use crate::common::{json_of, micrograph, sem_dir, sem_file, semvis, tempdir};
use std::path::Path;
use std::process::Output;

fn heightfield(args: &[&str], image: &Path) -> Output {
    semvis()
        .arg("heightfield")
        .arg(image)
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn json_reports_size_calibration_crop_and_statistics() {
    let p = micrograph("fbm_h030_256x192_8bit_zeissbar.tif");
    let j = json_of(&heightfield(&["--json"], &p));
    assert_eq!(
        (j["width"].as_u64(), j["height"].as_u64()),
        (Some(256), Some(192))
    );
    assert_eq!(j["original_height"], 216);
    assert!((j["pixel_size_m"].as_f64().unwrap() - 1e-8).abs() < 1e-16);
    assert_eq!(j["calibration_source"], "tiff-resolution");
    assert_eq!(j["crop"]["method"], "detected");
    assert_eq!(j["crop"]["removed_bottom_rows"], 24);
    assert!(j["instrument"].is_null());
    // The generator maps the surface to 8 %..92 % of 255: min 20, max 235 exactly.
    assert_eq!(
        (j["min"].as_f64(), j["max"].as_f64()),
        (Some(20.0), Some(235.0))
    );
    let mean = j["mean"].as_f64().unwrap();
    assert!(mean > 20.0 && mean < 235.0);
    assert_eq!(j["warnings"], serde_json::json!([]));
}

#[test]
fn uncalibrated_is_null_in_json_and_said_plainly_in_text() {
    let p = micrograph("fbm_h050_256x192_8bit.png");
    let j = json_of(&heightfield(&["--json"], &p));
    assert!(j["pixel_size_m"].is_null());
    assert_eq!(j["calibration_source"], "uncalibrated");
    let out = heightfield(&[], &p);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("pixel size: uncalibrated"), "{text}");
    // --pixel-size calibrates it.
    let j = json_of(&heightfield(&["--json", "--pixel-size", "2.5e-9"], &p));
    assert_eq!(j["pixel_size_m"], 2.5e-9);
    assert_eq!(j["calibration_source"], "user");
}

#[test]
fn resample_level_and_saved_files() {
    let dir = tempdir();
    let p = micrograph("fbm_h070_256x192_16bit_feibar.tif");
    let npy = dir.path().join("h.npy");
    let png = dir.path().join("h.png");
    let j = json_of(&heightfield(
        &[
            "--json",
            "--resample",
            "128",
            "--level",
            "--save-npy",
            npy.to_str().unwrap(),
            "--save-png",
            png.to_str().unwrap(),
        ],
        &p,
    ));
    assert_eq!(
        (j["width"].as_u64(), j["height"].as_u64()),
        (Some(128), Some(96))
    );
    assert_eq!(j["resample_factor"], 2.0);
    assert!((j["pixel_size_m"].as_f64().unwrap() - 2e-8).abs() < 1e-15);
    assert!(
        j["mean"].as_f64().unwrap().abs() < 1e-2,
        "levelled: zero mean"
    );
    // The saved .npy reads back as the same field (a height field of its own).
    let back = json_of(&heightfield(&["--json"], &npy));
    assert_eq!(
        (back["width"].as_u64(), back["height"].as_u64()),
        (Some(128), Some(96))
    );
    assert!((back["min"].as_f64().unwrap() - j["min"].as_f64().unwrap()).abs() < 1e-3);
    assert!((back["max"].as_f64().unwrap() - j["max"].as_f64().unwrap()).abs() < 1e-3);
    let pj = json_of(&heightfield(&["--json"], &png));
    assert_eq!(
        (pj["min"].as_f64(), pj["max"].as_f64()),
        (Some(0.0), Some(65535.0))
    );
}

#[test]
fn crop_options_none_bottom_and_rectangle() {
    let p = micrograph("fbm_h030_256x192_8bit_zeissbar.tif");
    let j = json_of(&heightfield(&["--json", "--crop", "none"], &p));
    assert_eq!(j["height"], 216);
    let j = json_of(&heightfield(&["--json", "--crop", "bottom:16"], &p));
    assert_eq!(
        (j["height"].as_u64(), j["crop"]["method"].as_str()),
        (Some(200), Some("user"))
    );
    let j = json_of(&heightfield(&["--json", "--crop", "10,20,30,40"], &p));
    assert_eq!(
        (j["width"].as_u64(), j["height"].as_u64()),
        (Some(30), Some(40))
    );
    let out = heightfield(&["--crop", "sideways"], &p);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("auto, none, bottom:PX or x,y,w,h"));
}

#[test]
fn real_fei_file_reports_pixel_size_databar_and_warnings() {
    if sem_dir().is_none() {
        return;
    }
    if let Some(p) = sem_file("FEI-Helios-Ebeam-8bits.tif") {
        let j = json_of(&heightfield(&["--json"], &p));
        assert_eq!(j["pixel_size_m"], 3.3724e-6);
        assert_eq!(j["calibration_source"], "fei-metadata");
        assert_eq!(
            (j["height"].as_u64(), j["crop"]["method"].as_str()),
            (Some(442), Some("metadata"))
        );
        assert!(j["instrument"].as_str().unwrap().starts_with("FEI"));
    }
    if let Some(p) = sem_file("FEI-Helios-navcam-with-no-IRBeam-bad-floats.tif") {
        let out = heightfield(&["--json"], &p);
        let j = json_of(&out);
        assert!(j["pixel_size_m"].is_null());
        assert!(j["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("notafloat")));
        assert!(String::from_utf8_lossy(&out.stderr).contains("warning"));
    }
    if let Some(p) = sem_file("ZEISS_SEM_multipage.tif") {
        let j = json_of(&heightfield(
            &["--json", "--page", "2", "--resample", "256"],
            &p,
        ));
        assert_eq!(
            (j["page"].as_u64(), j["page_count"].as_u64()),
            (Some(2), Some(2))
        );
        assert_eq!(
            (j["width"].as_u64(), j["height"].as_u64()),
            (Some(256), Some(192))
        );
        assert!((j["pixel_size_m"].as_f64().unwrap() - 8.0 * 25.24e-6 / 2048.0).abs() < 1e-15);
    }
}

#[test]
fn bad_input_exits_non_zero_naming_the_file() {
    let dir = tempdir();
    let empty = dir.path().join("empty.tif");
    std::fs::write(&empty, b"").unwrap();
    let text = dir.path().join("readme.tif");
    std::fs::write(&text, b"hello, I am text\n").unwrap();
    for (p, words) in [
        (empty, "empty"),
        (text, "text"),
        (dir.path().join("absent.png"), "cannot read"),
    ] {
        let out = heightfield(&[], &p);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        assert!(err.contains(&name) && err.contains(words), "{err}");
    }
    let p = micrograph("fbm_h050_256x192_8bit.png");
    let out = heightfield(&["--max-pixels", "1000"], &p);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("256x192"));
}
