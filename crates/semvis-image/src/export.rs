//! Exports of a height field: `.npy` (f32, exact) and 16-bit grey PNG (rescaled).
//!
//! The functions return bytes; writing them to disk (atomically) is the caller's business.

use crate::{HeightField, ImageError};
use std::path::PathBuf;

fn source(field: &HeightField) -> PathBuf {
    field
        .provenance
        .file
        .clone()
        .unwrap_or_else(|| PathBuf::from("<height field>"))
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
