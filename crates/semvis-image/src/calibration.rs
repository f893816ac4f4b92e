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

use crate::acquisition::{iso_date_time, magnification, parse_date, si_value, Acquisition};

/// The ISO 8601 date and time of the metadata's `date` and `time` fields; a date that is not a
/// date (`2016-02-31`) leaves the record's date empty, with a warning naming the value.
fn date_time(c: &mut Calibration, date: Option<&str>, time: Option<&str>) -> Option<String> {
    let date = date?.trim();
    if date.is_empty() {
        return None;
    }
    if parse_date(date).is_none() {
        c.warnings.push(format!(
            "acquisition date {date:?} is not a possible date; the record's date is left empty"
        ));
        return None;
    }
    iso_date_time(date, time)
}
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
    /// Tescan TIFF tag 50431.
    Tescan,
    /// Hitachi sidecar `.txt` (`[SemImageFile]`).
    Hitachi,
    /// TIFF XResolution + ResolutionUnit, or ImageJ's unit in the ImageDescription.
    TiffResolution,
    /// The header of a height-field file (GSF `XReal / XRes`, SDF `Xscale`).
    FileHeader,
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
            CalibrationSource::Tescan => "tescan-metadata",
            CalibrationSource::Hitachi => "hitachi-sidecar",
            CalibrationSource::TiffResolution => "tiff-resolution",
            CalibrationSource::FileHeader => "file-header",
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
    /// The acquisition record (magnification, beam, detector, stage, date; see
    /// [`crate::acquisition`]).
    pub acquisition: Acquisition,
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
    // "Date :23 Dec 2015" and "Time :9:40:32" have no " = ".
    let colon = |k: &str| {
        text.split(['\r', '\n']).find_map(|l| {
            let rest = l.trim().strip_prefix(k)?.trim_start();
            rest.strip_prefix(':').map(|v| v.trim().to_string())
        })
    };
    let length_of = |k: &str| get(k).and_then(parse_length_m);
    let degrees = |k: &str| get(k).and_then(|v| si_value(v.trim_end_matches('°'), "", 1.0));
    c.acquisition = Acquisition {
        magnification: get("Mag").and_then(magnification),
        beam_voltage_v: c.beam_voltage_v,
        beam_current_a: get("I Probe").and_then(|v| si_value(v, "A", 1.0)),
        working_distance_m: c.working_distance_m,
        dwell_time_s: get("Dwell Time").and_then(|v| si_value(v, "s", 1.0)),
        // Older records have no "Detector", only the signal of channel A.
        detector: get("Detector")
            .or_else(|| get("Signal A"))
            .filter(|d| !d.is_empty())
            .map(str::to_string),
        stage: crate::acquisition::Stage {
            x_m: length_of("Stage at X"),
            y_m: length_of("Stage at Y"),
            z_m: length_of("Stage at Z"),
            tilt_deg: degrees("Stage at T"),
            rotation_deg: degrees("Stage at R"),
        },
        date_time: date_time(&mut c, colon("Date").as_deref(), colon("Time").as_deref()),
        instrument: c.instrument.clone(),
        serial: get("Serial No.")
            .filter(|s| !s.is_empty())
            .map(str::to_string),
        scan_speed: get("Scan Speed").and_then(|v| v.trim().parse().ok()),
    };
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
    let beam = get("Beam", "Beam")
        .filter(|b| !b.is_empty())
        .unwrap_or("EBeam");
    let text_of = |s: &str, k: &str| get(s, k).filter(|v| !v.is_empty()).map(str::to_string);
    let detector = text_of("Detectors", "Name").map(|name| match text_of("Detectors", "Mode") {
        Some(mode) => format!("{name} ({mode})"),
        None => name,
    });
    let hfw = num(beam, "HFW", &mut c).or_else(|| num("Scan", "HorFieldsize", &mut c));
    let canvas = num("Image", "MagCanvasRealWidth", &mut c);
    let radians = |k: &str, c: &mut Calibration| num("Stage", k, c).map(f64::to_degrees);
    c.acquisition = Acquisition {
        magnification: match (canvas, hfw) {
            (Some(w), Some(h)) if w > 0.0 && h > 0.0 => Some(w / h),
            _ => None,
        },
        beam_voltage_v: c.beam_voltage_v,
        beam_current_a: num(beam, "BeamCurrent", &mut c),
        working_distance_m: c.working_distance_m,
        dwell_time_s: num("Scan", "Dwelltime", &mut c),
        detector,
        stage: crate::acquisition::Stage {
            x_m: num("Stage", "StageX", &mut c),
            y_m: num("Stage", "StageY", &mut c),
            z_m: num("Stage", "StageZ", &mut c),
            tilt_deg: radians("StageT", &mut c),
            rotation_deg: radians("StageR", &mut c),
        },
        date_time: date_time(&mut c, get("User", "Date"), get("User", "Time")),
        instrument: c.instrument.clone(),
        serial: text_of("System", "Dnumber"),
        scan_speed: None,
    };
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
    c.beam_voltage_v = get("$CM_ACCEL_VOLT").and_then(|v| si_value(&v, "V", 1e3));
    c.working_distance_m = get("$SM_WD").and_then(|v| si_value(&v, "m", 1e-3));
    c.acquisition = Acquisition {
        magnification: get("$CM_MAG").and_then(|m| magnification(&m)),
        beam_voltage_v: c.beam_voltage_v,
        working_distance_m: c.working_distance_m,
        detector: get("$CM_SIGNAL").filter(|s| !s.is_empty()),
        date_time: date_time(
            &mut c,
            get("$CM_DATE").as_deref(),
            get("$CM_TIME").as_deref(),
        ),
        instrument: c.instrument.clone(),
        serial: get("$CM_SERIAL").filter(|s| !s.is_empty()),
        ..Acquisition::default()
    };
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

