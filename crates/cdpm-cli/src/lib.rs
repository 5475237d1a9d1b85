//! The `cdpm` command: the subcommands over the log library `cdpm_log` (MCAP and CSV logs in
//! and out, the `fuse` pipeline), and their figures. `src/main.rs` only calls [`main`]; [`run`] runs a command line in-process.

// Public: what the integration tests, the examples and the binary use.
mod cli;
pub mod commands;
pub mod error;
mod figures;
mod png;
mod svg;

// The log library's public modules under the paths this crate had before the library was
// split out (`cdpm_cli::mcap_io`, …).
#[doc(hidden)]
pub use cdpm_log::fuzzing;
pub use cdpm_log::{channels, estimator, foxglove, log_samples, mcap_io, robot, ros2};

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
    SIGNALS.call_once(cdpm_log::temp_output::install_signal_cleanup);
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
