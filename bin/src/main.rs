//! `semvis`: the command-line program. It does not link libtorch, so it starts in milliseconds;
//! `train`, `predict` and `reproduce` run in `semvis-models` (see `app`).

use anyhow::{Context, Result};
use std::process::ExitCode;

mod app;
mod cmd;
mod log;

fn main() -> ExitCode {
    app::main(hand_over_to_models_binary)
}

/// Runs the same command line in `semvis-models`, which sits beside this executable. The arguments
/// were already checked by the parse; they are passed on unchanged (as OS strings).
fn hand_over_to_models_binary(_: app::ModelsCommand) -> Result<ExitCode> {
    let me = std::env::current_exe().context("cannot locate the semvis executable")?;
    let models = me.with_file_name(format!("semvis-models{}", std::env::consts::EXE_SUFFIX));
    if !models.is_file() {
        anyhow::bail!(
            "this command fits or loads models and runs in {}, which is missing (build or install \
             both executables: `cargo build --release` or `cargo install --path .`)",
            models.display()
        );
    }
    let mut command = std::process::Command::new(&models);
    command.args(std::env::args_os().skip(1));
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // exec replaces this process: exit status, signals and standard streams stay the user's.
        let err = command.arg0("semvis").exec();
        Err(err).with_context(|| format!("cannot run {}", models.display()))
    }
    #[cfg(not(unix))]
    {
        let status = command
            .status()
            .with_context(|| format!("cannot run {}", models.display()))?;
        Ok(match status.code() {
            Some(code) => ExitCode::from(code.clamp(0, 255) as u8),
            None => ExitCode::FAILURE,
        })
    }
}
