//! Decoding the pixels of a micrograph into grey levels (f32), one page at a time.
//!
//! TIFF goes through our own header parser ([`crate::tiffmeta`]) and then the `tiff` crate; PNG,
//! JPEG and BMP through the `image` crate; `.npy` through `ndarray-npy`. Every path reads the
//! declared dimensions first and refuses them against the pixel limit before allocating pixels.

use crate::error::ImageError;
use crate::format::{sniff, Format, SIGNATURES};
use crate::tiffmeta::{self, TiffInfo};
use ndarray::Array2;
use std::io::Cursor;
use std::path::Path;

/// Luma weights of ITU-R BT.709 (the ones the `image` crate uses too), in units of 1/10000 so that
/// a grey colour (R = G = B) maps to exactly its own value.
pub const LUMA_WEIGHTS_BT709: [u32; 3] = [2126, 7152, 722];

/// The grey image of one page plus what is known about where it came from.
pub(crate) struct Decoded {
    pub heights: Array2<f32>,
    /// Human-readable format, e.g. "TIFF 8-bit palette".
    pub format: String,
    /// Pages in the file (1 for everything but multi-page TIFF).
    pub page_count: usize,
    /// The TIFF structure, for the metadata readers.
    pub tiff: Option<TiffInfo>,
    /// The pixel size a height-field file's own header states (GSF, SDF): (x, y) metres.
    pub header_pixel_m: Option<(f64, Option<f64>)>,
}

fn luma_int(r: u32, g: u32, b: u32) -> f32 {
    let [wr, wg, wb] = LUMA_WEIGHTS_BT709;
    // Exact in f64 for 16-bit inputs; one rounding to f32 at the end.
    ((wr as f64 * r as f64 + wg as f64 * g as f64 + wb as f64 * b as f64) / 10000.0) as f32
}

/// BT.709 luma of interleaved colour pixels of `channels` samples each (R, G, B first; alpha and
/// any further samples ignored).
fn luma_of_pixels<T: Copy + Into<u32>>(samples: &[T], channels: usize) -> Vec<f32> {
    samples
        .chunks_exact(channels)
        .map(|c| luma_int(c[0].into(), c[1].into(), c[2].into()))
        .collect()
}

fn luma_f(r: f32, g: f32, b: f32) -> f32 {
    let [wr, wg, wb] = LUMA_WEIGHTS_BT709;
    ((wr as f64 * r as f64 + wg as f64 * g as f64 + wb as f64 * b as f64) / 10000.0) as f32
}

fn check_limit(path: &Path, w: u64, h: u64, max_pixels: u64) -> Result<(), ImageError> {
    if w.saturating_mul(h) > max_pixels {
        return Err(ImageError::TooLarge {
            path: path.to_path_buf(),
            width: w,
            height: h,
            max_pixels,
        });
    }
    Ok(())
}

fn fmt_err(path: &Path, detail: impl Into<String>) -> ImageError {
    ImageError::Format {
        path: path.to_path_buf(),
        detail: detail.into(),
    }
}

fn page_err(path: &Path, page: usize, count: usize) -> ImageError {
    ImageError::BadOption {
        path: path.to_path_buf(),
        detail: format!(
            "page {page} requested, but the file has {count} page{} (pages count from 1)",
            if count == 1 { "" } else { "s" }
        ),
    }
}

