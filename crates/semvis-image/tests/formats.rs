//! Round trips through files written here (palette TIFF via the `tiff` crate, PNG/BMP/JPEG via
//! `image`, `.npy` via `ndarray-npy`, the project's synthetic micrographs) and the bad-input list.

use ndarray::Array2;
use semvis_image::micrograph::{
    encode_micrograph, BitDepth, DatabarStyle, FileFormat, MicrographSpec,
};
use semvis_image::{
    export, read_height_field, CalibrationSource, CropMethod, CropSpec, ImageError, ReadOptions,
};
use std::path::{Path, PathBuf};
use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// An 8-bit palette TIFF: indices plus a ColorMap (R[256], G[256], B[256], 16-bit each) and an
/// optional extra tag.
fn palette_tiff(w: u32, h: u32, idx: &[u8], map: &[u16], extra: Option<(u16, &[u8])>) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out).unwrap();
    let mut img = enc.new_image::<colortype::Gray8>(w, h).unwrap();
    img.encoder()
        .write_tag(Tag::PhotometricInterpretation, 3u16)
        .unwrap();
    img.encoder().write_tag(Tag::ColorMap, map).unwrap();
    if let Some((tag, bytes)) = extra {
        img.encoder().write_tag(Tag::Unknown(tag), bytes).unwrap();
    }
    img.write_data(idx).unwrap();
    out.into_inner()
}

fn grey_map() -> Vec<u16> {
    let g: Vec<u16> = (0..256u32).map(|i| (i * 257) as u16).collect();
    [g.clone(), g.clone(), g].concat()
}

fn read(p: &Path) -> Result<semvis_image::HeightField, ImageError> {
    read_height_field(
        p,
        &ReadOptions {
            crop: CropSpec::None,
            ..Default::default()
        },
    )
}

#[test]
fn palette_tiff_round_trips_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (37u32, 23u32);
    let idx: Vec<u8> = (0..w * h).map(|i| ((i * 97 + i / 7) % 256) as u8).collect();
    let p = write(
        dir.path(),
        "pal.tif",
        &palette_tiff(w, h, &idx, &grey_map(), None),
    );
    let f = read(&p).unwrap();
    assert_eq!(f.provenance.format, "TIFF 8-bit palette");
    let expect = Array2::from_shape_vec(
        (h as usize, w as usize),
        idx.iter().map(|&i| i as f32).collect(),
    )
    .unwrap();
    assert_eq!(f.heights, expect);
}

#[test]
fn colour_palette_entries_become_bt709_luma() {
    let dir = tempfile::tempdir().unwrap();
    // Entry 0 pure red, 1 pure green, 2 pure blue, 3 a grey, the rest black.
    let mut map = vec![0u16; 768];
    map[0] = 65535;
    map[256 + 1] = 65535;
    map[512 + 2] = 65535;
    for c in 0..3 {
        map[c * 256 + 3] = 100 * 257;
    }
    let p = write(
        dir.path(),
        "c.tif",
        &palette_tiff(4, 2, &[0, 1, 2, 3, 3, 2, 1, 0], &map, None),
    );
    let f = read(&p).unwrap();
    let want = [0.2126 * 255.0, 0.7152 * 255.0, 0.0722 * 255.0, 100.0];
    for (x, &v) in want.iter().enumerate() {
        assert!(
            (f.heights[[0, x]] as f64 - v).abs() < 1e-3,
            "{x}: {}",
            f.heights[[0, x]]
        );
    }
}

#[test]
fn zeiss_tag_with_latin1_micro_sign_calibrates() {
    let dir = tempfile::tempdir().unwrap();
    let text = b"0\r\n5.8e-009\r\nAP_WIDTH\r\nWidth = 6.400 \xb5m\r\nSem = Test\r\n\0";
    let idx = vec![7u8; 64 * 48];
    let p = write(
        dir.path(),
        "z.tif",
        &palette_tiff(64, 48, &idx, &grey_map(), Some((34118, text))),
    );
    let f = read_height_field(&p, &ReadOptions::default()).unwrap();
    assert!((f.pixel_size_m.unwrap() - 6.4e-6 / 64.0).abs() < 1e-18);
    assert_eq!(f.provenance.calibration_source, CalibrationSource::Zeiss);
    assert_eq!(f.provenance.instrument.as_deref(), Some("Zeiss Test"));
    // Constant image: nothing detected, nothing cropped.
    assert_eq!(
        (f.height(), f.provenance.crop.method),
        (48, CropMethod::None)
    );
}

