//! The command line shared by the two executables, `semvis` and `semvis-models`: argument parsing
//! and dispatch. The science is in the library crates; every command is a thin call into them.
//!
//! Why two executables: libtorch's static initialisers cost some 0.2-0.3 s at every process start,
//! more than most commands take. `semvis` does not link it and hands the three commands that fit or
//! load models (`train`, `predict`, `reproduce`) to `semvis-models`, installed beside it, which does.

use crate::cmd;
use anyhow::Result;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

/// SEM micrographs to 3D visibility networks, fractal measures and carbide-content predictions.
#[derive(Parser)]
#[command(name = "semvis", version = semvis::BUILD_ID, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Say less on stderr: no progress and no notes (warnings, errors and a batch's summary line
    /// remain).
    #[arg(long, short, global = true)]
    quiet: bool,
    /// Say more on stderr: every image's line in a batch (even on a terminal) and the command's
    /// wall time.
    #[arg(long, short, global = true, conflicts_with = "quiet")]
    verbose: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise the numeric columns of a CSV table (count, mean, standard deviation, min, median, max).
    Summary(cmd::summary::Args),
    /// Triadic census (16 MAN types), size, density and triangles of a graph given as an edge list.
    Triads(cmd::triads::Args),
    /// The ten descriptive statistics of the article's Table 6 for a table's numeric columns.
    Stats(cmd::stats::Args),
    /// Kendall's tau-b (with p-value), Pearson's r and Spearman's rho of two columns of a table.
    Correlate(cmd::correlate::Args),
    /// The article's precision (%) of predicted columns against a measured column.
    Precision(cmd::precision::Args),
    /// Recompute the article's printed numbers from data/ and compare; non-zero exit on a mismatch.
    Reproduce(cmd::reproduce::Args),
    /// Read a micrograph (TIFF/PNG/JPEG/BMP/.npy) as a calibrated height field: size, pixel size, databar crop, heights.
    Heightfield(cmd::heightfield::Args),
    /// Hurst exponent of a series or micrograph by R/S, DFA and the variogram; the article's D3 = 3 - H.
    Hurst(cmd::hurst::Args),
    /// Box-counting dimension of a binarised micrograph (x3) and differential box counting.
    Fractal(cmd::fractal::Args),
    /// Surface texture (ISO 25178-2: Sa, Sq, ..., Sdr, Sal, Str, Std) and the power spectral density.
    Surface(cmd::surface::Args),
    /// Area fraction (ASTM E1245), point count (E562) and particles of a phase, e.g. carbides.
    Phase(cmd::phase::Args),
    /// Visibility network of a height field: exact 3D (any node set) or image visibility graphs IVG_8/IVG_4.
    Network(cmd::network::Args),
    /// Natural or horizontal visibility graph of a 1D series (.npy or one number per line).
    Vg1d(cmd::vg1d::Args),
    /// Whole pipeline over folders of micrographs: features.csv, per-image JSON, figures (exit 2: some failed).
    Analyze(cmd::analyze::Args),
    /// Freeze the list of micrographs of folders (name, size, SHA-256) for a sharded batch.
    Manifest(cmd::manifest::Args),
    /// Merge the results of a sharded analyze into features.csv and errors.csv (exit 2: incomplete).
    Merge(cmd::merge::Args),
    /// One self-contained HTML page of a batch: summary, features table, images, failures, predictions.
    Report(cmd::report::Args),
    /// Write synthetic micrographs (fBm surfaces; 8/16-bit and palette TIFF with databars, PNG).
    Synth(cmd::synth::Args),
    /// Fit MR, NN, GP and the hybrid on a table, cross-validate them and save them.
    Train(cmd::train::Args),
    /// Predict carbide content of new specimens with models saved by `train`.
    Predict(cmd::predict::Args),
    /// Image features averaged per specimen into a specimen table (for `train` on one's own specimens).
    Join(cmd::join::Args),
    /// Ground-truth study: synthetic specimens of known carbide content through analyze, join and
    /// train, scored against the truth (`make validate`, docs/validation.md).
    Validate(cmd::validate::Args),
    /// Shell completions (bash, zsh, fish, powershell, elvish) on standard output.
    Completions(cmd::completions::Args),
    /// Manual pages (roff): `semvis.1` and one per command into a folder, or `semvis.1` on stdout.
    Man(cmd::completions::ManArgs),
    // New commands: one variant here, one arm in `main`, one module in cmd/.
}

/// The whole command line as clap describes it (for completions and manual pages).
pub fn command() -> clap::Command {
    Cli::command()
}