/// Decodes page `page` (1-based) of the image in `bytes`.
pub(crate) fn decode(
    path: &Path,
    bytes: &[u8],
    page: usize,
    max_pixels: u64,
) -> Result<Decoded, ImageError> {
    if bytes.is_empty() {
        return Err(ImageError::Empty {
            path: path.to_path_buf(),
        });
    }
    let one_page = |page: usize| {
        if page != 1 {
            Err(page_err(path, page, 1))
        } else {
            Ok(())
        }
    };
    match sniff(bytes) {
        Some(Format::Tiff) => decode_tiff(path, bytes, page, max_pixels),
        Some(Format::Npy) => {
            one_page(page)?;
            decode_npy(path, bytes, max_pixels)
        }
        Some(kind @ (Format::Gsf | Format::Sdf)) => {
            one_page(page)?;
            let f = if kind == Format::Gsf {
                crate::fieldfiles::read_gsf(path, bytes, max_pixels)?
            } else {
                crate::fieldfiles::read_sdf(path, bytes, max_pixels)?
            };
            Ok(Decoded {
                heights: f.heights,
                format: f.format,
                page_count: 1,
                tiff: None,
                header_pixel_m: f.pixel_size_m.map(|x| (x, f.pixel_height_m)),
            })
        }
        Some(kind @ (Format::Png | Format::Jpeg | Format::Bmp)) => {
            one_page(page)?;
            // The png crate accepts a file cut inside its end chunk; a cut file is still cut.
            const IEND: [u8; 12] = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82];
            if kind == Format::Png && !bytes.windows(12).rev().any(|w| w == IEND) {
                return Err(ImageError::Truncated {
                    path: path.to_path_buf(),
                    detail: "the PNG does not end with its IEND chunk".into(),
                });
            }
            let f = match kind {
                Format::Png => image::ImageFormat::Png,
                Format::Jpeg => image::ImageFormat::Jpeg,
                _ => image::ImageFormat::Bmp,
            };
            decode_with_image_crate(path, bytes, f, max_pixels)
        }
        None => match image::guess_format(bytes) {
            Ok(image::ImageFormat::Bmp) => Err(ImageError::Truncated {
                path: path.to_path_buf(),
                detail: format!("a BMP of {} bytes has no complete header", bytes.len()),
            }),
            Ok(f) => Err(ImageError::Unsupported {
                path: path.to_path_buf(),
                detail: format!("{f:?} images are not read (TIFF, PNG, JPEG, BMP and .npy are)"),
            }),
            Err(_) => {
                let text = bytes
                    .iter()
                    .take(512)
                    .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace());
                Err(fmt_err(
                    path,
                    if text {
                        format!("the file is text, not an image (no {SIGNATURES} signature)")
                    } else {
                        format!("no {SIGNATURES} signature at the start of the file")
                    },
                ))
            }
        },
    }
}

