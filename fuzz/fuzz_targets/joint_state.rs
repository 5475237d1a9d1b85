//! `cargo +nightly fuzz run joint_state`: see `harness::joint_state`.

#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::joint_state(data));
