//! Which specimen each micrograph belongs to: one rule ([`SpecimenRule`]) chosen by
//! `analyze --specimen-from`, applied once when the tables are written; `features.csv` carries
//! the result in its `specimen` column, and everything after it (specimens.csv, the report,
//! `predict --features`) reads that column ([`SpecimenOf`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::join::specimen_of_file;

/// How images are grouped into specimens.
#[derive(Debug, Clone, Default)]
pub enum SpecimenRule {
    /// The prefix of the file's base name up to the first `_`, `-`, `.` or space
    /// ([`specimen_of_file`]): `S1_01.tif` and `sub/S1-b.png` belong to `S1`.
    #[default]
    Prefix,
    /// The named group `specimen` of a regular expression matched against the image's name
    /// (relative to its input folder, `/` separators), e.g. `regex:^(?P<specimen>[A-Z]+\d+)`.
    Regex(regex::Regex),
    /// The name of the folder that holds the file (`lab/S7/field3.tif` belongs to `S7`).
    Folder,
    /// A CSV table `file,specimen` read from `file`: an image's name (or, failing that, its base
    /// name) to its specimen.
    Map {
        /// The table, as given.
        file: PathBuf,
        /// Image name to specimen.
        specimens: BTreeMap<String, String>,
    },
}

impl std::fmt::Display for SpecimenRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SpecimenRule::Prefix => f.write_str("prefix"),
            SpecimenRule::Regex(r) => write!(f, "regex:{}", r.as_str()),
            SpecimenRule::Folder => f.write_str("folder"),
            SpecimenRule::Map { file, .. } => write!(f, "map:{}", file.display()),
        }
    }
}

impl std::str::FromStr for SpecimenRule {
    type Err = String;

    /// Parses `prefix`, `regex:PATTERN` (with a named group `specimen`), `folder` or
    /// `map:FILE.csv` (the table is read now; an error names it and what is wrong).
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        match t {
            "prefix" => return Ok(SpecimenRule::Prefix),
            "folder" => return Ok(SpecimenRule::Folder),
            _ => {}
        }
        if let Some(pattern) = t.strip_prefix("regex:") {
            let r = regex::Regex::new(pattern).map_err(|e| format!("{s:?}: {e}"))?;
            if !r.capture_names().any(|n| n == Some("specimen")) {
                return Err(format!(
                    "{s:?}: the pattern needs a named group `specimen`, e.g. \
                     regex:^(?P<specimen>[^_]+)_"
                ));
            }
            return Ok(SpecimenRule::Regex(r));
        }
        if let Some(file) = t.strip_prefix("map:") {
            let file = PathBuf::from(file);
            let specimens = read_specimen_map(&file)?;
            return Ok(SpecimenRule::Map { file, specimens });
        }
        Err(format!(
            "{s:?}: expected prefix, regex:PATTERN, folder or map:FILE.csv"
        ))
    }
}

/// Reads a `file,specimen` table (a header row naming both columns, other columns ignored).
fn read_specimen_map(path: &Path) -> Result<BTreeMap<String, String>, String> {
    let shown = path.display();
    let bytes = std::fs::read(path).map_err(|e| format!("map:{shown}: {e}"))?;
    let mut reader = csv::ReaderBuilder::new()
        .flexible(false)
        .from_reader(bytes.as_slice());
    let headers = reader
        .headers()
        .map_err(|e| format!("map:{shown}: {e}"))?
        .clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h.trim() == name)
            .ok_or_else(|| format!("map:{shown}: no column `{name}` (expected file,specimen)"))
    };
    let (fc, sc) = (col("file")?, col("specimen")?);
    let mut map = BTreeMap::new();
    for (i, row) in reader.records().enumerate() {
        let row = row.map_err(|e| format!("map:{shown}: {e}"))?;
        let (file, specimen) = (row[fc].trim(), row[sc].trim());
        if file.is_empty() || specimen.is_empty() {
            return Err(format!(
                "map:{shown}: row {}: empty file or specimen",
                i + 2
            ));
        }
        if let Some(before) = map.insert(file.to_string(), specimen.to_string()) {
            if before != specimen {
                return Err(format!(
                    "map:{shown}: row {}: {file} is mapped to both {before} and {specimen}",
                    i + 2
                ));
            }
        }
    }
    Ok(map)
}

