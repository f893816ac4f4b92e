//! Frozen lists of micrographs for batches split over many tasks (Slurm job arrays): the manifest,
//! its shards balanced by file size, and the merge of the shards' results.
//!
//! # The manifest file
//! Tab-separated, one line per file found (sorted by name), after the line `# semvis manifest 1`
//! and a header line `name kind size_bytes sha256 path`:
//! - `name`: the file's name relative to its input folder (`/` separators), which names its result
//!   file `OUT/<name>.json` exactly as [`super::analyze_batch`] does;
//! - `kind`: `micrograph`, or `skipped` for a file that is not one (it is listed in `errors.csv`
//!   with stage `skipped`, as a folder run lists it);
//! - `size_bytes`, `sha256`: the content when the manifest was made; a shard that finds other
//!   content records the image as failed (stage read, "changed since the manifest");
//! - `path`: the path as found (the input as given, then the walk). A relative path is opened
//!   relative to the working directory, else relative to the manifest's folder, so run the tasks
//!   from the folder the manifest was made in (Slurm's default: the submission folder) or give
//!   absolute inputs.
//!
//! Names and paths holding a tab or a line break are refused: they would not survive the format.
//!
//! # Shards
//! [`Manifest::shards`] deals the micrographs to `N` shards by decreasing size (ties by name),
//! each to the shard with the fewest bytes so far (ties to the lowest index): deterministic, and
//! within one file of the best balance by bytes. Shard `K` (`0 <= K < N`) of the same manifest is
//! always the same files.

use super::batch::BatchError;
use super::discover::{discover, Found, WalkOptions};
use super::options::hex;
use super::record::InputId;
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The first line of every manifest.
pub const MANIFEST_MAGIC: &str = "# semvis manifest 1";

/// The column names, in order.
pub const MANIFEST_COLUMNS: [&str; 5] = ["name", "kind", "size_bytes", "sha256", "path"];

/// One file of a manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ManifestEntry {
    /// Name relative to its input folder (`/` separators): the result is `OUT/<name>.json`.
    pub name: String,
    /// Whether it is a micrograph (else listed as skipped).
    pub micrograph: bool,
    /// Content when the manifest was made.
    pub input: InputId,
    /// Path as found.
    pub path: PathBuf,
}

/// A frozen, sorted list of the files of a batch.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Manifest {
    /// The files, sorted by name.
    pub entries: Vec<ManifestEntry>,
    /// The folder of the manifest file (relative paths fall back to it); empty when built in memory.
    pub folder: PathBuf,
}

/// A manifest that cannot be read, or a shard that cannot be.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// The file cannot be read.
    #[error("{path}: {cause}")]
    Io {
        /// The manifest.
        path: PathBuf,
        /// Why.
        cause: std::io::Error,
    },
    /// A line is not a manifest line.
    #[error("{path}, line {line}: {message}")]
    Format {
        /// The manifest.
        path: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A shard outside `0..N`, or `N = 0`.
    #[error("shard {k}/{n}: {message}")]
    Shard {
        /// The shard index asked for.
        k: usize,
        /// The shard count asked for.
        n: usize,
        /// What is wrong.
        message: String,
    },
}

/// SHA-256 and size of a file, streamed (the file is never held in memory whole).
fn hash_file(path: &Path) -> std::io::Result<InputId> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut size = 0u64;
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
        size += n as u64;
    }
    Ok(InputId {
        size_bytes: size,
        sha256: hex(&hasher.finalize()),
    })
}

/// Whether a name or path survives the tab-separated format.
fn plain_text(s: &str) -> bool {
    !s.contains(['\t', '\n', '\r'])
}

