//! Instrument metadata -> pixel size (metres per pixel), scanned rows and instrument name.
//!
//! Sources, in this order (the first that yields a pixel size wins):
//! - Zeiss: TIFF tag 34118 (CZ_SEM), text records `Key = value unit`. The reported pixel size is
//!   `Width / columns`: the records "Pixel Size" and "Image Pixel Size" do not always refer to
//!   the stored frame (in RosettaSciIO's `test_tiff_Zeiss_SEM_512pix.tif` "Pixel Size" is half of
//!   Width / 512). "Image Pixel Size", then "Pixel Size", are used only when Width is missing, and a
//!   disagreement of more than 2 % with Width / columns is reported as a warning.
//! - FEI / Thermo Fisher: TIFF tag 34682 (FEI_HELIOS) or 34680 (FEI_SFEG), INI text. Pixel size
//!   `[Scan] PixelWidth` (metres), else `HFW / [Image] ResolutionX` of the section named by
//!   `[Beam] Beam=` (navigation cameras, ion beams); scanned rows `[Image] ResolutionY`. If
//!   ResolutionX differs from the stored columns the pixel size is rescaled to the stored frame.
//! - JEOL: sidecar `<stem>.txt` (Latin-1): `$$SM_MICRON_MARKER <length><unit>` over
//!   `$$SM_MICRON_BAR <pixels>`; the bar is measured in the `$CM_FULL_SIZE` frame, rescaled to the
//!   stored columns if they differ; `$CM_FULL_SIZE` height = scanned rows.
//! - TIFF XResolution with an explicit ResolutionUnit tag of inch or centimetre, only when no
//!   vendor metadata was found (vendors write a screen resolution there, e.g. FEI's 64 per inch).
//! - A user-given pixel size overrides all of these (a warning says when it disagrees).
//!
//! Malformed values never fail the read: they become warnings and the value is ignored.

use crate::tiffmeta::{self, TiffInfo};
use std::path::Path;

/// Where the pixel size came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CalibrationSource {
    /// Zeiss CZ_SEM tag (34118).
    Zeiss,
    /// FEI / Thermo Fisher INI tag (34682 or 34680).
    Fei,
    /// JEOL sidecar `.txt`.
    Jeol,
    /// TIFF XResolution + ResolutionUnit.
    TiffResolution,
    /// Given by the user (`ReadOptions::pixel_size_m`, `--pixel-size`).
    User,
    /// No pixel size: distances are in pixels.
    #[default]
    Uncalibrated,
}

impl CalibrationSource {
    /// Stable lower-case name, as written in JSON output.
    pub fn as_str(self) -> &'static str {
        match self {
            CalibrationSource::Zeiss => "zeiss-cz-sem",
            CalibrationSource::Fei => "fei-metadata",
            CalibrationSource::Jeol => "jeol-sidecar",
            CalibrationSource::TiffResolution => "tiff-resolution",
            CalibrationSource::User => "user",
            CalibrationSource::Uncalibrated => "uncalibrated",
        }
    }
}

impl std::fmt::Display for CalibrationSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What the metadata says about one page.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Calibration {
    /// Metres per pixel of the stored frame, `None` if unknown.
    pub pixel_size_m: Option<f64>,
    /// Where it came from.
    pub source: CalibrationSource,
    /// How it was computed, e.g. "Width = 5.965 µm / 512 columns".
    pub detail: String,
    /// Vendor and model, e.g. "Zeiss Merlin"; `None` if no vendor metadata.
    pub instrument: Option<String>,
    /// Rows of the scanned area as the metadata states (rows below are the databar).
    pub scanned_rows: Option<usize>,
    /// Physical height of the scanned area (metres), when the metadata states it.
    pub scan_height_m: Option<f64>,
    /// Accelerating voltage (volts), when stated.
    pub beam_voltage_v: Option<f64>,
    /// Working distance (metres), when stated.
    pub working_distance_m: Option<f64>,
    /// Malformed or inconsistent metadata, in words.
    pub warnings: Vec<String>,
}