fn decode_tiff(
    path: &Path,
    bytes: &[u8],
    page: usize,
    max_pixels: u64,
) -> Result<Decoded, ImageError> {
    let info = tiffmeta::parse(bytes).map_err(|d| {
        if d.starts_with("truncated") {
            ImageError::Truncated {
                path: path.to_path_buf(),
                detail: d.trim_start_matches("truncated: ").to_string(),
            }
        } else {
            fmt_err(path, format!("broken TIFF: {d}"))
        }
    })?;
    let page_count = info.ifds.len();
    if page == 0 || page > page_count {
        return Err(page_err(path, page, page_count));
    }
    let p = page - 1;
    let w = info
        .uint(p, tiffmeta::TAG_WIDTH)
        .ok_or_else(|| fmt_err(path, format!("TIFF page {page} has no ImageWidth tag")))?;
    let h = info
        .uint(p, tiffmeta::TAG_HEIGHT)
        .ok_or_else(|| fmt_err(path, format!("TIFF page {page} has no ImageLength tag")))?;
    if w == 0 || h == 0 {
        return Err(fmt_err(
            path,
            format!("TIFF page {page} declares {w}x{h} pixels"),
        ));
    }
    check_limit(path, w, h, max_pixels)?;
    info.check_extents(p, bytes.len()).map_err(|d| {
        if d.starts_with("truncated") {
            ImageError::Truncated {
                path: path.to_path_buf(),
                detail: d.trim_start_matches("truncated: ").to_string(),
            }
        } else {
            fmt_err(path, d)
        }
    })?;
    let photometric = info.uint(p, tiffmeta::TAG_PHOTOMETRIC).unwrap_or(1);
    let bits = info.uint(p, tiffmeta::TAG_BITS).unwrap_or(1);
    let samples = info.uint(p, tiffmeta::TAG_SAMPLES).unwrap_or(1);
    // Bounds the decoder's buffer (pixels x samples x bytes) before it allocates anything.
    if !(1..=4).contains(&samples) || !(1..=64).contains(&bits) {
        return Err(ImageError::Unsupported {
            path: path.to_path_buf(),
            detail: format!(
                "{samples} samples of {bits} bits per pixel (1 to 4 samples of up to 64 bits are read)"
            ),
        });
    }

    // The tiff crate does not decode palette images; it does decode their indices if the page is
    // relabelled as grey. So patch PhotometricInterpretation 3 -> 1 in a copy, decode, then look
    // the indices up in the ColorMap ourselves.
    let palette = photometric == 3;
    let patched;
    let data: &[u8] = if palette {
        if samples != 1 || !(bits == 8 || bits == 16) {
            return Err(ImageError::Unsupported {
                path: path.to_path_buf(),
                detail: format!("{bits}-bit palette TIFF with {samples} samples per pixel (8- and 16-bit palettes are read)"),
            });
        }
        let e = info
            .entry(p, tiffmeta::TAG_PHOTOMETRIC)
            .expect("photometric present");
        let mut copy = bytes.to_vec();
        let at = e.value_field_at;
        let one: Vec<u8> = match (e.typ, info.little_endian) {
            (3, true) => 1u16.to_le_bytes().to_vec(),
            (3, false) => 1u16.to_be_bytes().to_vec(),
            (4, true) => 1u32.to_le_bytes().to_vec(),
            (4, false) => 1u32.to_be_bytes().to_vec(),
            _ => {
                return Err(fmt_err(
                    path,
                    "PhotometricInterpretation tag of an unexpected type",
                ))
            }
        };
        copy[at..at + one.len()].copy_from_slice(&one);
        patched = copy;
        &patched
    } else {
        bytes
    };

    // Saturating: the pixel limit may be set as high as u64::MAX.
    let needed = w
        .saturating_mul(h)
        .saturating_mul(samples)
        .saturating_mul(bits.div_ceil(8))
        .try_into()
        .unwrap_or(usize::MAX);
    let mut limits = tiff::decoder::Limits::default();
    limits.decoding_buffer_size = limits.decoding_buffer_size.max(needed);
    let tiff_err = |e: tiff::TiffError| -> ImageError {
        match e {
            tiff::TiffError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
                ImageError::Truncated {
                    path: path.to_path_buf(),
                    detail: "the pixel data ends early".into(),
                }
            }
            tiff::TiffError::UnsupportedError(u) => ImageError::Unsupported {
                path: path.to_path_buf(),
                detail: u.to_string(),
            },
            other => fmt_err(path, format!("TIFF decoding failed: {other}")),
        }
    };
    let mut dec = tiff::decoder::Decoder::new(Cursor::new(data))
        .map_err(tiff_err)?
        .with_limits(limits);
    if p > 0 {
        dec.seek_to_image(p).map_err(tiff_err)?;
    }
    let colortype = dec.colortype().map_err(tiff_err)?;
    let result = dec.read_image().map_err(tiff_err)?;
    let (w, h) = (w as usize, h as usize);
    use tiff::decoder::DecodingResult as R;
    let values: Vec<f32> = match &result {
        R::U8(v) => v.iter().map(|&x| x as f32).collect(),
        R::U16(v) => v.iter().map(|&x| x as f32).collect(),
        R::U32(v) => v.iter().map(|&x| x as f32).collect(),
        R::U64(v) => v.iter().map(|&x| x as f32).collect(),
        R::I8(v) => v.iter().map(|&x| x as f32).collect(),
        R::I16(v) => v.iter().map(|&x| x as f32).collect(),
        R::I32(v) => v.iter().map(|&x| x as f32).collect(),
        R::I64(v) => v.iter().map(|&x| x as f32).collect(),
        R::F32(v) => v.clone(),
        R::F64(v) => v.iter().map(|&x| x as f32).collect(),
    };
    let (grey, format) = if palette {
        let map = info
            .uints(p, tiffmeta::TAG_COLORMAP)
            .ok_or_else(|| fmt_err(path, "palette TIFF without a ColorMap tag"))?;
        let n = 1usize << bits;
        if map.len() != 3 * n {
            return Err(fmt_err(
                path,
                format!(
                    "ColorMap has {} values; a {bits}-bit palette needs {}",
                    map.len(),
                    3 * n
                ),
            ));
        }
        // ColorMap values are 16-bit; divide by 257 so an 8-bit grey palette maps to 0..255.
        let lut: Vec<f32> = (0..n)
            .map(|i| {
                let v = luma_int(map[i] as u32, map[n + i] as u32, map[2 * n + i] as u32) as f64;
                (v / 257.0) as f32
            })
            .collect();
        // The indices are decoded by the tiff crate, which may read other (duplicate) tags than
        // the ones checked above: an index past the ColorMap is an error, not a panic.
        let grey = values
            .iter()
            .map(|&i| {
                lut.get(i as usize).copied().ok_or_else(|| {
                    fmt_err(
                        path,
                        format!("palette index {i} is outside the {n}-entry ColorMap"),
                    )
                })
            })
            .collect::<Result<Vec<f32>, _>>()?;
        (grey, format!("TIFF {bits}-bit palette"))
    } else {
        use tiff::ColorType as C;
        match colortype {
            C::Gray(b) => (values, format!("TIFF {b}-bit grey")),
            C::RGB(b) | C::RGBA(b) => {
                let k = if matches!(colortype, C::RGB(_)) { 3 } else { 4 };
                let grey = values
                    .chunks_exact(k)
                    .map(|c| luma_f(c[0], c[1], c[2]))
                    .collect();
                (
                    grey,
                    format!("TIFF {b}-bit {}", if k == 3 { "RGB" } else { "RGBA" }),
                )
            }
            other => {
                return Err(ImageError::Unsupported {
                    path: path.to_path_buf(),
                    detail: format!(
                        "TIFF colour type {other:?} (grey, palette, RGB and RGBA are read)"
                    ),
                })
            }
        }
    };
    if grey.len() != w * h {
        return Err(fmt_err(
            path,
            format!("decoded {} pixels for a {w}x{h} page", grey.len()),
        ));
    }
    // Float samples may be NaN or infinite outright, and f64 ones overflow f32.
    if let Some((i, &v)) = grey.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ImageError::NonFinite {
            path: path.to_path_buf(),
            value: v as f64,
            row: i / w,
            col: i % w,
        });
    }
    let heights = Array2::from_shape_vec((h, w), grey).expect("length checked");
    Ok(Decoded {
        heights,
        format,
        page_count,
        tiff: Some(info),
        header_pixel_m: None,
    })
}

