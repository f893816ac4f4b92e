//! `semvis analyze`: the whole pipeline over folders of micrographs (see `semvis::pipeline`).

use crate::log::{LogFormat, ProgressLines, Verbosity};
use anyhow::Result;
use semvis::fractal::SeriesKind;
use semvis::image::CropSpec;
use semvis::measures::phase::{Background, Denoise, MinArea, Split};
use semvis::pipeline::{
    analyze_batch, analyze_shard, AnalyzeOptions, BatchError, BatchOptions, Manifest, MaxWindow,
    OptionError, OptionsFormat, Outcome, Progress, ProtocolFile, ShardSpec, StageSet, PRESETS,
};
use semvis::visibility::nodes::NodeSpec;
use semvis::visibility::Criterion;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;

/// Exit codes: 0 every micrograph analysed (or reused); 2 some failed (see OUT/errors.csv);
/// 1 usage errors (bad option, missing input, unwritable output folder).
#[derive(clap::Args)]
#[command(after_help = "\
Per image: height field -> exact 3D visibility network -> network measures -> Hurst exponents and
box counting. Writes OUT/<name>.json (every number, parameters and their hash, calibration, crop,
timings, version), OUT/features.csv (one row per image, sorted by file), OUT/errors.csv
(file,stage,message; non-micrographs appear with stage `skipped`) and OUT/specimens.csv (per
specimen, as --specimen-from groups the images, by default by file-name prefix: mean area fraction, ASTM E562 point-count mean, sd, 95 % CI; the
interior particles' count, density and diameter percentiles), OUT/particles.csv (every particle of
every image) and OUT/run.json (command line, version, commit, host, times, options, counts).
Re-running skips images whose JSON holds the same parameters and input content and was written by
this build (version, commit, stage versions); --force recomputes.

Sharded (job arrays): `--manifest M --shard K/N` analyses the K-th of N shards of a manifest made
by `semvis manifest` (K from 0; in a Slurm array task K and N default from SLURM_ARRAY_TASK_ID -
SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT, --jobs from SLURM_CPUS_PER_TASK) into the shared
OUT, with the shard's tables OUT/features.K-of-N.csv and OUT/errors.K-of-N.csv; `semvis merge`
then writes features.csv and errors.csv.

