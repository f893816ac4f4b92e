#![no_main]
//! Fuzz target `csv_table`: see [`semvis_fuzz::csv_table`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| semvis_fuzz::csv_table(data));
