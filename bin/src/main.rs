//! The `semvis` command-line program: argument parsing, progress and output files. The science is in
//! the library crates; every command is a thin call into them.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cmd;

/// SEM micrographs to 3D visibility networks, fractal measures and carbide-content predictions.
#[derive(Parser)]
#[command(name = "semvis", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise the numeric columns of a CSV table (count, mean, standard deviation, min, median, max).
    Summary(cmd::summary::Args),
    // New commands: one variant here, one arm in `main`, one module in cmd/.
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Summary(args) => cmd::summary::run(args),
        // New command arms above this line.
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("semvis: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
