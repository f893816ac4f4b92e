//! Synthetic micrographs for tests and `data/`: fBm surfaces of a chosen Hurst exponent written as
//! 8- or 16-bit grey TIFF or PNG, optionally with a fake databar.
//!
//! # How a micrograph is made
//! 1. A surface from [`crate::synth`]: by default [`SurfaceKind::RowCutPath`], one exact
//!    (Davies-Harte) fBm path of `rows · cols` points cut into rows (each row an exact fBm path;
//!    the rows laid end to end give the path back); or [`SurfaceKind::Spectral`], the isotropic
//!    spectral-synthesis surface.
//! 2. Linear map of the surface's [min, max] to grey levels [8 %, 92 %] of full scale (255 or
//!    65535), rounded. Linear, so the Hurst exponent is unchanged; the margins keep the image
//!    content away from the extreme levels the databar uses.
//! 3. Optionally `databar_rows` rows appended below (the stored frame gets taller; the scanned
//!    area keeps `rows` rows): [`DatabarStyle::ZeissBox`] is a black rule line, then white with
//!    black glyph blocks and a black bottom line; [`DatabarStyle::FeiBand`] a white rule line, then
//!    black with white glyph blocks. The glyph pattern is fixed (not random), so detection does
//!    not depend on the seed.
//! 4. TIFF only: a pixel size is written as XResolution/YResolution per centimetre.

use crate::synth::{try_fbm_surface, try_fbm_surface_spectral};
use crate::ImageError;
use ndarray::Array2;
use std::path::PathBuf;

/// Which fBm surface to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SurfaceKind {
    /// One exact fBm path cut into rows ([`crate::synth::fbm_surface`]).
    #[default]
    RowCutPath,
    /// Isotropic spectral synthesis ([`crate::synth::fbm_surface_spectral`]).
    Spectral,
}

/// What the fake databar looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DatabarStyle {
    /// White box with a black frame and black text (as Zeiss's data zone).
    #[default]
    ZeissBox,
    /// Black band under a white rule line, white text (as FEI's databar).
    FeiBand,
}

/// Grey depth of the written file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BitDepth {
    /// 0..255.
    #[default]
    Eight,
    /// 0..65535.
    Sixteen,
}

/// File format of the written micrograph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FileFormat {
    /// Uncompressed grey TIFF.
    #[default]
    Tiff,
    /// Grey PNG.
    Png,
    /// 8-bit palette TIFF (PhotometricInterpretation 3 with a grey ColorMap), as Zeiss
    /// instruments write; needs [`BitDepth::Eight`] and writes no resolution tags (Zeiss keeps its
    /// calibration in the CZ_SEM tag).
    PaletteTiff,
}

/// Everything that defines a synthetic micrograph.
#[derive(Debug, Clone, PartialEq)]
pub struct MicrographSpec {
    /// Rows of the scanned area (pixels).
    pub rows: usize,
    /// Columns (pixels).
    pub cols: usize,
    /// Hurst exponent in (0, 1).
    pub hurst: f64,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
    /// Which surface.
    pub surface: SurfaceKind,
    /// Grey depth.
    pub bits: BitDepth,
    /// Rows of fake databar appended below the scanned area (0 = none).
    pub databar_rows: usize,
    /// Look of the databar.
    pub databar_style: DatabarStyle,
    /// Pixel size written into TIFF resolution tags (metres); `None` = none written.
    pub pixel_size_m: Option<f64>,
}

impl Default for MicrographSpec {
    fn default() -> Self {
        MicrographSpec {
            rows: 192,
            cols: 256,
            hurst: 0.5,
            seed: 1,
            surface: SurfaceKind::RowCutPath,
            bits: BitDepth::Eight,
            databar_rows: 0,
            databar_style: DatabarStyle::ZeissBox,
            pixel_size_m: None,
        }
    }
}

fn spec_err(detail: String) -> ImageError {
    ImageError::Encode {
        path: PathBuf::from("<synthetic micrograph>"),
        detail,
    }
}