impl Manifest {
    /// Finds the files of `inputs` as [`super::analyze_batch`] would (by content; hidden files
    /// skipped; subfolders and links as `walk` says; each file once) and hashes them, `jobs` at
    /// once (0 = one per core). `notes` receives what was skipped and why.
    pub fn build(
        inputs: &[PathBuf],
        walk: WalkOptions,
        jobs: usize,
        notes: &mut Vec<String>,
    ) -> Result<Manifest, BatchError> {
        let discovery = discover(inputs, walk, None)?;
        notes.extend(discovery.notes);
        notes.extend(discovery.skipped.iter().map(|s| s.reason.clone()));
        let found = discovery.found;
        for f in &found {
            let shown = f.path.display().to_string();
            if !plain_text(&f.name) || !plain_text(&shown) {
                return Err(BatchError::Input {
                    path: f.path.clone(),
                    message: "a tab or a line break in the name; a manifest cannot list it".into(),
                });
            }
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| BatchError::Threads {
                jobs,
                message: e.to_string(),
            })?;
        let entries: Result<Vec<ManifestEntry>, BatchError> = pool.install(|| {
            found
                .par_iter()
                .map(|f: &Found| {
                    let input = hash_file(&f.path).map_err(|cause| BatchError::Input {
                        path: f.path.clone(),
                        message: format!("cannot read: {cause}"),
                    })?;
                    Ok(ManifestEntry {
                        name: f.name.clone(),
                        micrograph: f.kind.is_some(),
                        input,
                        path: f.path.clone(),
                    })
                })
                .collect()
        });
        Ok(Manifest {
            entries: entries?,
            folder: PathBuf::new(),
        })
    }

    /// The manifest file's bytes (see the module docs).
    pub fn to_tsv(&self) -> Vec<u8> {
        let mut s = String::with_capacity(64 + self.entries.len() * 128);
        s.push_str(MANIFEST_MAGIC);
        s.push('\n');
        s.push_str(&MANIFEST_COLUMNS.join("\t"));
        s.push('\n');
        for e in &self.entries {
            s.push_str(&format!(
                "{}\t{}\t{}\t{}\t{}\n",
                e.name,
                if e.micrograph {
                    "micrograph"
                } else {
                    "skipped"
                },
                e.input.size_bytes,
                e.input.sha256,
                e.path.display()
            ));
        }
        s.into_bytes()
    }

    /// Reads a manifest file; every error names the file and the line.
    pub fn read(path: &Path) -> Result<Manifest, ManifestError> {
        let text = std::fs::read_to_string(path).map_err(|cause| ManifestError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        let bad = |line: usize, message: String| ManifestError::Format {
            path: path.to_path_buf(),
            line,
            message,
        };
        let mut lines = text.lines().enumerate();
        match lines.next() {
            Some((_, l)) if l.trim_end() == MANIFEST_MAGIC => {}
            _ => {
                return Err(bad(
                    1,
                    format!("not a semvis manifest (the first line is not {MANIFEST_MAGIC:?})"),
                ))
            }
        }
        match lines.next() {
            Some((_, l)) if l.trim_end().split('\t').eq(MANIFEST_COLUMNS) => {}
            _ => {
                return Err(bad(
                    2,
                    format!("the header must be {}", MANIFEST_COLUMNS.join(" (tab) ")),
                ))
            }
        }
        let mut entries: Vec<ManifestEntry> = Vec::new();
        for (i, l) in lines {
            let line = i + 1;
            if l.is_empty() {
                continue;
            }
            let cells: Vec<&str> = l.split('\t').collect();
            let [name, kind, size, sha, file] = cells[..] else {
                return Err(bad(line, format!("{} fields, expected 5", cells.len())));
            };
            let micrograph = match kind {
                "micrograph" => true,
                "skipped" => false,
                other => {
                    return Err(bad(
                        line,
                        format!("kind {other:?} (expected micrograph or skipped)"),
                    ))
                }
            };
            let size_bytes = size
                .parse()
                .map_err(|_| bad(line, format!("size_bytes {size:?} is not a byte count")))?;
            if name.is_empty() || file.is_empty() {
                return Err(bad(line, "an empty name or path".into()));
            }
            if let Some(prev) = entries.last() {
                if prev.name.as_str() >= name {
                    return Err(bad(
                        line,
                        format!(
                            "{name:?} after {:?}: names must be sorted and distinct",
                            prev.name
                        ),
                    ));
                }
            }
            entries.push(ManifestEntry {
                name: name.to_string(),
                micrograph,
                input: InputId {
                    size_bytes,
                    sha256: sha.to_string(),
                },
                path: PathBuf::from(file),
            });
        }
        let folder = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(Manifest { entries, folder })
    }

    /// Where to open an entry: its path if absolute or present from the working directory, else
    /// relative to the manifest's folder.
    pub fn locate(&self, e: &ManifestEntry) -> PathBuf {
        if e.path.is_absolute() || e.path.exists() || self.folder.as_os_str().is_empty() {
            e.path.clone()
        } else {
            let beside = self.folder.join(&e.path);
            if beside.exists() {
                beside
            } else {
                e.path.clone()
            }
        }
    }

    /// The shard of every entry for `n` shards (`None` for skipped files), see the module docs.
    pub fn shards(&self, n: usize) -> Result<Vec<Option<usize>>, ManifestError> {
        if n == 0 {
            return Err(ManifestError::Shard {
                k: 0,
                n,
                message: "the shard count must be at least 1".into(),
            });
        }
        let mut order: Vec<usize> = (0..self.entries.len())
            .filter(|&i| self.entries[i].micrograph)
            .collect();
        order.sort_by(|&a, &b| {
            let (ea, eb) = (&self.entries[a], &self.entries[b]);
            eb.input
                .size_bytes
                .cmp(&ea.input.size_bytes)
                .then_with(|| ea.name.cmp(&eb.name))
        });
        let mut load: BinaryHeap<Reverse<(u64, usize)>> = (0..n).map(|k| Reverse((0, k))).collect();
        let mut shard = vec![None; self.entries.len()];
        for i in order {
            let Reverse((bytes, k)) = load.pop().expect("n >= 1 shards");
            shard[i] = Some(k);
            // One byte at least, so that empty files still rotate over the shards.
            load.push(Reverse((
                bytes + self.entries[i].input.size_bytes.max(1),
                k,
            )));
        }
        Ok(shard)
    }

    /// The entries of shard `k` of `n` (micrographs only), in name order.
    pub fn shard(&self, k: usize, n: usize) -> Result<Vec<&ManifestEntry>, ManifestError> {
        if k >= n {
            return Err(ManifestError::Shard {
                k,
                n,
                message: format!("the shard index must be below the count (0..{n})"),
            });
        }
        let of = self.shards(n)?;
        Ok(self
            .entries
            .iter()
            .zip(of)
            .filter(|(_, s)| *s == Some(k))
            .map(|(e, _)| e)
            .collect())
    }
}

/// A shard `K/N` (`0 <= K < N`), as `--shard` writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardSpec {
    /// Index, from 0.
    pub k: usize,
    /// Count.
    pub n: usize,
}

