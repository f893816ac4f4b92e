//! Which measurement protocol made a table of features: a small JSON sidecar beside the table
//! (`features.csv` -> `features.csv.protocol.json`), so that features measured one way are never
//! fed to a model trained on features measured another way without a word.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The protocol of a features table.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Protocol {
    /// The protocol's name: `article` (the article's features, `semvis analyze --preset article`
    /// or the article's own tables), `default` (`semvis analyze`'s defaults), or
    /// `custom-<hash>` for any other measurement options.
    pub protocol: String,
    /// The parameter hash of the analysis that made the table, when semvis made it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameter_hash: Option<String>,
    /// The semvis version that made it, when semvis made it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub semvis_version: Option<String>,
    /// Where the numbers come from, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// The protocol of the table's features other than the phase's (the network's and the
    /// fractal measures, the article's x3, x4, x5), when it differs from `protocol`: the phase's
    /// filters (background, denoise, ...) do not change them, so a model trained on them
    /// applies whatever phase recipe the batch used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_protocol: Option<String>,
}

/// Why a protocol sidecar cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct ProtocolError {
    /// The sidecar.
    pub path: PathBuf,
    /// What is wrong.
    pub message: String,
}

/// The sidecar file of a table: its file name plus `.protocol.json`.
pub fn sidecar_path(table: &Path) -> PathBuf {
    let mut name = table
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".protocol.json");
    table.with_file_name(name)
}

impl Protocol {
    /// A protocol known by name only.
    pub fn named(name: impl Into<String>) -> Self {
        Protocol {
            protocol: name.into(),
            parameter_hash: None,
            semvis_version: None,
            source: None,
            image_protocol: None,
        }
    }

    /// The sidecar's JSON (pretty, with a final newline).
    pub fn to_json(&self) -> Vec<u8> {
        let mut v = serde_json::to_vec_pretty(self).expect("a protocol serialises");
        v.push(b'\n');
        v
    }

    /// Reads the protocol of the table at `table` from its sidecar; `Ok(None)` when there is none.
    pub fn of_table(table: &Path) -> Result<Option<Protocol>, ProtocolError> {
        let path = sidecar_path(table);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => {
                return Err(ProtocolError {
                    path,
                    message: format!("cannot read: {e}"),
                })
            }
        };
        serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| ProtocolError {
                path,
                message: format!("not a protocol sidecar: {e}"),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sidecar_sits_beside_the_table_and_round_trips() {
        assert_eq!(
            sidecar_path(Path::new("out/features.csv")),
            Path::new("out/features.csv.protocol.json")
        );
        let dir = tempfile::tempdir().unwrap();
        let table = dir.path().join("t.csv");
        assert_eq!(Protocol::of_table(&table).unwrap(), None);
        let p = Protocol {
            parameter_hash: Some("ab12".into()),
            ..Protocol::named("article")
        };
        std::fs::write(sidecar_path(&table), p.to_json()).unwrap();
        assert_eq!(Protocol::of_table(&table).unwrap(), Some(p));
        std::fs::write(sidecar_path(&table), b"{not json").unwrap();
        let e = Protocol::of_table(&table).unwrap_err().to_string();
        assert!(
            e.contains("t.csv.protocol.json") && e.contains("not a protocol"),
            "{e}"
        );
    }
}
