//! Every real micrograph in ../shared/data/sem/ beside the repository (or in the folder named by
//! SEMVIS_SEM_DIR) reads with the pixel size its metadata states and its databar removed. Skips
//! (with a message) when the folder is absent, as in a fresh clone.

use semvis_image::{read_height_field, CalibrationSource, CropMethod, CropSpec, ReadOptions};
use std::path::PathBuf;

/// The folder of the real SEM files: `SEMVIS_SEM_DIR` if set, else `../shared/data/sem` beside the
/// repository (this crate's manifest folder is `crates/semvis-image`, two levels below it).
fn sem_dir() -> PathBuf {
    match std::env::var_os("SEMVIS_SEM_DIR") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sem"),
    }
}

fn sem(name: &str) -> Option<PathBuf> {
    let p = sem_dir().join(name);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is absent (real SEM files live in ../shared/data/sem, or where \
             SEMVIS_SEM_DIR says)",
            p.display()
        );
        None
    }
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn zeiss_512_pixel_size_is_width_over_columns_and_the_data_zone_is_cut() {
    let Some(p) = sem("test_tiff_Zeiss_SEM_512pix.tif") else {
        return;
    };
    let f = read_height_field(&p, &ReadOptions::default()).unwrap();
    // Width = 5.965 µm over 512 columns; RosettaSciIO's test expects 0.011649976 µm.
    let px = f.pixel_size_m.unwrap();
    assert!(rel(px, 5.965e-6 / 512.0) < 1e-12, "{px}");
    assert!(rel(px, 0.011649976e-6) < 2e-4, "{px}");
    assert_eq!(f.provenance.calibration_source, CalibrationSource::Zeiss);
    // The info box's black top frame line is row 350 of 384.
    assert_eq!((f.width(), f.height()), (512, 350));
    assert_eq!(f.provenance.crop.method, CropMethod::Detected);
    assert_eq!(f.provenance.crop.removed_bottom_rows, 34);
    assert!(f.provenance.format.contains("palette"));
    // "Pixel Size = 5.825 nm" refers to another frame: a warning, not the answer.
    assert!(
        f.warnings.iter().any(|w| w.contains("Pixel Size")),
        "{:?}",
        f.warnings
    );
    assert!(f
        .provenance
        .instrument
        .as_deref()
        .unwrap()
        .starts_with("Zeiss"));
}

