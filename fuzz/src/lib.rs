//! The entry points of semvis's fuzz targets, one function per target, each taking the fuzzer's
//! bytes. Shared by the targets (`fuzz_targets/*.rs`, built by cargo-fuzz) and by the replay test
//! of the normal suite (`tests/cli/fuzz_corpus.rs` includes this file), which runs every file of
//! `fuzz/corpus/<target>/` and `fuzz/regressions/<target>/` through the same function.
//!
//! A function returns normally for any input: readers refuse bad input with an error. It panics
//! only where a reader breaks a promise (a panic of its own, a result that breaks a documented
//! invariant), which the fuzzer reports as a crash.

use semvis_image::calibration::{parse_vendor_text, CalibrationSource};
use semvis_image::{CropSpec, ReadOptions};
use std::path::Path;

/// Pixel limit of the image targets (2^20 pixels, 4 MiB of f32 heights): far above the seeds,
/// far below what would let one input allocate the fuzzer's memory away.
pub const MAX_PIXELS: u64 = 1 << 20;

/// Where the inputs are said to come from: a folder that does not exist, so that the JEOL and
/// Hitachi sidecar look-up (`<stem>.txt` beside the image) finds nothing.
const SOURCE: &str = "/nonexistent-semvis-fuzz/input.tif";

/// Marks an input of the `micrograph` target that ends with read options: the file's bytes, then
/// [`OPTIONS_LEN`] bytes of options, then this marker. Any other input is a file read with the
/// default options (and the pixel limit [`MAX_PIXELS`]).
pub const OPTIONS_MARKER: &[u8] = b"semvis:read-options";

/// Bytes of the options before [`OPTIONS_MARKER`]: a selector byte and six little-endian u64.
pub const OPTIONS_LEN: usize = 1 + 6 * 8;

/// Splits an input of the `micrograph` target into the file's bytes and the read options.
///
/// The selector byte chooses:
/// - bits 0-2: crop `auto` (0-3), `none` (4), `bottom:N` (5), `x,y,w,h` (6, 7);
/// - bit 3: a pixel size override (any f64 bit pattern, so NaN, infinities and negatives too);
/// - bit 4: level; bit 5: resample to the longer side N;
/// - bits 6-7: page 1 (0, 1), 2 (2) or 0 (3, refused).
///
/// The six numbers that follow are N, x, y, w, h (the crop's in that order, bottom's N first),
/// the resampling target and the pixel size's bits, over their whole range as a user could type
/// them.
pub fn split_micrograph_input(data: &[u8]) -> (&[u8], ReadOptions) {
    let defaults = ReadOptions {
        max_pixels: MAX_PIXELS,
        ..ReadOptions::default()
    };
    let Some(body) = data.strip_suffix(OPTIONS_MARKER) else {
        return (data, defaults);
    };
    let Some(split) = body.len().checked_sub(OPTIONS_LEN) else {
        return (data, defaults);
    };
    let (file, options) = body.split_at(split);
    let selector = options[0];
    let number = |k: usize| {
        let at = 1 + 8 * k;
        u64::from_le_bytes(options[at..at + 8].try_into().expect("8 bytes"))
    };
    let size = |k: usize| number(k) as usize;
    let crop = match selector & 7 {
        0..=3 => CropSpec::Auto,
        4 => CropSpec::None,
        5 => CropSpec::Bottom(size(0)),
        _ => CropSpec::Rect {
            x: size(0),
            y: size(1),
            w: size(2),
            h: size(3),
        },
    };
    let options = ReadOptions {
        page: match selector >> 6 {
            0 | 1 => 1,
            2 => 2,
            _ => 0,
        },
        crop,
        resample: (selector & 0x20 != 0).then(|| size(4)),
        level: selector & 0x10 != 0,
        max_pixels: MAX_PIXELS,
        pixel_size_m: (selector & 0x08 != 0).then(|| f64::from_bits(number(5))),
    };
    (file, options)
}

/// Target `micrograph`: the whole reader on one file's bytes
/// ([`semvis_image::height_field_from_bytes`]): sniffing, the TIFF directory parser, raster
/// decoding (TIFF, PNG, JPEG, BMP, `.npy`), vendor metadata (Zeiss 34118, FEI 34682/34680,
/// Tescan 50431), crop, resampling and levelling, with the options of
/// [`split_micrograph_input`].
pub fn micrograph(data: &[u8]) {
    let (file, options) = split_micrograph_input(data);
    if let Ok(field) = semvis_image::height_field_from_bytes(Path::new(SOURCE), file, &options) {
        check_field(&field);
    }
}