fn decode_with_image_crate(
    path: &Path,
    bytes: &[u8],
    format: image::ImageFormat,
    max_pixels: u64,
) -> Result<Decoded, ImageError> {
    let img_err = |e: image::ImageError| -> ImageError {
        let s = e.to_string();
        if s.contains("eof") || s.contains("EOF") || s.contains("end of") || s.contains("truncat") {
            ImageError::Truncated {
                path: path.to_path_buf(),
                detail: s,
            }
        } else {
            fmt_err(path, format!("{format:?} decoding failed: {s}"))
        }
    };
    let reader = || {
        let mut r = image::ImageReader::new(Cursor::new(bytes));
        r.set_format(format);
        let mut limits = image::Limits::default();
        limits.max_alloc = None; // Our own pixel limit is checked from the header instead.
        r.limits(limits);
        r
    };
    let (w, h) = reader().into_dimensions().map_err(img_err)?;
    if w == 0 || h == 0 {
        return Err(fmt_err(path, format!("the image declares {w}x{h} pixels")));
    }
    check_limit(path, w as u64, h as u64, max_pixels)?;
    let img = reader().decode().map_err(img_err)?;
    let (w, h) = (w as usize, h as usize);
    use image::DynamicImage as D;
    let (grey, kind): (Vec<f32>, &str) = match img {
        D::ImageLuma8(b) => (
            b.into_raw().into_iter().map(f32::from).collect(),
            "8-bit grey",
        ),
        D::ImageLumaA8(b) => (
            b.into_raw().chunks_exact(2).map(|c| c[0] as f32).collect(),
            "8-bit grey+alpha",
        ),
        D::ImageLuma16(b) => (
            b.into_raw().into_iter().map(f32::from).collect(),
            "16-bit grey",
        ),
        D::ImageLumaA16(b) => (
            b.into_raw().chunks_exact(2).map(|c| c[0] as f32).collect(),
            "16-bit grey+alpha",
        ),
        D::ImageRgb8(b) => (luma_of_pixels(&b.into_raw(), 3), "8-bit RGB"),
        D::ImageRgba8(b) => (luma_of_pixels(&b.into_raw(), 4), "8-bit RGBA"),
        D::ImageRgb16(b) => (luma_of_pixels(&b.into_raw(), 3), "16-bit RGB"),
        D::ImageRgba16(b) => (luma_of_pixels(&b.into_raw(), 4), "16-bit RGBA"),
        other => (
            other
                .to_rgb32f()
                .into_raw()
                .chunks_exact(3)
                .map(|c| luma_f(c[0], c[1], c[2]))
                .collect(),
            "float RGB",
        ),
    };
    let heights = Array2::from_shape_vec((h, w), grey)
        .map_err(|_| fmt_err(path, "decoded pixel count does not match the dimensions"))?;
    Ok(Decoded {
        heights,
        format: format!("{format:?} {kind}"),
        page_count: 1,
        tiff: None,
        header_pixel_m: None,
    })
}