impl ShardSpec {
    /// The shard of a Slurm array task: `K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN`,
    /// `N = SLURM_ARRAY_TASK_COUNT`, read through `var` (`None`: not in an array task).
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Option<Result<ShardSpec, String>> {
        let id = var("SLURM_ARRAY_TASK_ID")?;
        let num = |name: &str| -> Result<usize, String> {
            let v = var(name).ok_or_else(|| format!("{name} is not set"))?;
            v.trim()
                .parse()
                .map_err(|_| format!("{name}={v:?} is not a count"))
        };
        Some((|| {
            let id: usize = id
                .trim()
                .parse()
                .map_err(|_| format!("SLURM_ARRAY_TASK_ID={id:?} is not a count"))?;
            let min = num("SLURM_ARRAY_TASK_MIN")?;
            let n = num("SLURM_ARRAY_TASK_COUNT")?;
            let k = id.checked_sub(min).ok_or_else(|| {
                format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}")
            })?;
            ShardSpec::new(k, n)
        })())
    }

    /// Checks `k < n`.
    pub fn new(k: usize, n: usize) -> Result<ShardSpec, String> {
        if n == 0 || k >= n {
            return Err(format!(
                "shard {k}/{n}: the index must be below the count (0..N, N >= 1); a Slurm array \
                 of N tasks is --array=0-(N-1)"
            ));
        }
        Ok(ShardSpec { k, n })
    }

    /// The suffix of the shard's tables: `K-of-N`.
    pub fn tag(&self) -> String {
        format!("{}-of-{}", self.k, self.n)
    }
}

impl std::fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl std::str::FromStr for ShardSpec {
    type Err = String;

