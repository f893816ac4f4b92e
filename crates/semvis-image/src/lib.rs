//! Stage 1 of semvis: SEM micrographs to calibrated height fields.
//!
//! A micrograph's grey level is read as height (the article's "converted ... by using the colour
//! depth"); the result is a [`HeightField`], the input of every later stage.
//!
//! # Example
//! One of the shipped synthetic micrographs (`data/micrographs/`): 256 x 192 scanned pixels above a
//! 24-row Zeiss-like databar, 10 nm pixels in the TIFF resolution tags.
//! ```
//! use semvis_image::{read_height_field, CropMethod, ReadOptions};
//! use std::path::Path;
//!
//! let path = Path::new(env!("CARGO_MANIFEST_DIR"))
//!     .join("../../data/micrographs/fbm_h030_256x192_8bit_zeissbar.tif");
//! let field = read_height_field(&path, &ReadOptions::default())?;
//! assert_eq!(field.provenance.original_size, (256, 216)); // columns, rows as stored
//! assert_eq!((field.width(), field.height()), (256, 192)); // the databar is cut off
//! assert_eq!(field.provenance.crop.method, CropMethod::Detected);
//! let pixel = field.pixel_size_m.expect("calibrated");
//! assert!((pixel - 10e-9).abs() < 1e-6 * 10e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # What is read
//! - TIFF: 8-, 16- and 32-bit grey (and float), 8- and 16-bit palette (every Zeiss SEM TIFF; read
//!   as indices through the `tiff` crate, then looked up in the ColorMap), RGB and RGBA,
//!   multi-page (page 1 by default, [`ReadOptions::page`] counts from 1).
//! - PNG, JPEG, BMP through the `image` crate.
//! - NumPy `.npy` 2D float or integer arrays, taken as heights as they are.
//! - Gwyddion Simple Field `.gsf` and ISO 25178-71 SDF `.sdf` height fields, calibrated by their
//!   headers ([`fieldfiles`]); [`export`] writes both, and 32-bit float TIFF with ImageJ's
//!   calibration (read back through ImageJ's `unit=` in the ImageDescription).
//!
//! # Grey levels
//! Heights are the stored grey values as f32, not rescaled: 0..255 for 8-bit images, 0..65535 for
//! 16-bit ones. Colour becomes grey by **ITU-R BT.709 luma**, `Y = 0.2126 R + 0.7152 G + 0.0722 B`
//! (the `image` crate's weights; see [`LUMA_WEIGHTS_BT709`]); alpha is ignored. A palette entry's
//! grey is the luma of its 16-bit ColorMap colour divided by 257, so an 8-bit grey palette maps
//! index `i` to exactly `i`.
//!
//! # Calibration and databar
//! See [`calibration`] for the pixel size (Zeiss CZ_SEM Width / columns, FEI `[Scan]
//! PixelWidth`, JEOL sidecar, TIFF resolution tags, user override) and [`crop`] for the databar:
//! the metadata's scanned rows where it states them (FEI `[Image] ResolutionY`, JEOL
//! `$CM_FULL_SIZE`), else detection of the rule line that starts the databar.
//!
//! # Order of operations in [`read_height_field`]
//! decode page -> calibrate -> crop -> size check ([`MIN_SIDE`]) -> resample -> level.
//! Malformed metadata never fails a read: it is reported in [`HeightField::warnings`].

use ndarray::Array2;
use std::path::{Path, PathBuf};

pub mod acquisition;
pub mod calibration;
pub mod carbides;
pub mod crop;
mod error;
pub mod export;
pub mod fieldfiles;
pub mod filters;
mod format;
pub mod micrograph;
pub mod morphology;
pub mod ops;
mod raster;
pub mod series;
pub mod synth;
pub mod threshold;
mod tiffmeta;

pub use calibration::{Calibration, CalibrationSource};
pub use crop::{CropMethod, CropRecord, CropSpec};
pub use error::ImageError;
pub use format::{sniff, sniff_file, Format, SIGNATURES, SNIFF_LEN};
pub use raster::{npy_header_check, NpyInfo, LUMA_WEIGHTS_BT709};

