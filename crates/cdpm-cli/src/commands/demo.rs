//! `cdpm demo`: the paper's experiment, simulated — simulate the planar robot, fuse, print
//! the Table-I/II comparison beside the paper's numbers, self-calibrate the sensor offsets
//! from the same log, fuse again, and write the logs and a figure.

use std::path::{Path, PathBuf};

use clap::Args;

use cdpm_analysis::calibration::CalibrationReport;

use crate::commands::calibrate::{self, CalibrateArgs};
use crate::commands::fuse::{self, FuseArgs, FuseReport};
use crate::commands::simulate::{self, SensorOffsets, SimulateArgs};
use crate::error::{CliError, LogError, print_stdout};
use cdpm_log::outputs::write_atomic;
use cdpm_log::robot;

/// Help text after the options.
pub const AFTER_HELP: &str = "\
Writes DIR/sim.mcap (the simulated log: JointState lengths and angles with the paper's error \
sources, ground truth), DIR/fused.mcap (the log plus the three estimators' poses), \
DIR/report.json (the error tables and counts), DIR/trajectory.svg (x and y over time: truth and \
the three estimators, raw and aligned, like the paper's Figs. 7 and 8, and their errors; \
every figure also as PNG), DIR/robot.toml, \
DIR/calibrated.toml (the sensor offsets self-calibrated from the log, as `cdpm calibrate` \
finds them), DIR/fused-calibrated.mcap, DIR/report-calibrated.json and \
DIR/trajectory-calibrated.svg (the log fused again with the calibrated robot).

Exit codes:
  0  success
  1  a file could not be written, or the fusion or the calibration solved nothing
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
    std::fs::create_dir_all(&args.out).map_err(|source| LogError::WriteFile {
        path: args.out.clone(),
        source,
    })?;
    let path = |name: &str| args.out.join(name);
    let robot_path = path("robot.toml");
    write_atomic(&robot_path, robot::PAPER_PLANAR_TOML.as_bytes())?;
    let robot = robot::load(&robot_path)?;
    let sim = path("sim.mcap");
    let sargs = SimulateArgs {
        seed: args.seed,
        samples: args.samples,
        ..SimulateArgs::new(robot_path.clone(), sim.clone())
    };
    let s = simulate::simulate(&sargs, &robot)?;

    // 1. The nominal robot: the sensors' offsets are unknown.
    let (fused, report_path) = (path("fused.mcap"), path("report.json"));
    let report = fuse_once(&sim, &robot_path, &fused, &report_path)?;
    let figure = path("trajectory.svg");
    let title = "cdpm demo: pose of the end-effector, ground truth and the three estimators";
    crate::png::write_figure(&figure, &crate::figures::trajectory_svg(&fused, title)?)?;

    // 2. Self-calibration from the same log (readings only, no ground truth).
    let calibrated = path("calibrated.toml");
    let cargs = CalibrateArgs::new(sim.clone(), robot_path, calibrated.clone());
    let (_, cal) = calibrate::calibrate(&cargs, &robot)?;
    write_atomic(&calibrated, cal.robot.to_toml_string().as_bytes())?;

    // 3. The same log fused again with the calibrated robot.
    let (fused_cal, report_cal) = (
        path("fused-calibrated.mcap"),
        path("report-calibrated.json"),
    );
    let after = fuse_once(&sim, &calibrated, &fused_cal, &report_cal)?;
    let figure_cal = path("trajectory-calibrated.svg");
    let title = "cdpm demo, after self-calibration: ground truth and the three estimators";
    crate::png::write_figure(
        &figure_cal,
        &crate::figures::trajectory_svg(&fused_cal, title)?,
    )?;

    let mut text = format!(
        "cdpm demo: the paper's planar robot (anchors 1 m apart), simulated with its error \
         sources\n  (lengths ~1 cm: encoder initialisation + backlash; angles ~2°: initialisation; \
         quantisation, noise, dropouts;\n  ground truth ~1 mm), {} samples at 100 Hz, seed {}, \
         fused by lengths only, angles only and fusion.\n\n1. Fused with the nominal robot \
         (the sensors' offsets unknown):\n",
        s.samples, args.seed
    );
    text.push_str(&fuse::error_table(&report, true));
    text.push_str(BEFORE_CALIBRATION);
    text.push_str(&offsets_table(&cal.report, &s.offsets));
    text.push_str("\n3. Fused again with the calibrated robot:\n");
    text.push_str(&fuse::error_table(&after, false));
    text.push_str(&format!(
        "\nwrote, in {}:\n  sim.mcap  simulated log\n  fused.mcap  log + estimates \
         (open in Foxglove: the 3-D scene /cdpm/scene, the poses \
         /cdpm/<estimator>/foxglove)\n  report.json  error tables and \
         counts\n  {}  x and y over time (like the paper's Figs. 7-8; also as PNG)\n  robot.toml  the \
         robot description\n  calibrated.toml  the self-calibrated robot description\n  \
         fused-calibrated.mcap, report-calibrated.json, trajectory-calibrated.svg  the log \
         fused with it\n",
        show(&args.out),
        file_name(&figure),
    ));
    print_stdout(&text)
}