#[test]
fn rgb_png_and_grey_bmp_and_jpeg_read() {
    let dir = tempfile::tempdir().unwrap();
    let rgb = image::RgbImage::from_fn(5, 3, |x, y| {
        image::Rgb([(x * 50) as u8, (y * 100) as u8, 200])
    });
    let p = dir.path().join("c.png");
    rgb.save(&p).unwrap();
    let f = read(&p).unwrap();
    for (x, y, px) in rgb.enumerate_pixels() {
        let want = 0.2126 * px[0] as f64 + 0.7152 * px[1] as f64 + 0.0722 * px[2] as f64;
        assert!((f.heights[[y as usize, x as usize]] as f64 - want).abs() < 1e-3);
    }
    let grey = image::GrayImage::from_fn(6, 4, |x, y| image::Luma([(x * 40 + y) as u8]));
    let b = dir.path().join("g.bmp");
    grey.save(&b).unwrap();
    let f = read(&b).unwrap();
    assert_eq!(f.heights[[3, 5]], 203.0);
    assert_eq!((f.width(), f.height()), (6, 4));
    let j = dir.path().join("g.jpg");
    image::GrayImage::from_pixel(16, 8, image::Luma([120]))
        .save(&j)
        .unwrap();
    let f = read(&j).unwrap();
    assert!(
        f.heights.iter().all(|&v| (v - 120.0).abs() <= 2.0),
        "JPEG of a constant is ~constant"
    );
}

#[test]
fn npy_float_and_integer_arrays_are_height_fields() {
    use ndarray_npy::write_npy;
    let dir = tempfile::tempdir().unwrap();
    let a = Array2::from_shape_fn((3, 4), |(y, x)| x as f64 * 0.5 - y as f64);
    let p = dir.path().join("a.npy");
    write_npy(&p, &a).unwrap();
    let f = read_height_field(&p, &ReadOptions::default()).unwrap();
    assert_eq!(f.heights, a.mapv(|v| v as f32));
    let i = Array2::from_shape_fn((2, 5), |(y, x)| (x * 1000) as i32 - y as i32);
    let q = dir.path().join("i.npy");
    write_npy(&q, &i).unwrap();
    assert_eq!(
        read_height_field(&q, &ReadOptions::default())
            .unwrap()
            .heights,
        i.mapv(|v| v as f32)
    );
    // NaN and 3D arrays are refused with the file named.
    let mut n = a.clone();
    n[[1, 2]] = f64::NAN;
    let r = dir.path().join("nan.npy");
    write_npy(&r, &n).unwrap();
    let e = read_height_field(&r, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("nan.npy") && e.contains("row 1, column 2"),
        "{e}"
    );
    let t = dir.path().join("t.npy");
    write_npy(&t, &ndarray::Array3::<f32>::zeros((2, 2, 2))).unwrap();
    let e = read_height_field(&t, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.npy") && e.contains("3 dimensions"), "{e}");
}

#[test]
fn float_tiffs_read_exactly_and_nan_or_infinity_is_refused() {
    let tiff_of = |v: &[f32]| {
        let mut out = std::io::Cursor::new(Vec::new());
        TiffEncoder::new(&mut out)
            .unwrap()
            .write_image::<colortype::Gray32Float>(4, 3, v)
            .unwrap();
        out.into_inner()
    };
    let p = Path::new("float.tif");
    let mut v: Vec<f32> = (0..12).map(|i| i as f32 * 0.25 - 1.0).collect();
    let f =
        semvis_image::height_field_from_bytes(p, &tiff_of(&v), &ReadOptions::default()).unwrap();
    assert_eq!(f.heights.as_slice().unwrap(), &v[..]);
    assert_eq!(f.provenance.format, "TIFF 32-bit grey");
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        v[6] = bad; // row 1, column 2
        let err = semvis_image::height_field_from_bytes(p, &tiff_of(&v), &ReadOptions::default())
            .unwrap_err();
        assert!(
            matches!(err, ImageError::NonFinite { row: 1, col: 2, .. }),
            "{err}"
        );
        assert!(err.to_string().starts_with("float.tif: "), "{err}");
    }
}

