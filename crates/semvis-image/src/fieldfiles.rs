//! Height-field files of the surface-metrology tools: Gwyddion Simple Field (`.gsf`) and ISO
//! 25178-71 SDF (`.sdf`), written ([`to_gsf_bytes`], [`to_sdf_bytes`]) and read back (through
//! [`crate::read_height_field`], like any micrograph).
//!
//! * GSF (Gwyddion's documentation of the format): the text line `Gwyddion Simple Field 1.0`,
//!   `Key = value` lines (`XRes`, `YRes`, `XReal`, `YReal` in `XYUnits`, `ZUnits`, `Title`), NUL
//!   bytes (1 to 4) padding the header to a multiple of 4 bytes, then `XRes x YRes`
//!   little-endian IEEE single-precision values, row by row from the top left.
//! * SDF (ISO 25178-71, the Eurostar format): written as binary ISO-1.0: the magic `bISO-1.0`,
//!   a packed little-endian header (`ManufacID` 10 bytes, `CreateDate` and `ModDate` 12 ASCII
//!   digits `DDMMYYYYHHMM`, `NumPoints` and `NumProfiles` u16, `Xscale`, `Yscale`, `Zscale`,
//!   `Zresolution` f64, `Compression`, `DataType`, `CheckType` u8), then the profiles (rows) as
//!   little-endian doubles (`DataType` 7); lengths are metres by the standard. Read: binary
//!   ISO-1.0 and ISO-2.0 (u32 sizes) of data types 3 (f32), 4 (i8), 5 (i16), 6 (i32) and 7 (f64),
//!   and ASCII ISO-1.0/2.0 (`Key = value` header, `*`, the values, `*`).
//!
//! Heights are written as they are, in the field's unit (grey levels for a micrograph): GSF says
//! so with an empty `ZUnits`; SDF has no unit field (its z is metres by the standard), so
//! `Zscale` is 1 and a reader shows grey levels as metres. The pixel size goes in `XReal / XRes`
//! (GSF, metres) and `Xscale` (SDF, metres). An uncalibrated field is written to GSF with a pixel
//! of 1 and no `XYUnits` (unitless, as Gwyddion and gsffile read it); SDF has no way to say
//! "no unit" (sdfio and surfalize would read 1 m pixels), so [`to_sdf_bytes`] refuses it.

use crate::error::ImageError;
use crate::export::source;
use crate::HeightField;
use ndarray::Array2;
use std::path::Path;

/// The first line of a GSF file.
pub const GSF_MAGIC: &[u8] = b"Gwyddion Simple Field 1.0\n";

/// The magics of SDF files: ASCII and binary, ISO-1.0 and ISO-2.0.
pub const SDF_MAGICS: [&[u8; 8]; 4] = [b"aISO-1.0", b"bISO-1.0", b"aISO-2.0", b"bISO-2.0"];

/// What a field file holds: the heights and the pixel size its header states.
pub(crate) struct FieldFile {
    pub heights: Array2<f32>,
    /// Metres per pixel along x, if the header states a physical one.
    pub pixel_size_m: Option<f64>,
    /// Metres per pixel along y, for the non-square warning.
    pub pixel_height_m: Option<f64>,
    pub format: String,
}