Exit status: 0 all micrographs succeeded, 2 some failed, 1 usage error.")]
pub struct Args {
    /// Micrograph files or folders of them (found by content: TIFF, PNG, JPEG, BMP, NumPy, GSF, SDF).
    #[arg(
        required_unless_present_any = ["manifest", "print_options"],
        conflicts_with = "manifest",
        value_name = "DIR|FILE"
    )]
    pub inputs: Vec<PathBuf>,
    /// Load a protocol: a TOML (or, named .json, JSON) file of analyze options by their names
    /// (nodes, resample, background, ...; `preset = "carbide"` to start from a preset), as
    /// --print-options writes it. Options typed on the command line beat the file's, the file's
    /// beat its preset's. Copied into OUT as options.toml (options.json).
    #[arg(long = "options", value_name = "FILE")]
    pub options_file: Option<PathBuf>,
    /// Print the effective options (after --preset, --options and the flags) as a protocol file,
    /// toml (default) or json, and exit without analysing.
    #[arg(long, value_name = "FORMAT", num_args = 0..=1, default_missing_value = "toml")]
    pub print_options: Option<OptionsFormat>,
    /// Analyse the files of this manifest (`semvis manifest`) instead of folders; with --shard,
    /// one shard of them.
    #[arg(long, value_name = "FILE")]
    pub manifest: Option<PathBuf>,
    /// The shard K/N of the manifest to analyse (K from 0 to N - 1); default: the Slurm array
    /// task's, else 0/1 (all of it).
    #[arg(long, value_name = "K/N", requires = "manifest")]
    pub shard: Option<ShardSpec>,
    /// Output folder (created if missing).
    #[arg(long, short, default_value = "semvis-out", value_name = "DIR")]
    pub out: PathBuf,
    /// Search subfolders too.
    #[arg(long, short)]
    pub recursive: bool,
    /// Enter symbolic links to folders (a link back to a parent is named once in errors.csv and
    /// not entered; a file reached by two paths is analysed once).
    #[arg(long)]
    pub follow_links: bool,
    /// Images analysed at once (threads); 0 = one per core (in a Slurm task: SLURM_CPUS_PER_TASK).
    /// Results do not depend on it.
    #[arg(long, short, value_name = "N")]
    pub jobs: Option<usize>,
    /// Base seed (integer); each image's seed is derived from it and the image's file name.
    #[arg(long, default_value_t = AnalyzeOptions::default().seed, value_name = "S")]
    pub seed: u64,
    /// Node set of the 3D visibility network: random:N (N grid points), lattice:RxC, all, or
    /// extrema (the strict local extrema, the article's choice; slow on large images).
    #[arg(long, default_value_t = AnalyzeOptions::default().nodes, value_name = "SPEC")]
    pub nodes: NodeSpec,
    /// Longer side (pixels) of the block-averaged field the network is built on; 0 = full
    /// resolution. Fractal measures and the extreme number always use the full resolution.
    #[arg(long, default_value_t = AnalyzeOptions::default().resample.unwrap_or(0), value_name = "PX")]
    pub resample: usize,
    /// Databar removal: auto (metadata, else detection), none, bottom:PX, or x,y,w,h (pixels) to keep.
    #[arg(long, default_value_t = AnalyzeOptions::default().crop, value_name = "SPEC")]
    pub crop: CropSpec,
    /// Horizontal visibility (every crossing below both ends) instead of natural visibility.
    #[arg(long)]
    pub horizontal: bool,
    /// Subtract the least-squares plane from the heights first.
    #[arg(long)]
    pub level: bool,
    /// Page of multi-page TIFFs, counted from 1.
    #[arg(long, default_value_t = AnalyzeOptions::default().page, value_name = "N")]
    pub page: usize,
    /// Pixel size in metres for every image, overriding the metadata.
    #[arg(long, value_name = "M")]
    pub pixel_size: Option<f64>,
    /// Refuse images declaring more pixels than this.
    #[arg(long, value_name = "N", default_value_t = AnalyzeOptions::default().max_pixels)]
    pub max_pixels: u64,
    /// How the Hurst estimators read the grey levels: noise (the article) or path (a topography).
    #[arg(long = "as", default_value_t = AnalyzeOptions::default().hurst_as, value_name = "KIND")]
    pub hurst_as: SeriesKind,
    /// Box-counting threshold in grey levels (default: Otsu's).
    #[arg(long, value_name = "GREY")]
    pub threshold: Option<f64>,
    /// Dark pixels are the box-counting foreground.
    #[arg(long)]
    pub invert: bool,
    /// Write PNG figures per image: shaded 3D surface, network over the image, Hurst log-log fit.
    #[arg(long)]
    pub figures: bool,
    /// Write OUT/report.html after the batch: one self-contained page (see `semvis report`).
    #[arg(long)]
    pub report: bool,
    /// Nodes per side of the lattice drawn in the network figure.
    #[arg(long, default_value_t = AnalyzeOptions::default().figure_lattice, value_name = "N")]
    pub figure_lattice: u32,
    /// Write each network's edge list to OUT/<name>.edges ("u v" per line).
    #[arg(long)]
    pub edges: bool,
    /// Largest window of the Hurst fits: quarter-series (a quarter of the joined rows), half-row,
    /// or a number of samples.
    #[arg(long, default_value_t = AnalyzeOptions::default().hurst_max_window, value_name = "W")]
    pub hurst_max_window: MaxWindow,
    /// Start from a named option set: default; article (the article's x3, x4, x5: the all-node
    /// network of the micrograph averaged to a 16-pixel longer side); or carbide (the phase
    /// measured after --background poly:2 --denoise gaussian:auto --fill-holes --min-area 3
    /// --split watershed; see
    /// README).
    /// Options typed on the command line override the preset's, even when equal to the default.
    #[arg(long, default_value = "default", value_name = "NAME", value_parser = clap::builder::PossibleValuesParser::new(PRESETS))]
    pub preset: String,
    /// The phase (area fraction, particles): flat-field correction before its threshold: none,
    /// poly:K (a polynomial of degree K, 1-4, fitted to the matrix and removed), rolling-ball:R
    /// (ImageJ's sliding paraboloid) or tophat:R (flat octagon), R in pixels, in µm (2um) or auto
    /// (above the largest particle of a first pass).
    #[arg(long, default_value_t = AnalyzeOptions::default().background, value_name = "SPEC")]
    pub background: Background,
    /// The phase: denoising before its threshold, none, gaussian:SIGMA or median:R (pixels), or
    /// gaussian:auto (the least Gaussian after which the measurement is not fragile).
    #[arg(long, default_value_t = AnalyzeOptions::default().denoise, value_name = "SPEC")]
    pub denoise: Denoise,
    /// The phase: fill holes in its particles.
    #[arg(long)]
    pub fill_holes: bool,
    /// The phase: drop particles smaller than this, pixels (3) or square micrometres (0.05um2).
    #[arg(long, default_value_t = AnalyzeOptions::default().min_area, value_name = "AREA")]
    pub min_area: MinArea,
    /// The phase: separate touching particles, none or watershed (distance transform,
    /// marker-controlled watershed; the area fraction is measured before the cut).
    #[arg(long, default_value_t = AnalyzeOptions::default().split, value_name = "SPEC")]
    pub split: Split,
    /// The per-image stages to run, comma-separated: read (always), phase, network, measures
    /// (the extreme number; needs network), fractal, texture (ISO 25178-2 surface texture and
    /// the PSD), figures (needs network, fractal, phase), or all. The others' columns stay empty in features.csv; the set is part of the parameter
    /// hash, and a later run with more stages takes the stages already done from the result
    /// files.
    #[arg(long, default_value_t = AnalyzeOptions::default().stages, value_name = "LIST")]
    pub stages: StageSet,
    /// The texture stage's form removal before the ISO 25178-2 parameters: none (heights from
    /// their mean), plane or poly:K (degree K up to 6).
    #[arg(long, default_value_t = AnalyzeOptions::default().texture_level, value_name = "FORM")]
    pub texture_level: semvis::fractal::Levelling,
    /// How images are grouped into specimens (features.csv's specimen column, specimens.csv, the
    /// report, predict --features): prefix (the file name up to the first _ - . or space),
    /// regex:PATTERN (its named group `specimen`, matched against the name relative to the
    /// input folder), folder (the folder holding the file) or map:FILE.csv (columns
    /// file,specimen). Changes no image's result.
    #[arg(long, default_value = "prefix", value_name = "RULE")]
    pub specimen_from: semvis::pipeline::SpecimenRule,
    /// Recompute images even when their result exists for the same parameters.
    #[arg(long)]
    pub force: bool,
    /// How progress and events go to stderr: text (a bar on a terminal; otherwise one plain
    /// line per image, at most one a second, with the count, rate and time left) or json (one
    /// JSON object per line: run_started, image, warning, note, summary; schema 1, see README).
    #[arg(long, value_enum, default_value_t = LogFormat::Text, value_name = "FORMAT")]
    pub log_format: LogFormat,
}