#[test]
fn exports_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = semvis_image::HeightField::new(Array2::from_shape_fn((4, 6), |(y, x)| {
        (x * x) as f32 - 2.5 * y as f32
    }));
    let npy = dir.path().join("e.npy");
    std::fs::write(&npy, export::to_npy_bytes(&f).unwrap()).unwrap();
    assert_eq!(
        read_height_field(&npy, &ReadOptions::default())
            .unwrap()
            .heights,
        f.heights
    );
    let (png, (lo, hi)) = export::to_png16_bytes(&f).unwrap();
    assert_eq!((lo, hi), (-7.5, 25.0));
    let back = image::load_from_memory(&png).unwrap().into_luma16();
    for ((y, x), &v) in f.heights.indexed_iter() {
        let g = back.get_pixel(x as u32, y as u32)[0] as f64;
        assert!(
            (lo + g / 65535.0 * (hi - lo) - v as f64).abs() <= 0.5 * (hi - lo) / 65535.0 + 1e-9
        );
    }
    f.heights.fill(3.0);
    let (png, _) = export::to_png16_bytes(&f).unwrap();
    assert!(image::load_from_memory(&png)
        .unwrap()
        .into_luma16()
        .pixels()
        .all(|p| p[0] == 0));
}

#[test]
fn synthetic_micrographs_round_trip_and_lose_their_databar() {
    let dir = tempfile::tempdir().unwrap();
    for (bits, fmt, style) in [
        (BitDepth::Sixteen, FileFormat::Tiff, DatabarStyle::ZeissBox),
        (BitDepth::Eight, FileFormat::Tiff, DatabarStyle::FeiBand),
        (BitDepth::Eight, FileFormat::Png, DatabarStyle::ZeissBox),
        (BitDepth::Sixteen, FileFormat::Png, DatabarStyle::FeiBand),
    ] {
        let spec = MicrographSpec {
            rows: 60,
            cols: 80,
            hurst: 0.7,
            seed: 9,
            bits,
            databar_rows: 12,
            databar_style: style,
            pixel_size_m: Some(5e-9),
            ..Default::default()
        };
        let (bytes, grey) = encode_micrograph(&spec, fmt).unwrap();
        let p = write(
            dir.path(),
            &format!("s.{}", if fmt == FileFormat::Png { "png" } else { "tif" }),
            &bytes,
        );
        let full = read(&p).unwrap();
        assert_eq!(
            full.heights,
            grey.mapv(f32::from),
            "{bits:?} {fmt:?}: exact grey levels"
        );
        let f = read_height_field(&p, &ReadOptions::default()).unwrap();
        assert_eq!(
            (f.width(), f.height()),
            (80, 60),
            "{bits:?} {fmt:?} {style:?}: databar removed"
        );
        assert_eq!(f.provenance.crop.method, CropMethod::Detected);
        if fmt == FileFormat::Tiff {
            assert_eq!(
                f.provenance.calibration_source,
                CalibrationSource::TiffResolution
            );
            assert!((f.pixel_size_m.unwrap() - 5e-9).abs() / 5e-9 < 1e-8);
        } else {
            assert_eq!(f.pixel_size_m, None);
        }
        // Without a databar nothing is cut.
        let (bytes, _) = encode_micrograph(
            &MicrographSpec {
                databar_rows: 0,
                ..spec
            },
            fmt,
        )
        .unwrap();
        let q = write(
            dir.path(),
            &format!("n.{}", if fmt == FileFormat::Png { "png" } else { "tif" }),
            &bytes,
        );
        let g = read_height_field(&q, &ReadOptions::default()).unwrap();
        assert_eq!(
            (g.height(), g.provenance.crop.method),
            (60, CropMethod::None)
        );
    }
}