/// Why the first table's fused column can look worse than lengths only, and what step 2
/// does. Checked on the default seed: the fused error's largest departures from its mean are
/// the samples with one reading missing.
const BEFORE_CALIBRATION: &str = "  (paper columns: the paper's experiment, Tables I and II; a \
simulation does not reproduce them exactly)
  Every sensor still carries its constant offset, and lengths and angles are biased in \
different directions: the fused pose is a compromise between them whose error changes with \
the pose, and jumps at the samples where one reading dropped out (the compromise of the \
other three differs). Removing the first sample's error (\"aligned\", Table II) cannot \
remove that, so the fused aligned max can exceed lengths only's. Calibration removes the \
cause.

2. Self-calibrated from the same log (readings only, no ground truth):
";

/// The calibrated offsets beside the ones the simulation drew.
fn offsets_table(r: &CalibrationReport, truth: &SensorOffsets) -> String {
    let value = |name: &str| -> Option<f64> {
        let (cable, kind) = name.strip_prefix("cable[")?.split_once("].")?;
        let i: usize = cable.parse().ok()?;
        let v = match kind {
            "length_offset" => &truth.length,
            "theta_offset" => &truth.theta,
            "phi_offset" => &truth.phi,
            _ => return None,
        };
        v.get(i).copied()
    };
    let rows: Vec<Vec<String>> = r
        .parameters
        .iter()
        .map(|p| {
            let unit = |v: f64| {
                if p.name.ends_with("length_offset") {
                    format!("{:.2} mm", 1e3 * v)
                } else {
                    format!("{:.3}°", v.to_degrees())
                }
            };
            vec![
                p.name.clone(),
                value(&p.name).map_or_else(|| "-".into(), unit),
                unit(p.estimate),
                calibrate::std_cell(p, unit),
            ]
        })
        .collect();
    let mut s = cdpm_log::format::table(
        "  ",
        &["parameter", "simulated", "calibrated", "std"],
        &rows,
    );
    s.push_str(&format!(
        "  ({} iterations on {} samples; cost {:.1} → {:.1}. The simulated backlash, ±2 mm with \
         the direction of motion, is no constant offset: the calibration absorbs part of it, \
         and its std assumes independent reading errors, hence the differences beyond the \
         std.)\n",
        r.iterations, r.samples_used, r.initial_cost, r.final_cost
    ));
    s
}

/// Fuses `sim` with `robot` into `out`, writes the report and refuses a run that solved
/// nothing.
fn fuse_once(sim: &Path, robot: &Path, out: &Path, report: &Path) -> Result<FuseReport, CliError> {
    let fargs = FuseArgs {
        report: Some(report.to_path_buf()),
        ..FuseArgs::new(sim.to_path_buf(), robot.to_path_buf(), out.to_path_buf())
    };
    let loaded = robot::load(robot)?;
    let r = fuse::fuse(&fargs, &loaded)?;
    fuse::write_report(report, &r)?;
    fuse::finish_status(&r)?;
    Ok(r)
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
