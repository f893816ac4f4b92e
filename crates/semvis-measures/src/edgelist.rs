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
         allowed without an explicit node count (declare the node count if this is intended)",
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
///
/// Lines of the usual form (ASCII digits separated by spaces, tabs or commas, optionally a `#`
/// comment) are parsed byte by byte; any other line goes through the general rules (Unicode
/// whitespace, a leading `+`, and the error messages), so both give the same result.
pub fn parse_edge_list(
    source: impl AsRef<Path>,
    text: &str,
    nodes: Option<usize>,
) -> Result<EdgeList, EdgeListError> {
    let path = source.as_ref();
    let bytes = text.as_bytes();
    // About 8 bytes per line in typical lists: reserving avoids most regrowth copies.
    let mut edges = Vec::with_capacity(bytes.len() / 8);
    let mut max_id: Option<u32> = None;
    // Range check of one id, in line order (the first offending id of a line is the one named).
    let mut check = |id: u32, line: usize| -> Result<(), EdgeListError> {
        if let Some(n) = nodes {
            if id as usize >= n {
                return Err(EdgeListError::OutOfRange {
                    path: path.to_path_buf(),
                    line,
                    id,
                    nodes: n,
                });
            }
        } else if id as usize >= MAX_IMPLICIT_NODES {
            return Err(EdgeListError::ImplicitTooLarge {
                path: path.to_path_buf(),
                line,
                id,
                limit: MAX_IMPLICIT_NODES,
            });
        }
        max_id = max_id.max(Some(id));
        Ok(())
    };
    let mut pos = 0usize;
    let mut line = 0usize;
    while pos < bytes.len() {
        line += 1;
        let (ids, next) = match fast_line(bytes, pos) {
            Fast::Pair(ids, next) => {
                check(ids[0], line)?;
                check(ids[1], line)?;
                (Some(ids), next)
            }
            Fast::Blank(next) => (None, next),
            Fast::Other(next) => {
                // Same line boundaries as `str::lines` (a final "\r" before "\n" is dropped).
                let raw = &text[pos..next];
                let raw = raw.strip_suffix('\n').unwrap_or(raw);
                let raw = raw.strip_suffix('\r').unwrap_or(raw);
                (general_line(path, raw, line, &mut check)?, next)
            }
        };
        if let Some(ids) = ids {
            edges.push((ids[0], ids[1]));
        }
        pos = next;
    }
    let nodes = nodes.unwrap_or_else(|| max_id.map_or(0, |m| m as usize + 1));
    Ok(EdgeList { nodes, edges })
}

/// What the byte-level parser made of one line; each variant carries the start of the next line.
enum Fast {
    /// Two ids.
    Pair([u32; 2], usize),
    /// Only separators and/or a comment.
    Blank(usize),
    /// Anything else: left to [`general_line`].
    Other(usize),
}

/// Separators of the byte-level parser: ASCII whitespace other than the newline (all of it is
/// whitespace for `char::is_whitespace` too) and the comma.
#[inline(always)]
fn is_sep(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b',' | b'\r' | 0x0b | 0x0c)
}

