//! A small, bounds-checked reader of TIFF directories (IFDs), independent of the `tiff` crate.
//!
//! Why our own: vendor tags (Zeiss 34118, FEI 34682/34680) are ASCII by type but hold Latin-1
//! bytes (the "µ" of µm), which the `tiff` crate rejects as invalid UTF-8; and the header must be
//! read (dimensions, page count, strip extents) before anything is allocated for pixels.

/// One directory entry: the tag, its field type, value count and the raw value bytes (in the file's
/// byte order), plus where the entry sits in the file (to patch it, see `read_pixels`).
#[derive(Debug, Clone)]
pub(crate) struct Entry {
    pub tag: u16,
    pub typ: u16,
    pub count: u64,
    pub bytes: Vec<u8>,
    /// File offset of the entry's inline value/offset field.
    pub value_field_at: usize,
}

/// One image file directory (a page).
#[derive(Debug, Clone)]
pub(crate) struct Ifd {
    pub entries: Vec<Entry>,
}

/// The parsed structure of a TIFF file.
#[derive(Debug, Clone)]
pub(crate) struct TiffInfo {
    pub little_endian: bool,
    pub ifds: Vec<Ifd>,
}

pub(crate) const TAG_WIDTH: u16 = 256;
pub(crate) const TAG_HEIGHT: u16 = 257;
pub(crate) const TAG_BITS: u16 = 258;
pub(crate) const TAG_PHOTOMETRIC: u16 = 262;
pub(crate) const TAG_STRIP_OFFSETS: u16 = 273;
pub(crate) const TAG_SAMPLES: u16 = 277;
pub(crate) const TAG_STRIP_BYTES: u16 = 279;
pub(crate) const TAG_DESCRIPTION: u16 = 270;
pub(crate) const TAG_XRES: u16 = 282;
pub(crate) const TAG_YRES: u16 = 283;
pub(crate) const TAG_RES_UNIT: u16 = 296;
pub(crate) const TAG_COLORMAP: u16 = 320;
pub(crate) const TAG_TILE_OFFSETS: u16 = 324;
pub(crate) const TAG_TILE_BYTES: u16 = 325;
pub(crate) const TAG_ZEISS: u16 = 34118;
pub(crate) const TAG_FEI_SFEG: u16 = 34680;
pub(crate) const TAG_FEI_HELIOS: u16 = 34682;
pub(crate) const TAG_TESCAN: u16 = 50431;

/// Upper bound on pages followed, against IFD chains that loop or never end.
const MAX_IFDS: usize = 4096;

fn type_size(typ: u16) -> Option<u64> {
    Some(match typ {
        1 | 2 | 6 | 7 => 1,
        3 | 8 => 2,
        4 | 9 | 11 | 13 => 4,
        5 | 10 | 12 | 16 | 17 | 18 => 8,
        _ => return None,
    })
}

/// Is this a TIFF at all (either byte order, classic or BigTIFF)?
pub(crate) fn is_tiff(bytes: &[u8]) -> bool {
    crate::format::sniff(bytes) == Some(crate::format::Format::Tiff)
}

struct Rd<'a> {
    b: &'a [u8],
    le: bool,
}

impl Rd<'_> {
    fn u16(&self, at: usize) -> Result<u16, String> {
        let s = self
            .b
            .get(at..at + 2)
            .ok_or_else(|| format!("header field at byte {at} lies past the end of the file"))?;
        let a = [s[0], s[1]];
        Ok(if self.le {
            u16::from_le_bytes(a)
        } else {
            u16::from_be_bytes(a)
        })
    }
    fn u32(&self, at: usize) -> Result<u32, String> {
        let s = self
            .b
            .get(at..at + 4)
            .ok_or_else(|| format!("header field at byte {at} lies past the end of the file"))?;
        let a = [s[0], s[1], s[2], s[3]];
        Ok(if self.le {
            u32::from_le_bytes(a)
        } else {
            u32::from_be_bytes(a)
        })
    }
    fn u64(&self, at: usize) -> Result<u64, String> {
        let s = self
            .b
            .get(at..at + 8)
            .ok_or_else(|| format!("header field at byte {at} lies past the end of the file"))?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(if self.le {
            u64::from_le_bytes(a)
        } else {
            u64::from_be_bytes(a)
        })
    }
}