/// Tescan metadata (TIFF tag 50431): INI text, section `[MAIN]`, SI units (`PixelSizeX` in
/// metres, `HV` in volts, `WD` in metres, `DwellTime` in seconds).
pub(crate) fn tescan(text: &str) -> Calibration {
    let kv = ini(text);
    let get = |k: &str| {
        kv.iter()
            .find(|(sec, key, v)| (sec == "MAIN" || sec.is_empty()) && key == k && !v.is_empty())
            .map(|(_, _, v)| v.as_str())
    };
    let mut c = Calibration {
        source: CalibrationSource::Tescan,
        instrument: Some(match get("Device") {
            Some(d) => format!("Tescan {d}"),
            None => "Tescan".into(),
        }),
        ..Default::default()
    };
    let num = |k: &str, c: &mut Calibration| -> Option<f64> {
        let v = get(k)?;
        match crate::acquisition::number_and_unit(v) {
            Some((x, _)) => Some(x),
            None => {
                c.warnings.push(format!(
                    "Tescan metadata {k}={v:?} is not a number; ignored"
                ));
                None
            }
        }
    };
    let px = num("PixelSizeX", &mut c).filter(|&p| p > 0.0);
    if let (Some(x), Some(y)) = (px, num("PixelSizeY", &mut c)) {
        if ((y - x) / x).abs() > 0.02 {
            c.warnings.push(format!(
                "Tescan PixelSizeX {x:e} m and PixelSizeY {y:e} m differ (non-square pixels); \
                 the x value is used"
            ));
        }
    }
    match px {
        Some(p) => {
            c.pixel_size_m = Some(p);
            c.detail = format!("Tescan PixelSizeX = {p:e} m");
        }
        None => {
            c.source = CalibrationSource::Uncalibrated;
            c.warnings
                .push("Tescan metadata states no PixelSizeX; uncalibrated".into());
        }
    }
    c.beam_voltage_v = num("HV", &mut c);
    c.working_distance_m = num("WD", &mut c);
    c.acquisition = Acquisition {
        magnification: get("Magnification").and_then(magnification),
        beam_voltage_v: c.beam_voltage_v,
        beam_current_a: num("BeamCurrent", &mut c).or_else(|| num("EmissionCurrent", &mut c)),
        working_distance_m: c.working_distance_m,
        dwell_time_s: num("DwellTime", &mut c),
        detector: get("Detector").map(str::to_string),
        stage: crate::acquisition::Stage {
            x_m: num("StageX", &mut c),
            y_m: num("StageY", &mut c),
            z_m: num("StageZ", &mut c),
            tilt_deg: num("StageTilt", &mut c),
            rotation_deg: num("StageRotation", &mut c),
        },
        date_time: date_time(&mut c, get("Date"), get("Time")),
        instrument: c.instrument.clone(),
        serial: get("SerialNumber").map(str::to_string),
        scan_speed: None,
    };
    c
}

