//! `cargo +nightly fuzz run json_sample`: see `harness::json_sample`.

#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::json_sample(data));