/// Parses a length such as "5.965 µm", "2.677 mm", "24.65 nm", "5um" into metres.
/// The micro sign may be U+00B5, U+03BC or "u".
pub fn parse_length_m(text: &str) -> Option<f64> {
    let t = text.trim();
    let split = t
        .char_indices()
        .find(|&(_, c)| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .map(|(i, _)| i)
        .unwrap_or(t.len());
    // "e" may start a unit? No unit starts with e; but "5e" alone is not a number, handled below.
    let (num, unit) = t.split_at(split);
    let v: f64 = num.trim().parse().ok()?;
    let scale = match unit.trim() {
        "pm" => 1e-12,
        "nm" => 1e-9,
        "µm" | "μm" | "um" => 1e-6,
        "mm" => 1e-3,
        "cm" => 1e-2,
        "m" => 1.0,
        "fm" => 1e-15,
        _ => return None,
    };
    v.is_finite().then_some(v * scale)
}

fn fmt_len(m: f64) -> String {
    let a = m.abs();
    if a >= 1e-3 {
        format!("{:.4} mm", m * 1e3)
    } else if a >= 1e-6 {
        format!("{:.4} µm", m * 1e6)
    } else {
        format!("{:.4} nm", m * 1e9)
    }
}

/// Zeiss CZ_SEM text: `Key = value` lines (the leading lines of raw numbers are skipped).
fn zeiss_records(text: &str) -> Vec<(String, String)> {
    text.split(['\r', '\n'])
        .filter_map(|l| {
            let (k, v) = l.split_once(" = ").or_else(|| l.split_once('='))?;
            Some((k.trim().to_string(), v.trim().to_string()))
        })
        .collect()
}

pub(crate) fn zeiss(text: &str, columns: usize) -> Calibration {
    let recs = zeiss_records(text);
    let get = |k: &str| {
        recs.iter()
            .find(|(key, _)| key == k)
            .map(|(_, v)| v.as_str())
    };
    let mut c = Calibration {
        source: CalibrationSource::Zeiss,
        instrument: Some(match get("Sem") {
            Some(m) if !m.is_empty() => format!("Zeiss {m}"),
            _ => "Zeiss".to_string(),
        }),
        ..Default::default()
    };
    let length = |key: &str, c: &mut Calibration| -> Option<f64> {
        let v = get(key)?;
        match parse_length_m(v) {
            Some(x) if x > 0.0 => Some(x),
            _ => {
                c.warnings.push(format!(
                    "Zeiss metadata \"{key} = {v}\" is not a length; ignored"
                ));
                None
            }
        }
    };
    let width = length("Width", &mut c);
    let image_px = length("Image Pixel Size", &mut c);
    let px = length("Pixel Size", &mut c);
    c.scan_height_m = length("Height", &mut c);
    if let Some(kv) = get("EHT") {
        c.beam_voltage_v = parse_kv(kv);
    }
    if let Some(wd) = get("WD") {
        c.working_distance_m = parse_length_m(wd);
    }
    if let Some(w) = width {
        let p = w / columns as f64;
        c.pixel_size_m = Some(p);
        c.detail = format!("Width = {} / {columns} columns", fmt_len(w));
        for (name, other) in [("Image Pixel Size", image_px), ("Pixel Size", px)] {
            if let Some(o) = other {
                if ((o - p) / p).abs() > 0.02 {
                    c.warnings.push(format!(
                        "Zeiss \"{name}\" ({}) disagrees with Width / columns ({}); the latter \
                         is used (the record refers to another frame)",
                        fmt_len(o),
                        fmt_len(p)
                    ));
                }
            }
        }
    } else if let Some(p) = image_px {
        c.pixel_size_m = Some(p);
        c.detail = format!("Image Pixel Size = {} (no Width record)", fmt_len(p));
    } else if let Some(p) = px {
        c.pixel_size_m = Some(p);
        c.detail = format!("Pixel Size = {} (no Width record)", fmt_len(p));
        c.warnings.push(
            "Zeiss metadata has no Width: using \"Pixel Size\", which may refer to the scan \
             frame rather than the stored image"
                .into(),
        );
    } else {
        c.source = CalibrationSource::Uncalibrated;
        c.warnings
            .push("Zeiss metadata has no Width or pixel size record; uncalibrated".into());
    }
    if let Some(sr) = get("Store resolution") {
        let cols = sr
            .split('*')
            .next()
            .and_then(|s| s.trim().parse::<usize>().ok());
        if let Some(cols) = cols {
            if cols != columns {
                c.warnings.push(format!(
                    "Zeiss \"Store resolution = {sr}\" but the stored image has {columns} columns"
                ));
            }
        }
    }
    c
}

fn parse_kv(v: &str) -> Option<f64> {
    let t = v.trim();
    let (num, unit) = t.split_at(t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len()));
    let x: f64 = num.trim().parse().ok()?;
    match unit.trim() {
        "kV" => Some(x * 1e3),
        "V" => Some(x),
        "MV" => Some(x * 1e6),
        _ => None,
    }
}