#[test]
fn options_crop_resample_level_and_limits() {
    let dir = tempfile::tempdir().unwrap();
    let spec = MicrographSpec {
        rows: 64,
        cols: 96,
        databar_rows: 8,
        ..Default::default()
    };
    let (bytes, grey) = encode_micrograph(&spec, FileFormat::Tiff).unwrap();
    let p = write(dir.path(), "o.tif", &bytes);
    let opts = |crop, resample, level| ReadOptions {
        crop,
        resample,
        level,
        ..Default::default()
    };
    let f = read_height_field(
        &p,
        &opts(
            CropSpec::Rect {
                x: 10,
                y: 5,
                w: 20,
                h: 30,
            },
            None,
            false,
        ),
    )
    .unwrap();
    assert_eq!(f.heights[[0, 0]], grey[[5, 10]] as f32);
    assert_eq!(
        (f.width(), f.height(), f.provenance.crop.removed_bottom_rows),
        (20, 30, 37)
    );
    let f = read_height_field(&p, &opts(CropSpec::Bottom(8), Some(48), false)).unwrap();
    assert_eq!(
        (f.width(), f.height(), f.provenance.resample_factor),
        (48, 32, 2.0)
    );
    let mean_in: f64 = grey
        .slice(ndarray::s![..64, ..])
        .iter()
        .map(|&v| v as f64)
        .sum::<f64>()
        / (64.0 * 96.0);
    assert!(
        (f.mean().unwrap() - mean_in).abs() < 1e-3,
        "block averaging preserves the mean"
    );
    let f = read_height_field(&p, &opts(CropSpec::Auto, None, true)).unwrap();
    assert!(f.mean().unwrap().abs() < 1e-3 && f.provenance.levelled);
    let e = read_height_field(
        &p,
        &ReadOptions {
            max_pixels: 1000,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ImageError::TooLarge {
                width: 96,
                height: 72,
                ..
            }
        ),
        "{e}"
    );
    let e = read_height_field(
        &p,
        &ReadOptions {
            pixel_size_m: Some(-1.0),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("o.tif"), "{e}");
}

/// A classic little-endian TIFF header with one IFD declaring `w` x `h` 8-bit grey pixels in one
/// strip of `strip_bytes` at offset 8 (the strip itself is not written).
fn header_only_tiff(w: u32, h: u32, strip_bytes: u32) -> Vec<u8> {
    let entries: [(u16, u16, u32, u32); 7] = [
        (256, 4, 1, w),
        (257, 4, 1, h),
        (258, 3, 1, 8),
        (262, 3, 1, 1),
        (273, 4, 1, 8),
        (278, 4, 1, h),
        (279, 4, 1, strip_bytes),
    ];
    let mut b = b"II*\0".to_vec();
    b.extend_from_slice(&8u32.to_le_bytes());
    b.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, typ, count, value) in entries {
        b.extend_from_slice(&tag.to_le_bytes());
        b.extend_from_slice(&typ.to_le_bytes());
        b.extend_from_slice(&count.to_le_bytes());
        if typ == 3 {
            b.extend_from_slice(&(value as u16).to_le_bytes());
            b.extend_from_slice(&[0, 0]);
        } else {
            b.extend_from_slice(&value.to_le_bytes());
        }
    }
    b.extend_from_slice(&0u32.to_le_bytes());
    b
}

