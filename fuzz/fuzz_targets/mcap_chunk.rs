//! `cargo +nightly fuzz run mcap_chunk`: see `harness::mcap_chunk`.

#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::mcap_chunk(data));
