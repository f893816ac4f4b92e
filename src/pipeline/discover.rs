//! Finding micrographs in the inputs: by content (the format sniffer of semvis-image), not by
//! extension; hidden files and the output folder are never inputs.
//!
//! The walk is `walkdir`'s, sorted by file name so that a batch sees its files in the same order
//! on every machine. Symbolic links to folders are entered only with
//! [`WalkOptions::follow_links`]; then a link back to one of its own ancestors (a loop) is named
//! once and not entered, and a folder reached a second time (a link to a sibling) is not searched
//! again. A file reached by two paths (a symbolic or a hard link: the same device and inode) is
//! analysed once, under the first path in walk order; the others are listed as skipped
//! duplicates. Nothing found inside a folder stops the walk: unreadable entries, loops,
//! duplicates and names whose result file another image already takes become [`Skipped`] rows.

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

/// An entry of the inputs that is not analysed, and why (an `errors.csv` row of stage `skipped`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Skipped {
    /// Name relative to its input folder, as a found file's would be.
    pub name: String,
    /// Path as found.
    pub path: PathBuf,
    /// Why, in words (names the path, and the link's target for links).
    pub reason: String,
}

/// How folders are walked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WalkOptions {
    /// Search subfolders.
    pub recursive: bool,
    /// Enter symbolic links to folders (loops are detected and named).
    pub follow_links: bool,
}

/// What a walk of the inputs found.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Discovery {
    /// The files, micrographs or not, sorted by name.
    pub found: Vec<Found>,
    /// Entries not analysed: loops, duplicates, name clashes, unreadable entries, links not
    /// followed.
    pub skipped: Vec<Skipped>,
    /// Folders passed over as asked (subfolders without `recursive`), in words.
    pub notes: Vec<String>,
}

