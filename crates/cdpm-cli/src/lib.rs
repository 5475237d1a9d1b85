//! The `cdpm` command's library: MCAP input and output, ROS 2 and Foxglove messages, and the
//! subcommands. `src/main.rs` only calls [`main`].

// Public: what the integration tests, the example and the binary use.
pub mod channels;
mod cli;
pub mod commands;
mod copy_through;
pub mod error;
mod fast_encode;
mod fault;
mod figures;
mod format;
pub mod foxglove;
#[doc(hidden)]
pub mod fuzzing;
mod input;
mod joint_names;
mod log_input;
pub mod mcap_io;
mod metrics;
mod outputs;
mod pipeline;
mod report;
pub mod robot;
pub mod ros2;
mod svg;
mod temp_output;
mod verdict;

use std::process::ExitCode;

use clap::Parser;

/// Parses the arguments, runs the command, and turns its outcome into the exit code
/// (listed in `cdpm --help` and the CLI README).
pub fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    temp_output::install_signal_cleanup();
    match cli.command.run() {
        Ok(()) => ExitCode::from(error::EXIT_OK),
        Err(e) => {
            eprintln!("cdpm: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