/// The command-line flag of an [`AnalyzeOptions`] field.
fn flag(option: &str) -> String {
    match option {
        "hurst_as" => "--as".into(),
        "pixel_size_m" => "--pixel-size".into(),
        other => format!("--{}", other.replace('_', "-")),
    }
}

/// An option error in the command line's words.
fn usage(e: &OptionError) -> String {
    format!("{} {}: {}", flag(e.option), e.value, e.reason)
}

/// The arguments of [`Args`] that are analyze options, with their names in
/// [`semvis::pipeline::OPTION_NAMES`].
const OPTION_ARGS: [(&str, &str); 23] = [
    ("nodes", "nodes"),
    ("resample", "resample"),
    ("crop", "crop"),
    ("horizontal", "horizontal"),
    ("level", "level"),
    ("seed", "seed"),
    ("page", "page"),
    ("pixel_size", "pixel_size_m"),
    ("max_pixels", "max_pixels"),
    ("hurst_as", "hurst_as"),
    ("threshold", "threshold"),
    ("invert", "invert"),
    ("figures", "figures"),
    ("figure_lattice", "figure_lattice"),
    ("edges", "edges"),
    ("hurst_max_window", "hurst_max_window"),
    ("background", "background"),
    ("denoise", "denoise"),
    ("fill_holes", "fill_holes"),
    ("min_area", "min_area"),
    ("split", "split"),
    ("stages", "stages"),
    ("texture_level", "texture_level"),
];

