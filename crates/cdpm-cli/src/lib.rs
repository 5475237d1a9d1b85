//! The `cdpm` command's library: MCAP input and output, ROS 2 and Foxglove messages, and the
//! subcommands. `src/main.rs` only calls [`main`].

pub mod cli;
pub mod commands;
pub mod copy_through;
pub mod error;
pub mod fast_encode;
pub mod format;
pub mod foxglove;
pub mod input;
pub mod joint_names;
pub mod log_input;
pub mod mcap_io;
pub mod metrics;
pub mod outputs;
pub mod pipeline;
pub mod robot;
pub mod ros2;
pub mod svg;
pub mod verdict;

use std::process::ExitCode;

use clap::Parser;

/// Parses the arguments, runs the command, and turns its outcome into the exit code
/// (see [`cli::EXIT_CODES_HELP`]).
pub fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    outputs::install_signal_cleanup();
    match cli.command.run() {
        Ok(()) => ExitCode::from(error::EXIT_OK),
        Err(e) => {
            eprintln!("cdpm: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
