//! `cdpm calibrate`: self-calibration of a robot file from a log (sensor offsets, optionally
//! anchors, anchor frames and a length scale), with the log read exactly as `cdpm fuse`
//! reads it.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use cdpm_analysis::DynRobot;
use cdpm_analysis::calibration::{
    Calibration, CalibrationError, CalibrationOptions, CalibrationReport, LogData, Loss,
    OnUnobservable, ParameterEstimate,
};
use clap::{Args, ValueEnum};

use crate::error::{CliError, print_stdout};
use crate::joint_names::JointPatternArgs;
use crate::log_input::InputCounts;
use crate::log_samples::{self, LogQuery};
use crate::robot;

/// Help text after the options.
pub const AFTER_HELP: &str = "\
Input: as `cdpm fuse` (JointState or the JSON input channel on the robot file's [log] \
joint_states topics or --topic; messages within the pairing tolerance form one sample).

Estimated by default: the zero offset of every length sensor and angle encoder. --anchors, \
--frames and --scale add anchor positions, anchor-frame rotations and a common length scale; \
--no-offsets leaves the offsets out. Parameters that the log cannot determine (gauge \
symmetries, or directions found numerically) are held at their nominal values and listed \
with the reason; --strict makes numerically unobservable directions an error instead.

Against a reference: --reference-topic TOPIC reads the marker poses \
(geometry_msgs/msg/PoseStamped, e.g. motion capture) on TOPIC of the same MCAP log and \
estimates the sensor offsets, the rigid transform from the reference frame to F, the \
marker's pose on the platform and the clock offset (|τ| ≤ --max-clock-offset-ms), fitted on \
the first --fit-fraction of the samples and reported with the residuals of the rest. \
Unobservable parameters (the clock offset of a platform at rest, …) are an error.

Output: the calibrated robot file (TOML, written to a temporary file and renamed), with \
length_offset / theta_offset / phi_offset / length_scale and the new anchors and frames; \
`cdpm fuse --robot calibrated.toml` applies them. The report goes to stdout, diagnostics to \
stderr.

Memory: every sample of the log is held while it is read (windowing and --max-samples are \
applied after reading), about 0.33 KB per sample for an 8-cable robot (measured in the \
README), plus the calibration's rows for the samples used.

Exit codes:
  0  success
  1  the input is unreadable, truncated or corrupt, holds too few usable measurements, the \
calibration failed (or, with --strict, found unobservable directions), or the output could \
not be written
  2  usage error (bad arguments, invalid robot file, nothing to estimate)";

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
    /// Measurement topic(s) (JointState or JSON); overrides the robot file's `[log] joint_states`.
    #[arg(long, value_name = "TOPIC")]
    pub topic: Vec<String>,
    /// Messages this close in time form one sample (ms); default: the robot file's.
    #[arg(long, value_name = "MS")]
    pub pairing_tolerance_ms: Option<f64>,
    #[command(flatten)]
    pub joints: JointPatternArgs,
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
    /// Start pose of the first sample (its coordinates, comma-separated); default: below the
    /// anchors' centroid.
    #[arg(
        long,
        value_name = "X,Y,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub initial: Option<Vec<f64>>,
    /// Exit 1 when the log cannot determine what was asked (instead of holding those
    /// directions at their nominal values).
    #[arg(long)]
    pub strict: bool,
    /// Calibrate against the reference poses (geometry_msgs/msg/PoseStamped of a marker) on
    /// this topic: sensor offsets, reference frame, marker pose and clock offset.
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
pub fn read_samples(args: &CalibrateArgs, robot: &DynRobot) -> Result<CalibrationData, CliError> {
    let m = robot.cables();
    if args.max_samples == Some(0) {
        return Err(CliError::Usage("--max-samples must be at least 1".into()));
    }
    let query = LogQuery {
        joints: args.joints.clone(),
        topics: args.topic.clone(),
        ground_truth: None,
        pairing_tolerance_ms: args.pairing_tolerance_ms,
    };
    let log = log_samples::read_samples(&args.input, robot.description(), &query)?;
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
        warnings: log.warnings.clone(),
    };
    for &j in &keep {
        let k = in_window[j];
        d.times_ns.push(log.times_ns[k]);
        let v = &log.values[3 * m * k..3 * m * (k + 1)];
        for i in 0..m {
            d.lengths.push(v[3 * i]);
            d.theta.push(v[3 * i + 1]);
            d.phi.push(v[3 * i + 2]);
        }
    }
    Ok(d)
}

