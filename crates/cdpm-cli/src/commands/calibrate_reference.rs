//! `cdpm calibrate --reference-topic`: calibration against reference poses
//! (`geometry_msgs/msg/PoseStamped` of a motion-capture or laser-tracker marker) with
//! [`cdpm_analysis::calibration::reference`]; reading and reporting only.

use std::fmt::Write as _;
use std::path::Path;

use cdpm_analysis::DynRobot;
use cdpm_analysis::calibration::reference::{
    ReferenceCalibration, ReferenceLog, ReferenceOptions, ReferenceReport, ResidualRms,
    calibrate_reference,
};

use super::calibrate_input::{CalibrateArgs, CalibrationData, LossArg, read_samples};
use crate::error::{CliError, LogError, UsageError};
use cdpm_log::format;
use cdpm_log::mcap_io::{McapEvent, McapFile};
use cdpm_log::ros2::{self, PoseStamped};

/// Every `PoseStamped` on `topic`: times (header stamp, else log time) \[ns\] and
/// `x y z qx qy qz qw`, in time order.
fn read_reference(path: &Path, topic: &str) -> Result<(Vec<u64>, Vec<[f64; 7]>), CliError> {
    let input_error = |source| LogError::Input {
        path: path.to_path_buf(),
        source: Box::new(source),
    };
    let file = McapFile::open(path).map_err(input_error)?;
    let mut poses: Vec<(u64, [f64; 7])> = Vec::new();
    let mut undecodable = 0usize;
    for ev in file.walk() {
        let McapEvent::Message(msg) = ev.map_err(input_error)? else {
            continue;
        };
        if msg.channel.topic != topic {
            continue;
        }
        match ros2::decode::<PoseStamped>(&msg.data) {
            Ok(p) => {
                let t = p.header.time_or(msg.log_time);
                let (x, q) = (p.pose.position, p.pose.orientation);
                poses.push((t, [x.x, x.y, x.z, q.x, q.y, q.z, q.w]));
            }
            Err(_) => undecodable += 1,
        }
    }
    if poses.is_empty() {
        return Err(CliError::Log(LogError::Data(format!(
            "{}: no geometry_msgs/msg/PoseStamped message on the reference topic {topic}{}",
            path.display(),
            if undecodable > 0 {
                format!(" ({undecodable} messages could not be decoded)")
            } else {
                String::new()
            }
        ))));
    }
    poses.sort_by_key(|p| p.0);
    Ok(poses.into_iter().unzip())
}

/// The self-calibration flags that have no meaning here.
fn check_flags(args: &CalibrateArgs) -> Result<(), CliError> {
    let self_only = [
        ("--anchors", args.anchors),
        ("--frames", args.frames),
        ("--scale", args.scale),
        ("--initial", args.start.initial.is_some()),
        (
            "--loss",
            args.loss != LossArg::Huber || args.loss_threshold != 3.0,
        ),
    ];
    if let Some((flag, _)) = self_only.iter().find(|f| f.1) {
        return Err(UsageError::combination(
            flag,
            "a self-calibration flag; with --reference-topic the offsets, the attitude mount, the reference frame, the marker pose and the clock offset are estimated",
        ));
    }
    if cdpm_log::csv_log::is_csv(&args.input) {
        return Err(UsageError::combination(
            "--reference-topic",
            "needs an MCAP log (the reference's PoseStamped messages)",
        ));
    }
    Ok(())
}

/// Reads the log and the reference and calibrates.
pub fn calibrate(
    args: &CalibrateArgs,
    robot: &DynRobot,
    topic: &str,
) -> Result<(CalibrationData, ReferenceCalibration), CliError> {
    check_flags(args)?;
    let opts = ReferenceOptions {
        length_offsets: !args.no_offsets,
        angle_offsets: !args.no_offsets,
        fit_fraction: args.fit_fraction,
        max_clock_offset: args.max_clock_offset_ms * 1e-3,
        max_iterations: args.max_iterations,
        ..ReferenceOptions::default()
    };
    let data = read_samples(args, robot)?;
    if data.samples() == 0 {
        return Err(CliError::Log(LogError::NoSamples {
            input: args.input.clone(),
            in_window: data.samples_read > 0,
        }));
    }
    let (ref_ns, poses) = read_reference(&args.input, topic)?;
    // Seconds from a common origin: nanosecond stamps since 1970 lose precision as f64.
    let t0 = ref_ns[0].min(data.times_ns[0]);
    let secs =
        |v: &[u64]| -> Vec<f64> { v.iter().map(|&t| (t as f64 - t0 as f64) * 1e-9).collect() };
    let (times, reference_times) = (secs(&data.times_ns), secs(&ref_ns));
    // Equal stamps (a duplicated message) cannot be interpolated between: keep the first.
    let mut rt = Vec::with_capacity(reference_times.len());
    let mut rp = Vec::with_capacity(7 * poses.len());
    for (t, p) in reference_times.iter().zip(&poses) {
        if rt.last().is_none_or(|last| t > last) {
            rt.push(*t);
            rp.extend_from_slice(p);
        }
    }
    let planar = robot.model().is_planar();
    let log = ReferenceLog {
        times: &times,
        lengths: Some(&data.lengths),
        theta: (!planar).then_some(&data.theta[..]),
        phi: Some(&data.phi),
        // The Imu's orientations: the mount is then estimated with the rest.
        attitude: robot.has_attitude().then_some(&data.attitude[..]),
        reference_times: &rt,
        reference: &rp,
    };
    let cal = calibrate_reference(robot.description(), &log, &opts)?;
    Ok((data, cal))
}

fn rms_line(name: &str, r: &ResidualRms) -> String {
    format!(
        "  {name}: {} samples; rms length {} m, theta {} rad, phi {} rad, attitude {} rad; normalised {}",
        r.samples,
        format::number(r.length),
        format::number(r.theta),
        format::number(r.phi),
        format::number(r.attitude),
        format::number(r.normalised)
    )
}

/// The text report.
pub fn report_text(r: &ReferenceReport, output: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "reference calibration converged after {} iterations; cost {} before, {} after; residual sigma {:.3}",
        r.iterations,
        format::number(r.initial_cost),
        format::number(r.final_cost),
        r.residual_sigma
    );
    let _ = writeln!(
        s,
        "parameters (rotations as rotation-vector components [rad], clock offset [s]):"
    );
    s.push_str(&format::parameter_table(
        "start",
        r.parameters.iter().map(|p| {
            let std = format!("± {}", format::number(p.std_dev));
            (p.name.as_str(), p.initial, p.estimate, std)
        }),
    ));
    let _ = writeln!(s, "residuals:");
    let _ = writeln!(s, "{}", rms_line("fit", &r.fit));
    let _ = writeln!(s, "{}", rms_line("held out", &r.held_out));
    let _ = writeln!(
        s,
        "samples outside the reference: {}; unusable: {}; rank {} (condition number {})",
        r.samples_outside_reference,
        r.samples_unusable,
        r.rank,
        format::number(r.condition_number)
    );
    let _ = writeln!(s, "wrote {output}");
    s
}
