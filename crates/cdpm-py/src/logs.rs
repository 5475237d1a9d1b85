//! `cdpm.read_log` and `cdpm.fuse_log`: the `cdpm` command's log reading and `fuse` pipeline,
//! called in-process (`cdpm_log`); this file converts arguments and results only.

use std::path::PathBuf;

use cdpm_analysis::DynRobot;
use cdpm_log::estimator::Estimator;
use cdpm_log::fuse::{self, FuseArgs};
use cdpm_log::log_samples::{LogQuery, LogSamples, read_samples};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{to_numpy, to_numpy_of};
use crate::describe::json;
use crate::errors::Error;
use crate::robot::Robot;

/// A `Robot`, or the path of a robot file (or `builtin:<name>`), as the CLI's `--robot`.
enum RobotArg<'py> {
    Object(Bound<'py, Robot>),
    Loaded(Box<DynRobot>, PathBuf),
}

impl<'py> RobotArg<'py> {
    fn new(obj: &Bound<'py, PyAny>) -> PyResult<Self> {
        if let Ok(r) = obj.cast::<Robot>() {
            return Ok(RobotArg::Object(r.clone()));
        }
        let path: PathBuf = obj.extract().map_err(|_| {
            Error::value("robot: expected a cdpm.Robot or the path of a robot file")
        })?;
        let robot = cdpm_log::robot::load(&path).map_err(Error::log)?;
        Ok(RobotArg::Loaded(Box::new(robot), path))
    }
    fn robot(&self) -> &DynRobot {
        match self {
            RobotArg::Object(r) => &r.get().inner,
            RobotArg::Loaded(r, _) => r,
        }
    }
    /// What `cdpm fuse` gets as `--robot`: the file, or (for a `Robot`) a name that is no
    /// file, so that no output is compared with it.
    fn path(&self) -> PathBuf {
        match self {
            RobotArg::Object(_) => PathBuf::from("builtin:python"),
            RobotArg::Loaded(_, p) => p.clone(),
        }
    }
}

fn query(
    topics: Option<Vec<String>>,
    ground_truth: Option<String>,
    pairing_tolerance_ms: Option<f64>,
    joints: (Option<String>, Option<String>, Option<String>),
) -> LogQuery {
    let mut q = LogQuery {
        topics: topics.unwrap_or_default(),
        ground_truth,
        pairing_tolerance_ms,
        ..LogQuery::default()
    };
    let (l, t, p) = joints;
    q.joints.length_joint = l.unwrap_or(q.joints.length_joint);
    q.joints.theta_joint = t.unwrap_or(q.joints.theta_joint);
    q.joints.phi_joint = p.unwrap_or(q.joints.phi_joint);
    q
}

/// Serialisable data as a Python object, through JSON.
fn to_python<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| Error::value(e.to_string()))?;
    json(py)?.call_method1("loads", (text,))
}

fn samples_dict<'py>(py: Python<'py>, s: LogSamples, planar: bool) -> PyResult<Bound<'py, PyDict>> {
    let (n, m) = (s.samples(), s.cables);
    let slot = |k: usize| -> Vec<f64> { s.values.iter().skip(k).step_by(3).copied().collect() };
    let d = PyDict::new(py);
    let ns: Vec<i64> = s.times_ns.iter().map(|&t| t as i64).collect();
    d.set_item(
        "times",
        to_numpy(
            py,
            s.times_ns.iter().map(|&t| t as f64 * 1e-9).collect(),
            &[n],
        )?,
    )?;
    d.set_item("times_ns", to_numpy_of(py, ns, &[n])?)?;
    d.set_item("lengths", to_numpy(py, slot(0), &[n, m])?)?;
    if planar {
        d.set_item("angles", to_numpy(py, slot(2), &[n, m])?)?;
    } else {
        let tp = s
            .values
            .chunks_exact(3)
            .flat_map(|c| [c[1], c[2]])
            .collect();
        d.set_item("angles", to_numpy(py, tp, &[n, m, 2])?)?;
    }
    d.set_item("attitude", to_numpy(py, s.attitude.clone(), &[n, 3])?)?;
    d.set_item("tilt", to_numpy(py, s.tilt.clone(), &[n, 2])?)?;
    d.set_item("ground_truth", to_numpy(py, s.truth.clone(), &[n, 3])?)?;
    let g = s.truth_times_ns.len();
    let gt_ns: Vec<i64> = s.truth_times_ns.iter().map(|&t| t as i64).collect();
    d.set_item("ground_truth_times_ns", to_numpy_of(py, gt_ns, &[g])?)?;
    let gp = s.truth_positions.iter().flatten().copied().collect();
    d.set_item("ground_truth_positions", to_numpy(py, gp, &[g, 3])?)?;
    d.set_item("ground_truth_topic", &s.ground_truth_topic)?;
    d.set_item("pairing_tolerance_ns", s.tolerance_ns)?;
    d.set_item("counts", to_python(py, &s.counts)?)?;
    Ok(d)
}