/// The grey levels of the micrograph (scanned area plus databar), `[[y, x]]`, as written.
pub fn micrograph_grey(spec: &MicrographSpec) -> Result<Array2<u16>, ImageError> {
    if spec.rows < 2 || spec.cols < 2 {
        return Err(spec_err(format!(
            "a {}x{} micrograph is too small",
            spec.cols, spec.rows
        )));
    }
    let surface = match spec.surface {
        SurfaceKind::RowCutPath => try_fbm_surface(spec.rows, spec.cols, spec.hurst, spec.seed),
        SurfaceKind::Spectral => {
            try_fbm_surface_spectral(spec.rows, spec.cols, spec.hurst, spec.seed)
        }
    }
    .map_err(|e| spec_err(e.to_string()))?;
    let full = match spec.bits {
        BitDepth::Eight => 255.0,
        BitDepth::Sixteen => 65535.0,
    };
    let (lo, hi) = surface
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v as f64), b.max(v as f64))
        });
    let span = if hi > lo { hi - lo } else { 1.0 };
    let h = spec.rows + spec.databar_rows;
    let mut grey = Array2::from_shape_fn((h, spec.cols), |(y, x)| {
        if y < spec.rows {
            let t = (surface[[y, x]] as f64 - lo) / span;
            (full * (0.08 + 0.84 * t)).round() as u16
        } else {
            0
        }
    });
    draw_databar(&mut grey, spec.rows, spec.databar_style, full as u16);
    Ok(grey)
}

/// Draws a fake databar over the rows of `grey` from `first_row` down: a rule line and blocks of
/// "glyphs", black on white (Zeiss) or white on black (FEI), `full` being the white level.
pub fn draw_databar(grey: &mut Array2<u16>, first_row: usize, style: DatabarStyle, full: u16) {
    let rows = grey.nrows().saturating_sub(first_row);
    let (ink, paper) = match style {
        DatabarStyle::ZeissBox => (0, full),
        DatabarStyle::FeiBand => (full, 0),
    };
    for r in 0..rows {
        for x in 0..grey.ncols() {
            let rule = r == 0 || (style == DatabarStyle::ZeissBox && r + 1 == rows);
            // Glyph blocks: 3-pixel cells, a fixed pattern inside a margin of 2 rows.
            let glyph = r >= 2
                && r + 2 < rows
                && x % 8 < 5
                && ((x / 8) * 7 + r / 3) % 3 != 0
                && (r / 3) % 2 == 0;
            grey[[first_row + r, x]] = if rule || glyph { ink } else { paper };
        }
    }
}

/// The closest fraction n/d to `v` >= 0 with both in u32: the last convergent of `v`'s
/// continued fraction (or its best semiconvergent) that fits. A power-of-ten denominator would
/// keep only 7 digits of small values (0.0038 pixels per micrometre, an overview image).
pub(crate) fn rational(v: f64) -> tiff::encoder::Rational {
    let max = u32::MAX as f64;
    if !(v.is_finite() && v > 0.0) {
        return tiff::encoder::Rational { n: 0, d: 1 };
    }
    if v >= max {
        return tiff::encoder::Rational { n: u32::MAX, d: 1 };
    }
    // Convergents h/k of [a0; a1, a2, ...].
    let (mut h0, mut h1, mut k0, mut k1) = (0.0f64, 1.0f64, 1.0f64, 0.0f64);
    let mut x = v;
    for _ in 0..64 {
        let a = x.floor();
        let (h2, k2) = (a * h1 + h0, a * k1 + k0);
        if h2 > max || k2 > max {
            // The largest semiconvergent that fits, if it is closer than h1/k1.
            let t = ((max - h0) / h1).min((max - k0) / k1).floor();
            let (hs, ks) = (t * h1 + h0, t * k1 + k0);
            if ks > 0.0 && (hs / ks - v).abs() < (h1 / k1 - v).abs() {
                (h1, k1) = (hs, ks);
            }
            break;
        }
        (h0, h1, k0, k1) = (h1, h2, k1, k2);
        let frac = x - a;
        if frac < 1e-15 || (h1 / k1 - v).abs() <= f64::EPSILON * v {
            break;
        }
        x = 1.0 / frac;
    }
    tiff::encoder::Rational {
        n: h1 as u32,
        d: k1 as u32,
    }
}

