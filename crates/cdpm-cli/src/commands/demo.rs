//! `cdpm demo`: the paper's experiment, simulated — simulate the planar robot, fuse, print
//! the Table-I/II comparison beside the paper's numbers, and write the logs and a figure.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::commands::fuse::{self, FuseArgs};
use crate::commands::simulate::{self, SimulateArgs};
use crate::error::{CliError, print_stdout};
use crate::mcap_io::{McapEvent, McapFile};
use crate::robot;
use crate::ros2::{self, PoseStamped, PoseWithCovarianceStamped};
use crate::svg;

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
    let figure = write("trajectory.svg", &figure(&fused)?)?;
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

/// x and y over time: truth and the estimators, raw (top) and with the initial offset
/// removed (bottom), from a fused log.
pub fn figure(fused: &Path) -> Result<String, CliError> {
    let file = McapFile::open(fused).map_err(|source| CliError::Input {
        path: fused.to_path_buf(),
        source: Box::new(source),
    })?;
    let mut truth: Vec<(f64, [f64; 2])> = Vec::new();
    let mut est: Vec<Vec<(f64, [f64; 2])>> = vec![Vec::new(); 3];
    let mut t0 = None;
    let mut rel = |ns: u64| {
        let z = *t0.get_or_insert(ns);
        (ns.saturating_sub(z)) as f64 * 1e-9
    };
    for ev in file.walk() {
        let Ok(McapEvent::Message(m)) = ev else {
            continue;
        };
        let topic = m.channel.topic.as_str();
        if topic == "/ground_truth" {
            if let Ok(p) = ros2::decode::<PoseStamped>(&m.data) {
                truth.push((rel(m.log_time), [p.pose.position.x, p.pose.position.y]));
            }
        } else if let Some(k) = ["/cdpm/lengths", "/cdpm/angles", "/cdpm/fusion"]
            .iter()
            .position(|t| *t == topic)
            && let Ok(p) = ros2::decode::<PoseWithCovarianceStamped>(&m.data)
        {
            let q = p.pose.pose.position;
            est[k].push((rel(m.log_time), [q.x, q.y]));
        }
    }
    let labels = ["lengths only", "angles only", "fusion"];
    let colours = ["#1f77b4", "#2ca02c", "#d62728"];
    let first_truth = truth.first().map(|t| t.1);
    let mut panels = Vec::new();
    for (aligned, axis) in [(false, 0), (false, 1), (true, 0), (true, 1)] {
        let name = ["x", "y"][axis];
        let mut series = vec![svg::Series {
            label: "ground truth",
            colour: "black",
            dashed: true,
            points: truth.iter().map(|(t, p)| (*t, p[axis])).collect(),
        }];
        for k in 0..3 {
            let off = match (aligned, est[k].first(), first_truth) {
                (true, Some(e), Some(g)) => e.1[axis] - g[axis],
                _ => 0.0,
            };
            series.push(svg::Series {
                label: labels[k],
                colour: colours[k],
                dashed: false,
                points: est[k].iter().map(|(t, p)| (*t, p[axis] - off)).collect(),
            });
        }
        panels.push((
            if aligned {
                format!("{name}, initial offset removed (Fig. 8)")
            } else {
                format!("{name}, raw (Fig. 7)")
            },
            format!("{name} [m]"),
            series,
        ));
    }
    let panels: Vec<svg::Panel> = panels
        .iter()
        .map(|(title, y, series)| svg::Panel {
            title,
            y_label: y,
            series: series
                .iter()
                .map(|s| svg::Series {
                    label: s.label,
                    colour: s.colour,
                    dashed: s.dashed,
                    points: s.points.clone(),
                })
                .collect(),
        })
        .collect();
    Ok(svg::plot(
        "cdpm demo: pose of the end-effector, ground truth and the three estimators",
        "time [s]",
        &panels,
    ))
}
