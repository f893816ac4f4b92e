//! Exports of a height field: `.npy` (f32, exact), 16-bit grey PNG (rescaled), 32-bit float TIFF
//! with ImageJ's calibration (exact), and the surface tools' Gwyddion GSF and ISO 25178-71 SDF
//! ([`crate::fieldfiles`], exact).
//!
//! The functions return bytes; writing them to disk (atomically) is the caller's business.

use crate::{HeightField, ImageError};
use std::path::PathBuf;

/// The field's file for messages (`<height field>` for a field made in memory).
pub(crate) fn source(field: &HeightField) -> PathBuf {
    field
        .provenance
        .file
        .clone()
        .unwrap_or_else(|| PathBuf::from("<height field>"))
}

/// A NumPy version-1.0 `.npy` file: the header `dict` (e.g. `{'descr': '<f8', 'fortran_order':
/// False, 'shape': (3,), }`) padded with spaces to a multiple of 64 bytes as NumPy pads it, then
/// `data` as given. For arrays of any dtype, and for crafted files in tests of the readers (`data`
/// may be shorter than the header declares).
pub fn npy_v1_bytes(dict: &str, data: &[u8]) -> Vec<u8> {
    let mut header = dict.to_string();
    while !(10 + header.len() + 1).is_multiple_of(64) {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

/// The header dict of a C-order array of `descr` (e.g. `<f4`) and `shape`, for [`npy_v1_bytes`].
pub fn npy_dict(descr: &str, shape: &[usize]) -> String {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = match dims.as_slice() {
        [one] => format!("({one},)"),
        _ => format!("({})", dims.join(", ")),
    };
    format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}")
}

/// The heights as a NumPy `.npy` file: a C-order 2D `<f4` array, rows = y. Exact.
pub fn to_npy_bytes(field: &HeightField) -> Result<Vec<u8>, ImageError> {
    use ndarray_npy::WriteNpyExt;
    let mut out = Vec::new();
    field
        .heights
        .write_npy(&mut out)
        .map_err(|e| ImageError::Encode {
            path: source(field),
            detail: format!(".npy: {e}"),
        })?;
    Ok(out)
}

/// The heights as a 32-bit float grey TIFF (exact), calibrated the way ImageJ and Fiji write and
/// read it: XResolution and YResolution in pixels per micrometre, ResolutionUnit 1 (none) and an
/// ImageDescription `ImageJ=1.11a`, `unit=micron` (plus `min=` and `max=`, ImageJ's display
/// range). tifffile reads the same (`imagej_metadata['unit']`, the resolution tags), and so does
/// semvis. An uncalibrated field gets no unit (the encoder's default resolution 1/1 with
/// ResolutionUnit none, which says nothing physical).
pub fn to_float_tiff_bytes(field: &HeightField) -> Result<Vec<u8>, ImageError> {
    use tiff::encoder::{colortype, TiffEncoder};
    let (h, w) = field.heights.dim();
    let terr = |e: tiff::TiffError| ImageError::Encode {
        path: source(field),
        detail: format!("TIFF: {e}"),
    };
    let (lo, hi, _) = field.min_max_mean().unwrap_or((0.0, 0.0, 0.0));
    let mut description = format!("ImageJ=1.11a\nmin={lo}\nmax={hi}\n");
    if field.pixel_size_m.is_some() {
        description.push_str("unit=micron\n");
    }
    let data: Vec<f32> = field.heights.iter().copied().collect();
    let mut out = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out).map_err(terr)?;
    let mut img = enc
        .new_image::<colortype::Gray32Float>(w as u32, h as u32)
        .map_err(terr)?;
    img.encoder()
        .write_tag(tiff::tags::Tag::ImageDescription, description.as_str())
        .map_err(terr)?;
    if let Some(p) = field.pixel_size_m {
        img.resolution(
            tiff::tags::ResolutionUnit::None,
            crate::micrograph::rational(1e-6 / p),
        );
    }
    img.write_data(&data).map_err(terr)?;
    Ok(out.into_inner())
}

pub use crate::fieldfiles::{to_gsf_bytes, to_sdf_bytes};

/// The heights as a 16-bit grey PNG, mapped linearly from [min, max] to [0, 65535] (rounded);
/// a constant field becomes all 0. Returns the bytes and the (min, max) used, so that heights can
/// be recovered as `min + v / 65535 · (max − min)` to within half a step.
pub fn to_png16_bytes(field: &HeightField) -> Result<(Vec<u8>, (f64, f64)), ImageError> {
    let (h, w) = field.heights.dim();
    let (lo, hi, _) = field.min_max_mean().ok_or_else(|| ImageError::Encode {
        path: source(field),
        detail: "PNG: the height field is empty".into(),
    })?;
    let span = hi - lo;
    let data: Vec<u16> = field
        .heights
        .iter()
        .map(|&v| {
            if span > 0.0 {
                ((v as f64 - lo) / span * 65535.0)
                    .round()
                    .clamp(0.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(w as u32, h as u32, data)
        .ok_or_else(|| ImageError::Encode {
            path: source(field),
            detail: "PNG: buffer size mismatch".into(),
        })?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| ImageError::Encode {
            path: source(field),
            detail: format!("PNG: {e}"),
        })?;
    Ok((out.into_inner(), (lo, hi)))
}