/// An uncompressed grey TIFF of `grey` (values already in the range of `bits`), with the pixel
/// size in its resolution tags (pixels per centimetre) when given.
pub fn grey_tiff_bytes(
    grey: &Array2<u16>,
    bits: BitDepth,
    pixel_size_m: Option<f64>,
) -> Result<Vec<u8>, ImageError> {
    grey_tiff_bytes_tagged(grey, bits, pixel_size_m, &[])
}

/// [`grey_tiff_bytes`] with extra text tags `(tag number, text)`, e.g. a vendor's metadata
/// (FEI's INI text in tag 34682, [`fei_metadata`]): ASCII text as an ASCII tag, other text as
/// Latin-1 bytes (BYTE tag), as Zeiss writes the `µm` of its CZ_SEM records.
pub fn grey_tiff_bytes_tagged(
    grey: &Array2<u16>,
    bits: BitDepth,
    pixel_size_m: Option<f64>,
    ascii_tags: &[(u16, &str)],
) -> Result<Vec<u8>, ImageError> {
    use tiff::encoder::{colortype, TiffEncoder};
    let (h, w) = grey.dim();
    let mut out = std::io::Cursor::new(Vec::new());
    let terr = |e: tiff::TiffError| spec_err(format!("TIFF: {e}"));
    let mut enc = TiffEncoder::new(&mut out).map_err(terr)?;
    let px_per_cm = pixel_size_m.map(|p| 0.01 / p);
    match bits {
        BitDepth::Eight => {
            let data: Vec<u8> = grey.iter().map(|&v| v as u8).collect();
            let mut img = enc
                .new_image::<colortype::Gray8>(w as u32, h as u32)
                .map_err(terr)?;
            if let Some(r) = px_per_cm {
                img.resolution(tiff::tags::ResolutionUnit::Centimeter, rational(r));
            }
            write_text_tags(img.encoder(), ascii_tags).map_err(terr)?;
            img.write_data(&data).map_err(terr)?;
        }
        BitDepth::Sixteen => {
            let data: Vec<u16> = grey.iter().copied().collect();
            let mut img = enc
                .new_image::<colortype::Gray16>(w as u32, h as u32)
                .map_err(terr)?;
            if let Some(r) = px_per_cm {
                img.resolution(tiff::tags::ResolutionUnit::Centimeter, rational(r));
            }
            write_text_tags(img.encoder(), ascii_tags).map_err(terr)?;
            img.write_data(&data).map_err(terr)?;
        }
    }
    Ok(out.into_inner())
}

/// Writes each `(tag, text)` as [`grey_tiff_bytes_tagged`] says.
fn write_text_tags<W: std::io::Write + std::io::Seek, K: tiff::encoder::TiffKind>(
    dir: &mut tiff::encoder::DirectoryEncoder<'_, W, K>,
    tags: &[(u16, &str)],
) -> tiff::TiffResult<()> {
    for &(tag, text) in tags {
        let tag = tiff::tags::Tag::Unknown(tag);
        if text.is_ascii() {
            dir.write_tag(tag, text)?;
        } else {
            // Latin-1: characters above U+00FF have no byte; a '?' stands for them.
            let latin1: Vec<u8> = text
                .chars()
                .map(|c| u8::try_from(u32::from(c)).unwrap_or(b'?'))
                .collect();
            dir.write_tag(tag, &latin1[..])?;
        }
    }
    Ok(())
}