/// Parses the header and every IFD. Errors are plain strings (the caller adds the path); an error
/// whose text starts with "truncated" means the file ends too early.
pub(crate) fn parse(bytes: &[u8]) -> Result<TiffInfo, String> {
    if !is_tiff(bytes) {
        return Err("no TIFF signature".into());
    }
    if bytes.len() < 8 {
        return Err("truncated: the TIFF header is cut short".into());
    }
    let le = bytes[0] == b'I';
    let r = Rd { b: bytes, le };
    let bigtiff = r.u16(2)? == 43;
    let mut next = if bigtiff {
        r.u64(8)
            .map_err(|_| "truncated: the BigTIFF header is cut short".to_string())?
    } else {
        r.u32(4)? as u64
    };
    let mut ifds = Vec::new();
    let mut seen = std::collections::HashSet::new();
    while next != 0 {
        if ifds.len() >= MAX_IFDS || !seen.insert(next) {
            return Err("the chain of image directories loops or is absurdly long".into());
        }
        let at = usize::try_from(next).map_err(|_| "IFD offset out of range".to_string())?;
        if at >= bytes.len() {
            return Err(format!(
                "truncated: image directory {} starts at byte {at}, but the file has {} bytes",
                ifds.len() + 1,
                bytes.len()
            ));
        }
        let (n, first, entry_len) = if bigtiff {
            (r.u64(at).map_err(trunc)?, at + 8, 20usize)
        } else {
            (r.u16(at).map_err(trunc)? as u64, at + 2, 12usize)
        };
        let n = usize::try_from(n).map_err(|_| "IFD entry count out of range".to_string())?;
        let end = n
            .checked_mul(entry_len)
            .and_then(|l| l.checked_add(first))
            .ok_or("IFD entry count out of range")?;
        if end > bytes.len() {
            return Err(format!(
                "truncated: image directory {} declares {n} entries, past the end of the file",
                ifds.len() + 1
            ));
        }
        let mut entries = Vec::with_capacity(n);
        for i in 0..n {
            let e = first + i * entry_len;
            let tag = r.u16(e)?;
            let typ = r.u16(e + 2)?;
            let (count, field, field_len) = if bigtiff {
                (r.u64(e + 4)?, e + 12, 8u64)
            } else {
                (r.u32(e + 4)? as u64, e + 8, 4u64)
            };
            let Some(size) = type_size(typ) else {
                continue; // Unknown field types are skipped, as the TIFF spec asks.
            };
            let len = size.checked_mul(count).ok_or("tag value size overflows")?;
            let (start, value_bytes) = if len <= field_len {
                (field, len)
            } else {
                let off = if bigtiff {
                    r.u64(field)?
                } else {
                    r.u32(field)? as u64
                };
                (
                    usize::try_from(off).map_err(|_| "tag offset out of range")?,
                    len,
                )
            };
            let stop = (start as u64)
                .checked_add(value_bytes)
                .ok_or("tag extent overflows")?;
            if stop > bytes.len() as u64 {
                // A value past the end: the file is cut short (or the tag is corrupt).
                if matches!(
                    tag,
                    TAG_WIDTH | TAG_HEIGHT | TAG_STRIP_OFFSETS | TAG_STRIP_BYTES
                ) {
                    return Err(format!(
                        "truncated: tag {tag} of image directory {} ends at byte {stop}, but the \
                         file has {} bytes",
                        ifds.len() + 1,
                        bytes.len()
                    ));
                }
                continue;
            }
            entries.push(Entry {
                tag,
                typ,
                count,
                bytes: bytes[start..stop as usize].to_vec(),
                value_field_at: field,
            });
        }
        let after = first + n * entry_len;
        next = if bigtiff {
            r.u64(after).unwrap_or(0)
        } else {
            r.u32(after).unwrap_or(0) as u64
        };
        ifds.push(Ifd { entries });
    }
    if ifds.is_empty() {
        return Err("the file has no image directory".into());
    }
    Ok(TiffInfo {
        little_endian: le,
        ifds,
    })
}

fn trunc(e: String) -> String {
    format!("truncated: {e}")
}