/// Smallest accepted side length (pixels) of a height field, after cropping.
pub const MIN_SIDE: usize = 2;

/// Default pixel limit: 2^27 = 134 217 728 pixels (512 MiB of f32 heights).
pub const DEFAULT_MAX_PIXELS: u64 = 1 << 27;

/// Where a height field came from and what was done to it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Provenance {
    /// The source file; `None` for fields built in memory.
    pub file: Option<PathBuf>,
    /// Page read (1-based), for multi-page TIFF; 1 otherwise.
    pub page: usize,
    /// Pages in the file.
    pub page_count: usize,
    /// The decoded format, e.g. "TIFF 8-bit palette".
    pub format: String,
    /// Columns and rows of the stored frame before cropping.
    pub original_size: (usize, usize),
    /// What was kept of the stored frame.
    pub crop: CropRecord,
    /// Vendor and model, e.g. "Zeiss Merlin"; `None` when no vendor metadata was found.
    pub instrument: Option<String>,
    /// Where [`HeightField::pixel_size_m`] came from.
    pub calibration_source: CalibrationSource,
    /// How the pixel size was computed, in words.
    pub calibration_detail: String,
    /// Physical height of the scanned area (metres), if the metadata states it.
    pub scan_height_m: Option<f64>,
    /// Accelerating voltage (volts), if the metadata states it.
    pub beam_voltage_v: Option<f64>,
    /// Working distance (metres), if the metadata states it.
    pub working_distance_m: Option<f64>,
    /// The acquisition record (magnification, beam, detector, stage, date; see
    /// [`acquisition`]).
    pub acquisition: acquisition::Acquisition,
    /// Source pixels per output pixel along each axis after resampling (1 = not resampled).
    pub resample_factor: f64,
    /// Whether the least-squares plane was subtracted.
    pub levelled: bool,
}

/// Heights on a regular grid, row = y, column = x, with the physical size of one pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightField {
    /// Heights in grey levels (or the unit of the source array), `heights[[y, x]]`.
    pub heights: Array2<f32>,
    /// Edge length of one pixel in metres; `None` when the image is uncalibrated.
    pub pixel_size_m: Option<f64>,
    /// Where the field came from (file, page, crop, instrument, calibration source).
    pub provenance: Provenance,
    /// Problems found on the way that did not stop the read (malformed metadata, ...).
    pub warnings: Vec<String>,
}

impl HeightField {
    /// Wraps an array of heights; the pixel size is unknown until calibrated, the provenance empty.
    pub fn new(heights: Array2<f32>) -> Self {
        let (h, w) = heights.dim();
        HeightField {
            heights,
            pixel_size_m: None,
            provenance: Provenance {
                page: 1,
                page_count: 1,
                original_size: (w, h),
                crop: CropRecord {
                    width: w,
                    height: h,
                    ..Default::default()
                },
                resample_factor: 1.0,
                ..Default::default()
            },
            warnings: Vec::new(),
        }
    }

    /// Number of columns (pixels along x).
    pub fn width(&self) -> usize {
        self.heights.ncols()
    }

    /// Number of rows (pixels along y).
    pub fn height(&self) -> usize {
        self.heights.nrows()
    }

    /// Mean height, accumulated in f64; `None` for an empty field.
    pub fn mean(&self) -> Option<f64> {
        let n = self.heights.len();
        (n > 0).then(|| self.heights.iter().map(|&z| z as f64).sum::<f64>() / n as f64)
    }

    /// Minimum, maximum and mean height (f64); `None` for an empty field.
    pub fn min_max_mean(&self) -> Option<(f64, f64, f64)> {
        ops::min_max_mean(&self.heights)
    }

    /// Subtracts the least-squares plane (see [`ops::level_plane`]).
    pub fn level(&mut self) {
        ops::level_plane(&mut self.heights);
        self.provenance.levelled = true;
    }

    /// Block-averages so that the longer side is `target` pixels (see
    /// [`ops::resample_block_mean`]); the pixel size grows by the same factor.
    pub fn resample(&mut self, target: usize) {
        let (z, s) = ops::resample_block_mean(&self.heights, target);
        self.heights = z;
        self.pixel_size_m = self.pixel_size_m.map(|p| p * s);
        self.provenance.resample_factor *= s;
    }
}

