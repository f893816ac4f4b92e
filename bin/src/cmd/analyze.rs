//! `semvis analyze`: the whole pipeline over folders of micrographs (see `semvis::pipeline`).

use anyhow::Result;
use semvis::pipeline::{
    analyze_batch, AnalyzeOptions, BatchError, BatchOptions, Outcome, Progress,
};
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
timings, version), OUT/features.csv (one row per image, sorted by file) and OUT/errors.csv
(file,stage,message; non-micrographs appear with stage `skipped`). Re-running skips images whose
JSON holds the same parameters and input content; --force recomputes.

Exit status: 0 all micrographs succeeded, 2 some failed, 1 usage error.")]
pub struct Args {
    /// Micrograph files or folders of them (found by content: TIFF, PNG, JPEG, BMP, NumPy).
    #[arg(required = true, value_name = "DIR|FILE")]
    pub inputs: Vec<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long, short, default_value = "semvis-out", value_name = "DIR")]
    pub out: PathBuf,
    /// Search subfolders too.
    #[arg(long, short)]
    pub recursive: bool,
    /// Images analysed at once (threads); 0 = one per core. Results do not depend on it.
    #[arg(long, short, default_value_t = 0, value_name = "N")]
    pub jobs: usize,
    /// Base seed (integer); each image's seed is derived from it and the image's file name.
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub seed: u64,
    /// Node set of the 3D visibility network: random:N (N grid points), lattice:RxC, all, or
    /// extrema (the strict local extrema, the article's choice; slow on large images).
    #[arg(long, default_value = "random:1000", value_name = "SPEC")]
    pub nodes: String,
    /// Longer side (pixels) of the block-averaged field the network is built on; 0 = full
    /// resolution. Fractal measures and the extreme number always use the full resolution.
    #[arg(long, default_value_t = 256, value_name = "PX")]
    pub resample: usize,
    /// Databar removal: auto (metadata, else detection), none, bottom:PX, or x,y,w,h (pixels) to keep.
    #[arg(long, default_value = "auto", value_name = "SPEC")]
    pub crop: String,
    /// Horizontal visibility (every crossing below both ends) instead of natural visibility.
    #[arg(long)]
    pub horizontal: bool,
    /// Subtract the least-squares plane from the heights first.
    #[arg(long)]
    pub level: bool,
    /// Page of multi-page TIFFs, counted from 1.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub page: usize,
    /// Pixel size in metres for every image, overriding the metadata.
    #[arg(long, value_name = "M")]
    pub pixel_size: Option<f64>,
    /// Refuse images declaring more pixels than this.
    #[arg(long, value_name = "N", default_value_t = semvis::image::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
    /// How the Hurst estimators read the grey levels: noise (the article) or path (a topography).
    #[arg(long = "as", default_value = "noise", value_name = "KIND")]
    pub hurst_as: String,
    /// Box-counting threshold in grey levels (default: Otsu's).
    #[arg(long, value_name = "GREY")]
    pub threshold: Option<f64>,
    /// Dark pixels are the box-counting foreground.
    #[arg(long)]
    pub invert: bool,
    /// Write PNG figures per image: shaded 3D surface, network over the image, Hurst log-log fit.
    #[arg(long)]
    pub figures: bool,
    /// Nodes per side of the lattice drawn in the network figure.
    #[arg(long, default_value_t = 12, value_name = "N")]
    pub figure_lattice: u32,
    /// Write each network's edge list to OUT/<name>.edges ("u v" per line).
    #[arg(long)]
    pub edges: bool,
    /// Recompute images even when their result exists for the same parameters.
    #[arg(long)]
    pub force: bool,
    /// No progress bar and no notes; the summary line only.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let options = AnalyzeOptions {
        nodes: args.nodes.clone(),
        resample: (args.resample > 0).then_some(args.resample),
        crop: args.crop.clone(),
        horizontal: args.horizontal,
        level: args.level,
        seed: args.seed,
        page: args.page,
        pixel_size_m: args.pixel_size,
        max_pixels: args.max_pixels,
        hurst_as: args.hurst_as.clone(),
        threshold: args.threshold,
        invert: args.invert,
        figures: args.figures,
        figure_lattice: args.figure_lattice,
        edges: args.edges,
    };
    if let Err(m) = options.validate() {
        eprintln!("semvis analyze: {m}");
        return Ok(ExitCode::from(1));
    }
    let batch = BatchOptions {
        jobs: args.jobs,
        recursive: args.recursive,
        force: args.force,
    };
    let show_bar = !args.quiet && std::io::stderr().is_terminal();
    let bar: Mutex<Option<indicatif::ProgressBar>> = Mutex::new(None);
    let progress = |p: Progress| {
        let mut guard = bar.lock().expect("progress lock");
        match p {
            Progress::Started { total } if show_bar => {
                let b = indicatif::ProgressBar::new(total as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{elapsed_precise} [{bar:40}] {pos}/{len} {msg}",
                    )
                    .expect("template")
                    .progress_chars("=> "),
                );
                *guard = Some(b);
            }
            Progress::Finished { name, outcome } => {
                if let Some(b) = guard.as_ref() {
                    b.inc(1);
                    b.set_message(name.clone());
                    if let Outcome::Failed(e) = &outcome {
                        b.println(format!("failed: {name}: {e}"));
                    }
                } else if !args.quiet {
                    if let Outcome::Failed(e) = &outcome {
                        eprintln!("failed: {name}: {e}");
                    }
                }
            }
            _ => {}
        }
    };
    let summary = match analyze_batch(&args.inputs, &args.out, &options, &batch, &progress) {
        Ok(s) => s,
        Err(
            e @ (BatchError::Options(_) | BatchError::Input { .. } | BatchError::NameClash { .. }),
        ) => {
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
    if !args.quiet {
        for n in &summary.notes {
            eprintln!("note: {n}");
        }
    }
    eprintln!(
        "semvis analyze: {} micrographs: {} analysed, {} up to date, {} failed; {} other files skipped; {:.1} s. Results: {}, {}",
        summary.images,
        summary.done,
        summary.up_to_date,
        summary.failed,
        summary.not_images,
        summary.elapsed_s,
        summary.features_csv.display(),
        summary.errors_csv.display()
    );
    Ok(if summary.failed > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}