#[test]
fn bad_input_gives_clear_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let check = |p: &Path, opts: &ReadOptions, words: &[&str]| {
        let e = read_height_field(p, opts).expect_err("must fail");
        let msg = e.to_string();
        let name = p.file_name().unwrap().to_string_lossy();
        assert!(msg.contains(&*name), "message must name the file: {msg}");
        for w in words {
            assert!(msg.contains(w), "{msg:?} should say {w:?}");
        }
        e
    };
    let d = ReadOptions::default();
    // Zero bytes.
    let p = write(dir.path(), "empty.tif", b"");
    assert!(matches!(
        check(&p, &d, &["empty"]),
        ImageError::Empty { .. }
    ));
    // Truncated TIFF: a real one cut in half.
    let (bytes, _) = encode_micrograph(&MicrographSpec::default(), FileFormat::Tiff).unwrap();
    let p = write(dir.path(), "cut.tif", &bytes[..bytes.len() / 2]);
    assert!(matches!(
        check(&p, &d, &["truncated"]),
        ImageError::Truncated { .. }
    ));
    // A header alone, cut inside the IFD.
    let p = write(dir.path(), "cut2.tif", &header_only_tiff(10, 10, 100)[..20]);
    assert!(matches!(
        check(&p, &d, &["truncated"]),
        ImageError::Truncated { .. }
    ));
    // Text named .tif.
    let p = write(
        dir.path(),
        "notes.tif",
        b"This is not an image.\nJust text.\n",
    );
    assert!(matches!(
        check(&p, &d, &["text"]),
        ImageError::Format { .. }
    ));
    // 1x1 image.
    let p = dir.path().join("one.png");
    image::GrayImage::from_pixel(1, 1, image::Luma([5]))
        .save(&p)
        .unwrap();
    assert!(matches!(
        check(&p, &d, &["1x1", "at least 2x2"]),
        ImageError::TooSmall { .. }
    ));
    // Too small after cropping.
    let p = dir.path().join("small.png");
    image::GrayImage::from_fn(10, 10, |x, y| image::Luma([(x + y) as u8]))
        .save(&p)
        .unwrap();
    let crop = ReadOptions {
        crop: CropSpec::Bottom(9),
        ..Default::default()
    };
    assert!(matches!(
        check(&p, &crop, &["10x1", "after cropping"]),
        ImageError::TooSmall { .. }
    ));
    let crop = ReadOptions {
        crop: CropSpec::Bottom(10),
        ..Default::default()
    };
    check(&p, &crop, &["removes all 10 rows"]);
    // 100000 x 100000 declared: refused from the header (the file is ~100 bytes).
    let p = write(
        dir.path(),
        "huge.tif",
        &header_only_tiff(100_000, 100_000, 10_000_000),
    );
    assert!(matches!(
        check(&p, &d, &["100000x100000", "raise the pixel limit"]),
        ImageError::TooLarge {
            width: 100_000,
            height: 100_000,
            ..
        }
    ));
    // A file too big for any image within the pixel limit is refused before it is read.
    let p = write(dir.path(), "big.bin", &vec![0u8; 70 << 20]);
    let tiny = ReadOptions {
        max_pixels: 100,
        ..Default::default()
    };
    assert!(matches!(
        check(&p, &tiny, &["73400320 bytes", "raise the pixel limit"]),
        ImageError::FileTooLarge { .. }
    ));
    // Declared strip beyond the end of the file.
    let p = write(dir.path(), "short.tif", &header_only_tiff(100, 100, 10_000));
    assert!(matches!(
        check(&p, &d, &["truncated"]),
        ImageError::Truncated { .. }
    ));
    // Unreadable: missing file, and a directory.
    let p = dir.path().join("missing.tif");
    assert!(matches!(
        check(&p, &d, &["cannot read"]),
        ImageError::Io { .. }
    ));
    let p = dir.path().join("adir.tif");
    std::fs::create_dir(&p).unwrap();
    assert!(matches!(
        check(&p, &d, &["cannot read"]),
        ImageError::Io { .. }
    ));
    // Page out of range on a one-page file.
    let p = write(dir.path(), "one.tif", &bytes);
    check(
        &p,
        &ReadOptions {
            page: 2,
            ..Default::default()
        },
        &["page 2", "1 page"],
    );
}

#[test]
fn databar_detection_holds_across_seeds_hurst_and_styles() {
    use semvis_image::crop::detect_databar;
    use semvis_image::micrograph::{micrograph_grey, SurfaceKind};
    for seed in 0..12u64 {
        for (hurst, surface) in [
            (0.2, SurfaceKind::RowCutPath),
            (0.8, SurfaceKind::RowCutPath),
            (0.5, SurfaceKind::Spectral),
        ] {
            for style in [DatabarStyle::ZeissBox, DatabarStyle::FeiBand] {
                for bar in [0usize, 9, 20] {
                    let spec = MicrographSpec {
                        rows: 70,
                        cols: 90,
                        hurst,
                        seed,
                        surface,
                        databar_rows: bar,
                        databar_style: style,
                        ..Default::default()
                    };
                    let g = micrograph_grey(&spec).unwrap().mapv(f32::from);
                    let want = (bar > 0).then_some(70);
                    assert_eq!(detect_databar(g.view()), want, "{spec:?}");
                }
            }
        }
    }
}