/// The calibration options the arguments ask for.
pub fn options(args: &CalibrateArgs, robot: &DynRobot) -> Result<CalibrationOptions, CliError> {
    let k = args.loss_threshold;
    if args.loss != LossArg::Squared && !(k.is_finite() && k > 0.0) {
        return Err(CliError::Usage(format!(
            "--loss-threshold must be > 0, got {k}"
        )));
    }
    if args.max_iterations == 0 {
        return Err(CliError::Usage(
            "--max-iterations must be at least 1".into(),
        ));
    }
    let n = robot.dof();
    let x0 = match &args.initial {
        Some(x) if x.len() == n && x.iter().all(|v| v.is_finite()) => x.clone(),
        Some(x) => {
            return Err(CliError::Usage(format!(
                "--initial: the {} model has {n} coordinates, got {} (finite values)",
                robot.model().name(),
                x.len()
            )));
        }
        None => robot::workspace_centre(robot),
    };
    if args.no_offsets && !(args.anchors || args.frames || args.scale) {
        return Err(CliError::Usage(
            "nothing to estimate: --no-offsets without --anchors, --frames or --scale".into(),
        ));
    }
    Ok(CalibrationOptions {
        length_offsets: !args.no_offsets,
        angle_offsets: !args.no_offsets,
        length_scale: args.scale,
        anchors: args.anchors,
        anchor_frames: args.frames,
        loss: match args.loss {
            LossArg::Huber => Loss::Huber(k),
            LossArg::Cauchy => Loss::Cauchy(k),
            LossArg::Squared => Loss::Squared,
        },
        max_iterations: args.max_iterations,
        on_unobservable: if args.strict {
            OnUnobservable::Error
        } else {
            OnUnobservable::Fix
        },
        x0: Some(x0),
        ..CalibrationOptions::default()
    })
}

impl CalibrateArgs {
    /// The arguments `cdpm calibrate INPUT --robot ROBOT -o OUTPUT` gets with every other flag
    /// at its command-line default, read from the clap definition itself (for `demo` and
    /// tests, which calibrate their own logs).
    pub fn new(input: PathBuf, robot: PathBuf, output: PathBuf) -> Self {
        let argv: [std::ffi::OsString; 5] = [
            input.into_os_string(),
            "--robot".into(),
            robot.into_os_string(),
            "--output".into(),
            output.into_os_string(),
        ];
        super::args_with_defaults("calibrate", &argv)
    }
}

fn calibration_error(e: CalibrationError) -> CliError {
    match e {
        CalibrationError::Robot(e) => CliError::Robot(e),
        e => CliError::Calibration(e),
    }
}

/// Reads the log and calibrates; returns the samples read and the calibration.
pub fn calibrate(
    args: &CalibrateArgs,
    robot: &DynRobot,
) -> Result<(CalibrationData, Calibration), CliError> {
    let opts = options(args, robot)?;
    let data = read_samples(args, robot)?;
    let s = data.samples();
    if s == 0 {
        return Err(CliError::NoSamples {
            input: args.input.clone(),
            in_window: data.samples_read > 0,
        });
    }
    let planar = robot.model().is_planar();
    let log = LogData {
        samples: s,
        lengths: Some(&data.lengths),
        theta: (!planar).then_some(&data.theta[..]),
        phi: Some(&data.phi),
    };
    let cal = cdpm_analysis::calibration::calibrate(robot.description(), &log, &opts)
        .map_err(calibration_error)?;
    Ok((data, cal))
}

fn num(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e5).contains(&a) {
        format!("{v:.4e}")
    } else {
        format!("{v:.6}")
    }
}

/// A parameter's standard deviation as a report cell (`fmt` formats the value), or
/// `unobservable`.
pub fn std_cell(p: &ParameterEstimate, fmt: impl Fn(f64) -> String) -> String {
    if p.observable && p.std_dev.is_finite() {
        format!("± {}", fmt(p.std_dev))
    } else {
        "unobservable".into()
    }
}