/// The field as a Gwyddion Simple Field file (see the module documentation).
pub fn to_gsf_bytes(field: &HeightField) -> Vec<u8> {
    let (rows, cols) = field.heights.dim();
    let mut header = String::from_utf8(GSF_MAGIC.to_vec()).expect("ASCII");
    header.push_str(&format!("XRes = {cols}\nYRes = {rows}\n"));
    match field.pixel_size_m {
        Some(p) => header.push_str(&format!(
            "XReal = {:e}\nYReal = {:e}\nXYUnits = m\n",
            p * cols as f64,
            p * rows as f64
        )),
        None => header.push_str(&format!("XReal = {cols}\nYReal = {rows}\n")),
    }
    header.push_str("ZUnits = \nTitle = semvis height field\n");
    let mut out = header.into_bytes();
    // At least one NUL, up to a multiple of 4 bytes.
    out.push(0);
    while !out.len().is_multiple_of(4) {
        out.push(0);
    }
    out.reserve(rows * cols * 4);
    for &v in field.heights.iter() {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// The field as a binary ISO 25178-71 SDF file, ISO-1.0 with doubles (see the module
/// documentation); an error for a field without a pixel size (SDF lengths are metres) or a side
/// over 65,535 pixels (ISO-1.0's u16 sizes).
pub fn to_sdf_bytes(field: &HeightField) -> Result<Vec<u8>, ImageError> {
    let (rows, cols) = field.heights.dim();
    let Some(step) = field.pixel_size_m else {
        return Err(ImageError::Encode {
            path: source(field),
            detail: "SDF states lengths in metres and the field has no pixel size; give one \
                     (--pixel-size M) or export to .gsf, which can say \"no unit\""
                .into(),
        });
    };
    let (Ok(points), Ok(profiles)) = (u16::try_from(cols), u16::try_from(rows)) else {
        return Err(ImageError::Encode {
            path: source(field),
            detail: format!("SDF ISO-1.0 holds at most 65535 x 65535 points, not {cols} x {rows}"),
        });
    };
    let mut out = b"bISO-1.0".to_vec();
    out.extend_from_slice(b"semvis    ");
    // No date is known for a derived field: the standard's unset date.
    out.extend_from_slice(b"000000000000");
    out.extend_from_slice(b"000000000000");
    out.extend_from_slice(&points.to_le_bytes());
    out.extend_from_slice(&profiles.to_le_bytes());
    for v in [step, step, 1.0, -1.0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&[0, 7, 0]);
    out.reserve(rows * cols * 8);
    for &v in field.heights.iter() {
        out.extend_from_slice(&f64::from(v).to_le_bytes());
    }
    Ok(out)
}

fn bad(path: &Path, detail: impl Into<String>) -> ImageError {
    ImageError::Format {
        path: path.to_path_buf(),
        detail: detail.into(),
    }
}

fn truncated(path: &Path, detail: impl Into<String>) -> ImageError {
    ImageError::Truncated {
        path: path.to_path_buf(),
        detail: detail.into(),
    }
}

/// Checks the declared size against the pixel limit and the file's length, before allocating.
fn sized(
    path: &Path,
    cols: u64,
    rows: u64,
    max_pixels: u64,
    data_bytes: Option<(usize, usize, usize)>,
) -> Result<(), ImageError> {
    if cols < 1 || rows < 1 {
        return Err(ImageError::TooSmall {
            path: path.to_path_buf(),
            width: cols as usize,
            height: rows as usize,
            min: crate::MIN_SIDE,
            context: String::new(),
        });
    }
    if cols.saturating_mul(rows) > max_pixels {
        return Err(ImageError::TooLarge {
            path: path.to_path_buf(),
            width: cols,
            height: rows,
            max_pixels,
        });
    }
    if let Some((start, item, have)) = data_bytes {
        let need = start as u128 + cols as u128 * rows as u128 * item as u128;
        if (have as u128) < need {
            return Err(truncated(
                path,
                format!("a {cols}x{rows} field needs {need} bytes, the file has {have}"),
            ));
        }
    }
    Ok(())
}

fn finite(path: &Path, heights: &Array2<f32>) -> Result<(), ImageError> {
    match heights.indexed_iter().find(|(_, v)| !v.is_finite()) {
        Some(((row, col), &v)) => Err(ImageError::NonFinite {
            path: path.to_path_buf(),
            value: v as f64,
            row,
            col,
        }),
        None => Ok(()),
    }
}

/// A header length in metres (`Some`) when it is a positive finite number.
fn positive(v: f64) -> Option<f64> {
    (v.is_finite() && v > 0.0).then_some(v)
}

/// The `Key = value` lines of a text header (`format` names it in the error for any other
/// line), keys and values trimmed.
fn key_values(
    path: &Path,
    format: &str,
    header: &str,
) -> Result<std::collections::HashMap<String, String>, ImageError> {
    header
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let (k, v) = line.split_once('=').ok_or_else(|| {
                bad(
                    path,
                    format!("{format} header line {line:?} is not `Key = value`"),
                )
            })?;
            Ok((k.trim().to_string(), v.trim().to_string()))
        })
        .collect()
}