/// Parses the line starting at `pos` if it is of the usual form (see [`parse_edge_list`]).
#[inline]
fn fast_line(b: &[u8], mut pos: usize) -> Fast {
    let end_of_line = |from: usize| {
        b[from..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(b.len(), |k| from + k + 1)
    };
    let mut ids = [0u32; 2];
    let mut count = 0usize;
    loop {
        while pos < b.len() && is_sep(b[pos]) {
            pos += 1;
        }
        if pos == b.len() {
            break;
        }
        match b[pos] {
            b'\n' => return finish(ids, count, pos + 1),
            b'#' => return finish(ids, count, end_of_line(pos)),
            c if c.is_ascii_digit() => {
                if count == 2 {
                    return Fast::Other(end_of_line(pos));
                }
                let mut v = 0u64;
                while pos < b.len() && b[pos].is_ascii_digit() {
                    v = v * 10 + (b[pos] - b'0') as u64;
                    if v > u32::MAX as u64 {
                        return Fast::Other(end_of_line(pos));
                    }
                    pos += 1;
                }
                // A digit run must end at a separator, a comment or the end of the line.
                if pos < b.len() && !(is_sep(b[pos]) || b[pos] == b'\n' || b[pos] == b'#') {
                    return Fast::Other(end_of_line(pos));
                }
                ids[count] = v as u32;
                count += 1;
            }
            _ => return Fast::Other(end_of_line(pos)),
        }
    }
    finish(ids, count, b.len())
}

#[inline(always)]
fn finish(ids: [u32; 2], count: usize, next: usize) -> Fast {
    match count {
        0 => Fast::Blank(next),
        2 => Fast::Pair(ids, next),
        _ => Fast::Other(next),
    }
}

/// One line by the general rules: `None` for a blank or comment line, the two ids (each parsed,
/// then range-checked by `check`, in order), or the error naming the file and line.
fn general_line(
    path: &Path,
    raw: &str,
    line: usize,
    check: &mut impl FnMut(u32, usize) -> Result<(), EdgeListError>,
) -> Result<Option<[u32; 2]>, EdgeListError> {
    let content = raw.split('#').next().unwrap_or("").trim();
    if content.is_empty() {
        return Ok(None);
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
        check(ids[k], line)?;
    }
    Ok(Some(ids))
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
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The former line-by-line parser (`str::lines`, split, `str::parse`): the reference that the
    /// byte-level parser must agree with, result and error message alike.
    fn reference_parse(
        path: &Path,
        text: &str,
        nodes: Option<usize>,
    ) -> Result<EdgeList, EdgeListError> {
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

    fn outcome(r: Result<EdgeList, EdgeListError>) -> Result<EdgeList, String> {
        r.map_err(|e| e.to_string())
    }

    #[test]
    fn byte_parser_agrees_with_the_line_parser() {
        // Random texts from pieces that are usual lines, odd but valid lines (a plus sign,
        // leading zeros, Unicode spaces, CRLF, tabs, commas, comments) and bad ones (overflow, a
        // letter, one or three ids, ids beyond the node count): every result and every error
        // message must be the same.
        let pieces = [
            "0 1",
            "17 3",
            "5\t6",
            "7,8",
            " 9  10 ",
            "1 2 # c",
            "# only",
            "",
            "   ",
            "\r",
            "3 4\r",
            "+5 6",
            "007 8",
            "4294967295 0",
            "4294967296 1",
            "1 2 3",
            "12",
            "1x 2",
            "x",
            "2 -3",
            "1\u{a0}2",
            "1\u{2003}2",
            "\u{feff}1 2",
            "1\u{b}2",
            "1\u{c}2",
            "30 31",
            "16777216 0",
            "99 z",
            "z 99",
            "1 2#3 4",
            "#",
            ",,3,,4,,",
            "8 9\t# x y z",
            "1,",
            "1 \u{85}2",
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let path = Path::new("g.txt");
        for trial in 0..3000 {
            let lines = rng.gen_range(0..8);
            let mut text = String::new();
            for k in 0..lines {
                // Mostly valid pieces, so that errors come at varied lines.
                let p = if rng.gen_bool(0.7) {
                    pieces[rng.gen_range(0..8)]
                } else {
                    pieces[rng.gen_range(0..pieces.len())]
                };
                text.push_str(p);
                if k + 1 < lines || rng.gen_bool(0.5) {
                    text.push_str(if rng.gen_bool(0.8) { "\n" } else { "\r\n" });
                }
            }
            for nodes in [None, Some(0), Some(10), Some(40), Some(1 << 33)] {
                assert_eq!(
                    outcome(parse_edge_list(path, &text, nodes)),
                    outcome(reference_parse(path, &text, nodes)),
                    "trial {trial}, nodes {nodes:?}, text {text:?}"
                );
            }
        }
    }

    #[test]
    fn byte_parser_on_a_large_generated_list() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut text = String::from("# n = 5000\n");
        let mut want = Vec::new();
        for _ in 0..20_000 {
            let (u, v) = (rng.gen_range(0..5000u32), rng.gen_range(0..5000u32));
            text.push_str(&format!("{u} {v}\n"));
            want.push((u, v));
        }
        let e = parse_edge_list("big.txt", &text, Some(5000)).unwrap();
        assert_eq!((e.nodes, e.edges), (5000, want));
        // The last line without its newline, then a bad last line: named by its number.
        let e = parse_edge_list("big.txt", text.trim_end(), None).unwrap();
        assert_eq!(e.edges.len(), 20_000);
        let err = parse_edge_list("big.txt", &(text.clone() + "1 2 3"), None).unwrap_err();
        assert!(err.to_string().starts_with("big.txt: line 20002:"), "{err}");
    }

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
            err.contains("g.txt: line 2")
                && err.contains("4000000001")
                && err.contains("declare the node count"),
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
