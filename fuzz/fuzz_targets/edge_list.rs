#![no_main]
//! Fuzz target `edge_list`: see [`semvis_fuzz::edge_list`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| semvis_fuzz::edge_list(data));
