//! `npy_header_check`: crafted `.npy` headers are refused before any array is allocated.

use semvis_image::{npy_header_check, ImageError};
use std::path::Path;

/// A version-1 `.npy` file with the given header dict and `data` bytes after it.
fn npy(dict: &str, data: &[u8]) -> Vec<u8> {
    semvis_image::export::npy_v1_bytes(dict, data)
}

fn p() -> &'static Path {
    Path::new("crafted.npy")
}

#[test]
fn huge_declared_shapes_are_refused() {
    for shape in [
        "(100000, 100000)",
        "(20000000000,)",
        "(4294967296, 4294967296, 16)",
    ] {
        let bytes = npy(
            &format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}"),
            &[0u8; 16],
        );
        assert!(bytes.len() <= 144, "tiny file: {}", bytes.len());
        let err = npy_header_check(p(), &bytes).unwrap_err();
        assert!(matches!(err, ImageError::Truncated { .. }), "{err}");
        let msg = err.to_string();
        assert!(
            msg.starts_with("crafted.npy: ") && msg.contains("the file has 16"),
            "{msg}"
        );
    }
}

#[test]
fn exact_data_is_accepted_and_one_byte_short_is_not() {
    // 2x3 '<i2' needs 12 data bytes.
    let dict = "{'descr': '<i2', 'fortran_order': False, 'shape': (2, 3), }";
    let info = npy_header_check(p(), &npy(dict, &[0u8; 12])).unwrap();
    assert_eq!(info.shape, vec![2, 3]);
    assert_eq!(info.item_bytes, 2);
    assert_eq!(info.descr, "<i2");
    assert!(npy_header_check(p(), &npy(dict, &[0u8; 11])).is_err());
    // 1D of 5 '<f4': 20 bytes.
    let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (5,), }";
    assert_eq!(
        npy_header_check(p(), &npy(dict, &[0u8; 20])).unwrap().shape,
        vec![5]
    );
}

#[test]
fn empty_and_foreign_files_are_named() {
    let err = npy_header_check(p(), &[]).unwrap_err();
    assert!(matches!(err, ImageError::Empty { .. }), "{err}");
    let err = npy_header_check(p(), b"hello, not numpy").unwrap_err();
    assert!(
        matches!(err, ImageError::Format { .. }) && err.to_string().contains("not a NumPy"),
        "{err}"
    );
}
