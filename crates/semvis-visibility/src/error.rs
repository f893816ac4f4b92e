//! Errors of the visibility stage.

/// What went wrong while building a node set or a visibility network.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum VisibilityError {
    /// A node-set specification string could not be parsed.
    #[error(
        "invalid node set {spec:?}: {reason} (expected all, lattice:RxC, random:N or extrema)"
    )]
    BadNodeSpec {
        /// The text as given.
        spec: String,
        /// Why it was refused.
        reason: String,
    },
    /// A node set does not fit the field (too many points, a node outside the grid, ...).
    #[error("node set does not fit the {rows}x{cols} field: {reason}")]
    NodesDoNotFit {
        /// Rows of the field.
        rows: usize,
        /// Columns of the field.
        cols: usize,
        /// Why.
        reason: String,
    },
    /// Heights or series values that are NaN or infinite.
    #[error("{what} holds a non-finite value at index {index}")]
    NonFinite {
        /// "height field" or "series".
        what: &'static str,
        /// Flat (row-major) index of the first offending value.
        index: usize,
    },
    /// An input file (series or node list) could not be read.
    #[error("{}: {reason}", path.display())]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The field is too large for u32 node ids or exact integer spans.
    #[error("field of {rows}x{cols} is too large (at most 2^31 nodes and 2^24 pixels per side)")]
    TooLarge {
        /// Rows of the field.
        rows: usize,
        /// Columns of the field.
        cols: usize,
    },
}