#[test]
fn every_truncation_and_many_byte_flips_give_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let spec = MicrographSpec {
        rows: 12,
        cols: 16,
        databar_rows: 4,
        ..Default::default()
    };
    for format in [FileFormat::Tiff, FileFormat::Png] {
        let (bytes, _) = encode_micrograph(&spec, format).unwrap();
        let p = dir.path().join("mangled.img");
        // Every proper prefix is an error (the TIFF directory and the PNG end chunk come last).
        for len in 0..bytes.len() {
            std::fs::write(&p, &bytes[..len]).unwrap();
            let e = read_height_field(&p, &ReadOptions::default())
                .map(|_| format!("{format:?} prefix of {len} of {} bytes read", bytes.len()))
                .expect_err("a truncated file must not read");
            assert!(e.to_string().contains("mangled.img"), "{e}");
        }
        // Deterministic byte flips: whatever happens, no panic and no non-finite height.
        let mut state = 0x9e3779b97f4a7c15u64;
        for _ in 0..400 {
            let mut m = bytes.clone();
            for _ in 0..3 {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let at = (state % m.len() as u64) as usize;
                m[at] ^= (state >> 32) as u8 | 1;
            }
            std::fs::write(&p, &m).unwrap();
            if let Ok(f) = read_height_field(&p, &ReadOptions::default()) {
                assert!(f.heights.iter().all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn jeol_sidecar_calibrates_and_crops_the_databar() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::GrayImage::from_fn(64, 56, |x, y| {
        image::Luma([if y < 48 { (x * 3 + y) as u8 } else { 0 }])
    });
    let p = dir.path().join("jeol.bmp");
    img.save(&p).unwrap();
    // Latin-1 text, as JEOL writes it (0xB5 = micro sign in a comment line).
    let mut txt =
        b"$CM_FORMAT JEOL/SEM\r\n$CM_INSTRUMENT JSM-7600F\r\n$CM_COMMENT 5\xb5m\r\n".to_vec();
    txt.extend_from_slice(
        b"$CM_FULL_SIZE 64 48\r\n$$SM_MICRON_BAR 32\r\n$$SM_MICRON_MARKER 2um\r\n",
    );
    std::fs::write(dir.path().join("jeol.txt"), txt).unwrap();
    let f = read_height_field(&p, &ReadOptions::default()).unwrap();
    assert_eq!(f.provenance.calibration_source, CalibrationSource::Jeol);
    assert!((f.pixel_size_m.unwrap() - 2e-6 / 32.0).abs() < 1e-18);
    assert_eq!((f.width(), f.height()), (64, 48));
    assert_eq!(f.provenance.crop.method, CropMethod::Metadata);
    assert_eq!(f.provenance.instrument.as_deref(), Some("JEOL JSM-7600F"));
    // A micron bar of 1e-320 pixels makes an infinite pixel size: malformed, so uncalibrated.
    std::fs::write(
        dir.path().join("jeol.txt"),
        b"$CM_FULL_SIZE 64 48\r\n$$SM_MICRON_BAR 1e-320\r\n$$SM_MICRON_MARKER 2um\r\n",
    )
    .unwrap();
    let f = read_height_field(&p, &ReadOptions::default()).unwrap();
    assert_eq!(f.pixel_size_m, None);
    assert_eq!(
        f.provenance.calibration_source,
        CalibrationSource::Uncalibrated
    );
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("jeol-sidecar pixel size inf m")),
        "{:?}",
        f.warnings
    );
}

/// A big-endian ("MM") 8-bit palette TIFF built byte by byte: the palette relabelling must patch
/// the PhotometricInterpretation value in the file's own byte order.
#[test]
fn big_endian_palette_tiff_reads() {
    let (w, h) = (3u32, 2u32);
    let idx = [0u8, 1, 2, 2, 1, 0];
    // ColorMap: entry i is grey 50 * (i + 1) (times 257), other entries black.
    let mut map = vec![0u16; 768];
    for c in 0..3 {
        for i in 0..3 {
            map[c * 256 + i] = 50 * (i as u16 + 1) * 257;
        }
    }
    let n_entries = 8u16;
    let ifd_at = 8u32;
    let after_ifd = ifd_at + 2 + 12 * n_entries as u32 + 4;
    let map_at = after_ifd;
    let data_at = map_at + 768 * 2;
    let mut b = b"MM\0*".to_vec();
    b.extend_from_slice(&ifd_at.to_be_bytes());
    b.extend_from_slice(&n_entries.to_be_bytes());
    let mut entry = |tag: u16, typ: u16, count: u32, value: u32| {
        b.extend_from_slice(&tag.to_be_bytes());
        b.extend_from_slice(&typ.to_be_bytes());
        b.extend_from_slice(&count.to_be_bytes());
        if typ == 3 && count == 1 {
            b.extend_from_slice(&(value as u16).to_be_bytes());
            b.extend_from_slice(&[0, 0]);
        } else {
            b.extend_from_slice(&value.to_be_bytes());
        }
    };
    entry(256, 3, 1, w);
    entry(257, 3, 1, h);
    entry(258, 3, 1, 8);
    entry(259, 3, 1, 1);
    entry(262, 3, 1, 3);
    entry(273, 4, 1, data_at);
    entry(279, 4, 1, w * h);
    entry(320, 3, 768, map_at);
    b.extend_from_slice(&0u32.to_be_bytes());
    for v in &map {
        b.extend_from_slice(&v.to_be_bytes());
    }
    b.extend_from_slice(&idx);
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "be.tif", &b);
    let f = read(&p).unwrap();
    assert_eq!(f.provenance.format, "TIFF 8-bit palette");
    let want: Vec<f32> = idx.iter().map(|&i| 50.0 * (i as f32 + 1.0)).collect();
    assert_eq!(f.heights.iter().copied().collect::<Vec<_>>(), want);
}

