//! Records the git commit of the build (`SEMVIS_GIT_COMMIT`, `unknown` outside a git checkout),
//! so that result files name the build that wrote them and a batch reuses only its own build's.

use std::path::PathBuf;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (out.status.success() && !text.is_empty()).then_some(text)
}

fn main() {
    println!("cargo:rerun-if-env-changed=SEMVIS_GIT_COMMIT");
    // A packager building from a tarball may name the commit itself.
    let commit = std::env::var("SEMVIS_GIT_COMMIT")
        .ok()
        .filter(|c| !c.is_empty())
        .or_else(|| git(&["rev-parse", "HEAD"]))
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=SEMVIS_GIT_COMMIT={commit}");
    // Rerun when HEAD moves: HEAD itself, the branch it names, the packed refs (only files that
    // exist, or cargo would rerun this script on every build).
    if let Some(dir) = git(&["rev-parse", "--git-dir"]).map(PathBuf::from) {
        let mut watched = vec![dir.join("HEAD"), dir.join("packed-refs")];
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watched.push(dir.join(branch));
        }
        for p in watched.into_iter().filter(|p| p.exists()) {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
}