impl Args {
    /// The options: those typed on the command line (clap's value source, so an option typed
    /// equal to its default counts too) over the preset's, by the library's one rule
    /// ([`AnalyzeOptions::layered`]).
    fn options(
        &self,
        matches: &clap::ArgMatches,
        protocol: &ProtocolFile,
    ) -> Result<AnalyzeOptions, OptionError> {
        let given = self.given().to_json_map();
        let mut typed = serde_json::Map::new();
        for (arg, option) in OPTION_ARGS {
            if matches.value_source(arg) == Some(clap::parser::ValueSource::CommandLine) {
                typed.insert(option.to_string(), given[option].clone());
            }
        }
        protocol.layered(self.typed_preset(matches), &typed)
    }

    /// `--preset` when typed on the command line (it beats a protocol file's preset).
    fn typed_preset(&self, matches: &clap::ArgMatches) -> Option<&str> {
        (matches.value_source("preset") == Some(clap::parser::ValueSource::CommandLine))
            .then_some(self.preset.as_str())
    }

    /// The options exactly as given on the command line (defaults where none was given).
    fn given(&self) -> AnalyzeOptions {
        AnalyzeOptions {
            nodes: self.nodes,
            resample: (self.resample > 0).then_some(self.resample),
            crop: self.crop,
            criterion: if self.horizontal {
                Criterion::Horizontal
            } else {
                Criterion::Natural
            },
            level: self.level,
            seed: self.seed,
            page: self.page,
            pixel_size_m: self.pixel_size,
            max_pixels: self.max_pixels,
            hurst_as: self.hurst_as,
            threshold: self.threshold,
            invert: self.invert,
            figures: self.figures,
            figure_lattice: self.figure_lattice,
            edges: self.edges,
            hurst_max_window: self.hurst_max_window,
            background: self.background,
            denoise: self.denoise,
            fill_holes: self.fill_holes,
            min_area: self.min_area,
            split: self.split,
            stages: self.stages,
            texture_level: self.texture_level,
        }
    }
}

