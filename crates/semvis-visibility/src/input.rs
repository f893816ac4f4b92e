//! Reading node lists (the CLI's `--nodes-npy`); 1D series are read by
//! [`semvis_image::series`].

use crate::nodes::Node;
use crate::VisibilityError;
use ndarray::Array2;
use ndarray_npy::ReadNpyExt;
use std::io::Cursor;
use std::path::Path;

/// Reads a `.npy` file whole and checks its header with [`semvis_image::npy_header_check`], so
/// that a header declaring more data than the file holds is refused before anything is allocated.
fn checked_npy_bytes(path: &Path) -> Result<Vec<u8>, VisibilityError> {
    let bytes = std::fs::read(path).map_err(|e| file_error(path, format!("cannot read: {e}")))?;
    semvis_image::npy_header_check(path, &bytes).map_err(|e| {
        // The image error starts with the path; VisibilityError::File adds it again.
        let text = e.to_string();
        let prefix = format!("{}: ", path.display());
        file_error(path, text.strip_prefix(&prefix).unwrap_or(&text))
    })?;
    Ok(bytes)
}

fn file_error(path: &Path, reason: impl Into<String>) -> VisibilityError {
    VisibilityError::File {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Reads a node list from a `.npy` file holding an (N, 2) integer array of `(row, col)`.
pub fn read_nodes_npy(path: &Path) -> Result<Vec<Node>, VisibilityError> {
    let bytes = checked_npy_bytes(path)?;
    macro_rules! try_types {
        ($($t:ty),*) => {$(
            if let Ok(a) = Array2::<$t>::read_npy(Cursor::new(&bytes[..])) {
                if a.ncols() != 2 {
                    return Err(file_error(path, format!("a node list must be (N, 2) (row, col), not ({}, {})", a.nrows(), a.ncols())));
                }
                let mut out = Vec::with_capacity(a.nrows());
                for (i, row) in a.rows().into_iter().enumerate() {
                    let (r, c) = (row[0] as i128, row[1] as i128);
                    if r < 0 || c < 0 || r > u32::MAX as i128 || c > u32::MAX as i128 {
                        return Err(file_error(path, format!("node {i} = ({r}, {c}) is not a grid point")));
                    }
                    out.push((r as u32, c as u32));
                }
                return Ok(out);
            }
        )*};
    }
    try_types!(i64, i32, u32, u64, i16, u16, u8, i8);
    match Array2::<i64>::read_npy(Cursor::new(&bytes[..])) {
        Err(e) => Err(file_error(
            path,
            format!("not an (N, 2) integer .npy array: {e}"),
        )),
        Ok(_) => unreachable!("handled above"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray_npy::write_npy;

    /// A version-1 `.npy` file with a hand-written header and 16 data bytes (~80 bytes in all).
    fn crafted(dict: &str) -> Vec<u8> {
        semvis_image::export::npy_v1_bytes(dict, &[0u8; 16])
    }

    #[test]
    fn huge_declared_node_lists_and_empty_files_are_refused_cleanly() {
        let dir = tempfile::tempdir().unwrap();
        let n = dir.path().join("bignodes.npy");
        std::fs::write(
            &n,
            crafted("{'descr': '<i8', 'fortran_order': False, 'shape': (10000000000, 2), }"),
        )
        .unwrap();
        let err = read_nodes_npy(&n).unwrap_err().to_string();
        assert!(
            err.contains("bignodes.npy") && err.contains("the file has 16"),
            "{err}"
        );
        let z = dir.path().join("zero.npy");
        std::fs::write(&z, b"").unwrap();
        let err = read_nodes_npy(&z).unwrap_err().to_string();
        assert!(err.contains("zero.npy") && err.contains("empty"), "{err}");
    }

    #[test]
    fn reads_node_lists_and_refuses_bad_ones() {
        let dir = tempfile::tempdir().unwrap();
        let nodes = dir.path().join("n.npy");
        write_npy(
            &nodes,
            &Array2::from_shape_vec((2, 2), vec![0i64, 1, 5, 3]).unwrap(),
        )
        .unwrap();
        assert_eq!(read_nodes_npy(&nodes).unwrap(), vec![(0, 1), (5, 3)]);
        write_npy(
            &nodes,
            &Array2::from_shape_vec((1, 2), vec![-1i32, 1]).unwrap(),
        )
        .unwrap();
        assert!(read_nodes_npy(&nodes).is_err());
        write_npy(&nodes, &Array2::<i64>::zeros((2, 3))).unwrap();
        assert!(read_nodes_npy(&nodes)
            .unwrap_err()
            .to_string()
            .contains("(N, 2)"));
        assert!(read_nodes_npy(&dir.path().join("missing.npy")).is_err());
    }
}