/// INI sections of FEI metadata: `[Section]` then `Key=Value`.
fn ini(text: &str) -> Vec<(String, String, String)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for line in text.split(['\r', '\n']) {
        let l = line.trim().trim_start_matches("\\n");
        if l.starts_with('[') && l.ends_with(']') {
            section = l[1..l.len() - 1].to_string();
        } else if let Some((k, v)) = l.split_once('=') {
            out.push((section.clone(), k.trim().to_string(), v.trim().to_string()));
        }
    }
    out
}

pub(crate) fn fei(text: &str, columns: usize, rows: usize) -> Calibration {
    let kv = ini(text);
    let get = |s: &str, k: &str| {
        kv.iter()
            .find(|(sec, key, _)| sec == s && key == k)
            .map(|(_, _, v)| v.as_str())
    };
    let has_section = |s: &str| text.contains(&format!("[{s}]"));
    let mut c = Calibration {
        source: CalibrationSource::Fei,
        instrument: Some(match get("System", "SystemType") {
            Some(m) if !m.is_empty() => format!("FEI {m}"),
            _ => "FEI".to_string(),
        }),
        ..Default::default()
    };
    // A present but unparsable number is a warning; an empty one just means "not recorded".
    let num = |s: &str, k: &str, c: &mut Calibration| -> Option<f64> {
        let v = get(s, k)?;
        if v.is_empty() {
            return None;
        }
        match v.parse::<f64>() {
            Ok(x) if x.is_finite() => Some(x),
            _ => {
                c.warnings.push(format!(
                    "FEI metadata [{s}] {k}={v:?} is not a number; ignored"
                ));
                None
            }
        }
    };
    let res_x = num("Image", "ResolutionX", &mut c);
    let res_y = num("Image", "ResolutionY", &mut c);
    c.beam_voltage_v = num("Beam", "HV", &mut c);
    c.working_distance_m = num("Stage", "WorkingDistance", &mut c);
    let scan_px = num("Scan", "PixelWidth", &mut c).filter(|&p| p > 0.0);
    let frame_cols = res_x
        .filter(|&x| x >= 1.0 && x.fract() == 0.0)
        .map(|x| x as usize);
    let (p, detail) = if let Some(p) = scan_px {
        (Some(p), format!("[Scan] PixelWidth = {p:e} m"))
    } else {
        match get("Beam", "Beam") {
            Some(beam) if !beam.is_empty() => {
                if !has_section(beam) {
                    c.warnings.push(format!(
                        "FEI metadata names the beam {beam:?} but has no [{beam}] section; no \
                         pixel size"
                    ));
                    (None, String::new())
                } else {
                    match (num(beam, "HFW", &mut c), frame_cols) {
                        (Some(hfw), Some(cols)) if hfw > 0.0 => (
                            Some(hfw / cols as f64),
                            format!("[{beam}] HFW = {hfw:e} m / ResolutionX = {cols}"),
                        ),
                        _ => (None, String::new()),
                    }
                }
            }
            _ => (None, String::new()),
        }
    };
    match p {
        Some(p) => {
            let scale = match frame_cols {
                Some(fc) if fc != columns => {
                    c.warnings.push(format!(
                        "FEI [Image] ResolutionX = {fc} but the stored image has {columns} \
                         columns; pixel size rescaled to the stored frame"
                    ));
                    fc as f64 / columns as f64
                }
                _ => 1.0,
            };
            c.pixel_size_m = Some(p * scale);
            c.detail = detail;
        }
        None => {
            c.source = CalibrationSource::Uncalibrated;
            if c.warnings.is_empty() {
                c.warnings
                    .push("FEI metadata states no pixel size; uncalibrated".into());
            }
        }
    }
    if let Some(y) = res_y {
        if y >= 1.0 && y.fract() == 0.0 {
            let y = y as usize;
            if y <= rows {
                c.scanned_rows = Some(y);
            } else {
                c.warnings.push(format!(
                    "FEI [Image] ResolutionY = {y} exceeds the {rows} stored rows; ignored"
                ));
            }
        }
    }
    if let (Some(p), Some(y)) = (c.pixel_size_m, c.scanned_rows) {
        c.scan_height_m = Some(p * y as f64);
    }
    c
}