#[test]
fn resolution_tags_calibrate_only_with_an_explicit_unit() {
    let dir = tempfile::tempdir().unwrap();
    let tiff_with = |unit: Option<tiff::tags::ResolutionUnit>| {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut out).unwrap();
        let mut img = enc.new_image::<colortype::Gray8>(4, 4).unwrap();
        let r = tiff::encoder::Rational { n: 2540, d: 1 };
        match unit {
            Some(u) => img.resolution(u, r),
            None => {
                img.encoder()
                    .write_tag(Tag::XResolution, r.clone())
                    .unwrap();
                img.encoder().write_tag(Tag::YResolution, r).unwrap();
            }
        }
        img.write_data(&[9u8; 16]).unwrap();
        out.into_inner()
    };
    // 2540 per inch = 10 µm pixels; 2540 per centimetre = 1/254000 m.
    let p = write(
        dir.path(),
        "inch.tif",
        &tiff_with(Some(tiff::tags::ResolutionUnit::Inch)),
    );
    let f = read(&p).unwrap();
    assert!((f.pixel_size_m.unwrap() - 1e-5).abs() < 1e-15);
    let p = write(
        dir.path(),
        "cm.tif",
        &tiff_with(Some(tiff::tags::ResolutionUnit::Centimeter)),
    );
    assert!((read(&p).unwrap().pixel_size_m.unwrap() - 0.01 / 2540.0).abs() < 1e-15);
    let p = write(dir.path(), "nounit.tif", &tiff_with(None));
    let f = read(&p).unwrap();
    assert_eq!(
        (f.pixel_size_m, f.provenance.calibration_source),
        (None, CalibrationSource::Uncalibrated)
    );
    let p = write(
        dir.path(),
        "none.tif",
        &tiff_with(Some(tiff::tags::ResolutionUnit::None)),
    );
    assert_eq!(read(&p).unwrap().pixel_size_m, None);
}