/// What every height field read promises: at least `MIN_SIDE` pixels a side, finite heights, a
/// positive finite pixel size when there is one.
fn check_field(field: &semvis_image::HeightField) {
    let min = semvis_image::MIN_SIDE;
    assert!(
        field.width() >= min && field.height() >= min,
        "a {}x{} field was returned",
        field.width(),
        field.height()
    );
    if let Some((row_col, v)) = field.heights.indexed_iter().find(|(_, v)| !v.is_finite()) {
        panic!("height {v} at {row_col:?} of a field that was returned");
    }
    if let Some(p) = field.pixel_size_m {
        assert!(p.is_finite() && p > 0.0, "pixel size {p} m");
    }
}

/// Target `vendor_text`: the vendor metadata parsers on text. Byte 0 picks the vendor (Zeiss,
/// FEI, Tescan, Hitachi, JEOL, by its value mod 5), bytes 1-2 and 3-4 the stored columns and rows
/// (little-endian u16), the rest is the text, decoded as the reader decodes vendor tags (UTF-8
/// when valid, else Latin-1).
pub fn vendor_text(data: &[u8]) {
    let Some((&vendor, rest)) = data.split_first() else {
        return;
    };
    let vendor = match vendor % 5 {
        0 => CalibrationSource::Zeiss,
        1 => CalibrationSource::Fei,
        2 => CalibrationSource::Tescan,
        3 => CalibrationSource::Hitachi,
        _ => CalibrationSource::Jeol,
    };
    let u16_at =
        |i: usize| u16::from_le_bytes([*rest.get(i).unwrap_or(&0), *rest.get(i + 1).unwrap_or(&0)]);
    let (columns, rows) = (usize::from(u16_at(0)), usize::from(u16_at(2)));
    let bytes = rest.get(4..).unwrap_or(&[]);
    let text = match std::str::from_utf8(bytes) {
        Ok(s) => s.to_string(),
        Err(_) => bytes.iter().map(|&b| b as char).collect(),
    };
    let c = parse_vendor_text(vendor, &text, columns, rows).expect("a vendor with a text format");
    if let Some(p) = c.pixel_size_m {
        assert!(!p.is_nan(), "NaN pixel size from {vendor} text");
    }
    if let Some(r) = c.scanned_rows {
        assert!(r <= rows, "{r} scanned rows of {rows} stored");
    }
}

/// Target `npy`: the `.npy` readers on one file's bytes: the header check
/// ([`semvis_image::npy_header_check`]), the series reader (1D arrays, and text when the bytes
/// are not NumPy; [`semvis_image::series::series_from_bytes`] and `classify`) and the height-field
/// reader (2D arrays).
pub fn npy(data: &[u8]) {
    let path = Path::new("/nonexistent-semvis-fuzz/input.npy");
    let _ = semvis_image::npy_header_check(path, data);
    let _ = semvis_image::series::classify(path, data);
    if let Ok(values) = semvis_image::series::series_from_bytes(path, data) {
        assert!(!values.is_empty(), "an empty series was returned");
        assert!(
            values.iter().all(|v| v.is_finite()),
            "a non-finite series value"
        );
    }
    let options = ReadOptions {
        max_pixels: MAX_PIXELS,
        ..ReadOptions::default()
    };
    if let Ok(field) = semvis_image::height_field_from_bytes(path, data, &options) {
        check_field(&field);
    }
}

/// Target `edge_list`: [`semvis_measures::edgelist::parse_edge_list`] on UTF-8 text (the file
/// reader refuses anything else), without a node count and then with the one it found, which must
/// give the same list.
pub fn edge_list(data: &[u8]) {
    use semvis_measures::edgelist::parse_edge_list;
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(list) = parse_edge_list("fuzz.edges", text, None) else {
        return;
    };
    for &(u, v) in &list.edges {
        assert!(
            (u.max(v) as usize) < list.nodes,
            "edge ({u}, {v}) of {} nodes",
            list.nodes
        );
    }
    let again = parse_edge_list("fuzz.edges", text, Some(list.nodes))
        .expect("the node count found fits the list");
    assert_eq!(again, list, "a declared node count changed the list");
}

/// Target `csv_table`: [`semvis_stats::Table::from_bytes`], then every accessor on every column
/// of the table it gives (by name and by index).
pub fn csv_table(data: &[u8]) {
    let Ok(table) = semvis_stats::Table::from_bytes("fuzz.csv", data) else {
        return;
    };
    for (c, name) in table.headers.iter().enumerate() {
        assert_eq!(table.column_index(name).ok(), Some(c), "column {name:?}");
        let text = table.text_column(name).expect("a column of the header");
        assert_eq!(text.len(), table.len());
        let numeric = table.numeric_column(name);
        assert_eq!(
            numeric.is_ok() && !table.is_empty(),
            table.is_numeric(c),
            "column {name:?}: numeric_column and is_numeric disagree"
        );
        if let Ok(values) = numeric {
            assert!(values.iter().all(|v| v.is_finite()));
        }
    }
}
