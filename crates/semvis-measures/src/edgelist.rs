//! Edge lists as text: one "u v" pair of node ids per line; `#` starts a comment; blank lines are
//! skipped. Node ids are u32 from 0.

use std::path::{Path, PathBuf};

/// Why an edge list could not be read.
#[derive(Debug, thiserror::Error)]
pub enum EdgeListError {
    /// The file could not be read.
    #[error("{path}: cannot read: {cause}")]
    Io {
        path: PathBuf,
        /// In the message, not a chained `source`, so `{err:#}` prints it once.
        cause: std::io::Error,
    },
    /// A line is not two node ids.
    #[error("{path}: line {line}: {message}")]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// A node id is not below the declared node count.
    #[error("{path}: line {line}: node {id} is not below the node count {nodes}")]
    OutOfRange {
        path: PathBuf,
        line: usize,
        id: u32,
        nodes: usize,
    },
    /// Without a declared node count, an id would make the graph larger than
    /// [`MAX_IMPLICIT_NODES`]; refused before anything of that size is allocated.
    #[error(
        "{path}: line {line}: node id {id} would make a graph of {} nodes, more than the {limit} \
         allowed without an explicit node count (pass --nodes N if this is intended)",
        *id as u64 + 1
    )]
    ImplicitTooLarge {
        path: PathBuf,
        line: usize,
        id: u32,
        limit: usize,
    },
}

/// The largest node count (2^24 = 16,777,216) taken from the ids alone, when no node count is
/// declared. The graph builders allocate per node (about 8 bytes each in the CSR offsets, more in
/// the census), so one stray line like "0 4000000000" would otherwise ask for tens of GB. A larger
/// graph is read when its node count is declared explicitly.
pub const MAX_IMPLICIT_NODES: usize = 1 << 24;

/// An edge list as read: the node count and the pairs in file order (duplicates and loops kept; the
/// graph builders drop them).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EdgeList {
    /// Number of nodes: the declared count, or the largest id + 1 when none was declared.
    pub nodes: usize,
    /// (u, v) pairs in file order.
    pub edges: Vec<(u32, u32)>,
}

/// Parses edge-list text; `source` names it in errors. `nodes`: the node count (to include isolated
/// nodes); every id must be below it. Without it, the count is the largest id + 1, which must not
/// exceed [`MAX_IMPLICIT_NODES`].
pub fn parse_edge_list(
    source: impl AsRef<Path>,
    text: &str,
    nodes: Option<usize>,
) -> Result<EdgeList, EdgeListError> {
    let path = source.as_ref();
    let mut edges = Vec::new();
    let mut max_id: Option<u32> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let parse_error = |message: String| EdgeListError::Parse {
            path: path.to_path_buf(),
            line,
            message,
        };
        let fields: Vec<&str> = content
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|f| !f.is_empty())
            .collect();
        if fields.len() != 2 {
            return Err(parse_error(format!(
                "expected two node ids \"u v\", found {content:?}"
            )));
        }
        let mut ids = [0u32; 2];
        for (k, f) in fields.iter().enumerate() {
            ids[k] = f.parse().map_err(|_| {
                parse_error(format!(
                    "{f:?} is not a node id (an integer 0..=4294967295)"
                ))
            })?;
            if let Some(n) = nodes {
                if ids[k] as usize >= n {
                    return Err(EdgeListError::OutOfRange {
                        path: path.to_path_buf(),
                        line,
                        id: ids[k],
                        nodes: n,
                    });
                }
            } else if ids[k] as usize >= MAX_IMPLICIT_NODES {
                return Err(EdgeListError::ImplicitTooLarge {
                    path: path.to_path_buf(),
                    line,
                    id: ids[k],
                    limit: MAX_IMPLICIT_NODES,
                });
            }
            max_id = max_id.max(Some(ids[k]));
        }
        edges.push((ids[0], ids[1]));
    }
    let nodes = nodes.unwrap_or_else(|| max_id.map_or(0, |m| m as usize + 1));
    Ok(EdgeList { nodes, edges })
}

/// Reads an edge-list file (see [`parse_edge_list`]).
pub fn read_edge_list(
    path: impl AsRef<Path>,
    nodes: Option<usize>,
) -> Result<EdgeList, EdgeListError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|cause| EdgeListError::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    parse_edge_list(path, &text, nodes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_comments_blanks_and_node_counts() {
        let t = "# a triangle\n0 1\n1\t2  # inline\n\n2,0\n";
        let e = parse_edge_list("g.txt", t, None).unwrap();
        assert_eq!(e.nodes, 3);
        assert_eq!(e.edges, vec![(0, 1), (1, 2), (2, 0)]);
        assert_eq!(parse_edge_list("g.txt", t, Some(10)).unwrap().nodes, 10);
        assert_eq!(parse_edge_list("g.txt", "# none\n", None).unwrap().nodes, 0);
    }

    #[test]
    fn huge_ids_need_an_explicit_node_count() {
        let t = "0 1\n0 4000000000\n";
        let err = parse_edge_list("g.txt", t, None).unwrap_err().to_string();
        assert!(
            err.contains("g.txt: line 2") && err.contains("4000000001") && err.contains("--nodes"),
            "{err}"
        );
        // The largest id accepted implicitly, and the first refused.
        let last = format!("0 {}\n", MAX_IMPLICIT_NODES - 1);
        assert_eq!(
            parse_edge_list("g.txt", &last, None).unwrap().nodes,
            MAX_IMPLICIT_NODES
        );
        let first = format!("{} 0\n", MAX_IMPLICIT_NODES);
        assert!(matches!(
            parse_edge_list("g.txt", &first, None),
            Err(EdgeListError::ImplicitTooLarge { line: 1, .. })
        ));
        // Declared explicitly, the same id is read (the caller asked for that size).
        let big = MAX_IMPLICIT_NODES + 1;
        assert_eq!(
            parse_edge_list("g.txt", &first, Some(big)).unwrap().nodes,
            big
        );
    }

    #[test]
    fn bad_lines_name_file_and_line() {
        let err = parse_edge_list("g.txt", "0 1\n1 x\n", None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("g.txt: line 2") && err.contains("\"x\""),
            "{err}"
        );
        let err = parse_edge_list("g.txt", "0 1 2\n", None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 1") && err.contains("two node ids"),
            "{err}"
        );
        let err = parse_edge_list("g.txt", "0 1\n0 5\n", Some(5))
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2") && err.contains("node 5"), "{err}");
        let err = read_edge_list("/nonexistent/e.txt", None)
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/e.txt"), "{err}");
    }

    #[test]
    fn os_error_is_printed_once_in_the_chain() {
        // What `{err:#}` prints: the message, then each source after ": ".
        let e = read_edge_list("/nonexistent/e.txt", None).unwrap_err();
        let mut chain = e.to_string();
        let mut src = std::error::Error::source(&e);
        while let Some(c) = src {
            chain += &format!(": {c}");
            src = c.source();
        }
        assert_eq!(chain.matches("os error").count(), 1, "{chain}");
    }
}
