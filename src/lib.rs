//! # cdpm
//!
//! The facade of the cdpm workspace: the allocation-free core ([`cdpm_core`], re-exported
//! at the root) and the std analysis crate ([`analysis`]). The top-level `tests/`,
//! `benches/` and `examples/` of the repository belong to this package.

pub use cdpm_analysis as analysis;
pub use cdpm_core::*;

/// The README's Rust examples, compiled and run by `cargo test --doc`.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
