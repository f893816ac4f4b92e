//! Writing output files so that a reader never sees half of one.

use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Temporary files of this process, numbered (short names: a result file whose own name is
/// near the file system's limit must not fail for its temporary's).
static TEMPORARIES: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` atomically: into a temporary file in the same directory, flushed to
/// disk, then renamed over `path`. A crash or a full disk leaves either the old file or the new
/// one, never a part; the temporary is removed on failure.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> std::io::Result<()> {
    let path = path.as_ref();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if path.file_name().is_none() {
        return Err(std::io::Error::other(format!(
            "{}: not a file path",
            path.display()
        )));
    }
    let tmp = dir.join(format!(
        ".semvis-{}-{}.tmp",
        std::process::id(),
        TEMPORARIES.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        injected_fault(bytes.len())?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Whether `e` says the file system is full or the user's quota is used up (ENOSPC, EDQUOT).
pub fn is_storage_full(e: &std::io::Error) -> bool {
    #[cfg(unix)]
    {
        // ENOSPC and EDQUOT (Linux: 28 and 122; the BSDs and macOS: 28 and 69).
        const ENOSPC: i32 = 28;
        const EDQUOT: i32 = if cfg!(target_os = "linux") { 122 } else { 69 };
        if matches!(e.raw_os_error(), Some(ENOSPC) | Some(EDQUOT)) {
            return true;
        }
    }
    e.kind() == std::io::ErrorKind::StorageFull
}

/// Test hook for the full-disk case where no small file system can be mounted:
/// `SEMVIS_FAULT_STORAGE_FULL_AFTER_BYTES=N` makes writes fail with ENOSPC once this process has
/// written N bytes through [`write_atomic`]. Unset, it costs one environment lookup per process.
fn injected_fault(len: usize) -> std::io::Result<()> {
    static LIMIT: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    static WRITTEN: AtomicU64 = AtomicU64::new(0);
    let limit = LIMIT.get_or_init(|| {
        std::env::var("SEMVIS_FAULT_STORAGE_FULL_AFTER_BYTES")
            .ok()
            .and_then(|v| v.parse().ok())
    });
    match limit {
        Some(limit) if WRITTEN.fetch_add(len as u64, Ordering::Relaxed) + len as u64 > *limit => {
            Err(std::io::Error::from_raw_os_error(28))
        }
        _ => Ok(()),
    }
}

/// A number for people to read: at most four decimals, trailing zeros dropped (`0.1894`, `12`,
/// `2.5`), scientific notation outside [1e-3, 1e6) (`2.000e-8`). Tables and files keep full
/// precision; figures and the report show this.
pub fn fmt_num(x: f64) -> String {
    if x == 0.0 || (x.abs() >= 1e-3 && x.abs() < 1e6) {
        let s = format!("{x:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
        if s.is_empty() || s == "-" {
            "0".into()
        } else {
            s
        }
    } else {
        format!("{x:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_content_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
        assert!(write_atomic(dir.path().join("missing/out.csv"), b"x").is_err());
    }

    #[test]
    fn a_name_at_the_limit_is_written_and_one_past_it_fails_whole() {
        let dir = tempfile::tempdir().unwrap();
        // 255 bytes is the longest name of ext4, tmpfs and most others.
        let longest = dir.path().join("x".repeat(255));
        write_atomic(&longest, b"kept").unwrap();
        assert_eq!(std::fs::read(&longest).unwrap(), b"kept");
        let too_long = dir.path().join("y".repeat(256));
        assert!(write_atomic(&too_long, b"lost").is_err());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "no temporary left behind");
    }

    #[test]
    fn storage_full_is_told_apart() {
        assert!(is_storage_full(&std::io::Error::from_raw_os_error(28)));
        assert!(!is_storage_full(&std::io::Error::from_raw_os_error(13)));
        assert!(!is_storage_full(&std::io::Error::other("x")));
    }
}