/// Hitachi sidecar (`[SemImageFile]` section): `PixelSize` in nm, `AcceleratingVoltage` in volts
/// (or with a unit), `WorkingDistance` in µm (or with a unit), `EmissionCurrent` in nA.
pub(crate) fn hitachi(text: &str, columns: usize) -> Calibration {
    let kv = ini(text);
    let get = |k: &str| {
        kv.iter()
            .find(|(sec, key, v)| sec == "SemImageFile" && key == k && !v.is_empty())
            .map(|(_, _, v)| v.as_str())
    };
    let mut c = Calibration {
        source: CalibrationSource::Hitachi,
        instrument: Some(match get("InstructName") {
            Some(m) => format!("Hitachi {m}"),
            None => "Hitachi".into(),
        }),
        ..Default::default()
    };
    let px = get("PixelSize").map(|v| (v, si_value(v, "m", 1e-9).filter(|&p| p > 0.0)));
    match px {
        Some((_, Some(p))) => {
            c.pixel_size_m = Some(p);
            c.detail = format!("Hitachi PixelSize = {}", fmt_len(p));
        }
        Some((v, None)) => {
            c.source = CalibrationSource::Uncalibrated;
            c.warnings.push(format!(
                "Hitachi PixelSize={v:?} is not a length; uncalibrated"
            ));
        }
        None => {
            c.source = CalibrationSource::Uncalibrated;
            c.warnings
                .push("Hitachi sidecar states no PixelSize; uncalibrated".into());
        }
    }
    if let Some(dx) =
        get("DataSize").and_then(|d| d.split('x').next()?.trim().parse::<usize>().ok())
    {
        if dx != columns {
            c.warnings.push(format!(
                "Hitachi DataSize has {dx} columns but the stored image has {columns}"
            ));
        }
    }
    c.beam_voltage_v = get("AcceleratingVoltage").and_then(|v| {
        let v = v.replace("Volt", "V");
        si_value(&v, "V", 1.0)
    });
    c.working_distance_m = get("WorkingDistance").and_then(|v| si_value(v, "m", 1e-6));
    c.acquisition = Acquisition {
        magnification: get("Magnification").and_then(magnification),
        beam_voltage_v: c.beam_voltage_v,
        beam_current_a: get("EmissionCurrent").and_then(|v| si_value(v, "A", 1e-9)),
        working_distance_m: c.working_distance_m,
        detector: get("SignalName").map(str::to_string),
        date_time: date_time(&mut c, get("Date"), get("Time")),
        instrument: c.instrument.clone(),
        serial: get("SerialNumber").map(str::to_string),
        ..Acquisition::default()
    };
    c
}

