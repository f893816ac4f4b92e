#![no_main]
//! Fuzz target `npy`: see [`semvis_fuzz::npy`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| semvis_fuzz::npy(data));