/// Options of [`read_height_field`].
#[derive(Debug, Clone, PartialEq)]
pub struct ReadOptions {
    /// Page of a multi-page TIFF, counted from 1.
    pub page: usize,
    /// Databar removal or explicit crop.
    pub crop: CropSpec,
    /// Longer side after block-average resampling (pixels); `None` keeps the resolution.
    pub resample: Option<usize>,
    /// Subtract the least-squares plane.
    pub level: bool,
    /// Refuse images declaring more pixels than this (checked on the header, before decoding).
    pub max_pixels: u64,
    /// Pixel size override in metres (wins over all metadata).
    pub pixel_size_m: Option<f64>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            page: 1,
            crop: CropSpec::Auto,
            resample: None,
            level: false,
            max_pixels: DEFAULT_MAX_PIXELS,
            pixel_size_m: None,
        }
    }
}

/// Reads a micrograph (TIFF, PNG, JPEG, BMP), a `.npy` array or a `.gsf` / `.sdf` height field and
/// lifts it to a calibrated,
/// cropped height field. See the crate docs for the order of operations.
pub fn read_height_field(path: &Path, options: &ReadOptions) -> Result<HeightField, ImageError> {
    let bytes = read_image_bytes(path, options.max_pixels)?;
    height_field_from_bytes(path, &bytes, options)
}

/// Reads a micrograph file's bytes once its size is known to fit `max_pixels`: up to 4 samples of
/// 8 bytes per pixel plus 64 MiB of metadata, nothing larger can be an image within the limit, so
/// a huge file is refused before any of it is read.
pub fn read_image_bytes(path: &Path, max_pixels: u64) -> Result<Vec<u8>, ImageError> {
    let io = |cause| ImageError::Io {
        path: path.to_path_buf(),
        cause,
    };
    let limit = max_pixels.saturating_mul(32).saturating_add(64 << 20);
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > limit {
        return Err(ImageError::FileTooLarge {
            path: path.to_path_buf(),
            bytes: len,
            limit,
            max_pixels,
        });
    }
    std::fs::read(path).map_err(io)
}