/// The parts of a `.npy` header we need before reading the data.
struct NpyHeader {
    descr: String,
    shape: Vec<u64>,
    data_start: usize,
}

fn npy_header(bytes: &[u8]) -> Result<NpyHeader, String> {
    if bytes.len() < 10 {
        return Err("truncated: the NumPy header is cut short".into());
    }
    let major = bytes[6];
    let (len, start): (usize, usize) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err("truncated: the NumPy header is cut short".into());
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        v => return Err(format!("NumPy format version {v} is unknown")),
    };
    let end = start
        .checked_add(len)
        .ok_or("NumPy header length overflows")?;
    let text = bytes
        .get(start..end)
        .ok_or("truncated: the NumPy header is cut short")?;
    let dict = npy_dict(&String::from_utf8_lossy(text))?;
    Ok(NpyHeader {
        descr: dict.descr,
        shape: dict.shape,
        data_start: end,
    })
}

/// The header dict of a `.npy` file.
struct NpyDict {
    descr: String,
    shape: Vec<u64>,
}

/// Parses the header dict as NumPy writes it, `{'descr': '<f8', 'fortran_order': False,
/// 'shape': (3, 4), }`: exactly the keys `descr` (a string), `fortran_order` (True or False) and
/// `shape` (a tuple of whole numbers), quoted with ' or ", in any order. Nothing else is accepted
/// (no escapes, expressions, comments or other keys), so that every header accepted here means
/// the same to `ndarray-npy`, which reads the data: the shape checked against the file's size is
/// the one it allocates for.
fn npy_dict(text: &str) -> Result<NpyDict, String> {
    let mut p = PyLiteral {
        rest: text.trim_start(),
    };
    p.expect('{')?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        p.skip_space();
        if p.eat('}') {
            break;
        }
        let key = p.string()?;
        p.skip_space();
        p.expect(':')?;
        p.skip_space();
        let duplicate = match key.as_str() {
            "descr" => descr.replace(p.string()?).is_some(),
            "fortran_order" => fortran.replace(p.boolean()?).is_some(),
            "shape" => shape.replace(p.tuple()?).is_some(),
            other => return Err(format!("NumPy header has an unknown key {other:?}")),
        };
        if duplicate {
            return Err(format!("NumPy header names {key:?} twice"));
        }
        p.skip_space();
        if p.eat('}') {
            break;
        }
        p.expect(',')?;
    }
    if !p.rest.trim().is_empty() {
        return Err("NumPy header has text after its dict".into());
    }
    let descr = descr.ok_or("NumPy header has no 'descr'")?;
    fortran.ok_or("NumPy header has no 'fortran_order'")?;
    let shape = shape.ok_or("NumPy header has no 'shape'")?;
    Ok(NpyDict { descr, shape })
}

/// A cursor over the Python literal of a `.npy` header dict (see [`npy_dict`]).
struct PyLiteral<'a> {
    rest: &'a str,
}

