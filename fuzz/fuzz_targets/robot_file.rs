//! `cargo +nightly fuzz run robot_file`: see `harness::robot_file`.

#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::robot_file(data));