/// FEI / Thermo Fisher INI metadata (the text of TIFF tag 34682) for a `cols x rows` scan with
/// square pixels of `pixel_size_m` metres (no `[Scan]` section when `None`): `[System]`, `[Beam]
/// HV` (volts), `[Stage] WorkingDistance` (metres), `[Scan] PixelWidth/PixelHeight` (metres),
/// `[Image] ResolutionX/Y` (the scanned pixels, so a databar below them is cropped by the
/// metadata).
pub fn fei_metadata(
    cols: usize,
    rows: usize,
    pixel_size_m: Option<f64>,
    beam_voltage_v: f64,
    working_distance_m: f64,
) -> String {
    let Some(pixel_size_m) = pixel_size_m else {
        return format!(
            "[System]\r\nType=SEM\r\nSystemType=semvis synthetic\r\n\
             [Beam]\r\nHV={beam_voltage_v}\r\n\
             [Stage]\r\nWorkingDistance={working_distance_m:e}\r\n\
             [Image]\r\nResolutionX={cols}\r\nResolutionY={rows}\r\n"
        );
    };
    format!(
        "[User]\r\nDate=12/16/2026\r\nTime=10:00:00 AM\r\n\
         [System]\r\nType=SEM\r\nSystemType=semvis synthetic\r\n\
         [Beam]\r\nHV={beam_voltage_v}\r\nBeam=EBeam\r\n\
         [EBeam]\r\nHV={beam_voltage_v}\r\nHFW={hfw:e}\r\n\
         [Stage]\r\nWorkingDistance={working_distance_m:e}\r\n\
         [Scan]\r\nPixelWidth={pixel_size_m:e}\r\nPixelHeight={pixel_size_m:e}\r\nHorFieldsize={hfw:e}\r\n\
         [Image]\r\nResolutionX={cols}\r\nResolutionY={rows}\r\n",
        hfw = pixel_size_m * cols as f64
    )
}

/// Zeiss CZ_SEM metadata (the text of TIFF tag 34118, as SmartSEM writes its records) for a
/// `cols x rows` scan with square pixels of `pixel_size_m` metres: `Width` and `Height` of the
/// scanned area (the reader's pixel size is `Width / columns`), `Image Pixel Size`, `EHT`
/// (kilovolts), `WD` (millimetres), the detector and the date. Zeiss states no scanned rows: the
/// reader finds the data zone below the image by its frame ([`DatabarStyle::ZeissBox`]).
pub fn zeiss_metadata(
    cols: usize,
    rows: usize,
    pixel_size_m: f64,
    beam_voltage_v: f64,
    working_distance_m: f64,
) -> String {
    format!(
        "0\r\n{pixel_size_m:e}\r\nSem = semvis synthetic\r\n\
         Width = {w:.4} \u{b5}m\r\nHeight = {h:.4} \u{b5}m\r\n\
         Image Pixel Size = {p:.4} nm\r\n\
         EHT = {kv:.2} kV\r\nWD = {wd:.3} mm\r\nDetector = SE2\r\n\
         Date :16 Dec 2026\r\nTime :10:00:00\r\n",
        w = pixel_size_m * cols as f64 * 1e6,
        h = pixel_size_m * rows as f64 * 1e6,
        p = pixel_size_m * 1e9,
        kv = beam_voltage_v / 1e3,
        wd = working_distance_m * 1e3,
    )
}

