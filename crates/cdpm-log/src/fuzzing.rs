//! The private parsers that the fuzz targets in `fuzz/` (and their stable replay,
//! `tests/fuzz_replay.rs`) drive directly: not an API, hidden from the docs.

pub use crate::csv_log::csv_bytes_as_mcap;
pub use crate::input::{JSON_SAMPLE_SCHEMA_NAME, JointMap, read_joint_state};
pub use crate::joint_names::JointPatterns;
pub use crate::log_input::LogInput;