impl PyLiteral<'_> {
    fn skip_space(&mut self) {
        self.rest = self.rest.trim_start_matches([' ', '\t', '\n', '\r']);
    }

    fn eat(&mut self, c: char) -> bool {
        match self.rest.strip_prefix(c) {
            Some(r) => {
                self.rest = r;
                true
            }
            None => false,
        }
    }

    fn expect(&mut self, c: char) -> Result<(), String> {
        if self.eat(c) {
            return Ok(());
        }
        let found: String = self.rest.chars().take(12).collect();
        Err(format!("NumPy header dict: expected {c:?} at {found:?}"))
    }

    /// A string in ' or " quotes, without escapes.
    fn string(&mut self) -> Result<String, String> {
        let quote = match self.rest.chars().next() {
            Some(q @ ('\'' | '"')) => q,
            _ => return Err("NumPy header dict: expected a quoted string".into()),
        };
        let body = &self.rest[1..];
        let close = body
            .find(quote)
            .ok_or("NumPy header dict: a string is not closed")?;
        let s = &body[..close];
        if s.contains('\\') {
            return Err("NumPy header dict: escapes in strings are not read".into());
        }
        self.rest = &body[close + 1..];
        Ok(s.to_string())
    }

    fn boolean(&mut self) -> Result<bool, String> {
        for (word, value) in [("True", true), ("False", false)] {
            if let Some(r) = self.rest.strip_prefix(word) {
                self.rest = r;
                return Ok(value);
            }
        }
        Err("NumPy header dict: 'fortran_order' is not True or False".into())
    }

    /// A tuple of whole numbers: `()`, `(5,)`, `(3, 4)`, `(3, 4,)`.
    fn tuple(&mut self) -> Result<Vec<u64>, String> {
        let not_tuple = || "NumPy 'shape' is not a tuple of whole numbers".to_string();
        self.expect('(').map_err(|_| not_tuple())?;
        let mut out = Vec::new();
        let mut comma_after_last = false;
        loop {
            self.skip_space();
            if self.eat(')') {
                break;
            }
            let digits = self
                .rest
                .find(|c: char| !c.is_ascii_digit())
                .unwrap_or(self.rest.len());
            if digits == 0 {
                return Err(not_tuple());
            }
            let entry = &self.rest[..digits];
            out.push(
                entry
                    .parse::<u64>()
                    .map_err(|_| format!("NumPy shape entry {entry} is out of range"))?,
            );
            self.rest = &self.rest[digits..];
            self.skip_space();
            comma_after_last = self.eat(',');
            if !comma_after_last {
                self.skip_space();
                self.expect(')').map_err(|_| not_tuple())?;
                break;
            }
        }
        // `(5)` is the number 5 in Python, not a tuple.
        if out.len() == 1 && !comma_after_last {
            return Err(not_tuple());
        }
        Ok(out)
    }
}

/// Bytes per element of a NumPy dtype string such as `<f8` or `|u1` (0 if it names no size).
fn npy_item_bytes(descr: &str) -> u64 {
    let kind = descr.trim_start_matches(['<', '>', '|', '=']);
    kind.get(1..).and_then(|s| s.parse().ok()).unwrap_or(0)
}

/// Data bytes that `shape` elements of `item_bytes` each need, counting at least one byte per
/// element (a dtype of unknown size is still read element by element); u128, so that no declared
/// shape overflows.
fn npy_data_bytes(shape: &[u64], item_bytes: u64) -> u128 {
    shape.iter().fold(item_bytes.max(1) as u128, |acc, &d| {
        acc.saturating_mul(d as u128)
    })
}

/// What [`npy_header_check`] learned from a `.npy` header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NpyInfo {
    /// The dtype string as written, e.g. `"<f8"`.
    pub descr: String,
    /// The declared shape (elements per axis).
    pub shape: Vec<u64>,
    /// Bytes per element, from the dtype (0 if the dtype names none).
    pub item_bytes: u64,
}