/// As [`read_height_field`], from bytes already in memory; `path` names the source in messages
/// and is where a JEOL sidecar is looked for.
pub fn height_field_from_bytes(
    path: &Path,
    bytes: &[u8],
    options: &ReadOptions,
) -> Result<HeightField, ImageError> {
    if let Some(p) = options.pixel_size_m {
        if !(p.is_finite() && p > 0.0) {
            return Err(ImageError::BadOption {
                path: path.to_path_buf(),
                detail: format!("pixel size {p} m is not a positive length"),
            });
        }
    }
    let dec = raster::decode(path, bytes, options.page, options.max_pixels)?;
    let (h, w) = dec.heights.dim();
    if w < MIN_SIDE || h < MIN_SIDE {
        return Err(ImageError::TooSmall {
            path: path.to_path_buf(),
            width: w,
            height: h,
            min: MIN_SIDE,
            context: String::new(),
        });
    }
    let page0 = options.page - 1;
    let mut warnings = Vec::new();
    let vendor = calibration::from_metadata(path, dec.tiff.as_ref(), page0, w, h);
    let mut cal = match (vendor, dec.header_pixel_m) {
        (Some(c), _) => c,
        (None, Some((x, y))) => calibration::Calibration {
            pixel_size_m: Some(x),
            source: CalibrationSource::FileHeader,
            detail: format!("{} header: {x:e} m per pixel", dec.format),
            warnings: y
                .filter(|y| ((y - x) / x).abs() > 1e-6)
                .map(|y| {
                    vec![format!(
                        "the file's pixels are {x:e} m wide and {y:e} m high (not square); the \
                         width is used"
                    )]
                })
                .unwrap_or_default(),
            ..Default::default()
        },
        (None, None) => dec
            .tiff
            .as_ref()
            .and_then(|t| calibration::tiff_resolution(t, page0))
            .unwrap_or_default(),
    };
    warnings.append(&mut cal.warnings);
    // Metadata can state lengths whose quotient over- or underflows (a micron bar of 1e-320
    // pixels, an XResolution of 5e-324 per cm): such a pixel size is malformed metadata too.
    if let Some(p) = cal.pixel_size_m.filter(|p| !(p.is_finite() && *p > 0.0)) {
        warnings.push(format!(
            "the {} pixel size {p:e} m ({}) is not a positive length; uncalibrated",
            cal.source, cal.detail
        ));
        cal.pixel_size_m = None;
        cal.source = CalibrationSource::Uncalibrated;
        cal.detail = String::new();
        cal.scan_height_m = None;
    }
    if let Some(user) = options.pixel_size_m {
        if let Some(meta) = cal.pixel_size_m {
            if ((meta - user) / user).abs() > 0.02 {
                warnings.push(format!(
                    "the given pixel size {user:e} m overrides the {} value {meta:e} m",
                    cal.source
                ));
            }
        }
        cal.pixel_size_m = Some(user);
        cal.source = CalibrationSource::User;
        cal.detail = format!("given by the user: {user:e} m");
    }
    let scanned = cal.scanned_rows.map(|r| {
        let why = match cal.source {
            CalibrationSource::Jeol => format!("JEOL $CM_FULL_SIZE height = {r}"),
            _ => format!("FEI [Image] ResolutionY = {r}"),
        };
        (r, why)
    });
    let (heights, crop) = crop::apply(&dec.heights, options.crop, scanned).map_err(|detail| {
        ImageError::BadOption {
            path: path.to_path_buf(),
            detail,
        }
    })?;
    let (ch, cw) = heights.dim();
    if cw < MIN_SIDE || ch < MIN_SIDE {
        return Err(ImageError::TooSmall {
            path: path.to_path_buf(),
            width: cw,
            height: ch,
            min: MIN_SIDE,
            context: format!(" after cropping ({})", crop.detail),
        });
    }
    let mut field = HeightField {
        heights,
        pixel_size_m: cal.pixel_size_m,
        provenance: Provenance {
            file: Some(path.to_path_buf()),
            page: options.page,
            page_count: dec.page_count,
            format: dec.format,
            original_size: (w, h),
            crop,
            instrument: cal.instrument,
            calibration_source: cal.source,
            calibration_detail: cal.detail,
            scan_height_m: cal.scan_height_m,
            beam_voltage_v: cal.beam_voltage_v,
            working_distance_m: cal.working_distance_m,
            acquisition: cal.acquisition,
            resample_factor: 1.0,
            levelled: false,
        },
        warnings,
    };
    if let Some(target) = options.resample {
        if target < MIN_SIDE {
            return Err(ImageError::BadOption {
                path: path.to_path_buf(),
                detail: format!("resample target {target} is below {MIN_SIDE} pixels"),
            });
        }
        field.resample(target);
        if field.width() < MIN_SIDE || field.height() < MIN_SIDE {
            return Err(ImageError::TooSmall {
                path: path.to_path_buf(),
                width: field.width(),
                height: field.height(),
                min: MIN_SIDE,
                context: format!(" after resampling to {target}"),
            });
        }
    }
    if options.level {
        field.level();
    }
    Ok(field)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_and_mean() {
        let f = HeightField::new(Array2::from_shape_fn((2, 3), |(y, x)| (y * 3 + x) as f32));
        assert_eq!((f.width(), f.height()), (3, 2));
        assert_eq!(f.mean(), Some(2.5));
        assert_eq!(f.provenance.original_size, (3, 2));
        assert_eq!(HeightField::new(Array2::zeros((0, 0))).mean(), None);
    }

    #[test]
    fn resampling_scales_the_pixel_size() {
        let mut f = HeightField::new(Array2::from_shape_fn((8, 16), |(y, x)| (x + y) as f32));
        f.pixel_size_m = Some(1e-8);
        f.resample(4);
        assert_eq!((f.width(), f.height()), (4, 2));
        assert!((f.pixel_size_m.unwrap() - 4e-8).abs() < 1e-20);
        assert_eq!(f.provenance.resample_factor, 4.0);
    }
}
