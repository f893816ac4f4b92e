//! Edge lists as text: one "u v" pair of node ids per line; `#` starts a comment; blank lines are
//! skipped. Node ids are u32 from 0.

use std::path::{Path, PathBuf};

/// Why an edge list could not be read.
#[derive(Debug, thiserror::Error)]
pub enum EdgeListError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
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
}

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
/// nodes); every id must be below it. Without it, the count is the largest id + 1.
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
    let text = std::fs::read_to_string(path).map_err(|source| EdgeListError::Io {
        path: path.to_path_buf(),
        source,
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
}
