//! Which file formats semvis reads, told by their first bytes: the one sniffer used by the reader
//! and by the pipeline's discovery of micrographs in folders.

use std::io::Read;
use std::path::Path;

/// The signatures semvis looks for, in words (for messages about files that have none).
pub const SIGNATURES: &str = "TIFF, PNG, JPEG, BMP, NumPy, Gwyddion GSF or ISO 25178-71 SDF";

/// Bytes [`sniff`] needs at most.
pub const SNIFF_LEN: usize = 26;

/// A file format semvis reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// TIFF or BigTIFF, either byte order.
    Tiff,
    /// PNG.
    Png,
    /// JPEG.
    Jpeg,
    /// Windows bitmap.
    Bmp,
    /// NumPy `.npy` array.
    Npy,
    /// Gwyddion Simple Field `.gsf`.
    Gsf,
    /// ISO 25178-71 surface data file `.sdf`.
    Sdf,
}

impl Format {
    /// Lower-case name: `tiff`, `png`, `jpeg`, `bmp`, `npy`, `gsf`, `sdf`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Tiff => "tiff",
            Format::Png => "png",
            Format::Jpeg => "jpeg",
            Format::Bmp => "bmp",
            Format::Npy => "npy",
            Format::Gsf => "gsf",
            Format::Sdf => "sdf",
        }
    }

    /// The format a file name promises by its extension (case-insensitive), if any.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "tif" | "tiff" => Some(Format::Tiff),
            "png" => Some(Format::Png),
            "jpg" | "jpeg" => Some(Format::Jpeg),
            "bmp" => Some(Format::Bmp),
            "npy" => Some(Format::Npy),
            "gsf" => Some(Format::Gsf),
            "sdf" => Some(Format::Sdf),
            _ => None,
        }
    }
}

/// What the first bytes of a file say it is (`None`: none of the formats semvis reads).
pub fn sniff(head: &[u8]) -> Option<Format> {
    let tiff = [
        [b'I', b'I', 42, 0],
        [b'M', b'M', 0, 42],
        [b'I', b'I', 43, 0],
        [b'M', b'M', 0, 43],
    ];
    if head.len() >= 4 && tiff.iter().any(|t| head[..4] == *t) {
        Some(Format::Tiff)
    } else if head.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some(Format::Png)
    } else if head.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some(Format::Jpeg)
    } else if head.starts_with(b"BM") && head.len() >= 14 {
        Some(Format::Bmp)
    } else if head.starts_with(b"\x93NUMPY") {
        Some(Format::Npy)
    } else if head.starts_with(crate::fieldfiles::GSF_MAGIC) {
        Some(Format::Gsf)
    } else if crate::fieldfiles::SDF_MAGICS
        .iter()
        .any(|m| head.starts_with(&m[..]))
    {
        Some(Format::Sdf)
    } else {
        None
    }
}

/// Sniffs the first [`SNIFF_LEN`] bytes of a file. A zero-byte file named like a micrograph is
/// reported as that format: it is a broken micrograph, and the reader says "the file is empty".
pub fn sniff_file(path: &Path) -> std::io::Result<Option<Format>> {
    let mut head = [0u8; SNIFF_LEN];
    let mut f = std::fs::File::open(path)?;
    let mut n = 0;
    while n < head.len() {
        let k = f.read(&mut head[n..])?;
        if k == 0 {
            break;
        }
        n += k;
    }
    if n == 0 {
        return Ok(Format::from_extension(path));
    }
    Ok(sniff(&head[..n]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magic_bytes() {
        assert_eq!(sniff(b"II*\0rest"), Some(Format::Tiff));
        assert_eq!(sniff(b"MM\0*rest"), Some(Format::Tiff));
        assert_eq!(sniff(b"II+\0rest"), Some(Format::Tiff));
        assert_eq!(sniff(b"\x89PNG\r\n\x1a\nxx"), Some(Format::Png));
        assert_eq!(sniff(&[0xFF, 0xD8, 0xFF, 0xE0]), Some(Format::Jpeg));
        assert_eq!(sniff(b"BM0123456789abcdef"), Some(Format::Bmp));
        assert_eq!(sniff(b"BM01"), None);
        assert_eq!(sniff(b"\x93NUMPY\x01\x00"), Some(Format::Npy));
        assert_eq!(sniff(b"hello world"), None);
        assert_eq!(sniff(b""), None);
        assert_eq!(sniff(b"II"), None);
    }

    #[test]
    fn extensions_name_formats_case_insensitively() {
        assert_eq!(
            Format::from_extension(Path::new("a.TIF")),
            Some(Format::Tiff)
        );
        assert_eq!(
            Format::from_extension(Path::new("a.jpeg")),
            Some(Format::Jpeg)
        );
        assert_eq!(Format::from_extension(Path::new("a.txt")), None);
        assert_eq!(Format::from_extension(Path::new("a")), None);
    }
}
