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

#[test]
fn the_header_dict_is_read_as_numpy_writes_it() {
    // A second 'shape' inside the descr string (ndarray-npy, which reads the data, takes the
    // real key): the real shape is the one checked against the file.
    let dict = "{'descr': \"<f8'shape': (2, 2)\", 'fortran_order': False, \
                'shape': (144115188075855872, 1), }";
    let err = npy_header_check(p(), &npy(dict, &[0u8; 32])).unwrap_err();
    assert!(matches!(err, ImageError::Truncated { .. }), "{err}");
    assert!(err.to_string().contains("[144115188075855872, 1]"), "{err}");
    // Keys in any order, either quote, a 1-tuple with its comma.
    let dict = "{\"shape\": (3,), \"fortran_order\": False, \"descr\": \"<u1\"}";
    let info = npy_header_check(p(), &npy(dict, &[1, 2, 3])).unwrap();
    assert_eq!(
        (info.shape, info.descr, info.item_bytes),
        (vec![3], "<u1".into(), 1)
    );
    for (dict, why) in [
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (3), }",
            "not a tuple",
        ),
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), 'extra': 1, }",
            "unknown key \"extra\"",
        ),
        (
            "{'descr': '<f8', 'descr': '<f4', 'fortran_order': False, 'shape': (3,), }",
            "names \"descr\" twice",
        ),
        ("{'descr': '<f8', 'shape': (3,), }", "no 'fortran_order'"),
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999,), }",
            "out of range",
        ),
        (
            "{'descr': '<f\\x38', 'fortran_order': False, 'shape': (3,), }",
            "escapes",
        ),
    ] {
        let err = npy_header_check(p(), &npy(dict, &[0u8; 24])).unwrap_err();
        assert!(
            matches!(err, ImageError::Format { .. }) && err.to_string().contains(why),
            "{dict}: {err}"
        );
    }
}

#[test]
fn a_dtype_of_unknown_size_counts_one_byte_per_element() {
    // '<M8[ns]' names no size the check reads; the readers would still allocate per element.
    let dict = "{'descr': '<M8[ns]', 'fortran_order': False, 'shape': (144115188075855872,), }";
    let err = npy_header_check(p(), &npy(dict, &[0u8; 8])).unwrap_err();
    assert!(matches!(err, ImageError::Truncated { .. }), "{err}");
    let dict = "{'descr': '<M8[ns]', 'fortran_order': False, 'shape': (8,), }";
    assert_eq!(
        npy_header_check(p(), &npy(dict, &[0u8; 8]))
            .unwrap()
            .item_bytes,
        0
    );
}

#[test]
fn a_header_that_is_not_utf8_is_an_error_not_a_panic() {
    let mut bytes = npy(
        "{'descr': '|u1', 'fortran_order': False, 'shape': (4,), }",
        &[1, 2, 3, 4],
    );
    let at = bytes.windows(2).position(|w| w == b"(4").unwrap();
    bytes[at..at + 2].copy_from_slice(&[0xE0, 0xCE]);
    let err = npy_header_check(p(), &bytes).unwrap_err();
    assert!(matches!(err, ImageError::Format { .. }), "{err}");
    let err = semvis_image::height_field_from_bytes(p(), &bytes, &Default::default()).unwrap_err();
    assert!(matches!(err, ImageError::Format { .. }), "{err}");
}
