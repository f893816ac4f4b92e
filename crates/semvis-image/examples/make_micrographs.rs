//! Writes the synthetic micrographs of `semvis_image::micrograph::shipped()` into a folder
//! (default `data/micrographs` of the workspace):
//! `cargo run -p semvis-image --release --example make_micrographs [DIR]`.

use semvis_image::micrograph::{encode_micrograph, shipped};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/micrographs")
        });
    std::fs::create_dir_all(&dir)?;
    for (name, spec, format) in shipped() {
        let (bytes, grey) = encode_micrograph(&spec, format)?;
        let path = dir.join(name);
        std::fs::write(&path, &bytes)?;
        println!(
            "{}: {}x{} ({} databar rows), H = {}, seed {}, {} bytes",
            path.display(),
            grey.ncols(),
            grey.nrows(),
            spec.databar_rows,
            spec.hurst,
            spec.seed,
            bytes.len()
        );
    }
    Ok(())
}