/// JEOL sidecar text (Latin-1 decoded by the caller).
pub(crate) fn jeol(text: &str, columns: usize, rows: usize) -> Calibration {
    let mut c = Calibration {
        source: CalibrationSource::Jeol,
        instrument: Some("JEOL".into()),
        ..Default::default()
    };
    let get = |k: &str| {
        text.lines().find_map(|l| {
            let l = l.trim();
            let rest = l.strip_prefix(k)?;
            (rest.starts_with([' ', '\t'])).then(|| rest.trim().to_string())
        })
    };
    if let Some(m) = get("$CM_INSTRUMENT") {
        c.instrument = Some(format!("JEOL {m}"));
    }
    let full: Option<(usize, usize)> = get("$CM_FULL_SIZE").and_then(|v| {
        let mut it = v.split_whitespace().map(|s| s.parse::<usize>().ok());
        Some((it.next()??, it.next()??))
    });
    if get("$CM_FULL_SIZE").is_some() && full.is_none() {
        c.warnings
            .push("JEOL $CM_FULL_SIZE is not two pixel counts; ignored".into());
    }
    let bar = get("$$SM_MICRON_BAR");
    let marker = get("$$SM_MICRON_MARKER");
    let bar_px = bar
        .as_deref()
        .and_then(|b| b.parse::<f64>().ok())
        .filter(|&b| b > 0.0);
    let marker_m = marker
        .as_deref()
        .and_then(parse_length_m)
        .filter(|&m| m > 0.0);
    if bar.is_some() && bar_px.is_none() {
        c.warnings.push(format!(
            "JEOL $$SM_MICRON_BAR {:?} is not a pixel count; ignored",
            bar.unwrap_or_default()
        ));
    }
    if marker.is_some() && marker_m.is_none() {
        c.warnings.push(format!(
            "JEOL $$SM_MICRON_MARKER {:?} is not a length; ignored",
            marker.unwrap_or_default()
        ));
    }
    match (bar_px, marker_m) {
        (Some(b), Some(m)) => {
            let mut p = m / b;
            let mut detail = format!("$$SM_MICRON_MARKER {} / $$SM_MICRON_BAR {b} px", fmt_len(m));
            if let Some((fw, _)) = full {
                if fw != columns && fw > 0 {
                    p *= fw as f64 / columns as f64;
                    detail.push_str(&format!(" x ({fw} full-size columns / {columns} stored)"));
                }
            }
            c.pixel_size_m = Some(p);
            c.detail = detail;
        }
        _ => {
            c.source = CalibrationSource::Uncalibrated;
            c.warnings
                .push("JEOL sidecar has no usable micron bar; uncalibrated".into());
        }
    }
    if let Some((fw, fh)) = full {
        if fw == columns && fh < rows {
            c.scanned_rows = Some(fh);
        }
    }
    c
}

/// TIFF XResolution / ResolutionUnit: pixels per inch (2) or per centimetre (3).
pub(crate) fn tiff_resolution(info: &TiffInfo, page: usize) -> Option<Calibration> {
    // Only an explicit unit counts: XResolution alone (e.g. a bare 72) says nothing physical.
    let unit = info.uint(page, tiffmeta::TAG_RES_UNIT)?;
    let per_m = match unit {
        2 => 1.0 / 0.0254,
        3 => 100.0,
        _ => return None,
    };
    let xres = info.rational(page, tiffmeta::TAG_XRES)?;
    if !(xres.is_finite() && xres > 0.0) {
        return None;
    }
    let mut c = Calibration {
        pixel_size_m: Some(1.0 / (xres * per_m)),
        source: CalibrationSource::TiffResolution,
        detail: format!(
            "XResolution = {xres} per {}",
            if unit == 2 { "inch" } else { "centimetre" }
        ),
        ..Default::default()
    };
    if let Some(y) = info.rational(page, tiffmeta::TAG_YRES) {
        if ((y - xres) / xres).abs() > 1e-6 {
            c.warnings.push(format!(
                "TIFF XResolution {xres} and YResolution {y} differ (non-square pixels); the x \
                 value is used"
            ));
        }
    }
    Some(c)
}

/// Finds the JEOL sidecar of an image: same stem, extension `.txt` or `.TXT`.
pub(crate) fn jeol_sidecar(image: &Path) -> Option<std::path::PathBuf> {
    ["txt", "TXT"]
        .iter()
        .map(|e| image.with_extension(e))
        .find(|p| p != image && p.is_file())
}