/// Parses the header of a `.npy` file held in `bytes` and refuses it, before any array is
/// allocated, when the declared element count times the item size (at least one byte) exceeds the
/// data bytes the file actually has (a crafted or truncated header). The header must be the dict
/// NumPy writes (the keys `descr`, `fortran_order` and `shape`, nothing else). An empty file gives
/// [`ImageError::Empty`], a file that is not NumPy gives [`ImageError::Format`].
pub fn npy_header_check(path: &Path, bytes: &[u8]) -> Result<NpyInfo, ImageError> {
    if bytes.is_empty() {
        return Err(ImageError::Empty {
            path: path.to_path_buf(),
        });
    }
    if !bytes.starts_with(b"\x93NUMPY") {
        return Err(fmt_err(path, "not a NumPy .npy file (no \\x93NUMPY magic)"));
    }
    let hdr = npy_header(bytes).map_err(|d| {
        if d.starts_with("truncated") {
            ImageError::Truncated {
                path: path.to_path_buf(),
                detail: d.trim_start_matches("truncated: ").to_string(),
            }
        } else {
            fmt_err(path, d)
        }
    })?;
    let item_bytes = npy_item_bytes(&hdr.descr);
    let data = (bytes.len() as u64).saturating_sub(hdr.data_start as u64);
    let need = npy_data_bytes(&hdr.shape, item_bytes);
    if need > data as u128 {
        return Err(ImageError::Truncated {
            path: path.to_path_buf(),
            detail: format!(
                "the NumPy header declares shape {:?} of '{}' = {need} data bytes, the file has {data}",
                hdr.shape, hdr.descr
            ),
        });
    }
    Ok(NpyInfo {
        descr: hdr.descr,
        shape: hdr.shape,
        item_bytes,
    })
}

fn decode_npy(path: &Path, bytes: &[u8], max_pixels: u64) -> Result<Decoded, ImageError> {
    use ndarray_npy::ReadNpyExt;
    let hdr = npy_header(bytes).map_err(|d| {
        if d.starts_with("truncated") {
            ImageError::Truncated {
                path: path.to_path_buf(),
                detail: d.trim_start_matches("truncated: ").to_string(),
            }
        } else {
            fmt_err(path, d)
        }
    })?;
    if hdr.shape.len() != 2 {
        return Err(ImageError::Unsupported {
            path: path.to_path_buf(),
            detail: format!(
                "the NumPy array has {} dimensions (shape {:?}); a 2D height field is needed",
                hdr.shape.len(),
                hdr.shape
            ),
        });
    }
    let (h, w) = (hdr.shape[0], hdr.shape[1]);
    if w == 0 || h == 0 {
        return Err(ImageError::TooSmall {
            path: path.to_path_buf(),
            width: w as usize,
            height: h as usize,
            min: crate::MIN_SIDE,
            context: String::new(),
        });
    }
    check_limit(path, w, h, max_pixels)?;
    let kind = hdr.descr.trim_start_matches(['<', '>', '|', '=']);
    let need = hdr.data_start as u128 + npy_data_bytes(&hdr.shape, npy_item_bytes(&hdr.descr));
    if (bytes.len() as u128) < need {
        return Err(ImageError::Truncated {
            path: path.to_path_buf(),
            detail: format!(
                "a {h}x{w} '{}' array needs {need} bytes, the file has {}",
                hdr.descr,
                bytes.len()
            ),
        });
    }
    let cur = || Cursor::new(bytes);
    let npy_err = |e: ndarray_npy::ReadNpyError| fmt_err(path, format!("NumPy read failed: {e}"));
    let heights: Array2<f32> = match kind {
        "f4" => Array2::<f32>::read_npy(cur()).map_err(npy_err)?,
        "f8" => Array2::<f64>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(|v| v as f32),
        "i1" => Array2::<i8>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(f32::from),
        "i2" => Array2::<i16>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(f32::from),
        "i4" => Array2::<i32>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(|v| v as f32),
        "i8" => Array2::<i64>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(|v| v as f32),
        "u1" => Array2::<u8>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(f32::from),
        "u2" => Array2::<u16>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(f32::from),
        "u4" => Array2::<u32>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(|v| v as f32),
        "u8" => Array2::<u64>::read_npy(cur())
            .map_err(npy_err)?
            .mapv(|v| v as f32),
        _ => {
            return Err(ImageError::Unsupported {
                path: path.to_path_buf(),
                detail: format!(
                    "NumPy dtype '{}' (float and integer arrays are read)",
                    hdr.descr
                ),
            })
        }
    };
    // f64 -> f32 can overflow to infinity; NaN may be stored outright.
    if let Some(((row, col), &v)) = heights.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(ImageError::NonFinite {
            path: path.to_path_buf(),
            value: v as f64,
            row,
            col,
        });
    }
    Ok(Decoded {
        heights,
        format: format!("NumPy {}", hdr.descr),
        page_count: 1,
        tiff: None,
        header_pixel_m: None,
    })
}
