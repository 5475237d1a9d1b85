//! The command line: one [`Command`] variant per subcommand, each handled by a file in
//! [`crate::commands`]. To add a command, add its file there and a variant here.

use clap::{Parser, Subcommand};

use crate::commands;
use crate::error::CliError;

/// Exit codes shared by every command (listed in `--help`).
pub const EXIT_CODES_HELP: &str = "\
Exit codes:
  0  success
  1  input unreadable or corrupt, nothing usable in it, nothing solved, or output not written
     (a failed run writes nothing at its output paths; a cut input's readable part is the one
     exception, see `cdpm fuse --help`)
  2  usage error (bad arguments, invalid robot file, an output that is an input or cannot be
     written), found before any work

Outputs are written to a hidden `.<name>.cdpm-XXXXXX.partial` next to them and renamed when
complete; SIGINT, SIGTERM and SIGHUP remove it, and after a SIGKILL the next run to the same
output removes it.";

/// Pose estimation for cable-driven parallel robots, on MCAP logs (ROS 2 bags, Foxglove
/// recordings).
#[derive(Debug, Parser)]
#[command(name = "cdpm", version, after_help = EXIT_CODES_HELP)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Show what an MCAP file holds, and which of its channels cdpm can use.
    #[command(after_help = commands::info::AFTER_HELP)]
    Info(commands::info::InfoArgs),
    /// Estimate poses over a log (lengths only, angles only, fusion) and write them as a new
    /// MCAP file next to the input's messages.
    #[command(after_help = commands::fuse::AFTER_HELP)]
    Fuse(commands::fuse::FuseArgs),
    /// Write a realistic synthetic log (noisy, offset, quantised cable lengths and angles with
    /// dropouts, and ground truth): the way to try cdpm without a robot.
    #[command(after_help = commands::simulate::AFTER_HELP)]
    Simulate(commands::simulate::SimulateArgs),
    /// Simulate the paper's planar robot, fuse it, print the Table-I/II comparison and write
    /// the logs and a figure into a folder (default ./cdpm-demo).
    #[command(after_help = commands::demo::AFTER_HELP)]
    Demo(commands::demo::DemoArgs),
    /// Error regions of eq. (21) over a grid of poses (lengths only, angles only, fusion):
    /// box sizes, areas and the fusion gain, and SVG figures like the paper's Figs. 5 and 6.
    #[command(after_help = commands::regions::AFTER_HELP)]
    Regions(commands::regions::RegionsArgs),
    /// Regenerate every figure and table of the paper (Figs. 5-8, Tables I-II, the cable-model
    /// check) into a folder, with a README.md and results.json.
    #[command(after_help = commands::reproduce::AFTER_HELP)]
    Reproduce(commands::reproduce::ReproduceArgs),
    /// Estimate the sensor offsets (and optionally anchors, anchor frames, a length scale)
    /// from a log, and write the calibrated robot file.
    #[command(after_help = commands::calibrate::AFTER_HELP)]
    Calibrate(commands::calibrate::CalibrateArgs),
    /// Estimate poses of measurements as they come (JSON lines on stdin or UDP) and serve
    /// them, with the robot's 3-D scene, over the Foxglove WebSocket protocol; optionally
    /// record them to MCAP.
    #[command(after_help = commands::live::AFTER_HELP)]
    Live(commands::live::LiveArgs),
}

impl Command {
    /// Runs the subcommand. Results go to stdout, diagnostics to stderr.
    pub fn run(self) -> Result<(), CliError> {
        match self {
            Command::Info(args) => commands::info::run(&args),
            Command::Fuse(args) => Ok(commands::fuse::run(&args)?),
            Command::Simulate(args) => Ok(commands::simulate::run(&args)?),
            Command::Demo(args) => commands::demo::run(&args),
            Command::Regions(args) => commands::regions::run(&args),
            Command::Reproduce(args) => commands::reproduce::run(&args),
            Command::Calibrate(args) => commands::calibrate::run(&args),
            Command::Live(args) => commands::live::run(&args),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_consistent() {
        Cli::command().debug_assert();
    }
}