/// Reads a GSF file (see the module documentation).
pub(crate) fn read_gsf(
    path: &Path,
    bytes: &[u8],
    max_pixels: u64,
) -> Result<FieldFile, ImageError> {
    let end = bytes
        .iter()
        .position(|&b| b == 0)
        .ok_or_else(|| truncated(path, "the GSF header has no terminating NUL byte"))?;
    let header = std::str::from_utf8(&bytes[GSF_MAGIC.len()..end])
        .map_err(|_| bad(path, "the GSF header is not UTF-8 text"))?;
    let keys = key_values(path, "GSF", header)?;
    let int = |k: &str| -> Result<u64, ImageError> {
        keys.get(k)
            .ok_or_else(|| bad(path, format!("the GSF header has no {k}")))?
            .parse::<u64>()
            .map_err(|_| bad(path, format!("GSF {k} = {:?} is not a size", keys[k])))
    };
    let (cols, rows) = (int("XRes")?, int("YRes")?);
    let start = (end + 4) / 4 * 4;
    sized(path, cols, rows, max_pixels, Some((start, 4, bytes.len())))?;
    let n = (cols * rows) as usize;
    let values: Vec<f32> = bytes[start..start + 4 * n]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let heights =
        Array2::from_shape_vec((rows as usize, cols as usize), values).expect("the declared size");
    finite(path, &heights)?;
    let real = |k: &str| keys.get(k).and_then(|v| v.parse::<f64>().ok());
    // Lengths are physical only with a length unit: metres (Gwyddion's base unit) or a prefix.
    let unit = keys.get("XYUnits").map(|u| u.as_str()).unwrap_or("");
    let per_unit = match unit {
        "m" => Some(1.0),
        "mm" => Some(1e-3),
        "um" | "µm" => Some(1e-6),
        "nm" => Some(1e-9),
        _ => None,
    };
    let step = |k: &str, n: u64| {
        per_unit
            .and_then(|s| real(k).map(|r| r * s / n as f64))
            .and_then(positive)
    };
    Ok(FieldFile {
        heights,
        pixel_size_m: step("XReal", cols),
        pixel_height_m: step("YReal", rows),
        format: "Gwyddion Simple Field".into(),
    })
}

