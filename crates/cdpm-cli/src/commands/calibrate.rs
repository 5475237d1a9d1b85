//! `cdpm calibrate`: self-calibration of a robot file from a log (sensor offsets, optionally
//! anchors, anchor frames and a length scale), with the log read exactly as `cdpm fuse`
//! reads it.

use std::fmt::Write as _;
use std::time::Instant;

use cdpm_analysis::DynRobot;
use cdpm_analysis::calibration::{
    Calibration, CalibrationOptions, CalibrationReport, LogData, Loss, OnUnobservable,
    ParameterEstimate,
};

use crate::error::{CliError, LogError, UsageError, print_stdout};
use cdpm_log::format;
use cdpm_log::robot;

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

pub use super::calibrate_input::{
    CalibrateArgs, CalibrationData, LossArg, Window, decimate, read_samples,
};

/// The calibration options the arguments ask for.
pub fn options(args: &CalibrateArgs, robot: &DynRobot) -> Result<CalibrationOptions, CliError> {
    let k = args.loss_threshold;
    if args.loss != LossArg::Squared && !(k.is_finite() && k > 0.0) {
        return Err(UsageError::value("--loss-threshold", k, "must be > 0"));
    }
    if args.max_iterations == 0 {
        return Err(UsageError::value(
            "--max-iterations",
            0,
            "must be at least 1",
        ));
    }
    let x0 = robot::initial_pose(robot, args.start.initial.as_deref())?;
    if args.no_offsets && !(args.anchors || args.frames || args.scale) {
        return Err(UsageError::combination(
            "--no-offsets",
            "nothing to estimate without --anchors, --frames or --scale",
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

/// Reads the log and calibrates; returns the samples read and the calibration.
pub fn calibrate(
    args: &CalibrateArgs,
    robot: &DynRobot,
) -> Result<(CalibrationData, Calibration), CliError> {
    let opts = options(args, robot)?;
    let data = read_samples(args, robot)?;
    let s = data.samples();
    if s == 0 {
        return Err(CliError::Log(LogError::NoSamples {
            input: args.input.clone(),
            in_window: data.samples_read > 0,
        }));
    }
    let planar = robot.model().is_planar();
    let log = LogData {
        samples: s,
        lengths: Some(&data.lengths),
        theta: (!planar).then_some(&data.theta[..]),
        phi: Some(&data.phi),
    };
    let cal = cdpm_analysis::calibration::calibrate(robot.description(), &log, &opts)?;
    Ok((data, cal))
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
        format::number(r.initial_cost),
        format::number(r.final_cost),
        r.residual_sigma
    );
    let _ = writeln!(
        s,
        "outliers down-weighted: {} of {} readings",
        r.downweighted, r.residuals
    );
    let _ = writeln!(s, "parameters:");
    s.push_str(&format::parameter_table(
        "nominal",
        r.parameters.iter().map(|p| {
            (
                p.name.as_str(),
                p.nominal,
                p.estimate,
                std_cell(p, format::number),
            )
        }),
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
            format::number(r.condition_number)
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
                format::number(u.relative_eigenvalue)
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
    Ok(cdpm_log::outputs::check_output(&args.output, &inputs)?)
}

/// Runs `cdpm calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<(), CliError> {
    let started = Instant::now();
    let target = check_paths(args)?;
    let robot = robot::load(&args.robot)?;
    if let Some(topic) = &args.reference_topic {
        let (data, cal) = super::calibrate_reference::calibrate(args, &robot, topic)?;
        notes(&data);
        cdpm_log::outputs::write_atomic(&target, cal.robot.to_toml_string().as_bytes())?;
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
    cdpm_log::outputs::write_atomic(&target, cal.robot.to_toml_string().as_bytes())?;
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