/// The text report.
pub fn report_text(r: &CalibrationReport, output: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "calibration {} after {} iterations on {} samples ({} readings; {} samples dropped)",
        if r.converged {
            "converged"
        } else {
            "did not converge"
        },
        r.iterations,
        r.samples_used,
        r.residuals,
        r.samples_dropped
    );
    let drop = if r.initial_cost > 0.0 {
        100.0 * (1.0 - r.final_cost / r.initial_cost)
    } else {
        0.0
    };
    let _ = writeln!(
        s,
        "cost: {} before, {} after ({drop:.1}% lower); residual sigma {:.3}",
        num(r.initial_cost),
        num(r.final_cost),
        r.residual_sigma
    );
    let _ = writeln!(
        s,
        "outliers down-weighted: {} of {} readings",
        r.downweighted, r.residuals
    );
    let rows: Vec<Vec<String>> = r
        .parameters
        .iter()
        .map(|p| {
            vec![
                p.name.clone(),
                num(p.nominal),
                num(p.estimate),
                std_cell(p, num),
            ]
        })
        .collect();
    let _ = writeln!(s, "parameters:");
    s.push_str(&crate::format::table(
        "  ",
        &["parameter", "nominal", "estimate", "std"],
        &rows,
    ));
    if !r.fixed.is_empty() {
        let _ = writeln!(s, "fixed (held at nominal):");
        for f in &r.fixed {
            let _ = writeln!(s, "  {}: {}", f.name, f.reason);
        }
    }
    if r.unobservable.is_empty() {
        let _ = writeln!(
            s,
            "unobservable directions: none (rank {}, condition number {})",
            r.rank,
            num(r.condition_number)
        );
    } else {
        let _ = writeln!(
            s,
            "unobservable directions (held at nominal; rank {} of {}):",
            r.rank,
            r.singular_values.len()
        );
        for u in &r.unobservable {
            let _ = writeln!(
                s,
                "  {} (relative eigenvalue {})",
                u.description,
                num(u.relative_eigenvalue)
            );
        }
    }
    let _ = writeln!(s, "wrote {output}");
    s
}

/// Checks the output path against the inputs (the log, and the `--robot` file the
/// calibrated file must not replace) before any work.
pub fn check_paths(args: &CalibrateArgs) -> Result<std::path::PathBuf, CliError> {
    let mut inputs: Vec<(&str, &std::path::Path)> = vec![("input", &args.input)];
    if !robot::is_builtin(&args.robot) {
        inputs.push(("--robot file", &args.robot));
    }
    crate::outputs::check_output(&args.output, &inputs)
}

/// Runs `cdpm calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<(), CliError> {
    let started = Instant::now();
    let target = check_paths(args)?;
    let robot = robot::load(&args.robot)?;
    if let Some(topic) = &args.reference_topic {
        let (data, cal) = super::calibrate_reference::calibrate(args, &robot, topic)?;
        notes(&data);
        crate::outputs::write_atomic(&target, cal.robot.to_toml_string().as_bytes())?;
        eprintln!(
            "cdpm calibrate: done in {:.2} s",
            started.elapsed().as_secs_f64()
        );
        return print_stdout(&super::calibrate_reference::report_text(
            &cal.report,
            &args.output.display().to_string(),
        ));
    }
    let (data, cal) = calibrate(args, &robot)?;
    notes(&data);
    crate::outputs::write_atomic(&target, cal.robot.to_toml_string().as_bytes())?;
    eprintln!(
        "cdpm calibrate: done in {:.2} s",
        started.elapsed().as_secs_f64()
    );
    print_stdout(&report_text(
        &cal.report,
        &args.output.display().to_string(),
    ))
}

/// What reading the log found, on stderr.
fn notes(data: &CalibrationData) {
    let c = &data.counts;
    eprintln!(
        "cdpm calibrate: {} samples read from {} measurement messages ({} messages); {} in the \
         window, {} used",
        data.samples_read,
        c.measurement_messages,
        c.messages,
        data.samples_in_window,
        data.samples()
    );
    for (n, what) in [
        (c.undecodable_messages, "undecodable messages (skipped)"),
        (c.nan_values, "non-finite values (treated as missing)"),
        (c.missing_measurements, "missing measurements"),
        (c.paired_messages, "messages paired by timestamp"),
    ] {
        if n > 0 {
            eprintln!("  note: {n} {what}");
        }
    }
    for t in &c.missing_topics {
        eprintln!("  note: topic {t} is not in the log");
    }
    for w in &data.warnings {
        eprintln!("  warning: {w}");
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
