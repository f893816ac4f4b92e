//! Finding micrographs in the inputs: by content (the format sniffer of semvis-image), not by
//! extension; hidden files and the output folder are never inputs.

use super::batch::BatchError;
use super::stages::file_name;
use semvis_image::Format;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A file found in the inputs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    /// Path as found.
    pub path: PathBuf,
    /// Name relative to its input folder (`/` separators), or the file name of a file input.
    pub name: String,
    /// Format by magic bytes; `None`: not a micrograph.
    pub kind: Option<Format>,
}

/// Finds the files to analyse (see the module docs). `notes` receives what was skipped and why.
pub fn discover(
    inputs: &[PathBuf],
    recursive: bool,
    out_dir: Option<&Path>,
    notes: &mut Vec<String>,
) -> Result<Vec<Found>, BatchError> {
    let out_canon = out_dir.and_then(|d| std::fs::canonicalize(d).ok());
    let mut found = Vec::new();
    for input in inputs {
        let input_error = |message: String| BatchError::Input {
            path: input.clone(),
            message,
        };
        let meta = std::fs::metadata(input).map_err(|e| input_error(e.to_string()))?;
        if meta.is_dir() {
            let mut walk = Walk {
                recursive,
                out_canon: out_canon.as_deref(),
                found: &mut found,
                notes,
            };
            walk.folder(input, "")?;
        } else {
            let kind = semvis_image::sniff_file(input).map_err(|e| input_error(e.to_string()))?;
            found.push(Found {
                path: input.clone(),
                name: file_name(input),
                kind,
            });
        }
    }
    let mut by_json: HashMap<String, usize> = HashMap::new();
    for (i, f) in found.iter().enumerate() {
        if let Some(&j) = by_json.get(&json_name(&f.name)) {
            return Err(BatchError::NameClash {
                a: found[j].path.clone(),
                b: f.path.clone(),
                name: f.name.clone(),
            });
        }
        by_json.insert(json_name(&f.name), i);
    }
    found.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(found)
}

struct Walk<'a> {
    recursive: bool,
    out_canon: Option<&'a Path>,
    found: &'a mut Vec<Found>,
    notes: &'a mut Vec<String>,
}

impl Walk<'_> {
    fn folder(&mut self, dir: &Path, prefix: &str) -> Result<(), BatchError> {
        let listing = std::fs::read_dir(dir).map_err(|e| BatchError::Input {
            path: dir.to_path_buf(),
            message: format!("cannot list: {e}"),
        })?;
        let mut entries: Vec<PathBuf> = listing.filter_map(|e| e.ok().map(|e| e.path())).collect();
        entries.sort();
        for p in entries {
            let file = file_name(&p);
            if file.starts_with('.') {
                continue;
            }
            let name = format!("{prefix}{file}");
            let Ok(meta) = std::fs::metadata(&p) else {
                self.notes
                    .push(format!("{}: unreadable, skipped", p.display()));
                continue;
            };
            if meta.is_dir() {
                let is_out = self.out_canon.is_some()
                    && std::fs::canonicalize(&p).ok().as_deref() == self.out_canon;
                if is_out {
                    continue;
                }
                if self.recursive {
                    self.folder(&p, &format!("{name}/"))?;
                } else {
                    self.notes.push(format!(
                        "{}: a folder, skipped (subfolders are searched only when recursive)",
                        p.display()
                    ));
                }
            } else if meta.is_file() {
                match semvis_image::sniff_file(&p) {
                    Ok(kind) => self.found.push(Found {
                        path: p,
                        name,
                        kind,
                    }),
                    Err(e) => self
                        .notes
                        .push(format!("{}: cannot read ({e}), skipped", p.display())),
                }
            }
        }
        Ok(())
    }
}

/// The result file name of an image name: `/` replaced by `__`, plus `.json`.
pub fn json_name(name: &str) -> String {
    format!("{}.json", stem_of(name))
}

/// The stem of an image's output files: its name with `/` replaced by `__`.
pub fn stem_of(name: &str) -> String {
    name.replace('/', "__")
}

/// The note (and errors.csv message) of a file that is not a micrograph.
pub(crate) fn not_a_micrograph(path: &Path) -> String {
    format!(
        "{}: not a micrograph (no {} signature)",
        path.display(),
        semvis_image::SIGNATURES
    )
}