impl TiffInfo {
    /// Unsigned integer values of a tag (BYTE, SHORT, LONG, LONG8 types).
    pub(crate) fn uints(&self, page: usize, tag: u16) -> Option<Vec<u64>> {
        let e = self.ifds.get(page)?.entries.iter().find(|e| e.tag == tag)?;
        let r = Rd {
            b: &e.bytes,
            le: self.little_endian,
        };
        let n = e.count as usize;
        let mut out = Vec::with_capacity(n.min(1 << 20));
        for i in 0..n {
            out.push(match e.typ {
                1 | 7 => e.bytes[i] as u64,
                3 => r.u16(2 * i).ok()? as u64,
                4 | 13 => r.u32(4 * i).ok()? as u64,
                16 => r.u64(8 * i).ok()?,
                _ => return None,
            });
        }
        Some(out)
    }

    /// The first unsigned value of a tag.
    pub(crate) fn uint(&self, page: usize, tag: u16) -> Option<u64> {
        let e = self.ifds.get(page)?.entries.iter().find(|e| e.tag == tag)?;
        if e.count == 0 {
            return None;
        }
        let r = Rd {
            b: &e.bytes,
            le: self.little_endian,
        };
        match e.typ {
            1 | 7 => Some(e.bytes[0] as u64),
            3 => r.u16(0).ok().map(u64::from),
            4 | 13 => r.u32(0).ok().map(u64::from),
            16 => r.u64(0).ok(),
            _ => None,
        }
    }

    /// The first RATIONAL value of a tag, as f64 (`None` for a zero denominator).
    pub(crate) fn rational(&self, page: usize, tag: u16) -> Option<f64> {
        let e = self.ifds.get(page)?.entries.iter().find(|e| e.tag == tag)?;
        let r = Rd {
            b: &e.bytes,
            le: self.little_endian,
        };
        match e.typ {
            5 => {
                let (n, d) = (r.u32(0).ok()?, r.u32(4).ok()?);
                (d != 0).then(|| n as f64 / d as f64)
            }
            11 => r.u32(0).ok().map(|b| f32::from_bits(b) as f64),
            12 => r.u64(0).ok().map(f64::from_bits),
            _ => None,
        }
    }

    /// The raw bytes of a tag (for ASCII / UNDEFINED vendor text).
    pub(crate) fn raw(&self, page: usize, tag: u16) -> Option<&[u8]> {
        self.ifds
            .get(page)?
            .entries
            .iter()
            .find(|e| e.tag == tag)
            .map(|e| e.bytes.as_slice())
    }

    /// The entry itself (to patch its inline value).
    pub(crate) fn entry(&self, page: usize, tag: u16) -> Option<&Entry> {
        self.ifds.get(page)?.entries.iter().find(|e| e.tag == tag)
    }

    /// Checks that every strip or tile of a page lies inside the file.
    pub(crate) fn check_extents(&self, page: usize, file_len: usize) -> Result<(), String> {
        let (offs, counts) = match (
            self.uints(page, TAG_STRIP_OFFSETS),
            self.uints(page, TAG_STRIP_BYTES),
        ) {
            (Some(o), Some(c)) => (o, c),
            _ => match (
                self.uints(page, TAG_TILE_OFFSETS),
                self.uints(page, TAG_TILE_BYTES),
            ) {
                (Some(o), Some(c)) => (o, c),
                _ => return Err("the page has no strip or tile offsets".into()),
            },
        };
        for (i, (&o, &c)) in offs.iter().zip(&counts).enumerate() {
            let end = o.saturating_add(c);
            if end > file_len as u64 {
                return Err(format!(
                    "truncated: pixel data block {} of {} ends at byte {end}, but the file has \
                     {file_len} bytes",
                    i + 1,
                    offs.len()
                ));
            }
        }
        Ok(())
    }
}

/// Text of a vendor tag: UTF-8 if it is valid UTF-8, else Latin-1 (every byte one character),
/// with trailing NULs removed.
pub(crate) fn vendor_text(bytes: &[u8]) -> String {
    let s = match std::str::from_utf8(bytes) {
        Ok(s) => s.to_string(),
        Err(_) => bytes.iter().map(|&b| b as char).collect(),
    };
    s.trim_end_matches('\0').to_string()
}
