//! The one error type of the image stage. Every message names the file it is about.

use std::path::PathBuf;

/// Why a micrograph could not be read or exported. `Display` always starts with the file's path.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The operating system refused to read the file (missing, permission, directory, ...).
    #[error("{}: cannot read: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said (in the message, deliberately not a chained `source`,
        /// so that `{err:#}` does not print it twice).
        cause: std::io::Error,
    },
    /// The file has zero bytes.
    #[error("{}: the file is empty (0 bytes)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The bytes are not an image in any format this stage reads.
    #[error("{}: not a readable image: {detail}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        detail: String,
    },
    /// The file ends before the data its header declares.
    #[error("{}: the file is truncated: {detail}", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Which data is missing.
        detail: String,
    },
    /// A valid image of a kind this stage does not handle (e.g. 4-bit palette, complex samples).
    #[error("{}: unsupported image: {detail}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is not supported.
        detail: String,
    },
    /// The header declares more pixels than allowed; refused before any pixel buffer is allocated.
    #[error(
        "{}: the image declares {width}x{height} = {} pixels, more than the limit of {max_pixels} \
         (raise the pixel limit if this is intended)",
        path.display(), *width as u128 * *height as u128
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Declared columns.
        width: u64,
        /// Declared rows.
        height: u64,
        /// The limit in force (pixels).
        max_pixels: u64,
    },
    /// The file is larger than any image within the pixel limit could be; refused before reading.
    #[error(
        "{}: the file has {bytes} bytes, more than an image within the limit of {max_pixels} \
         pixels can take ({limit} bytes; raise the pixel limit if this is intended)",
        path.display()
    )]
    FileTooLarge {
        /// The file.
        path: PathBuf,
        /// Its size (bytes).
        bytes: u64,
        /// The largest size accepted (bytes).
        limit: u64,
        /// The pixel limit in force.
        max_pixels: u64,
    },
    /// Fewer than [`crate::MIN_SIDE`] pixels along a side (after cropping, if any).
    #[error("{}: the image is {width}x{height} pixels{context}; at least {min}x{min} are needed", path.display())]
    TooSmall {
        /// The file.
        path: PathBuf,
        /// Columns left.
        width: usize,
        /// Rows left.
        height: usize,
        /// The minimum side length (pixels).
        min: usize,
        /// E.g. " after cropping 77 databar rows", or empty.
        context: String,
    },
    /// An option does not fit this file (page out of range, crop outside the image, ...).
    #[error("{}: {detail}", path.display())]
    BadOption {
        /// The file.
        path: PathBuf,
        /// What does not fit.
        detail: String,
    },
    /// The heights contain NaN or infinity (only possible for float `.npy` arrays and float
    /// TIFFs).
    #[error("{}: the heights contain a non-finite value ({value}) at row {row}, column {col}", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The offending value.
        value: f64,
        /// Its row (y).
        row: usize,
        /// Its column (x).
        col: usize,
    },
    /// A series file (text or 1D `.npy`) cannot be read as a series.
    #[error("{}: {detail}", path.display())]
    Series {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        detail: String,
    },
    /// Encoding an export (`.npy`, PNG, TIFF) failed.
    #[error("{}: cannot encode: {detail}", path.display())]
    Encode {
        /// The file being written (or the source file, when encoding to memory).
        path: PathBuf,
        /// What failed.
        detail: String,
    },
}
