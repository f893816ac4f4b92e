#![no_main]
//! Fuzz target `micrograph`: see [`semvis_fuzz::micrograph`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| semvis_fuzz::micrograph(data));