/// The identity of a file on its file system: (device, inode). Two paths with the same identity
/// are the same file.
#[cfg(unix)]
fn identity(meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn identity(_: &std::fs::Metadata) -> Option<(u64, u64)> {
    None
}

/// Finds the files to analyse in `inputs` (see the module docs); `out_dir` is never entered.
/// `Err` only when an input itself does not exist or cannot be read.
pub fn discover(
    inputs: &[PathBuf],
    walk: WalkOptions,
    out_dir: Option<&Path>,
) -> Result<Discovery, BatchError> {
    let out_id = out_dir
        .and_then(|d| std::fs::metadata(d).ok())
        .and_then(|m| identity(&m));
    let mut d = Discovery::default();
    // Files and folders seen, by identity: the first path that reached each.
    let mut files: HashMap<(u64, u64), PathBuf> = HashMap::new();
    let mut folders: HashMap<(u64, u64), PathBuf> = HashMap::new();
    for input in inputs {
        let input_error = |message: String| BatchError::Input {
            path: input.clone(),
            message,
        };
        let meta = std::fs::metadata(input).map_err(|e| input_error(e.to_string()))?;
        if meta.is_dir() {
            if let Some(id) = identity(&meta) {
                folders.entry(id).or_insert_with(|| input.clone());
            }
            walk_folder(input, walk, out_id, &mut files, &mut folders, &mut d);
        } else {
            let kind = semvis_image::sniff_file(input).map_err(|e| input_error(e.to_string()))?;
            let f = Found {
                path: input.clone(),
                name: file_name(input),
                kind,
            };
            match identity(&meta).and_then(|id| files.get(&id).map(|p| (id, p))) {
                Some((_, first)) => d.skipped.push(duplicate(&f.name, &f.path, first)),
                None => {
                    if let Some(id) = identity(&meta) {
                        files.insert(id, input.clone());
                    }
                    d.found.push(f);
                }
            }
        }
    }
    d.found
        .sort_by(|a, b| a.name.cmp(&b.name).then_with(|| a.path.cmp(&b.path)));
    // Two names with one result file (`a/b.tif` and `a__b.tif`, or names that differ only in
    // bytes that are not UTF-8): the first keeps it, the others are skipped.
    let mut by_json: HashMap<String, usize> = HashMap::new();
    let mut kept = Vec::with_capacity(d.found.len());
    for f in std::mem::take(&mut d.found) {
        let json = json_name(&f.name);
        if let Some(&j) = by_json.get(&json) {
            let first: &Found = &kept[j];
            d.skipped.push(Skipped {
                reason: format!(
                    "{}: its result file {json} is already that of {}; rename one, or analyse \
                     them in separate runs",
                    f.path.display(),
                    first.path.display()
                ),
                name: f.name,
                path: f.path,
            });
            continue;
        }
        by_json.insert(json, kept.len());
        kept.push(f);
    }
    d.found = kept;
    d.skipped
        .sort_by(|a, b| a.name.cmp(&b.name).then_with(|| a.path.cmp(&b.path)));
    Ok(d)
}

fn duplicate(name: &str, path: &Path, first: &Path) -> Skipped {
    Skipped {
        name: name.to_string(),
        path: path.to_path_buf(),
        reason: format!(
            "{}: the same file as {} (same device and inode), analysed once under that name",
            path.display(),
            first.display()
        ),
    }
}

/// The name of `path` relative to `root`, components joined by `/`.
fn relative_name(root: &Path, path: &Path) -> String {
    path.strip_prefix(root)
        .unwrap_or(path)
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

fn walk_folder(
    root: &Path,
    walk: WalkOptions,
    out_id: Option<(u64, u64)>,
    files: &mut HashMap<(u64, u64), PathBuf>,
    folders: &mut HashMap<(u64, u64), PathBuf>,
    d: &mut Discovery,
) {
    let mut it = walkdir::WalkDir::new(root)
        .min_depth(1)
        .max_depth(if walk.recursive { usize::MAX } else { 1 })
        .follow_links(walk.follow_links)
        .sort_by_file_name()
        .into_iter();
    while let Some(entry) = it.next() {
        let entry = match entry {
            Ok(e) => e,
            Err(err) => {
                let path = err
                    .path()
                    .map(Path::to_path_buf)
                    .unwrap_or_else(|| root.into());
                let name = relative_name(root, &path);
                let reason = match err.loop_ancestor() {
                    Some(ancestor) => format!(
                        "{}: a symbolic link to {}, a folder that holds it (a loop); not entered",
                        path.display(),
                        ancestor.display()
                    ),
                    None => format!("{}: cannot be read ({err}), skipped", path.display()),
                };
                d.skipped.push(Skipped { name, path, reason });
                continue;
            }
        };
        let path = entry.path();
        if entry.file_name().to_string_lossy().starts_with('.') {
            if entry.file_type().is_dir() {
                it.skip_current_dir();
            }
            continue;
        }
        let name = relative_name(root, path);
        // Without follow_links, walkdir reports links as links: a link to a file is read
        // through (its target is a file like any other), a link to a folder is not entered.
        let meta = match std::fs::metadata(path) {
            Ok(m) => m,
            Err(e) => {
                let target = std::fs::read_link(path)
                    .map(|t| format!(" (a symbolic link to {})", t.display()))
                    .unwrap_or_default();
                d.skipped.push(Skipped {
                    name,
                    path: path.to_path_buf(),
                    reason: format!("{}{target}: cannot be read ({e}), skipped", path.display()),
                });
                continue;
            }
        };
        let id = identity(&meta);
        if meta.is_dir() {
            if entry.file_type().is_dir() {
                // walkdir descends into it (a real folder, or a link followed).
                if id.is_some() && id == out_id {
                    it.skip_current_dir();
                    continue;
                }
                if !walk.recursive {
                    d.notes.push(format!(
                        "{}: a folder, skipped (subfolders are searched only when recursive)",
                        path.display()
                    ));
                    continue;
                }
                if let Some(id) = id {
                    if let Some(first) = folders.get(&id) {
                        let via = if entry.path_is_symlink() {
                            format!(
                                " (a symbolic link to {})",
                                std::fs::read_link(path)
                                    .map(|t| t.display().to_string())
                                    .unwrap_or_else(|_| "?".into())
                            )
                        } else {
                            String::new()
                        };
                        d.skipped.push(Skipped {
                            name,
                            path: path.to_path_buf(),
                            reason: format!(
                                "{}{via}: the same folder as {}, searched once",
                                path.display(),
                                first.display()
                            ),
                        });
                        it.skip_current_dir();
                        continue;
                    }
                    folders.insert(id, path.to_path_buf());
                }
            } else if walk.recursive {
                // A symbolic link to a folder, not followed.
                let target = std::fs::read_link(path)
                    .map(|t| t.display().to_string())
                    .unwrap_or_else(|_| "?".into());
                d.skipped.push(Skipped {
                    name,
                    path: path.to_path_buf(),
                    reason: format!(
                        "{}: a symbolic link to the folder {target}, not followed \
                         (--follow-links follows links)",
                        path.display()
                    ),
                });
            } else {
                d.notes.push(format!(
                    "{}: a folder, skipped (subfolders are searched only when recursive)",
                    path.display()
                ));
            }
            continue;
        }
        if !meta.is_file() {
            continue;
        }
        if let Some(id) = id {
            if let Some(first) = files.get(&id) {
                d.skipped.push(duplicate(&name, path, first));
                continue;
            }
            files.insert(id, path.to_path_buf());
        }
        match semvis_image::sniff_file(path) {
            Ok(kind) => d.found.push(Found {
                path: path.to_path_buf(),
                name,
                kind,
            }),
            Err(e) => d.skipped.push(Skipped {
                name,
                path: path.to_path_buf(),
                reason: format!("{}: cannot be read ({e}), skipped", path.display()),
            }),
        }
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

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    fn tiff(path: &Path) {
        std::fs::write(path, b"II*\0 rest of a TIFF").unwrap();
    }

    fn names(d: &Discovery) -> Vec<&str> {
        d.found.iter().map(|f| f.name.as_str()).collect()
    }

    #[test]
    fn links_are_entered_only_when_asked_and_loops_are_named_once() {
        let t = tempfile::tempdir().unwrap();
        let root = t.path().join("in");
        std::fs::create_dir_all(root.join("a/b")).unwrap();
        std::fs::create_dir_all(root.join("c")).unwrap();
        tiff(&root.join("a/b/x.tif"));
        tiff(&root.join("c/y.tif"));
        symlink(&root, root.join("a/b/loop")).unwrap();
        symlink(root.join("c"), root.join("a/sibling")).unwrap();
        std::fs::hard_link(root.join("c/y.tif"), root.join("a/hard.tif")).unwrap();
        let inputs = [root.clone()];

        let plain = WalkOptions {
            recursive: true,
            follow_links: false,
        };
        let d = discover(&inputs, plain, None).unwrap();
        // The hard link comes first in walk order (a/ before c/), so c/y.tif is its duplicate.
        assert_eq!(names(&d), ["a/b/x.tif", "a/hard.tif"]);
        let skipped: Vec<&str> = d.skipped.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(skipped, ["a/b/loop", "a/sibling", "c/y.tif"]);
        assert!(d.skipped[0].reason.contains("not followed"));
        assert!(d.skipped[2].reason.contains("same file as"));

        let follow = WalkOptions {
            follow_links: true,
            ..plain
        };
        let d = discover(&inputs, follow, None).unwrap();
        assert_eq!(names(&d), ["a/b/x.tif", "a/hard.tif"]);
        let loops: Vec<&Skipped> = d
            .skipped
            .iter()
            .filter(|s| s.reason.contains("a loop"))
            .collect();
        assert_eq!(loops.len(), 1, "{:?}", d.skipped);
        assert_eq!(loops[0].name, "a/b/loop");
        assert!(loops[0].reason.contains(&root.display().to_string()));
        // The sibling link reaches c/ first (walk order a/ < c/); the real c/ is then the repeat.
        let again: Vec<&str> = d
            .skipped
            .iter()
            .filter(|s| s.reason.contains("same folder"))
            .map(|s| s.name.as_str())
            .collect();
        assert_eq!(again, ["c"]);
    }

    #[test]
    fn a_result_file_name_taken_twice_skips_the_second_not_the_batch() {
        let t = tempfile::tempdir().unwrap();
        std::fs::create_dir(t.path().join("a")).unwrap();
        tiff(&t.path().join("a/b.tif"));
        tiff(&t.path().join("a__b.tif"));
        let walk = WalkOptions {
            recursive: true,
            follow_links: false,
        };
        let d = discover(&[t.path().to_path_buf()], walk, None).unwrap();
        assert_eq!(names(&d), ["a/b.tif"]);
        assert_eq!(d.skipped.len(), 1);
        assert_eq!(d.skipped[0].name, "a__b.tif");
        assert!(d.skipped[0].reason.contains("a__b.tif.json"));
    }

    #[test]
    fn hidden_entries_and_the_output_folder_are_not_inputs() {
        let t = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(t.path().join(".hidden")).unwrap();
        std::fs::create_dir_all(t.path().join("out")).unwrap();
        tiff(&t.path().join(".hidden/x.tif"));
        tiff(&t.path().join(".y.tif"));
        tiff(&t.path().join("out/z.tif"));
        tiff(&t.path().join("w.tif"));
        let walk = WalkOptions {
            recursive: true,
            follow_links: true,
        };
        let out = t.path().join("out");
        let d = discover(&[t.path().to_path_buf()], walk, Some(&out)).unwrap();
        assert_eq!(names(&d), ["w.tif"]);
        assert!(d.skipped.is_empty());
        let d = discover(
            &[t.path().to_path_buf()],
            WalkOptions::default(),
            Some(&out),
        )
        .unwrap();
        assert_eq!(names(&d), ["w.tif"]);
        assert_eq!(d.notes.len(), 0, "the output folder is not a note");
    }
}