/// A command that needs the models crate (and so libtorch).
// `semvis` reads none of the parsed arguments: it passes the raw command line on.
#[allow(dead_code)]
pub enum ModelsCommand {
    Train(cmd::train::Args),
    Predict(cmd::predict::Args),
    Reproduce(cmd::reproduce::Args),
    Validate(cmd::validate::Args),
}

/// Runs a [`ModelsCommand`]: in `semvis-models` the command itself, in `semvis` a hand-over.
pub type ModelsRunner = fn(ModelsCommand) -> Result<ExitCode>;

/// Parses the command line and runs the command; `run_models` takes the models commands.
pub fn main(run_models: ModelsRunner) -> ExitCode {
    // Rust ignores SIGPIPE, which turns a closed pipe (`semvis ... | head`) into a panic in println!;
    // a command-line filter should just stop, as other Unix tools do.
    #[cfg(unix)]
    // SAFETY: called before any thread starts; SIG_DFL is a valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Usage errors exit 1, not clap's 2: `analyze` uses 2 for "some images failed".
    // The matches are kept: `analyze` asks them which options were typed (value sources).
    let parsed = Cli::command()
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m).map(|cli| (cli, m)));
    let (cli, matches) = match parsed {
        Ok(parsed) => parsed,
        Err(err) => {
            let _ = err.print();
            return if err.use_stderr() {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    crate::log::set_verbosity(if cli.quiet {
        crate::log::Verbosity::Quiet
    } else if cli.verbose {
        crate::log::Verbosity::Verbose
    } else {
        crate::log::Verbosity::Normal
    });
    let started = std::time::Instant::now();
    let name = matches.subcommand_name().unwrap_or("semvis").to_string();
    let result = match cli.command {
        Command::Summary(args) => cmd::summary::run(args),
        Command::Triads(args) => cmd::triads::run(args),
        Command::Stats(args) => cmd::stats::run(args),
        Command::Correlate(args) => cmd::correlate::run(args),
        Command::Precision(args) => cmd::precision::run(args),
        Command::Reproduce(args) => run_models(ModelsCommand::Reproduce(args)),
        Command::Heightfield(args) => cmd::heightfield::run(args),
        Command::Hurst(args) => cmd::hurst::run(args),
        Command::Fractal(args) => cmd::fractal::run(args),
        Command::Surface(args) => cmd::surface::run(args),
        Command::Phase(args) => cmd::phase::run(
            args,
            matches
                .subcommand_matches("phase")
                .expect("the phase subcommand was parsed"),
        ),
        Command::Network(args) => cmd::network::run(args),
        Command::Vg1d(args) => cmd::vg1d::run(args),
        Command::Analyze(args) => cmd::analyze::run(
            args,
            matches
                .subcommand_matches("analyze")
                .expect("the analyze subcommand was parsed"),
        ),
        Command::Synth(args) => cmd::synth::run(args),
        Command::Manifest(args) => cmd::manifest::run(args),
        Command::Merge(args) => cmd::merge::run(args),
        Command::Report(args) => cmd::report::run(args),
        Command::Train(args) => run_models(ModelsCommand::Train(args)),
        Command::Predict(args) => run_models(ModelsCommand::Predict(args)),
        Command::Join(args) => cmd::join::run(args),
        Command::Validate(args) => run_models(ModelsCommand::Validate(args)),
        Command::Completions(args) => cmd::completions::run(args),
        Command::Man(args) => cmd::completions::man(args),
        // New command arms above this line.
    };
    if crate::log::verbosity() == crate::log::Verbosity::Verbose {
        eprintln!("semvis {name}: {:.3} s", started.elapsed().as_secs_f64());
    }
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("semvis: error: {err:#}");
            if let Some(hint) = flag_hint(&err) {
                eprintln!("semvis: hint: {hint}");
            }
            ExitCode::FAILURE
        }
    }
}

/// The flag that addresses a library error, which names values, not flags.
fn flag_hint(err: &anyhow::Error) -> Option<&'static str> {
    use semvis::fractal::input::InputError;
    use semvis::image::ImageError;
    err.chain().find_map(|cause| {
        let image = match cause.downcast_ref::<InputError>() {
            Some(InputError::Image(e)) => e,
            _ => cause.downcast_ref::<ImageError>()?,
        };
        match image {
            ImageError::TooLarge { .. } | ImageError::FileTooLarge { .. } => {
                Some("--max-pixels N raises the pixel limit")
            }
            _ => None,
        }
    })
}

#[cfg(test)]
mod tests {
    /// clap's own consistency checks (no two flags with one name or short, global flags valid
    /// in every subcommand), which release builds skip.
    #[test]
    fn the_command_line_is_consistent() {
        super::command().debug_assert();
    }
}