/// Reads an SDF file (see the module documentation).
pub(crate) fn read_sdf(
    path: &Path,
    bytes: &[u8],
    max_pixels: u64,
) -> Result<FieldFile, ImageError> {
    let magic = &bytes[..8];
    if magic[0] == b'a' {
        return read_sdf_ascii(path, bytes, max_pixels);
    }
    let wide = magic == b"bISO-2.0";
    let size_bytes = if wide { 4 } else { 2 };
    let header_len = 8 + 10 + 24 + 2 * size_bytes + 32 + 3;
    if bytes.len() < header_len {
        return Err(truncated(
            path,
            format!(
                "the SDF header needs {header_len} bytes, the file has {}",
                bytes.len()
            ),
        ));
    }
    let mut at = 8 + 10 + 24;
    let mut size = || {
        let v = if wide {
            u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes")) as u64
        } else {
            u16::from_le_bytes(bytes[at..at + 2].try_into().expect("2 bytes")) as u64
        };
        at += size_bytes;
        v
    };
    let (cols, rows) = (size(), size());
    let f = |i: usize| f64::from_le_bytes(bytes[i..i + 8].try_into().expect("8 bytes"));
    let (xscale, yscale, zscale) = (f(at), f(at + 8), f(at + 16));
    let (compression, data_type) = (bytes[at + 32], bytes[at + 33]);
    if compression != 0 {
        return Err(ImageError::Unsupported {
            path: path.to_path_buf(),
            detail: format!("SDF compression {compression} (only uncompressed files are read)"),
        });
    }
    let item = match data_type {
        4 => 1,
        5 => 2,
        3 | 6 => 4,
        7 => 8,
        _ => {
            return Err(ImageError::Unsupported {
                path: path.to_path_buf(),
                detail: format!("SDF DataType {data_type} (3, 4, 5, 6 and 7 are read)"),
            })
        }
    };
    sized(
        path,
        cols,
        rows,
        max_pixels,
        Some((header_len, item, bytes.len())),
    )?;
    let n = (cols * rows) as usize;
    let data = &bytes[header_len..header_len + n * item];
    let values: Vec<f32> = match data_type {
        4 => data
            .iter()
            .map(|&b| f64::from(b as i8))
            .map(|v| (v * zscale) as f32)
            .collect(),
        5 => data
            .chunks_exact(2)
            .map(|c| (f64::from(i16::from_le_bytes([c[0], c[1]])) * zscale) as f32)
            .collect(),
        6 => data
            .chunks_exact(4)
            .map(|c| (f64::from(i32::from_le_bytes(c.try_into().expect("4"))) * zscale) as f32)
            .collect(),
        3 => data
            .chunks_exact(4)
            .map(|c| (f64::from(f32::from_le_bytes(c.try_into().expect("4"))) * zscale) as f32)
            .collect(),
        _ => data
            .chunks_exact(8)
            .map(|c| (f64::from_le_bytes(c.try_into().expect("8")) * zscale) as f32)
            .collect(),
    };
    field_file(
        path,
        rows,
        cols,
        values,
        xscale,
        yscale,
        format!("SDF binary {}", ascii(&magic[1..])),
    )
}

