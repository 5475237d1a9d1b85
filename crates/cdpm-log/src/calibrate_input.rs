//! What `cdpm calibrate` reads: its arguments and the samples it takes from the log
//! (shared by the self-calibration in `calibrate.rs` and the calibration against a
//! reference in `calibrate_reference.rs`).

use std::path::PathBuf;

use cdpm_analysis::DynRobot;
use clap::{Args, ValueEnum};

use crate::error::{LogError, UsageError};
use crate::log_input::InputCounts;
use crate::log_input::LogArgs;
use crate::log_samples;
use crate::robot::{self, StartArgs};

/// Robust losses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LossArg {
    Huber,
    Cauchy,
    Squared,
}

/// A time window of the log [s from its first sample].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub start: f64,
    pub end: f64,
}

impl std::str::FromStr for Window {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (a, b) = s
            .split_once("..")
            .ok_or_else(|| format!("expected START_S..END_S, got `{s}`"))?;
        let num = |v: &str, default: f64| -> Result<f64, String> {
            let v = v.trim();
            if v.is_empty() {
                return Ok(default);
            }
            v.parse::<f64>()
                .map_err(|_| format!("`{v}` is not a number of seconds"))
        };
        let start = num(a, 0.0)?;
        let end = num(b, f64::INFINITY)?;
        if start.is_nan() || end.is_nan() || start < 0.0 || end <= start {
            return Err(format!("expected 0 ≤ START < END, got `{s}`"));
        }
        Ok(Window { start, end })
    }
}

/// Arguments of `cdpm calibrate`.
#[derive(Debug, Clone, Args)]
pub struct CalibrateArgs {
    /// The log: a ROS 2 bag's .mcap, a Foxglove recording, `cdpm simulate`'s output, or a
    /// CSV log (.csv, .tsv; columns as the robot file's [log.csv] section says).
    #[arg(value_name = "INPUT.mcap|INPUT.csv")]
    pub input: PathBuf,
    #[arg(long, value_name = "ROBOT.toml", help = robot::ROBOT_HELP)]
    pub robot: PathBuf,
    /// The calibrated robot file.
    #[arg(short, long, value_name = "CALIBRATED.toml")]
    pub output: PathBuf,
    #[command(flatten)]
    pub log: LogArgs,
    /// Use only the samples in this window [s from the first sample]; either end may be left
    /// out (`10..`, `..60`).
    #[arg(long, value_name = "START_S..END_S", allow_hyphen_values = true)]
    pub window: Option<Window>,
    /// Use at most N samples, evenly spread over the (windowed) log.
    #[arg(long, value_name = "N")]
    pub max_samples: Option<usize>,
    /// Also estimate the anchor positions.
    #[arg(long)]
    pub anchors: bool,
    /// Also estimate small rotations of the anchor frames.
    #[arg(long)]
    pub frames: bool,
    /// Also estimate a common scale of the length sensors.
    #[arg(long)]
    pub scale: bool,
    /// Do not estimate the sensor offsets.
    #[arg(long)]
    pub no_offsets: bool,
    /// Robust loss against outlier readings.
    #[arg(long, value_enum, default_value_t = LossArg::Huber)]
    pub loss: LossArg,
    /// Threshold of the Huber / Cauchy loss, in robust standard deviations.
    #[arg(long, value_name = "K", default_value_t = 3.0)]
    pub loss_threshold: f64,
    /// Gauss–Newton iterations at most.
    #[arg(long, value_name = "N", default_value_t = 50)]
    pub max_iterations: usize,
    #[command(flatten)]
    pub start: StartArgs,
    /// Exit 1 when the log cannot determine what was asked (instead of holding those
    /// directions at their nominal values).
    #[arg(long)]
    pub strict: bool,
    /// Calibrate against the reference poses (geometry_msgs/msg/PoseStamped of a marker) on
    /// this topic: sensor offsets, the attitude sensor's mount (from the Imu topic of a robot
    /// with one), reference frame, marker pose and clock offset.
    #[arg(long, value_name = "TOPIC")]
    pub reference_topic: Option<String>,
    /// With --reference-topic: the share of the samples (the earliest) that is fitted; the
    /// rest is held out.
    #[arg(long, value_name = "F", default_value_t = 0.7)]
    pub fit_fraction: f64,
    /// With --reference-topic: bound on the clock offset between robot and reference (ms).
    #[arg(long, value_name = "MS", default_value_t = 200.0)]
    pub max_clock_offset_ms: f64,
}