/// TIFF XResolution / ResolutionUnit: pixels per inch (2) or per centimetre (3).
pub(crate) fn tiff_resolution(info: &TiffInfo, page: usize) -> Option<Calibration> {
    // Only an explicit unit counts: XResolution alone (e.g. a bare 72) says nothing physical.
    // ImageJ writes ResolutionUnit 1 (none) and the unit in its ImageDescription (`unit=micron`),
    // XResolution then counting pixels per that unit.
    let imagej = imagej_unit(info, page);
    let (per_m, unit_name) = match (info.uint(page, tiffmeta::TAG_RES_UNIT), imagej) {
        (Some(2), _) => (1.0 / 0.0254, "inch".to_string()),
        (Some(3), _) => (100.0, "centimetre".to_string()),
        (None | Some(1), Some((per_m, name))) => (per_m, format!("{name} (ImageJ)")),
        _ => return None,
    };
    let xres = info.rational(page, tiffmeta::TAG_XRES)?;
    if !(xres.is_finite() && xres > 0.0) {
        return None;
    }
    let mut c = Calibration {
        pixel_size_m: Some(1.0 / (xres * per_m)),
        source: CalibrationSource::TiffResolution,
        detail: format!("XResolution = {xres} per {unit_name}"),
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

/// The length unit of an ImageJ ImageDescription (`ImageJ=...` then `unit=micron`, `um`, `µm`,
/// `nm`, `mm`, `cm` or `m`): (units per metre, the unit's name).
fn imagej_unit(info: &TiffInfo, page: usize) -> Option<(f64, String)> {
    let text = tiffmeta::vendor_text(info.raw(page, tiffmeta::TAG_DESCRIPTION)?);
    if !text.starts_with("ImageJ=") {
        return None;
    }
    let unit = text
        .lines()
        .find_map(|l| l.strip_prefix("unit="))?
        .trim()
        // ImageJ escapes the micro sign as \u00B5.
        .replace("\\u00B5", "µ");
    let per_m = match unit.as_str() {
        "micron" | "microns" | "um" | "µm" => 1e6,
        "nm" => 1e9,
        "mm" => 1e3,
        "cm" => 1e2,
        "m" => 1.0,
        _ => return None,
    };
    Some((per_m, unit))
}

/// Finds the JEOL or Hitachi sidecar of an image: same stem, extension `.txt` or `.TXT`.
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
        if let Some(raw) = info.raw(page, tiffmeta::TAG_TESCAN) {
            return Some(tescan(&tiffmeta::vendor_text(raw)));
        }
    }
    if let Some(side) = jeol_sidecar(path) {
        // A sidecar larger than any real one is not read (a hostile or wrong file).
        let small = std::fs::metadata(&side).is_ok_and(|m| m.len() <= 1 << 20);
        if let Ok(bytes) = std::fs::read(&side).map(|b| if small { b } else { Vec::new() }) {
            // JEOL and Hitachi write Latin-1 (or ASCII).
            let text: String = bytes.iter().map(|&b| b as char).collect();
            if text.contains("[SemImageFile]") {
                return Some(hitachi(&text, columns));
            }
            if bytes.windows(4).any(|w| w == b"$CM_" || w == b"$$SM") {
                return Some(jeol(&text, columns, rows));
            }
        }
    }
    None
}

