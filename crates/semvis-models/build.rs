//! Doctests are linked in a temporary folder, where the rpaths relative to each binary (set in
//! `.cargo/config.toml`) do not reach the project's libtorch; this crate's own test and doctest
//! binaries get its absolute path as well. Other packages' binaries are not affected.
fn main() {
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    if let Ok(dir) = std::env::var("LIBTORCH") {
        let lib = std::path::Path::new(&dir).join("lib");
        if let Ok(lib) = lib.canonicalize() {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
        }
    }
}