fn ascii(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The field of an SDF's values, calibrated by its scales (metres per pixel).
fn field_file(
    path: &Path,
    rows: u64,
    cols: u64,
    values: Vec<f32>,
    xscale: f64,
    yscale: f64,
    format: String,
) -> Result<FieldFile, ImageError> {
    let heights = Array2::from_shape_vec((rows as usize, cols as usize), values).map_err(|_| {
        bad(
            path,
            "the SDF holds another number of values than it declares",
        )
    })?;
    finite(path, &heights)?;
    Ok(FieldFile {
        heights,
        pixel_size_m: positive(xscale),
        pixel_height_m: positive(yscale),
        format,
    })
}

fn read_sdf_ascii(path: &Path, bytes: &[u8], max_pixels: u64) -> Result<FieldFile, ImageError> {
    let text = std::str::from_utf8(bytes).map_err(|_| bad(path, "the ASCII SDF is not text"))?;
    let mut parts = text[8..].split('*');
    let (Some(header), Some(data)) = (parts.next(), parts.next()) else {
        return Err(truncated(path, "the ASCII SDF has no `*` after its header"));
    };
    let keys = key_values(path, "SDF", header)?;
    let get = |k: &str| -> Result<&str, ImageError> {
        keys.get(k)
            .map(|v| v.as_str())
            .ok_or_else(|| bad(path, format!("the SDF header has no {k}")))
    };
    let size = |k: &str| -> Result<u64, ImageError> {
        get(k)?
            .parse()
            .map_err(|_| bad(path, format!("SDF {k} is not a size")))
    };
    let scale = |k: &str| -> Result<f64, ImageError> {
        get(k)?
            .parse()
            .map_err(|_| bad(path, format!("SDF {k} is not a number")))
    };
    let (cols, rows) = (size("NumPoints")?, size("NumProfiles")?);
    sized(path, cols, rows, max_pixels, None)?;
    let zscale = scale("Zscale")?;
    let values = data
        .split_ascii_whitespace()
        .map(|v| match v {
            "BAD" => Ok(f32::NAN),
            _ => v.parse::<f64>().map(|x| (x * zscale) as f32),
        })
        .collect::<Result<Vec<f32>, _>>()
        .map_err(|_| bad(path, "an SDF value is not a number"))?;
    if values.len() as u64 != cols * rows {
        return Err(truncated(
            path,
            format!(
                "the SDF declares {cols}x{rows} values and holds {}",
                values.len()
            ),
        ));
    }
    let format = format!("SDF ASCII {}", ascii(&bytes[1..8]));
    field_file(
        path,
        rows,
        cols,
        values,
        scale("Xscale")?,
        scale("Yscale")?,
        format,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(pixel: Option<f64>) -> HeightField {
        let mut f = HeightField::new(Array2::from_shape_fn((3, 5), |(r, c)| {
            (r * 10 + c) as f32 - 7.25
        }));
        f.pixel_size_m = pixel;
        f
    }

    #[test]
    fn gsf_by_hand_and_back() {
        let bytes = to_gsf_bytes(&field(Some(2e-8)));
        let header_end = bytes.iter().position(|&b| b == 0).unwrap();
        let header = std::str::from_utf8(&bytes[..header_end]).unwrap();
        assert!(header.starts_with("Gwyddion Simple Field 1.0\nXRes = 5\nYRes = 3\n"));
        assert!(header.contains("XReal = 1e-7\n") && header.contains("XYUnits = m\n"));
        // Padded with NULs to a multiple of 4, then 15 little-endian floats.
        let start = (header_end + 4) / 4 * 4;
        assert_eq!(bytes.len(), start + 15 * 4);
        assert!(bytes[header_end..start].iter().all(|&b| b == 0));
        assert_eq!(&bytes[start..start + 4], &(-7.25f32).to_le_bytes());
        let back = read_gsf(Path::new("f.gsf"), &bytes, u64::MAX).unwrap();
        assert_eq!(back.heights, field(None).heights);
        assert!((back.pixel_size_m.unwrap() - 2e-8).abs() < 1e-20);
        // Without a pixel size: no length unit, read back uncalibrated.
        let bytes = to_gsf_bytes(&field(None));
        assert_eq!(
            read_gsf(Path::new("f.gsf"), &bytes, u64::MAX)
                .unwrap()
                .pixel_size_m,
            None
        );
        // Cut inside the data.
        let cut = &bytes[..bytes.len() - 3];
        assert!(matches!(
            read_gsf(Path::new("f.gsf"), cut, u64::MAX),
            Err(ImageError::Truncated { .. })
        ));
    }

    #[test]
    fn sdf_by_hand_and_back() {
        let bytes = to_sdf_bytes(&field(Some(2e-8))).unwrap();
        // 81 header bytes, then 15 doubles.
        assert_eq!(bytes.len(), 81 + 15 * 8);
        assert_eq!(&bytes[..8], b"bISO-1.0");
        assert_eq!(u16::from_le_bytes([bytes[42], bytes[43]]), 5, "NumPoints");
        assert_eq!(u16::from_le_bytes([bytes[44], bytes[45]]), 3, "NumProfiles");
        assert_eq!(f64::from_le_bytes(bytes[46..54].try_into().unwrap()), 2e-8);
        assert_eq!(bytes[79], 7, "DataType double");
        let back = read_sdf(Path::new("f.sdf"), &bytes, u64::MAX).unwrap();
        assert_eq!(back.heights, field(None).heights);
        assert_eq!(back.pixel_size_m, Some(2e-8));
        // The ASCII form of the same field, as other tools write it.
        let ascii = "aISO-1.0\r\nManufacID = x\r\nNumPoints = 5\r\nNumProfiles = 3\r\n\
                     Xscale = 2e-8\r\nYscale = 2e-8\r\nZscale = 1\r\nZresolution = -1\r\n\
                     Compression = 0\r\nDataType = 7\r\nCheckType = 0\r\n*\r\n"
            .to_string()
            + &field(None)
                .heights
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" ")
            + "\r\n*\r\n";
        let back = read_sdf(Path::new("a.sdf"), ascii.as_bytes(), u64::MAX).unwrap();
        assert_eq!(back.heights, field(None).heights);
        assert_eq!(back.pixel_size_m, Some(2e-8));
        // Too many pixels for the limit: refused from the header.
        assert!(matches!(
            read_sdf(Path::new("f.sdf"), &bytes, 10),
            Err(ImageError::TooLarge { .. })
        ));
    }
}