/// All vendor metadata of one page, in priority order; `None` if there is none.
pub(crate) fn from_metadata(
    path: &Path,
    info: Option<&TiffInfo>,
    page: usize,
    columns: usize,
    rows: usize,
) -> Option<Calibration> {
    if let Some(info) = info {
        if let Some(raw) = info.raw(page, tiffmeta::TAG_ZEISS) {
            return Some(zeiss(&tiffmeta::vendor_text(raw), columns));
        }
        for tag in [tiffmeta::TAG_FEI_HELIOS, tiffmeta::TAG_FEI_SFEG] {
            if let Some(raw) = info.raw(page, tag) {
                return Some(fei(&tiffmeta::vendor_text(raw), columns, rows));
            }
        }
    }
    if let Some(side) = jeol_sidecar(path) {
        if let Ok(bytes) = std::fs::read(&side) {
            if bytes.windows(4).any(|w| w == b"$CM_" || w == b"$$SM") {
                // JEOL writes Latin-1.
                let text: String = bytes.iter().map(|&b| b as char).collect();
                return Some(jeol(&text, columns, rows));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_in_every_unit_and_micro_sign() {
        let close = |a: Option<f64>, b: f64| (a.unwrap() - b).abs() <= 1e-12 * b.abs();
        assert!(close(parse_length_m("5.965 µm"), 5.965e-6));
        assert!(close(parse_length_m("5.965 μm"), 5.965e-6));
        assert!(close(parse_length_m("5um"), 5e-6));
        assert!(close(parse_length_m("2.677 mm"), 2.677e-3));
        assert!(close(parse_length_m("24.65 nm"), 24.65e-9));
        assert!(close(parse_length_m("300 pm"), 300e-12));
        assert_eq!(parse_length_m("notalength"), None);
        assert_eq!(parse_length_m("5 parsecs"), None);
    }

    #[test]
    fn zeiss_uses_width_over_columns_and_warns_on_disagreement() {
        let text = "0\r\n5.824988e-009\r\nSem = Merlin\r\nPixel Size = 5.825 nm\r\nWidth = 5.965 \u{b5}m\r\n";
        let c = zeiss(text, 512);
        assert_eq!(c.source, CalibrationSource::Zeiss);
        assert!((c.pixel_size_m.unwrap() - 5.965e-6 / 512.0).abs() < 1e-18);
        assert_eq!(c.instrument.as_deref(), Some("Zeiss Merlin"));
        assert_eq!(c.warnings.len(), 1, "{:?}", c.warnings);
        assert!(c.warnings[0].contains("Pixel Size"));
    }

    #[test]
    fn fei_bad_floats_are_warnings_and_navcam_uses_hfw() {
        let text = "[System]\r\nSystemType=Helios\r\n[Beam]\r\nHV=notafloat\r\nBeam=IRBeam\r\n\
                    [IRBeam]\r\nHFW=0.2\r\n[Image]\r\nResolutionX=800\r\nResolutionY=500\r\n";
        let c = fei(text, 800, 540);
        assert!((c.pixel_size_m.unwrap() - 0.2 / 800.0).abs() < 1e-15);
        assert_eq!(c.scanned_rows, Some(500));
        assert_eq!(c.beam_voltage_v, None);
        assert!(c.warnings.iter().any(|w| w.contains("HV=\"notafloat\"")));
        let missing = fei(
            "[Beam]\r\nBeam=IRBeam\r\n[Image]\r\nResolutionX=8\r\n",
            8,
            8,
        );
        assert_eq!(missing.pixel_size_m, None);
        assert_eq!(missing.source, CalibrationSource::Uncalibrated);
    }

    #[test]
    fn jeol_marker_over_bar_rescaled_to_stored_columns() {
        let text = "$CM_FULL_SIZE 1280 960\n$$SM_MICRON_BAR 256\n$$SM_MICRON_MARKER 5um\n";
        let c = jeol(text, 1280, 1024);
        assert!((c.pixel_size_m.unwrap() - 5e-6 / 256.0).abs() < 1e-18);
        assert_eq!(c.scanned_rows, Some(960));
        let half = jeol(text, 640, 512);
        assert!((half.pixel_size_m.unwrap() - 2.0 * 5e-6 / 256.0).abs() < 1e-18);
    }
}
