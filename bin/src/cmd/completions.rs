//! `semvis completions SHELL` and `semvis man`: the command line described for shells and for
//! `man`, from clap's own description of it (clap_complete, clap_mangen), so they never drift
//! from the flags. `make install` puts both under a prefix.

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The shell: bash, zsh, fish, powershell or elvish.
    pub shell: clap_complete::Shell,
}

#[derive(clap::Args)]
pub struct ManArgs {
    /// Write `semvis.1` and `semvis-<command>.1` for every command into this folder (created if
    /// missing); without it, `semvis.1` goes to standard output.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let mut cmd = crate::app::command();
    clap_complete::generate(args.shell, &mut cmd, "semvis", &mut std::io::stdout());
    Ok(ExitCode::SUCCESS)
}

/// The roff of `cmd`'s manual page.
fn page(cmd: clap::Command) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    clap_mangen::Man::new(cmd).render(&mut out)?;
    Ok(out)
}

pub fn man(args: ManArgs) -> Result<ExitCode> {
    let top = crate::app::command();
    let Some(dir) = args.out else {
        use std::io::Write;
        std::io::stdout().write_all(&page(top)?)?;
        return Ok(ExitCode::SUCCESS);
    };
    std::fs::create_dir_all(&dir).with_context(|| dir.display().to_string())?;
    let mut written = vec![("semvis.1".to_string(), page(top.clone())?)];
    for sub in top.get_subcommands() {
        // clap takes names as &'static str (no `string` feature): one small leak per page of
        // a process that ends right after.
        let name: &'static str = Box::leak(format!("semvis-{}", sub.get_name()).into_boxed_str());
        let sub = sub.clone().name(name).version(semvis::BUILD_ID);
        written.push((format!("{name}.1"), page(sub)?));
    }
    for (file, roff) in written {
        let path = dir.join(&file);
        semvis::output::write_atomic(&path, &roff).with_context(|| path.display().to_string())?;
        println!("{}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
