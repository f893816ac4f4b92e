//! `semvis-models`: the same command line as `semvis`, linked with the models crate and libtorch.
//! `semvis train|predict|reproduce|validate` run here; it accepts every other command too.

use anyhow::Result;
use std::process::ExitCode;

mod app;
mod cmd;
mod log;

fn main() -> ExitCode {
    app::main(run_models)
}

fn run_models(command: app::ModelsCommand) -> Result<ExitCode> {
    match command {
        app::ModelsCommand::Train(args) => cmd::train::run(args),
        app::ModelsCommand::Predict(args) => cmd::predict::run(args),
        app::ModelsCommand::Reproduce(args) => cmd::reproduce::run(args),
        app::ModelsCommand::Validate(args) => cmd::validate::run(args),
    }
}
