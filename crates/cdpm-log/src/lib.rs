//! Robot logs for cdpm: MCAP files (ROS 2 bags, Foxglove recordings) and CSV lab exports read
//! and written, and the estimation pipeline over them.
//!
//! - Reading: [`mcap_io`] (a damage-tolerant MCAP reader and a chunked writer that knows no
//!   message type), [`ros2`] (ROS 2 messages as CDR) and [`foxglove`] (Foxglove's protobuf
//!   messages), [`channels`] (their schemas on an MCAP writer); [`log_samples`] reads a log's
//!   cable samples (lengths, angles, IMU attitude, ground truth) as arrays, for calibration and
//!   analysis.
//! - Estimating: [`fuse`] runs the estimators over a log (the solvers of `cdpm-core`, the
//!   tracking filter and smoother of `cdpm-analysis`) and writes their poses, covariances,
//!   diagnostics and a 3-D scene next to the input's messages, completely or not at all;
//!   [`simulate`] writes simulated logs; [`robot`] loads robot files and the built-in robots.
//! - Errors: [`error::LogError`], typed, with the messages the `cdpm` command prints.
//!
//! The `cdpm` command (crate `cdpm-cli`) and the Python module (`cdpm-py`) are front ends over
//! this crate; the argument structs (`fuse::FuseArgs`, …) are the command's flags, with their
//! command-line defaults (`FuseArgs::new` takes the required ones). The modules hidden from
//! these docs (the pipeline's stages, output paths and temporaries, `cdpm live`'s recording)
//! serve the `cdpm` command and may change without notice.
//!
//! ```no_run
//! use std::path::Path;
//!
//! use cdpm_log::fuse::{self, FuseArgs};
//! use cdpm_log::log_samples::{LogQuery, read_samples};
//! use cdpm_log::robot;
//!
//! # fn main() -> Result<(), cdpm_log::error::LogError> {
//! let robot_file = Path::new("builtin:cogiro");
//! // The log's samples as arrays, as `cdpm fuse` pairs them (NaN: not measured).
//! let query = LogQuery::default();
//! let samples = read_samples(Path::new("run.mcap"), &robot::description(robot_file)?, &query)?;
//! println!("{} samples of {} cables", samples.samples(), samples.cables);
//!
//! // The estimators over the log, their poses written next to its messages.
//! let args = FuseArgs::new("run.mcap".into(), robot_file.into(), "fused.mcap".into());
//! let report = fuse::fuse(&args, &robot::load(robot_file)?)?;
//! eprint!("{}", fuse::warnings(&report));
//! fuse::finish_status(&report)?; // a damaged input is an error, though its part was written
//! # Ok(())
//! # }
//! ```

pub mod batch;
pub mod calibrate_input;
pub mod channels;
mod copy_through;
pub mod csv_log;
mod csv_out;
pub mod error;
pub mod estimator;
mod fast_encode;
mod fault;
#[doc(hidden)]
pub mod format;
pub mod foxglove;
pub mod fuse;
mod fuse_read;
pub mod fuse_summary;
#[doc(hidden)]
pub mod fuzzing;
mod imu_input;
pub mod input;
pub mod joint_names;
#[doc(hidden)]
pub mod latency;
pub mod live_input;
#[doc(hidden)]
pub mod live_sink;
pub mod log_input;
pub mod log_samples;
pub mod mcap_io;
pub mod metrics;
mod orientation;
mod outliers;
#[doc(hidden)]
pub mod output_channels;
#[doc(hidden)]
pub mod outputs;
#[doc(hidden)]
pub mod pipeline;
mod report;
pub mod robot;
pub mod ros2;
mod scene;
pub mod simulate;
#[doc(hidden)]
pub mod temp_output;
#[doc(hidden)]
pub mod tracking_stage;
mod verdict;

/// A command's arguments from `argv` (its required ones) with every other flag at its
/// command-line default, read from the clap definition itself: for the argument structs'
/// `new` and for tests, which run commands on their own files and override what they need.
#[doc(hidden)]
pub fn args_with_defaults<A: clap::Args + clap::FromArgMatches>(
    name: &'static str,
    argv: &[std::ffi::OsString],
) -> A {
    let matches = A::augment_args(clap::Command::new(name))
        .no_binary_name(true)
        .try_get_matches_from(argv)
        .unwrap_or_else(|e| panic!("`cdpm {name}` with its required arguments: {e}"));
    A::from_arg_matches(&matches).expect("clap's own defaults are valid")
}

/// The arguments of `cdpm NAME INPUT --robot ROBOT --output OUTPUT` with every other flag at
/// its command-line default ([`args_with_defaults`]).
pub(crate) fn io_args_with_defaults<A: clap::Args + clap::FromArgMatches>(
    name: &'static str,
    input: std::path::PathBuf,
    robot: std::path::PathBuf,
    output: std::path::PathBuf,
) -> A {
    let argv: [std::ffi::OsString; 5] = [
        input.into_os_string(),
        "--robot".into(),
        robot.into_os_string(),
        "--output".into(),
        output.into_os_string(),
    ];
    args_with_defaults(name, &argv)
}
