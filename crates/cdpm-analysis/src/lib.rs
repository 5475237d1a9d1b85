//! # cdpm-analysis
//!
//! The std side of cdpm: robot description files, robots of run-time size
//! ([`dynamic::DynRobot`]), batch estimation, and the analyses that need a heap:
//! error regions (eqs. 21–23), statics and tension distribution, the elastic catenary,
//! self-calibration of sensor offsets and geometry from a log.
//! The allocation-free estimator itself is `cdpm-core`.

pub mod calibration;
pub mod catenary;
pub mod dynamic;
pub mod pose_array;
pub mod regions;
pub mod robot_file;
mod samples;
pub mod simulation;
pub mod statics;
pub mod time_offset;

pub mod tracking;
pub mod workspace;

pub use dynamic::FilterStream;
pub use dynamic::{
    AnyError, BatchInput, BatchOutput, Corrected, DynRobot, Geometry, PlatformReadings, Rows,
    ShapeError,
};
pub use robot_file::{RobotDescription, RobotFileError};
pub use samples::Readings;
pub use tracking::{FilterInput, FilterOutput};
