//! The `cdpm` command's library: MCAP input and output, ROS 2 and Foxglove messages, and the
//! subcommands. `src/main.rs` only calls [`main`]; [`run`] runs a command line in-process.

// Public: what the integration tests, the example and the binary use.
mod batch;
pub mod channels;
mod cli;
pub mod commands;
mod copy_through;
mod csv_log;
mod csv_out;
pub mod error;
pub mod estimator;
mod fast_encode;
mod fault;
mod figures;
mod format;
pub mod foxglove;
#[doc(hidden)]
pub mod fuzzing;
mod imu_input;
mod input;
mod joint_names;
mod latency;
mod live_input;
mod live_sink;
mod log_input;
pub mod log_samples;
pub mod mcap_io;
mod metrics;
mod orientation;
mod outliers;
mod output_channels;
mod outputs;
mod pipeline;
mod png;
mod report;
pub mod robot;
pub mod ros2;
mod scene;
mod svg;
mod temp_output;
mod tracking_stage;
mod verdict;

use std::ffi::OsString;
use std::process::ExitCode;

use clap::Parser;

/// Runs the command line `args` (the program name first, as [`std::env::args_os`] gives
/// it) and returns the exit code (listed in `cdpm --help` and the CLI README). Help and
/// usage errors are printed as the binary prints them. The `cdpm` binary and the Python
/// package's `cdpm` command both run this.
///
/// The first call installs the SIGINT/SIGTERM/SIGHUP handler that removes unfinished
/// outputs and then ends the process, as the binary does: call it from a process whose
/// signals it may own.
pub fn run<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match cli::Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // `--help` and `--version` go to stdout with success; anything else is a usage error.
            let _ = e.print();
            return if e.use_stderr() {
                error::EXIT_USAGE
            } else {
                error::EXIT_OK
            };
        }
    };
    static SIGNALS: std::sync::Once = std::sync::Once::new();
    SIGNALS.call_once(temp_output::install_signal_cleanup);
    match cli.command.run() {
        Ok(()) => error::EXIT_OK,
        Err(e) => {
            eprintln!("cdpm: error: {e}");
            e.exit_code()
        }
    }
}

/// [`run`] on the process's arguments.
pub fn main() -> ExitCode {
    ExitCode::from(run(std::env::args_os()))
}