pub fn run(args: Args, matches: &clap::ArgMatches) -> Result<ExitCode> {
    let protocol = match &args.options_file {
        None => ProtocolFile::default(),
        Some(path) => match ProtocolFile::read(path) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("semvis analyze: --options {e}");
                return Ok(ExitCode::from(1));
            }
        },
    };
    let options = match args
        .options(matches, &protocol)
        .and_then(|o| o.validate().map(|()| o))
    {
        Ok(o) => o,
        Err(e) => {
            let from = match &args.options_file {
                Some(f) => format!(" (command line over {})", f.display()),
                None => String::new(),
            };
            eprintln!("semvis analyze: {}{from}", usage(&e));
            return Ok(ExitCode::from(1));
        }
    };
    // The grouping: typed, else the protocol file's, else the default prefix rule.
    let typed_rule =
        matches.value_source("specimen_from") == Some(clap::parser::ValueSource::CommandLine);
    let specimen_from = match (&protocol.specimen_from, typed_rule) {
        (Some(rule), false) => rule.parse().expect("checked when the file was read"),
        _ => args.specimen_from.clone(),
    };
    if let Some(format) = args.print_options {
        let preset = args
            .typed_preset(matches)
            .or(protocol.preset.as_deref())
            .unwrap_or("default");
        match options.to_protocol(preset, &specimen_from.to_string(), format) {
            Ok(text) => {
                print!("{text}");
                return Ok(ExitCode::SUCCESS);
            }
            Err(e) => {
                eprintln!("semvis analyze: --print-options: {e}");
                return Ok(ExitCode::from(1));
            }
        }
    }
    if let Some(path) = &args.options_file {
        // The protocol travels with the results it made.
        let copy = args
            .out
            .join(format!("options.{}", OptionsFormat::of_path(path).1));
        let written = std::fs::create_dir_all(&args.out)
            .and_then(|()| std::fs::read(path))
            .and_then(|bytes| semvis::output::write_atomic(&copy, &bytes));
        if let Err(e) = written {
            eprintln!(
                "semvis analyze: copying {} to {}: {e}",
                path.display(),
                copy.display()
            );
            return Ok(ExitCode::from(1));
        }
    }
    let env = |name: &str| std::env::var(name).ok();
    let jobs = match (args.jobs, env("SLURM_CPUS_PER_TASK")) {
        (Some(j), _) => j,
        (None, Some(v)) => match v.trim().parse() {
            Ok(j) => j,
            Err(_) => {
                eprintln!("semvis analyze: SLURM_CPUS_PER_TASK={v:?} is not a count");
                return Ok(ExitCode::from(1));
            }
        },
        (None, None) => 0,
    };
    let batch = BatchOptions {
        jobs,
        recursive: args.recursive,
        follow_links: args.follow_links,
        force: args.force,
        specimen_from,
    };
    // A sharded run: the manifest, and the shard given or the Slurm array task's.
    let sharded = match &args.manifest {
        None => None,
        Some(path) => {
            let manifest = match Manifest::read(path) {
                Ok(m) => m,
                Err(e) => {
                    eprintln!("semvis analyze: --manifest {e}");
                    return Ok(ExitCode::from(1));
                }
            };
            let shard = match args.shard.map(Ok).or_else(|| ShardSpec::from_slurm(env)) {
                None => ShardSpec { k: 0, n: 1 },
                Some(Ok(s)) => s,
                Some(Err(e)) => {
                    eprintln!("semvis analyze: the Slurm array task's shard: {e}");
                    return Ok(ExitCode::from(1));
                }
            };
            Some((manifest, shard))
        }
    };
    let verbosity = crate::log::verbosity();
    let quiet = verbosity == Verbosity::Quiet;
    let json = args.log_format == LogFormat::Json;
    // A bar on a terminal; plain lines for a log file (or every image with --verbose).
    let show_bar =
        !json && !quiet && verbosity < Verbosity::Verbose && std::io::stderr().is_terminal();
    let every = if verbosity == Verbosity::Verbose {
        std::time::Duration::ZERO
    } else {
        std::time::Duration::from_secs(1)
    };
    let bar: Mutex<Option<indicatif::ProgressBar>> = Mutex::new(None);
    let lines: Mutex<Option<ProgressLines>> = Mutex::new(None);
    if json {
        crate::log::json_event(
            "run_started",
            serde_json::json!({
                "semvis_version": semvis::VERSION,
                "out": args.out.display().to_string(),
                "protocol": options.protocol(),
                "parameter_hash": semvis::pipeline::parameter_hash(&options),
            }),
        );
    }
    let progress = |p: Progress| match p {
        Progress::Started { total } => {
            if json {
                crate::log::json_event("images_found", serde_json::json!({ "total": total }));
            } else if show_bar {
                let b = indicatif::ProgressBar::new(total as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{elapsed_precise} [{bar:40}] {pos}/{len} {msg}",
                    )
                    .expect("template")
                    .progress_chars("=> "),
                );
                *bar.lock().expect("progress lock") = Some(b);
            } else if !quiet {
                *lines.lock().expect("progress lock") = Some(ProgressLines::new(total, every));
            }
        }
        Progress::Finished { name, outcome } => {
            if json {
                let (kind, stage, error) = match &outcome {
                    Outcome::Done => ("done", None, None),
                    Outcome::Recomputed => ("recomputed", None, None),
                    Outcome::UpToDate => ("reused", None, None),
                    Outcome::Failed(e) => {
                        ("failed", Some(e.stage.as_str()), Some(e.message.as_str()))
                    }
                    Outcome::NotAnImage => ("not_an_image", None, None),
                };
                crate::log::json_event(
                    "image",
                    serde_json::json!({
                        "file": name, "outcome": kind, "stage": stage, "error": error,
                    }),
                );
                return;
            }
            let failed = match &outcome {
                Outcome::Failed(e) => Some(format!("failed: {name}: {e}")),
                _ => None,
            };
            if let Some(b) = bar.lock().expect("progress lock").as_ref() {
                b.inc(1);
                b.set_message(name.clone());
                if let Some(f) = failed {
                    b.println(f);
                }
                return;
            }
            if let Some(f) = &failed {
                eprintln!("{f}");
            }
            if let Some(l) = lines.lock().expect("progress lock").as_mut() {
                if let Some(line) = l.advance(&name) {
                    eprintln!("{line}");
                }
            }
        }
    };
    let result = match &sharded {
        None => analyze_batch(&args.inputs, &args.out, &options, &batch, &progress),
        Some((m, shard)) => analyze_shard(m, *shard, &args.out, &options, &batch, &progress),
    };
    let summary = match result {
        Ok(s) => s,
        Err(BatchError::Options(e)) => {
            eprintln!("semvis analyze: {}", usage(&e));
            return Ok(ExitCode::from(1));
        }
        Err(BatchError::Threads { jobs, message }) => {
            eprintln!("semvis analyze: --jobs {jobs}: {message}");
            return Ok(ExitCode::from(1));
        }
        Err(e @ BatchError::StorageFull { .. }) => {
            if let Some(b) = bar.lock().expect("progress lock").take() {
                b.abandon();
            }
            eprintln!("semvis analyze: {e}");
            return Ok(ExitCode::from(1));
        }
        Err(e) => {
            eprintln!("semvis analyze: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    if let Some(b) = bar.lock().expect("progress lock").take() {
        b.finish_and_clear();
    }
    if json {
        for n in &summary.notes {
            crate::log::json_event("note", serde_json::json!({ "message": n }));
        }
        for w in &summary.warnings {
            crate::log::json_event("warning", serde_json::json!({ "message": w }));
        }
        crate::log::json_event(
            "summary",
            serde_json::json!({
                "images": summary.images,
                "analysed": summary.done,
                "recomputed": summary.recomputed,
                "reused": summary.up_to_date,
                "failed": summary.failed,
                "not_images": summary.not_images,
                "skipped": summary.skipped,
                "elapsed_s": summary.elapsed_s,
                "features_csv": summary.features_csv.display().to_string(),
                "errors_csv": summary.errors_csv.display().to_string(),
            }),
        );
    }
    if !quiet && !json {
        for n in &summary.notes {
            eprintln!("note: {n}");
        }
    }
    for w in summary.warnings.iter().filter(|_| !json) {
        eprintln!("semvis analyze: warning: {w}");
    }
    let recomputed = if summary.recomputed > 0 {
        format!(
            " ({} recomputed: written by another build)",
            summary.recomputed
        )
    } else {
        String::new()
    };
    let skipped = if summary.skipped > 0 {
        format!(
            ", {} other entries skipped (links, duplicates; see errors.csv)",
            summary.skipped
        )
    } else {
        String::new()
    };
    if !json {
        eprintln!(
            "semvis analyze: {} micrographs: {} analysed{recomputed}, {} up to date, {} failed; {} other files skipped{skipped}; {:.1} s. Results: {}, {}",
            summary.images,
            summary.done,
            summary.up_to_date,
            summary.failed,
            summary.not_images,
            summary.elapsed_s,
            summary.features_csv.display(),
            summary.errors_csv.display()
        );
    }
    if args.report {
        let page = args.out.join("report.html");
        match semvis::report::write_report(&args.out, &page, &Default::default()) {
            Ok(r) if json => crate::log::json_event(
                "report",
                serde_json::json!({ "path": r.path.display().to_string(), "bytes": r.bytes }),
            ),
            Ok(r) => eprintln!(
                "semvis analyze: report {} ({:.0} kB)",
                r.path.display(),
                r.bytes as f64 / 1024.0
            ),
            Err(e) => {
                eprintln!("semvis analyze: report: {e}");
                return Ok(ExitCode::from(1));
            }
        }
    }
    Ok(exit_code(summary.failed))
}

/// 2 when some images failed, else 0.
fn exit_code(failed: usize) -> ExitCode {
    if failed > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    }
}
