//! One module per subcommand.

pub mod analyze;
pub mod completions;
pub mod correlate;
pub mod fractal;
pub mod heightfield;
pub mod hurst;
pub mod join;
pub mod manifest;
pub mod merge;
pub mod network;
pub mod phase;
pub mod precision;
pub mod report;
// Run only in `semvis-models` (libtorch); `semvis` parses it and hands it over.
#[allow(dead_code)]
pub mod predict;
// Run only in `semvis-models` (libtorch); `semvis` parses it and hands it over.
#[allow(dead_code)]
pub mod reproduce;
pub mod stats;
pub mod summary;
pub mod surface;
pub mod synth;
// Run only in `semvis-models` (libtorch); `semvis` parses it and hands it over.
#[allow(dead_code)]
pub mod train;
pub mod triads;
// Run only in `semvis-models` (libtorch); `semvis` parses it and hands it over.
#[allow(dead_code)]
pub mod validate;
pub mod vg1d;

/// How a one-image command reads its micrograph (flattened into `phase` and `surface`): the page,
/// the databar crop, a pixel size overriding the metadata, the pixel limit.
#[derive(clap::Args, Clone, Copy)]
pub struct ReadArgs {
    /// Page of a multi-page TIFF, counted from 1.
    #[arg(long, default_value_t = 1)]
    pub page: usize,
    /// Databar removal: auto (metadata, else detection), none, bottom:PX, or x,y,w,h to keep.
    #[arg(long, default_value = "auto")]
    pub crop: semvis::image::CropSpec,
    /// Pixel size in metres; overrides the file's metadata.
    #[arg(long, value_name = "M")]
    pub pixel_size: Option<f64>,
    /// Refuse images declaring more pixels than this.
    #[arg(long, value_name = "N", default_value_t = semvis::image::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
}

impl ReadArgs {
    /// The reader's options (full resolution, not levelled).
    pub fn options(&self) -> semvis::image::ReadOptions {
        semvis::image::ReadOptions {
            page: self.page,
            crop: self.crop,
            max_pixels: self.max_pixels,
            pixel_size_m: self.pixel_size,
            ..semvis::image::ReadOptions::default()
        }
    }
}

/// How an input table was written, when the detection should not decide (flattened into every
/// command that reads a CSV table).
#[derive(clap::Args, Clone, Copy, Default)]
pub struct TableFormat {
    /// The tables' separator: `,`, `;` or `tab` (default: detected from the header row).
    #[arg(long, value_name = "SEP", value_parser = parse_delimiter, global = false)]
    pub delimiter: Option<u8>,
    /// The tables' numbers have decimal commas (`1,5`); default: detected (with `;` or tabs).
    #[arg(long)]
    pub decimal_comma: bool,
}

fn parse_delimiter(s: &str) -> Result<u8, String> {
    match s {
        "," => Ok(b','),
        ";" => Ok(b';'),
        "tab" | "\\t" => Ok(b'\t'),
        _ => Err(format!("{s:?}: expected ',', ';' or tab")),
    }
}

/// Reads a CSV table as `format` says (detected where it says nothing) and notes on stderr
/// when it is not plain `,`-separated with decimal points.
pub fn read_table(
    path: &std::path::Path,
    format: &TableFormat,
) -> anyhow::Result<semvis::stats::Table> {
    use semvis::stats::{Dialect, Table};
    let table = if format.delimiter.is_none() && !format.decimal_comma {
        Table::read(path)?
    } else {
        let bytes = std::fs::read(path)
            .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", path.display()))?;
        let detected = Dialect::detect(&bytes);
        let dialect = Dialect {
            delimiter: format.delimiter.unwrap_or(detected.delimiter),
            decimal_comma: format.decimal_comma || detected.decimal_comma,
        };
        Table::from_bytes_as(path, &bytes, dialect)?
    };
    if let Some(note) = table.dialect_note() {
        crate::log::note(note);
    }
    Ok(table)
}

/// Lists on stderr what a join of image features to specimen rows left out: the specimens of
/// `table` without an image in `features`, and the images of no specimen of it.
pub fn note_unmatched(
    command: &str,
    joined: &semvis::pipeline::Joined,
    features: &std::path::Path,
    table: &std::path::Path,
) {
    if !joined.unmatched_specimens.is_empty() {
        eprintln!(
            "semvis {command}: {} specimens without an image in {}, left out: {}",
            joined.unmatched_specimens.len(),
            features.display(),
            joined.unmatched_specimens.join(", ")
        );
    }
    if !joined.unmatched_images.is_empty() {
        eprintln!(
            "semvis {command}: {} images of no specimen in {}: {}",
            joined.unmatched_images.len(),
            table.display(),
            joined.unmatched_images.join(", ")
        );
    }
}