/// The fuzzing entry point of the vendor text parsers (target `vendor_text` in `fuzz/`), not an
/// API to build on: parses `text` as the metadata that `vendor` writes, for a stored frame of
/// `columns` x `rows` pixels, with the parser the reader uses (Zeiss CZ_SEM records, FEI and
/// Tescan INI text, Hitachi and JEOL sidecars). `None` for the sources that have no text format
/// (TIFF resolution tags, user, uncalibrated).
#[doc(hidden)]
pub fn parse_vendor_text(
    vendor: CalibrationSource,
    text: &str,
    columns: usize,
    rows: usize,
) -> Option<Calibration> {
    match vendor {
        CalibrationSource::Zeiss => Some(zeiss(text, columns)),
        CalibrationSource::Fei => Some(fei(text, columns, rows)),
        CalibrationSource::Tescan => Some(tescan(text)),
        CalibrationSource::Hitachi => Some(hitachi(text, columns)),
        CalibrationSource::Jeol => Some(jeol(text, columns, rows)),
        CalibrationSource::TiffResolution
        | CalibrationSource::FileHeader
        | CalibrationSource::User
        | CalibrationSource::Uncalibrated => None,
    }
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

    #[test]
    fn zeiss_acquisition_record() {
        let text = "Sem = Merlin\r\nWidth = 5.965 \u{b5}m\r\nMag =   1.00 K X\r\nEHT = 25.00 kV\r\n\
                    I Probe =    1.0 nA\r\nWD = 14.808 mm\r\nDwell Time = 50 ns\r\n\
                    Detector = HE-SE2\r\nStage at X = 75.6442 mm\r\nStage at Y = 60.4901 mm\r\n\
                    Stage at Z = 25.193 mm\r\nStage at T =  -0.0 \u{b0}\r\nStage at R =  10.2 \u{b0}\r\n\
                    Date :23 Dec 2015\r\nTime :9:40:32\r\nSerial No. = Merlin-61-08\r\nScan Speed = 10\r\n";
        let a = zeiss(text, 512).acquisition;
        assert_eq!(a.magnification, Some(1000.0));
        assert_eq!(a.beam_voltage_v, Some(25000.0));
        assert_eq!(a.beam_current_a, Some(1e-9));
        assert!((a.working_distance_m.unwrap() - 0.014808).abs() < 1e-15);
        assert_eq!(a.dwell_time_s, Some(50e-9));
        assert_eq!(a.detector.as_deref(), Some("HE-SE2"));
        assert!((a.stage.x_m.unwrap() - 0.0756442).abs() < 1e-15);
        assert_eq!(
            (a.stage.tilt_deg, a.stage.rotation_deg),
            (Some(-0.0), Some(10.2))
        );
        assert_eq!(a.date_time.as_deref(), Some("2015-12-23T09:40:32"));
        assert_eq!(a.serial.as_deref(), Some("Merlin-61-08"));
        assert_eq!(a.instrument.as_deref(), Some("Zeiss Merlin"));
        assert_eq!(a.scan_speed, Some(10.0));
    }

    #[test]
    fn fei_acquisition_record() {
        let text = "[User]\r\nDate=06/13/2016\r\nTime=05:06:40 PM\r\n[System]\r\nDnumber=9922607\r\n\
                    SystemType=Helios\r\n[Beam]\r\nHV=5000\r\nBeam=EBeam\r\n[EBeam]\r\nHFW=0.002\r\n\
                    BeamCurrent=6.25e-012\r\n[Scan]\r\nDwelltime=1e-005\r\nPixelWidth=4e-6\r\n\
                    [Stage]\r\nStageX=2.5e-005\r\nStageY=-1e-4\r\nStageZ=0.008\r\nStageR=3.14159265358979\r\n\
                    StageT=0\r\nWorkingDistance=0.004\r\n[Image]\r\nResolutionX=500\r\n\
                    MagCanvasRealWidth=0.2\r\n[Detectors]\r\nName=ETD\r\nMode=SE\r\n";
        let a = fei(text, 500, 400).acquisition;
        // Magnification: the reference display's width over the field width, 0.2 / 0.002.
        assert!((a.magnification.unwrap() - 100.0).abs() < 1e-9);
        assert_eq!(
            (a.beam_voltage_v, a.beam_current_a),
            (Some(5000.0), Some(6.25e-12))
        );
        assert_eq!(
            (a.dwell_time_s, a.working_distance_m),
            (Some(1e-5), Some(0.004))
        );
        assert_eq!(a.detector.as_deref(), Some("ETD (SE)"));
        // Radians in the file, degrees in the record.
        assert!((a.stage.rotation_deg.unwrap() - 180.0).abs() < 1e-9);
        assert_eq!((a.stage.x_m, a.stage.z_m), (Some(2.5e-5), Some(0.008)));
        assert_eq!(a.date_time.as_deref(), Some("2016-06-13T17:06:40"));
        assert_eq!(a.serial.as_deref(), Some("9922607"));
    }

    #[test]
    fn impossible_dates_are_left_empty_with_a_warning_and_day_first_dates_read() {
        let with_date = |d: &str| {
            format!(
                "[User]\r\nDate={d}\r\nTime=05:06:40 PM\r\n[Scan]\r\nPixelWidth=4e-6\r\n\
                 [Image]\r\nResolutionX=500\r\n"
            )
        };
        let c = fei(&with_date("02/31/2016"), 500, 400);
        assert_eq!(c.acquisition.date_time, None);
        assert!(
            c.warnings.iter().any(|w| w.contains("\"02/31/2016\"")),
            "{:?}",
            c.warnings
        );
        let c = fei(&with_date("13/06/2016"), 500, 400);
        assert_eq!(
            c.acquisition.date_time.as_deref(),
            Some("2016-06-13T17:06:40")
        );
        assert!(
            c.warnings.iter().all(|w| !w.contains("date")),
            "{:?}",
            c.warnings
        );
    }

    #[test]
    fn tescan_metadata_calibrates_and_records_the_acquisition() {
        let text = "[MAIN]\r\nDevice=MIRA3\r\nSerialNumber=MI 1234\r\nDate=2019-01-31\r\n\
                    Time=14:02:03\r\nHV=15000\r\nWD=0.0101\r\nMagnification=5000\r\n\
                    PixelSizeX=5.5e-008\r\nPixelSizeY=5.5e-008\r\nDetector=SE\r\nDwellTime=3.2e-006\r\n\
                    BeamCurrent=2.5e-10\r\nStageX=0.01\r\nStageY=0.02\r\nStageZ=0.03\r\n\
                    StageTilt=15\r\nStageRotation=90\r\n";
        let c = tescan(text);
        assert_eq!(c.source, CalibrationSource::Tescan);
        assert_eq!(c.pixel_size_m, Some(5.5e-8));
        assert_eq!(c.instrument.as_deref(), Some("Tescan MIRA3"));
        let a = c.acquisition;
        assert_eq!(
            (a.magnification, a.beam_voltage_v),
            (Some(5000.0), Some(15000.0))
        );
        assert_eq!(
            (a.working_distance_m, a.dwell_time_s),
            (Some(0.0101), Some(3.2e-6))
        );
        assert_eq!(
            (a.beam_current_a, a.detector.as_deref()),
            (Some(2.5e-10), Some("SE"))
        );
        assert_eq!(
            (a.stage.tilt_deg, a.stage.rotation_deg),
            (Some(15.0), Some(90.0))
        );
        assert_eq!(a.date_time.as_deref(), Some("2019-01-31T14:02:03"));
        assert_eq!(a.serial.as_deref(), Some("MI 1234"));
        let bad = tescan("[MAIN]\r\nPixelSizeX=wide\r\n");
        assert_eq!(bad.source, CalibrationSource::Uncalibrated);
        assert!(bad.warnings[0].contains("PixelSizeX"), "{:?}", bad.warnings);
    }

    #[test]
    fn hitachi_sidecar_calibrates_and_records_the_acquisition() {
        let text = "[SemImageFile]\r\nInstructName=S-4800\r\nSerialNumber=4800-01\r\n\
                    DataSize=640x480\r\nPixelSize=49.6094\r\nAcceleratingVoltage=15000 Volt\r\n\
                    Magnification=2000\r\nWorkingDistance=8700 um\r\nEmissionCurrent=10000 nA\r\n\
                    SignalName=SE(U)\r\nDate=2019/02/20\r\nTime=14:30:50\r\n";
        let c = hitachi(text, 640);
        assert_eq!(c.source, CalibrationSource::Hitachi);
        assert!((c.pixel_size_m.unwrap() - 49.6094e-9).abs() < 1e-20);
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        let a = c.acquisition;
        assert_eq!(
            (a.magnification, a.beam_voltage_v),
            (Some(2000.0), Some(15000.0))
        );
        assert!((a.working_distance_m.unwrap() - 8.7e-3).abs() < 1e-15);
        assert!((a.beam_current_a.unwrap() - 1e-5).abs() < 1e-18);
        assert_eq!(a.detector.as_deref(), Some("SE(U)"));
        assert_eq!(a.date_time.as_deref(), Some("2019-02-20T14:30:50"));
        assert_eq!(a.instrument.as_deref(), Some("Hitachi S-4800"));
        // Another frame than the stored one is said.
        assert!(hitachi(text, 320).warnings[0].contains("640"));
    }

    #[test]
    fn jeol_acquisition_record() {
        let text = "$CM_FORMAT JEOL/SEM\n$CM_INSTRUMENT JSM-7800F\n$CM_MAG 5000\n\
                    $CM_ACCEL_VOLT 15.00\n$CM_SIGNAL SEI\n$CM_DATE 2019/01/31\n$CM_TIME 12:00:00\n\
                    $SM_WD 10.0\n$CM_FULL_SIZE 1280 960\n$$SM_MICRON_BAR 128\n$$SM_MICRON_MARKER 5um\n";
        let c = jeol(text, 1280, 1024);
        let a = c.acquisition;
        assert_eq!(
            (a.magnification, a.beam_voltage_v),
            (Some(5000.0), Some(15000.0))
        );
        assert_eq!(a.working_distance_m, Some(0.01));
        assert_eq!(a.detector.as_deref(), Some("SEI"));
        assert_eq!(a.date_time.as_deref(), Some("2019-01-31T12:00:00"));
        assert_eq!(a.instrument.as_deref(), Some("JEOL JSM-7800F"));
        assert_eq!(c.beam_voltage_v, Some(15000.0));
    }
}
