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

/// The exports for the surface tools read back by semvis as the same heights and pixel size: a
/// calibrated micrograph (10 nm in its resolution tags) and an uncalibrated one, which SDF
/// (lengths in metres, no "no unit") refuses.
#[test]
fn float_tiff_gsf_and_sdf_exports_read_back_exactly() {
    let dir = tempdir();
    for (name, calibrated) in [
        ("fbm_h070_256x192_16bit_feibar.tif", true),
        ("fbm_h050_256x192_8bit.png", false),
    ] {
        let p = micrograph(name);
        let path = |ext: &str| dir.path().join(format!("{name}.{ext}"));
        let s = |ext: &str| path(ext).to_str().unwrap().to_string();
        let formats: &[&str] = if calibrated {
            &["tiff", "gsf", "sdf"]
        } else {
            &["tiff", "gsf"]
        };
        let mut args = vec!["--json".to_string(), "--save-npy".into(), s("npy")];
        for ext in formats {
            args.extend([format!("--save-{ext}"), s(ext)]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let j = json_of(&heightfield(&args, &p));
        let pixel = j["pixel_size_m"].as_f64();
        assert_eq!(pixel.is_some(), calibrated, "{name}");
        let npy = std::fs::read(path("npy")).unwrap();
        if !calibrated {
            let o = heightfield(&["--save-sdf", &s("sdf")], &p);
            assert!(!o.status.success());
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(err.contains("SDF states lengths in metres"), "{err}");
            assert!(!path("sdf").exists(), "nothing half-written");
        }
        for ext in formats {
            let again = path(&format!("{ext}.npy"));
            let back = json_of(&heightfield(
                &["--json", "--save-npy", again.to_str().unwrap()],
                &path(ext),
            ));
            assert_eq!(back["width"], j["width"], "{name} .{ext}");
            assert_eq!(
                back["height"], j["height"],
                "{name} .{ext}: no databar cropped again"
            );
            assert_eq!(
                std::fs::read(&again).unwrap(),
                npy,
                "{name} .{ext}: the same heights"
            );
            match pixel {
                Some(px) => {
                    let got = back["pixel_size_m"].as_f64().unwrap();
                    assert!((got - px).abs() < 1e-8 * px, "{name} .{ext}: {got}");
                    let source = if *ext == "tiff" {
                        "tiff-resolution"
                    } else {
                        "file-header"
                    };
                    assert_eq!(back["calibration_source"], source);
                }
                None => assert!(back["pixel_size_m"].is_null(), "{name} .{ext}"),
            }
        }
        // The float TIFF carries ImageJ's calibration: the unit in its description.
        let tiff = std::fs::read(path("tiff")).unwrap();
        let has = |needle: &[u8]| tiff.windows(needle.len()).any(|w| w == needle);
        assert!(has(b"ImageJ=1.11a\n"));
        assert_eq!(has(b"unit=micron\n"), pixel.is_some(), "{name}");
    }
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

/// A grey 8-bit TIFF of `cols x rows` with the given ASCII tags (vendor metadata).
fn tagged_tiff(
    dir: &Path,
    name: &str,
    cols: usize,
    rows: usize,
    tags: &[(u16, &str)],
) -> std::path::PathBuf {
    use semvis::image::micrograph::{grey_tiff_bytes_tagged, BitDepth};
    let grey =
        ndarray::Array2::from_shape_fn((rows, cols), |(y, x)| ((x * 7 + y * 3) % 200) as u16);
    let bytes = grey_tiff_bytes_tagged(&grey, BitDepth::Eight, None, tags).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn tescan_and_hitachi_files_are_calibrated_with_their_acquisition_record() {
    // Minimal files built from the documented formats (no real Tescan or Hitachi file here).
    let dir = tempdir();
    let tescan = tagged_tiff(
        dir.path(),
        "tescan.tif",
        64,
        48,
        &[(
            50431,
            "[MAIN]\r\nDevice=VEGA3\r\nPixelSizeX=1.25e-007\r\nPixelSizeY=1.25e-007\r\nHV=20000\r\n\
             WD=0.015\r\nMagnification=1000\r\nDetector=BSE\r\nDate=2020-03-04\r\nTime=08:09:10\r\n",
        )],
    );
    let v = json_of(&heightfield(&["--json"], &tescan));
    assert_eq!(v["calibration_source"], "tescan-metadata");
    assert_eq!(v["pixel_size_m"].as_f64(), Some(1.25e-7));
    let a = &v["acquisition"];
    assert_eq!(a["magnification"].as_f64(), Some(1000.0));
    assert_eq!(a["beam_voltage_v"].as_f64(), Some(20000.0));
    assert_eq!(a["detector"], "BSE");
    assert_eq!(a["date_time"], "2020-03-04T08:09:10");
    assert_eq!(a["instrument"], "Tescan VEGA3");
    assert!(a["dwell_time_s"].is_null() && a["stage"]["tilt_deg"].is_null());

    let hitachi = tagged_tiff(dir.path(), "S1_hitachi.tif", 64, 48, &[]);
    std::fs::write(
        dir.path().join("S1_hitachi.txt"),
        "[SemImageFile]\r\nInstructName=SU8230\r\nDataSize=64x48\r\nPixelSize=250\r\n\
         AcceleratingVoltage=5000 Volt\r\nMagnification=500\r\nWorkingDistance=4000 um\r\n\
         SignalName=SE(L)\r\nDate=2021/07/08\r\nTime=16:17:18\r\n",
    )
    .unwrap();
    let v = json_of(&heightfield(&["--json"], &hitachi));
    assert_eq!(v["calibration_source"], "hitachi-sidecar");
    assert!((v["pixel_size_m"].as_f64().unwrap() - 250e-9).abs() < 1e-20);
    let a = &v["acquisition"];
    assert_eq!(a["magnification"].as_f64(), Some(500.0));
    assert_eq!(a["detector"], "SE(L)");
    assert!((a["working_distance_m"].as_f64().unwrap() - 4e-3).abs() < 1e-15);
    assert_eq!(a["date_time"], "2021-07-08T16:17:18");

    // analyze warns when one specimen's images were taken at other magnifications.
    let other = tagged_tiff(
        dir.path(),
        "S1_tescan.tif",
        64,
        48,
        &[(
            50431,
            "[MAIN]\r\nPixelSizeX=1e-7\r\nMagnification=2000\r\nDetector=SE(L)\r\n",
        )],
    );
    std::fs::remove_file(&tescan).unwrap();
    let out = semvis()
        .args(["analyze", dir.path().to_str().unwrap(), "--out"])
        .arg(dir.path().join("out"))
        .args(["--nodes", "random:50", "-q"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning: specimen S1: its images differ in magnification")
            && err.contains("S1_hitachi.tif 500x")
            && err.contains("S1_tescan.tif 2000x"),
        "{err}"
    );
    assert!(!err.contains("differ in detector"), "{err}");
    let _ = other;
}

#[test]
fn every_shared_real_file_reports_its_acquisition() {
    let Some(dir) = sem_dir() else {
        eprintln!("skipped: no shared SEM files (SEMVIS_SEM_DIR or ../shared/data/sem)");
        return;
    };
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().and_then(|e| e.to_str()) != Some("tif") {
            continue;
        }
        let v = json_of(&heightfield(&["--json"], &p));
        let a = &v["acquisition"];
        assert!(a.is_object(), "{}: {v}", p.display());
        for key in [
            "magnification",
            "beam_voltage_v",
            "beam_current_a",
            "working_distance_m",
            "dwell_time_s",
            "detector",
            "stage",
            "date_time",
            "instrument",
            "serial",
        ] {
            assert!(a.get(key).is_some(), "{}: no {key}", p.display());
        }
        // Every shared file (Zeiss and FEI) states its date and instrument.
        assert!(
            a["date_time"].as_str().is_some_and(|d| d.len() == 19),
            "{}: {a}",
            p.display()
        );
        assert!(a["instrument"].is_string(), "{}", p.display());
        seen += 1;
    }
    assert!(seen >= 5, "{seen} files");
}
