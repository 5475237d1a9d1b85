//! `cargo +nightly fuzz run csv_log`: see `harness::csv_log`.

#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::csv_log(data));