/// Encodes the micrograph as a file (bytes). Returns the bytes and the grey levels written.
pub fn encode_micrograph(
    spec: &MicrographSpec,
    format: FileFormat,
) -> Result<(Vec<u8>, Array2<u16>), ImageError> {
    let grey = micrograph_grey(spec)?;
    let (h, w) = grey.dim();
    let bytes = match format {
        FileFormat::Tiff => grey_tiff_bytes(&grey, spec.bits, spec.pixel_size_m)?,
        FileFormat::PaletteTiff => {
            if spec.bits != BitDepth::Eight {
                return Err(spec_err("a palette TIFF holds 8-bit indices".into()));
            }
            let indices: Vec<u8> = grey.iter().map(|&v| v.min(255) as u8).collect();
            palette_tiff_bytes(w, h, &indices)?
        }
        FileFormat::Png => {
            let mut out = std::io::Cursor::new(Vec::new());
            let perr = |e: image::ImageError| spec_err(format!("PNG: {e}"));
            match spec.bits {
                BitDepth::Eight => {
                    let data: Vec<u8> = grey.iter().map(|&v| v as u8).collect();
                    image::GrayImage::from_raw(w as u32, h as u32, data)
                        .expect("size")
                        .write_to(&mut out, image::ImageFormat::Png)
                        .map_err(perr)?;
                }
                BitDepth::Sixteen => {
                    let data: Vec<u16> = grey.iter().copied().collect();
                    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(
                        w as u32, h as u32, data,
                    )
                    .expect("size")
                    .write_to(&mut out, image::ImageFormat::Png)
                    .map_err(perr)?;
                }
            }
            out.into_inner()
        }
    };
    Ok((bytes, grey))
}

/// An 8-bit palette TIFF of `w x h` indices (row-major) with the grey ColorMap `i -> i * 257`.
fn palette_tiff_bytes(w: usize, h: usize, indices: &[u8]) -> Result<Vec<u8>, ImageError> {
    use tiff::encoder::{colortype, TiffEncoder};
    use tiff::tags::Tag;
    let grey: Vec<u16> = (0..256u32).map(|i| (i * 257) as u16).collect();
    let map = [grey.clone(), grey.clone(), grey].concat();
    let e = |e: tiff::TiffError| spec_err(format!("palette TIFF: {e}"));
    let mut out = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out).map_err(e)?;
    let mut img = enc
        .new_image::<colortype::Gray8>(w as u32, h as u32)
        .map_err(e)?;
    img.encoder()
        .write_tag(Tag::PhotometricInterpretation, 3u16)
        .map_err(e)?;
    img.encoder()
        .write_tag(Tag::ColorMap, &map[..])
        .map_err(e)?;
    img.write_data(indices).map_err(e)?;
    Ok(out.into_inner())
}

/// The demo set of `semvis synth` and `make demo`: an 8-bit TIFF with a Zeiss-like databar, a
/// 16-bit TIFF with an FEI-like databar, an 8-bit PNG, a 16-bit spectral PNG and an 8-bit palette
/// TIFF with a Zeiss-like databar, each `cols x rows` pixels of scanned area (databar rows extra,
/// `max(rows / 8, 8)`), 10 nm pixels in the TIFF resolution tags where there are any. Returns file
/// names and bytes.
pub fn demo_set(cols: usize, rows: usize) -> Result<Vec<(String, Vec<u8>)>, ImageError> {
    let bar = (rows / 8).max(8);
    let base = MicrographSpec {
        rows,
        cols,
        pixel_size_m: Some(10e-9),
        ..Default::default()
    };
    let specs = [
        (
            format!("fbm_h030_{cols}x{rows}_8bit_zeissbar.tif"),
            MicrographSpec {
                hurst: 0.3,
                seed: 30,
                databar_rows: bar,
                ..base.clone()
            },
            FileFormat::Tiff,
        ),
        (
            format!("fbm_h070_{cols}x{rows}_16bit_feibar.tif"),
            MicrographSpec {
                hurst: 0.7,
                seed: 70,
                bits: BitDepth::Sixteen,
                databar_rows: bar,
                databar_style: DatabarStyle::FeiBand,
                ..base.clone()
            },
            FileFormat::Tiff,
        ),
        (
            format!("fbm_h050_{cols}x{rows}_8bit.png"),
            MicrographSpec {
                hurst: 0.5,
                seed: 50,
                pixel_size_m: None,
                ..base.clone()
            },
            FileFormat::Png,
        ),
        (
            format!("fbm_h080_spectral_{cols}x{rows}_16bit.png"),
            MicrographSpec {
                hurst: 0.8,
                seed: 80,
                surface: SurfaceKind::Spectral,
                bits: BitDepth::Sixteen,
                pixel_size_m: None,
                ..base.clone()
            },
            FileFormat::Png,
        ),
        (
            format!("fbm_h060_{cols}x{rows}_palette_zeissbar.tif"),
            MicrographSpec {
                hurst: 0.6,
                seed: 60,
                databar_rows: bar,
                pixel_size_m: None,
                ..base
            },
            FileFormat::PaletteTiff,
        ),
    ];
    specs
        .into_iter()
        .map(|(name, spec, format)| Ok((name, encode_micrograph(&spec, format)?.0)))
        .collect()
}