impl SpecimenRule {
    /// The specimen of the image `name` (relative to its input folder, `/` separators) found at
    /// `path`; `None` when the rule does not place it (no match of the pattern, not in the map,
    /// no folder).
    pub fn specimen(&self, name: &str, path: &Path) -> Option<String> {
        let base = name.rsplit('/').next().unwrap_or(name);
        match self {
            SpecimenRule::Prefix => Some(specimen_of_file(name)),
            SpecimenRule::Regex(r) => r
                .captures(name)
                .and_then(|c| c.name("specimen"))
                .map(|m| m.as_str().to_string())
                .filter(|s| !s.is_empty()),
            SpecimenRule::Folder => {
                // The folder in the name if it has one, else the folder the file was found in.
                match name.rsplit_once('/') {
                    Some((dir, _)) => dir.rsplit('/').next().map(str::to_string),
                    None => path
                        .parent()
                        .and_then(|p| std::fs::canonicalize(p).ok())
                        .and_then(|p| p.file_name().map(|f| f.to_string_lossy().into_owned())),
                }
            }
            SpecimenRule::Map { specimens, .. } => {
                specimens.get(name).or_else(|| specimens.get(base)).cloned()
            }
        }
    }
}

/// The specimens of a table's images: the `specimen` cells of `features.csv` when it has that
/// column (as the rule of its run assigned them), else the file-name prefix of older tables.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpecimenOf {
    by_file: Option<BTreeMap<String, String>>,
}

impl SpecimenOf {
    /// From `(file, specimen)` pairs (an empty specimen: the image belongs to none).
    pub fn from_pairs<'a>(pairs: impl IntoIterator<Item = (&'a str, &'a str)>) -> Self {
        SpecimenOf {
            by_file: Some(
                pairs
                    .into_iter()
                    .map(|(f, s)| (f.to_string(), s.to_string()))
                    .collect(),
            ),
        }
    }

    /// The file-name prefix rule for every file.
    pub fn prefix() -> Self {
        SpecimenOf::default()
    }

    /// From a features table: its `file` and `specimen` columns, else the prefix rule.
    pub fn of_table(features: &semvis_stats::Table) -> Self {
        match (
            features.text_column("file"),
            features.text_column("specimen"),
        ) {
            (Ok(files), Ok(specimens)) => SpecimenOf::from_pairs(files.into_iter().zip(specimens)),
            _ => SpecimenOf::prefix(),
        }
    }

    /// The specimen of `file`; `None` when it belongs to none.
    pub fn get(&self, file: &str) -> Option<String> {
        match &self.by_file {
            None => Some(specimen_of_file(file)),
            Some(m) => m.get(file).filter(|s| !s.is_empty()).cloned(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule(s: &str) -> SpecimenRule {
        s.parse().unwrap()
    }

    #[test]
    fn each_rule_places_images_as_documented() {
        let p = Path::new("/nowhere/x.tif");
        assert_eq!(rule("prefix").specimen("S1_01.tif", p), Some("S1".into()));
        assert_eq!(rule("prefix").specimen("a/S2-b.png", p), Some("S2".into()));
        let r = rule(r"regex:^(?:.*/)?(?P<specimen>steel\d+)_field\d+");
        assert_eq!(
            r.specimen("run/steel12_field3.tif", p),
            Some("steel12".into())
        );
        assert_eq!(r.specimen("other.tif", p), None);
        assert_eq!(
            rule("folder").specimen("lab/S7/f3.tif", p),
            Some("S7".into())
        );
        assert_eq!(rule("folder").specimen("S8/f3.tif", p), Some("S8".into()));
    }

    #[test]
    fn a_map_reads_names_then_base_names_and_refuses_contradictions() {
        let dir = tempfile::tempdir().unwrap();
        let map = dir.path().join("m.csv");
        std::fs::write(&map, "file,specimen,note\na/f1.tif,A,x\nf2.tif,B,y\n").unwrap();
        let r = rule(&format!("map:{}", map.display()));
        let p = Path::new("f.tif");
        assert_eq!(r.specimen("a/f1.tif", p), Some("A".into()));
        assert_eq!(r.specimen("b/f2.tif", p), Some("B".into()));
        assert_eq!(r.specimen("f1.tif", p), None);
        std::fs::write(&map, "file,specimen\nf1.tif,A\nf1.tif,B\n").unwrap();
        let e = format!("map:{}", map.display())
            .parse::<SpecimenRule>()
            .unwrap_err();
        assert!(e.contains("both A and B") && e.contains("row 3"), "{e}");
        std::fs::write(&map, "file,sample\nf1.tif,A\n").unwrap();
        let e = format!("map:{}", map.display())
            .parse::<SpecimenRule>()
            .unwrap_err();
        assert!(e.contains("no column `specimen`"), "{e}");
    }

    #[test]
    fn a_pattern_without_the_specimen_group_is_refused() {
        let e = "regex:^(S\\d+)".parse::<SpecimenRule>().unwrap_err();
        assert!(e.contains("named group `specimen`"), "{e}");
        assert!("regex:(".parse::<SpecimenRule>().is_err());
        assert!("grouped".parse::<SpecimenRule>().is_err());
    }
}
