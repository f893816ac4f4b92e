#![no_main]
//! Fuzz target `vendor_text`: see [`semvis_fuzz::vendor_text`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| semvis_fuzz::vendor_text(data));