/// The synthetic micrographs shipped in `data/micrographs/`: file name, spec and format. The
/// example `make_micrographs` writes them; a test checks the shipped bytes are what it writes.
pub fn shipped() -> Vec<(&'static str, MicrographSpec, FileFormat)> {
    let base = MicrographSpec {
        rows: 192,
        cols: 256,
        pixel_size_m: Some(10e-9),
        ..Default::default()
    };
    vec![
        (
            "fbm_h030_256x192_8bit_zeissbar.tif",
            MicrographSpec {
                hurst: 0.3,
                seed: 30,
                databar_rows: 24,
                ..base.clone()
            },
            FileFormat::Tiff,
        ),
        (
            "fbm_h070_256x192_16bit_feibar.tif",
            MicrographSpec {
                hurst: 0.7,
                seed: 70,
                bits: BitDepth::Sixteen,
                databar_rows: 20,
                databar_style: DatabarStyle::FeiBand,
                ..base.clone()
            },
            FileFormat::Tiff,
        ),
        (
            "fbm_h050_256x192_8bit.png",
            MicrographSpec {
                hurst: 0.5,
                seed: 50,
                pixel_size_m: None,
                ..base.clone()
            },
            FileFormat::Png,
        ),
        (
            "fbm_h080_spectral_192x192_16bit.png",
            MicrographSpec {
                rows: 192,
                cols: 192,
                hurst: 0.8,
                seed: 80,
                surface: SurfaceKind::Spectral,
                bits: BitDepth::Sixteen,
                pixel_size_m: None,
                ..base
            },
            FileFormat::Png,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_levels_stay_inside_the_margins_and_databar_is_extreme() {
        let spec = MicrographSpec {
            rows: 40,
            cols: 64,
            databar_rows: 10,
            ..Default::default()
        };
        let g = micrograph_grey(&spec).unwrap();
        assert_eq!(g.dim(), (50, 64));
        let scan = g.slice(ndarray::s![..40, ..]);
        let (lo, hi) = scan
            .iter()
            .fold((u16::MAX, 0), |(a, b), &v| (a.min(v), b.max(v)));
        // 0.08 * 255 = 20.4 and 0.92 * 255 = 234.6: the surface's min and max land there.
        assert_eq!((lo, hi), (20, 235));
        assert!(g.row(40).iter().all(|&v| v == 0), "rule line");
        assert!(g
            .slice(ndarray::s![40.., ..])
            .iter()
            .all(|&v| v == 0 || v == 255));
        // Same seed, same micrograph; another seed, another.
        assert_eq!(g, micrograph_grey(&spec).unwrap());
        assert_ne!(
            g,
            micrograph_grey(&MicrographSpec {
                seed: 2,
                ..spec.clone()
            })
            .unwrap()
        );
        assert!(micrograph_grey(&MicrographSpec { hurst: 1.5, ..spec }).is_err());
    }

    #[test]
    fn rational_is_close() {
        // Pixels per centimetre and per micrometre, from a 10 nm pixel to a 264 µm navcam pixel.
        for v in [
            1e6,
            1.7167e6,
            3.3,
            123456.789,
            0.0037882517,
            100.0,
            81.14,
            1e-5,
        ] {
            let r = rational(v);
            assert!(
                ((r.n as f64 / r.d as f64) - v).abs() / v < 1e-12,
                "{v}: {}/{}",
                r.n,
                r.d
            );
        }
        let third = rational(1.0 / 3.0);
        assert_eq!((third.n, third.d), (1, 3));
    }
}