    /// Parses `K/N`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (k, n) = s
            .trim()
            .split_once('/')
            .ok_or_else(|| format!("shard {s:?}: expected K/N, e.g. 0/4"))?;
        let k = k
            .parse()
            .map_err(|_| format!("shard {s:?}: {k:?} is not an index"))?;
        let n = n
            .parse()
            .map_err(|_| format!("shard {s:?}: {n:?} is not a count"))?;
        ShardSpec::new(k, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(name: &str, size: u64, micrograph: bool) -> ManifestEntry {
        ManifestEntry {
            name: name.into(),
            micrograph,
            input: InputId {
                size_bytes: size,
                sha256: format!("{size:064x}"),
            },
            path: PathBuf::from(format!("in/{name}")),
        }
    }

    #[test]
    fn shards_are_balanced_by_size_by_hand() {
        // Sizes 9 8 7 5 4 3 2 into 3 shards by decreasing size, each to the lightest shard:
        // 9->0, 8->1, 7->2, 5->2 (12), 4->1 (12), 3->0 (12), 2->0 (14).
        let m = Manifest {
            entries: ["a", "b", "c", "d", "e", "f", "g", "readme"]
                .iter()
                .zip([9, 8, 7, 5, 4, 3, 2, 100])
                .map(|(n, s)| entry(n, s, *n != "readme"))
                .collect(),
            folder: PathBuf::new(),
        };
        let of = m.shards(3).unwrap();
        assert_eq!(
            of,
            vec![
                Some(0),
                Some(1),
                Some(2),
                Some(2),
                Some(1),
                Some(0),
                Some(0),
                None
            ]
        );
        let names: Vec<&str> = m.shard(0, 3).unwrap().iter().map(|e| &e.name[..]).collect();
        assert_eq!(names, ["a", "f", "g"]);
        assert!(m.shard(3, 3).is_err());
        assert!(m.shards(0).is_err());
        // One shard holds everything.
        assert_eq!(m.shard(0, 1).unwrap().len(), 7);
    }

    #[test]
    fn manifest_round_trips_and_refuses_bad_lines() {
        let dir = tempfile::tempdir().unwrap();
        let m = Manifest {
            entries: vec![
                entry("a.tif", 10, true),
                entry("sub/b.png", 0, true),
                entry("x.txt", 3, false),
            ],
            folder: PathBuf::new(),
        };
        let p = dir.path().join("m.tsv");
        std::fs::write(&p, m.to_tsv()).unwrap();
        let back = Manifest::read(&p).unwrap();
        assert_eq!(back.entries, m.entries);
        assert_eq!(back.folder, dir.path());
        let text = String::from_utf8(m.to_tsv()).unwrap();
        for (broken, needle) in [
            (text.replacen("# semvis manifest 1", "# other", 1), "line 1"),
            (text.replacen("size_bytes", "bytes", 1), "line 2"),
            (
                text.replacen("\t10\t", "\tten\t", 1),
                "line 3: size_bytes \"ten\"",
            ),
            (text.replacen("micrograph", "picture", 1), "line 3: kind"),
            (
                text.replacen("sub/b.png", "0.png", 1),
                "names must be sorted",
            ),
            (text.replacen("\tin/x.txt", "", 1), "line 5: 4 fields"),
        ] {
            std::fs::write(&p, broken).unwrap();
            let e = Manifest::read(&p).unwrap_err().to_string();
            assert!(e.contains("m.tsv") && e.contains(needle), "{e}");
        }
    }

    #[test]
    fn shard_specs_parse_and_come_from_slurm() {
        assert_eq!(
            "2/4".parse::<ShardSpec>().unwrap(),
            ShardSpec { k: 2, n: 4 }
        );
        assert!("4/4".parse::<ShardSpec>().is_err());
        assert!("1-4".parse::<ShardSpec>().is_err());
        assert!("0/0".parse::<ShardSpec>().is_err());
        assert_eq!(ShardSpec { k: 2, n: 4 }.tag(), "2-of-4");
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                vars.iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(ShardSpec::from_slurm(env(&[])), None);
        let s = ShardSpec::from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]));
        assert_eq!(s, Some(Ok(ShardSpec { k: 2, n: 4 })));
        let s = ShardSpec::from_slurm(env(&[("SLURM_ARRAY_TASK_ID", "1")]));
        assert!(s.unwrap().unwrap_err().contains("SLURM_ARRAY_TASK_MIN"));
    }
}
