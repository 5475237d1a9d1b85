//! `cdpm demo`: the paper's experiment, simulated — simulate the planar robot, fuse, print
//! the Table-I/II comparison beside the paper's numbers, and write the logs and a figure.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::commands::fuse::{self, FuseArgs};
use crate::commands::simulate::{self, SimulateArgs};
use crate::error::{CliError, print_stdout};
use crate::robot;

/// Help text after the options.
pub const AFTER_HELP: &str = "\
Writes DIR/sim.mcap (the simulated log: JointState lengths and angles with the paper's error \
sources, ground truth), DIR/fused.mcap (the log plus the three estimators' poses), \
DIR/report.json (the error tables and counts), DIR/trajectory.svg (x and y over time: truth and \
the three estimators, raw and aligned, like the paper's Figs. 7 and 8), DIR/robot.toml.

Exit codes:
  0  success
  1  a file could not be written
  2  usage error";

/// Arguments of `cdpm demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Folder for the logs, the report and the figure (created if needed).
    #[arg(long, value_name = "DIR", default_value = "cdpm-demo")]
    pub out: PathBuf,
    /// Random seed of the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Samples to simulate (at 100 Hz).
    #[arg(long, default_value_t = 6000)]
    pub samples: u64,
}

/// Runs `cdpm demo`.
pub fn run(args: &DemoArgs) -> Result<(), CliError> {
    std::fs::create_dir_all(&args.out).map_err(|source| CliError::WriteFile {
        path: args.out.clone(),
        source,
    })?;
    let write = |name: &str, text: &str| -> Result<PathBuf, CliError> {
        let p = args.out.join(name);
        std::fs::write(&p, text).map_err(|source| CliError::WriteFile {
            path: p.clone(),
            source,
        })?;
        Ok(p)
    };
    let robot_path = write("robot.toml", robot::PAPER_PLANAR_TOML)?;
    let robot = robot::load(&robot_path)?;
    let sim = args.out.join("sim.mcap");
    let fused = args.out.join("fused.mcap");
    let report_path = args.out.join("report.json");
    let sargs = SimulateArgs {
        seed: args.seed,
        samples: args.samples,
        ..SimulateArgs::new(robot_path.clone(), sim.clone())
    };
    let s = simulate::simulate(&sargs, &robot)?;
    let fargs = FuseArgs {
        report: Some(report_path.clone()),
        ..FuseArgs::new(sim.clone(), robot_path, fused.clone())
    };
    let report = fuse::fuse(&fargs, &robot)?;
    fuse::write_report(&report_path, &report)?;
    fuse::finish_status(&report)?;
    let figure = write("trajectory.svg", &crate::figures::trajectory_svg(&fused)?)?;
    let mut text = format!(
        "cdpm demo: the paper's planar robot (anchors 1 m apart), simulated with its error \
         sources\n  (lengths ~1 cm: encoder initialisation + backlash; angles ~2°: initialisation; \
         quantisation, noise, dropouts;\n  ground truth ~1 mm), {} samples at 100 Hz, seed {}, \
         fused by lengths only, angles only and fusion.\n\n",
        s.samples, args.seed
    );
    text.push_str(&fuse::error_table(&report, true));
    text.push_str(
        "  (paper columns: the paper's experiment, Tables I and II; a simulation does not \
         reproduce them exactly)\n\n",
    );
    text.push_str(&format!(
        "wrote, in {}:\n  {}  simulated log\n  {}  log + estimates (open in Foxglove: \
         /cdpm/<estimator>/foxglove)\n  {}  error tables and counts\n  {}  x and y over time \
         (like the paper's Figs. 7-8)\n  {}  the robot description\n",
        show(&args.out),
        file_name(&sim),
        file_name(&fused),
        file_name(&report_path),
        file_name(&figure),
        "robot.toml"
    ));
    print_stdout(&text)
}

fn show(p: &Path) -> String {
    std::path::absolute(p)
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string()
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
