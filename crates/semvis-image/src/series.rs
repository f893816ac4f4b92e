//! Reading 1D series (for the 1D visibility graphs and the Hurst estimators): one reader, so the
//! commands that take a series accept the same files.
//!
//! A series file is a NumPy `.npy` array of one dimension, or of two with one of them 1 (`(n, 1)`
//! or `(1, n)`), of floats or integers; or text with one number per line (blank lines and lines
//! starting with `#` are skipped), whatever its extension. Values must be finite and there must
//! be at least one.

use crate::error::ImageError;
use crate::format::{sniff, Format};
use ndarray::{Array1, Array2};
use ndarray_npy::ReadNpyExt;
use std::io::Cursor;
use std::path::Path;

/// What a file holds, by its content: a series, or an image (or a 2D array) for the height-field
/// reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesOrImage {
    /// A `.npy` of one dimension (or `(n, 1)`, `(1, n)`), or text.
    Series,
    /// A micrograph or a 2D `.npy` array.
    Image,
}

/// Classifies the bytes of a file (see the module docs). A `.npy` whose header cannot be read is
/// an error naming the file.
pub fn classify(path: &Path, bytes: &[u8]) -> Result<SeriesOrImage, ImageError> {
    match sniff(bytes) {
        Some(Format::Npy) => {
            let info = crate::npy_header_check(path, bytes)?;
            Ok(if is_series_shape(&info.shape) {
                SeriesOrImage::Series
            } else {
                SeriesOrImage::Image
            })
        }
        Some(_) => Ok(SeriesOrImage::Image),
        None => Ok(SeriesOrImage::Series),
    }
}

fn is_series_shape(shape: &[u64]) -> bool {
    match shape {
        [_] => true,
        [r, c] => *r == 1 || *c == 1,
        _ => false,
    }
}

fn bad(path: &Path, detail: impl Into<String>) -> ImageError {
    ImageError::Series {
        path: path.to_path_buf(),
        detail: detail.into(),
    }
}

/// Reads a series file (see the module docs).
pub fn read_series(path: &Path) -> Result<Vec<f64>, ImageError> {
    let bytes = std::fs::read(path).map_err(|cause| ImageError::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    series_from_bytes(path, &bytes)
}

/// As [`read_series`], from bytes in memory; `path` names the source in messages.
pub fn series_from_bytes(path: &Path, bytes: &[u8]) -> Result<Vec<f64>, ImageError> {
    if bytes.is_empty() {
        return Err(ImageError::Empty {
            path: path.to_path_buf(),
        });
    }
    let values = match sniff(bytes) {
        Some(Format::Npy) => npy_values(path, bytes)?,
        Some(f) => {
            return Err(bad(
                path,
                format!(
                    "the file is a {} image, not a series",
                    f.name().to_uppercase()
                ),
            ))
        }
        None => text_values(path, bytes)?,
    };
    if values.is_empty() {
        return Err(bad(path, "the series is empty"));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(bad(
            path,
            format!("value {i} is not finite ({})", values[i]),
        ));
    }
    Ok(values)
}

fn text_values(path: &Path, bytes: &[u8]) -> Result<Vec<f64>, ImageError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| bad(path, format!("not UTF-8 text of numbers ({e})")))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let v: f64 = t.parse().map_err(|_| {
            let shown: String = t.chars().take(60).collect();
            bad(path, format!("line {} is not a number: {shown:?}", i + 1))
        })?;
        out.push(v);
    }
    Ok(out)
}

fn npy_values(path: &Path, bytes: &[u8]) -> Result<Vec<f64>, ImageError> {
    // Refuses headers declaring more data than the file holds before anything is allocated.
    let info = crate::npy_header_check(path, bytes)?;
    if !is_series_shape(&info.shape) {
        return Err(bad(
            path,
            format!("a series must be 1D, not of shape {:?}", info.shape),
        ));
    }
    macro_rules! try_types {
        ($($t:ty),*) => {$(
            if let Ok(a) = Array1::<$t>::read_npy(Cursor::new(bytes)) {
                return Ok(a.iter().map(|&x| x as f64).collect());
            }
            if let Ok(a) = Array2::<$t>::read_npy(Cursor::new(bytes)) {
                return Ok(a.iter().map(|&x| x as f64).collect());
            }
        )*};
    }
    try_types!(f64, f32, i64, i32, i16, u16, u8, i8, u32);
    let why = Array1::<f64>::read_npy(Cursor::new(bytes))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    Err(bad(
        path,
        format!("not a readable 1D .npy array of numbers: {why}"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
        let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
        crate::export::npy_v1_bytes(&dict, data)
    }

    fn f8(values: &[f64]) -> Vec<u8> {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    #[test]
    fn text_and_npy_series_by_content() {
        let p = Path::new("s.dat");
        assert_eq!(
            series_from_bytes(p, b"# header\n1\n2.5\n\n-3e1\n").unwrap(),
            [1.0, 2.5, -30.0]
        );
        let e = series_from_bytes(p, b"1\nabc\n").unwrap_err().to_string();
        assert!(e.starts_with("s.dat: ") && e.contains("line 2"), "{e}");
        for shape in ["(3,)", "(3, 1)", "(1, 3)"] {
            let b = npy("<f8", shape, &f8(&[1.0, 2.0, 4.0]));
            assert_eq!(
                series_from_bytes(p, &b).unwrap(),
                [1.0, 2.0, 4.0],
                "{shape}"
            );
            assert_eq!(classify(p, &b).unwrap(), SeriesOrImage::Series);
        }
        let b = npy("<i2", "(2,)", &[5, 0, 0xFF, 0xFF]);
        assert_eq!(series_from_bytes(p, &b).unwrap(), [5.0, -1.0]);
        let b = npy("<f8", "(2, 2)", &f8(&[1.0, 2.0, 3.0, 4.0]));
        assert_eq!(classify(p, &b).unwrap(), SeriesOrImage::Image);
        assert!(series_from_bytes(p, &b)
            .unwrap_err()
            .to_string()
            .contains("must be 1D"));
        assert_eq!(classify(p, b"1\n2\n").unwrap(), SeriesOrImage::Series);
        assert_eq!(
            classify(p, b"\x89PNG\r\n\x1a\n").unwrap(),
            SeriesOrImage::Image
        );
    }

    #[test]
    fn empty_non_finite_and_huge_declared_series_are_refused() {
        let p = Path::new("s.npy");
        assert!(series_from_bytes(p, b"")
            .unwrap_err()
            .to_string()
            .contains("empty"));
        assert!(series_from_bytes(p, b"# only a comment\n")
            .unwrap_err()
            .to_string()
            .contains("the series is empty"));
        let e = series_from_bytes(p, b"1\nNaN\n").unwrap_err().to_string();
        assert!(e.contains("value 1 is not finite"), "{e}");
        let b = npy("<f8", "(20000000000,)", &[0u8; 16]);
        let e = series_from_bytes(p, &b).unwrap_err().to_string();
        assert!(
            e.contains("20000000000") && e.contains("the file has 16"),
            "{e}"
        );
        let e = series_from_bytes(p, b"II*\0rest of a tiff")
            .unwrap_err()
            .to_string();
        assert!(e.contains("TIFF image, not a series"), "{e}");
    }
}