#[test]
fn zeiss_1k_reads_2_677_mm_over_1024_and_cuts_the_info_box() {
    let Some(p) = sem("test_tiff_Zeiss_SEM_1k.tif") else {
        return;
    };
    let f = read_height_field(&p, &ReadOptions::default()).unwrap();
    let px = f.pixel_size_m.unwrap();
    assert!(rel(px, 2.677e-3 / 1024.0) < 1e-12, "{px}");
    assert!(
        rel(px, 2.614514e-6) < 2e-4,
        "RosettaSciIO: 2.614514 µm, got {px}"
    );
    assert_eq!((f.width(), f.height()), (1024, 691));
    assert_eq!(f.provenance.crop.method, CropMethod::Detected);
    assert_eq!(f.provenance.instrument.as_deref(), Some("Zeiss Merlin"));
    // The kept part is real microstructure, not the white box.
    let (lo, hi, mean) = f.min_max_mean().unwrap();
    assert!(lo < hi && mean > 20.0 && mean < 235.0, "{lo} {hi} {mean}");
    // With --crop none the whole stored frame is kept.
    let full = read_height_field(
        &p,
        &ReadOptions {
            crop: CropSpec::None,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!((full.width(), full.height()), (1024, 768));
}

#[test]
fn zeiss_multipage_reads_page_1_and_2_and_refuses_page_3() {
    let Some(p) = sem("ZEISS_SEM_multipage.tif") else {
        return;
    };
    let mut pages = Vec::new();
    for page in [1, 2] {
        let f = read_height_field(
            &p,
            &ReadOptions {
                page,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(
            (f.width(), f.height()),
            (2048, 1536),
            "page {page}: no data zone"
        );
        assert_eq!((f.provenance.page, f.provenance.page_count), (page, 2));
        // Width = 25.24 µm / 2048 = 12.32 nm, agreeing with "Image Pixel Size = 12.33 nm".
        assert!(rel(f.pixel_size_m.unwrap(), 25.24e-6 / 2048.0) < 1e-12);
        assert_eq!(f.provenance.instrument.as_deref(), Some("Zeiss Auriga 60"));
        pages.push(f.heights);
    }
    assert_ne!(pages[0], pages[1], "the two pages are different images");
    let err = read_height_field(
        &p,
        &ReadOptions {
            page: 3,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("ZEISS_SEM_multipage.tif") && err.contains("2 pages"),
        "{err}"
    );
}

#[test]
fn fei_8_and_16_bit_use_scan_pixel_width_and_resolution_y() {
    for (name, bits) in [
        ("FEI-Helios-Ebeam-8bits.tif", 8),
        ("FEI-Helios-Ebeam-16bits.tif", 16),
    ] {
        let Some(p) = sem(name) else { return };
        let f = read_height_field(&p, &ReadOptions::default()).unwrap();
        assert!(rel(f.pixel_size_m.unwrap(), 3.3724e-6) < 1e-12, "{name}");
        assert_eq!(f.provenance.calibration_source, CalibrationSource::Fei);
        // [Image] ResolutionY = 442 of 471 stored rows: 29 databar rows (= DatabarHeight).
        assert_eq!((f.width(), f.height()), (512, 442), "{name}");
        assert_eq!(f.provenance.crop.method, CropMethod::Metadata);
        assert_eq!(f.provenance.crop.removed_bottom_rows, 29);
        assert!(
            f.provenance.format.contains(&format!("{bits}-bit grey")),
            "{}",
            f.provenance.format
        );
        // The scanned area of these files is blank (all zeros): a constant field.
        assert_eq!(f.min_max_mean(), Some((0.0, 0.0, 0.0)));
        assert_eq!(f.provenance.beam_voltage_v, Some(5000.0));
        assert!(f.warnings.is_empty(), "{:?}", f.warnings);
    }
}

#[test]
fn fei_navcam_uses_irbeam_hfw_over_resolution_x() {
    let Some(p) = sem("FEI-Helios-navcam.tif") else {
        return;
    };
    let f = read_height_field(&p, &ReadOptions::default()).unwrap();
    // [IRBeam] HFW = 0.202732 m over 768 columns; RosettaSciIO expects 0.2640 mm.
    let px = f.pixel_size_m.unwrap();
    assert!(rel(px, 0.202732 / 768.0) < 1e-12, "{px}");
    assert!(rel(px, 0.2640e-3) < 1e-3);
    assert_eq!((f.width(), f.height()), (768, 512));
    assert_eq!(f.provenance.crop.removed_bottom_rows, 39);
}

#[test]
fn fei_bad_floats_warn_and_still_read() {
    let Some(p) = sem("FEI-Helios-navcam-with-no-IRBeam-bad-floats.tif") else {
        return;
    };
    let f = read_height_field(&p, &ReadOptions::default()).unwrap();
    assert_eq!(
        f.pixel_size_m, None,
        "no [IRBeam] section: the metadata states no pixel size"
    );
    assert_eq!(
        f.provenance.calibration_source,
        CalibrationSource::Uncalibrated
    );
    assert_eq!((f.width(), f.height()), (768, 512));
    let all = f.warnings.join("\n");
    assert!(all.contains("HV=\"notafloat\""), "{all}");
    assert!(all.contains("WorkingDistance=\"notafloat\""), "{all}");
    assert!(all.contains("IRBeam"), "{all}");
    // A user pixel size calibrates it.
    let g = read_height_field(
        &p,
        &ReadOptions {
            pixel_size_m: Some(2e-4),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(
        (g.pixel_size_m, g.provenance.calibration_source),
        (Some(2e-4), CalibrationSource::User)
    );
}

#[test]
fn databar_detection_alone_agrees_with_the_metadata_on_fei_files() {
    use semvis_image::crop::detect_databar;
    let none = ReadOptions {
        crop: CropSpec::None,
        ..Default::default()
    };
    for (name, top) in [
        ("FEI-Helios-Ebeam-8bits.tif", Some(442)),
        ("FEI-Helios-Ebeam-16bits.tif", Some(442)),
        // The navcam databar is blank like its scanned area: one constant image, nothing to find.
        ("FEI-Helios-navcam.tif", None),
        ("test_tiff_Zeiss_SEM_1k.tif", Some(691)),
        ("test_tiff_Zeiss_SEM_512pix.tif", Some(350)),
    ] {
        let Some(p) = sem(name) else { return };
        let f = read_height_field(&p, &none).unwrap();
        assert_eq!(detect_databar(f.heights.view()), top, "{name}");
    }
}