/// Read a log's samples as `cdpm fuse` reads them (topics, joint names, pairing of split
/// messages, ground truth matched within the pairing tolerance). Returns a dict of arrays:
/// `times` [s] and `times_ns` (S,), `lengths` (S, m), `angles` (S, m, 2) θ, φ for spatial
/// robots or (S, m) φ for planar ones (NaN = missing; as logged, offsets not removed; what
/// `Robot.estimate` takes), `attitude` (S, 3) the paired Imu orientations of a robot that
/// reads an Imu (rotation vectors, `Robot.estimate`'s `attitude`; NaN = none), `tilt`
/// (S, 2) the paired inclinometer roll and pitch of a robot that reads one (`Robot.estimate`'s
/// `tilt`; NaN = none),
/// `ground_truth` (S, 3) matched positions (NaN = none), every
/// ground-truth message (`ground_truth_times_ns`, `ground_truth_positions`), and `counts`.
#[pyfunction]
#[pyo3(signature = (path, robot, *, topics=None, ground_truth=None, pairing_tolerance_ms=None, length_joint=None, theta_joint=None, phi_joint=None))]
#[allow(clippy::too_many_arguments)]
pub fn read_log<'py>(
    py: Python<'py>,
    path: PathBuf,
    robot: &Bound<'py, PyAny>,
    topics: Option<Vec<String>>,
    ground_truth: Option<String>,
    pairing_tolerance_ms: Option<f64>,
    length_joint: Option<String>,
    theta_joint: Option<String>,
    phi_joint: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let robot = RobotArg::new(robot)?;
    let q = query(
        topics,
        ground_truth,
        pairing_tolerance_ms,
        (length_joint, theta_joint, phi_joint),
    );
    let r = robot.robot();
    let s = py
        .detach(|| read_samples(&path, r.description(), &q))
        .map_err(Error::log)?;
    if !s.warnings.is_empty() {
        user_warning(py, &s.warnings.join("\n"))?;
    }
    samples_dict(py, s, r.model().is_planar())
}

/// Run `cdpm fuse`'s pipeline on `input` and write `output` (the same file the command
/// writes), with the GIL released. Returns the report (what `cdpm fuse --report` writes) as
/// a dict. A robot/log mismatch is a `UserWarning` (an error with `strict=True`).
#[pyfunction]
#[pyo3(signature = (input, robot, output, *, estimators=None, topics=None, ground_truth=None, pairing_tolerance_ms=None, length_joint=None, theta_joint=None, phi_joint=None, initial=None, align_samples=1, copy=true, strict=false, newton=true, sequential=false))]
#[allow(clippy::too_many_arguments)]
pub fn fuse_log<'py>(
    py: Python<'py>,
    input: PathBuf,
    robot: &Bound<'py, PyAny>,
    output: PathBuf,
    estimators: Option<Vec<String>>,
    topics: Option<Vec<String>>,
    ground_truth: Option<String>,
    pairing_tolerance_ms: Option<f64>,
    length_joint: Option<String>,
    theta_joint: Option<String>,
    phi_joint: Option<String>,
    initial: Option<Vec<f64>>,
    align_samples: usize,
    copy: bool,
    strict: bool,
    newton: bool,
    sequential: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let robot = RobotArg::new(robot)?;
    let mut args = FuseArgs::new(input, robot.path(), output);
    if let Some(e) = estimators {
        args.estimators = e
            .iter()
            .map(|m| {
                Estimator::from_name(m).ok_or_else(|| {
                    Error::value(format!(
                        "estimators: unknown estimator {m:?} (expected \"lengths\", \"angles\", \"fusion\", \"filter\" or \"smoother\")"
                    ))
                })
            })
            .collect::<Result<Vec<Estimator>, _>>()?;
    }
    let q = query(
        topics,
        ground_truth,
        pairing_tolerance_ms,
        (length_joint, theta_joint, phi_joint),
    );
    args.log.topic = q.topics;
    args.ground_truth = q.ground_truth;
    args.log.pairing_tolerance_ms = q.pairing_tolerance_ms;
    args.log.joints = q.joints;
    args.start.initial = initial;
    args.align_samples = align_samples;
    args.no_copy = !copy;
    args.strict = strict;
    args.gauss_newton = !newton;
    args.sequential = sequential;
    let r = robot.robot();
    let mut report = py
        .detach(|| {
            let report = fuse::fuse(&args, r)?;
            fuse::finish_status(&report).map(|()| report)
        })
        .map_err(Error::log)?;
    if let RobotArg::Object(_) = robot {
        report.robot = r
            .description()
            .name
            .clone()
            .unwrap_or_else(|| "Robot".into());
    }
    let warn = fuse::warnings(&report);
    if !warn.is_empty() {
        user_warning(py, warn.trim_end())?;
    }
    to_python(py, &report)
}

fn user_warning(py: Python<'_>, text: &str) -> PyResult<()> {
    let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
    py.import("warnings")?
        .call_method1("warn", (text, category))
        .map(drop)
}