/// The samples taken from a log for calibration.
#[derive(Debug, Clone)]
pub struct CalibrationData {
    pub counts: InputCounts,
    /// Samples in the log, in the window, and used.
    pub samples_read: usize,
    pub samples_in_window: usize,
    pub cables: usize,
    /// Times of the samples used \[ns\].
    pub times_ns: Vec<u64>,
    pub lengths: Vec<f64>,
    pub theta: Vec<f64>,
    pub phi: Vec<f64>,
    /// `samples × 3`: the attitude reading (rotation vector \[rad\]) paired with each sample,
    /// NaN without one (robots with an attitude sensor).
    pub attitude: Vec<f64>,
    /// What reading skipped (rows and cells of a CSV log).
    pub warnings: Vec<String>,
}

impl CalibrationData {
    pub fn samples(&self) -> usize {
        self.lengths.len() / self.cables.max(1)
    }
}

/// Evenly spread indices: `n` of `0..len` (all of them when `n ≥ len`).
pub fn decimate(len: usize, n: usize) -> Vec<usize> {
    if n >= len {
        return (0..len).collect();
    }
    (0..n).map(|i| i * len / n).collect()
}

/// Reads the log's samples as `fuse` does ([`log_samples::read_samples`]), then windows and
/// decimates them.
pub fn read_samples(args: &CalibrateArgs, robot: &DynRobot) -> Result<CalibrationData, LogError> {
    let m = robot.cables();
    if args.max_samples == Some(0) {
        return Err(UsageError::value("--max-samples", 0, "must be at least 1"));
    }
    let log = log_samples::read_samples(&args.input, robot.description(), &args.log.query(None))?;
    let t0 = log.times_ns.first().copied().unwrap_or(0);
    let in_window: Vec<usize> = (0..log.samples())
        .filter(|&k| {
            args.window.is_none_or(|w| {
                let s = log.times_ns[k].saturating_sub(t0) as f64 * 1e-9;
                s >= w.start && s < w.end
            })
        })
        .collect();
    let keep = decimate(in_window.len(), args.max_samples.unwrap_or(usize::MAX));
    let mut d = CalibrationData {
        counts: log.counts.clone(),
        samples_read: log.samples(),
        samples_in_window: in_window.len(),
        cables: m,
        times_ns: Vec::with_capacity(keep.len()),
        lengths: Vec::with_capacity(keep.len() * m),
        theta: Vec::with_capacity(keep.len() * m),
        phi: Vec::with_capacity(keep.len() * m),
        attitude: Vec::with_capacity(keep.len() * 3),
        warnings: log.warnings.clone(),
    };
    for &j in &keep {
        let k = in_window[j];
        d.times_ns.push(log.times_ns[k]);
        d.attitude
            .extend_from_slice(&log.attitude[3 * k..3 * (k + 1)]);
        let v = &log.values[3 * m * k..3 * m * (k + 1)];
        for i in 0..m {
            d.lengths.push(v[3 * i]);
            d.theta.push(v[3 * i + 1]);
            d.phi.push(v[3 * i + 2]);
        }
    }
    Ok(d)
}

impl CalibrateArgs {
    /// The arguments `cdpm calibrate INPUT --robot ROBOT -o OUTPUT` gets with every other flag
    /// at its command-line default, read from the clap definition itself (for `demo` and
    /// tests, which calibrate their own logs).
    pub fn new(input: PathBuf, robot: PathBuf, output: PathBuf) -> Self {
        crate::io_args_with_defaults("calibrate", input, robot, output)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_parse() {
        assert_eq!(
            "1.5..3".parse::<Window>().unwrap(),
            Window {
                start: 1.5,
                end: 3.0
            }
        );
        assert_eq!("..3".parse::<Window>().unwrap().start, 0.0);
        assert!("2..".parse::<Window>().unwrap().end.is_infinite());
        assert!("3..2".parse::<Window>().is_err());
        assert!("x..2".parse::<Window>().is_err());
        assert!("3".parse::<Window>().is_err());
    }

    #[test]
    fn decimation_is_even() {
        assert_eq!(decimate(10, 5), vec![0, 2, 4, 6, 8]);
        assert_eq!(decimate(3, 5), vec![0, 1, 2]);
        assert_eq!(decimate(10, 3), vec![0, 3, 6]);
    }
}
