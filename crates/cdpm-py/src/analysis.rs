//! Error regions, statics, workspace maps and self-calibration: argument conversion around
//! `cdpm_analysis::{regions, statics, calibration}` (through `DynRobot`). No algorithm here.

use cdpm_analysis::calibration::reference::ReferenceOptions;
use cdpm_analysis::calibration::{self, Calibration, CalibrationOptions, LogData, OnUnobservable};
use cdpm_analysis::regions::{BoxMethod, ErrorBounds, MapOptions, RegionSummary};
use cdpm_analysis::statics::StaticsParams;
use cdpm_analysis::{DynRobot, RobotDescription};
use nalgebra::{Vector3, Vector6};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{batch_shape, fmt_shape, read, require_finite, to_numpy, to_numpy_of};
use crate::describe::parse_method;
use crate::errors::Error;
use crate::reference::{ParameterEntry, parameter_list};
use crate::robot::Robot;

/// A bound argument: `b ≥ 0` (symmetric, ±b) or `(lo, hi)` with `lo ≤ hi`.
pub(crate) fn bound(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 2]> {
    let a = read(obj, name)?;
    let [lo, hi] = match a.shape.as_slice() {
        [] | [1] => {
            let b = a.data[0];
            // A negative half-width is a sign error, not the bound ±|b|.
            if !(b >= 0.0 && b.is_finite()) {
                return Err(Error::value(format!(
                    "{name}: a symmetric bound ±b needs a finite b >= 0, got {b}"
                ))
                .into());
            }
            [-b, b]
        }
        [2] => [a.data[0], a.data[1]],
        s => {
            return Err(Error::shape(format!(
                "{name}: expected a number (±bound) or a pair (lo, hi), got shape {}",
                fmt_shape(s)
            ))
            .into());
        }
    };
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(
            Error::value(format!("{name}: [{lo}, {hi}] must be finite with lo <= hi")).into(),
        );
    }
    Ok([lo, hi])
}

/// A `box_method` argument: "auto" (the exact polygon for 2-DOF robots, LPs otherwise) or
/// "lp" (always the LPs).
pub(crate) fn box_method(name: &str) -> PyResult<BoxMethod> {
    match name {
        "auto" => Ok(BoxMethod::Auto),
        "lp" => Ok(BoxMethod::Lp),
        other => Err(Error::value(format!(
            "box_method: expected 'auto' or 'lp', got {other:?}"
        ))
        .into()),
    }
}

pub(crate) fn bounds(
    length_bound: &Bound<'_, PyAny>,
    angle_bound: &Bound<'_, PyAny>,
) -> PyResult<ErrorBounds> {
    Ok(ErrorBounds {
        length: bound(length_bound, "length_bound")?,
        angle: bound(angle_bound, "angle_bound")?,
    })
}

/// A finite vector argument of one of the lengths in `lens`.
fn vector(obj: &Bound<'_, PyAny>, name: &str, lens: &[usize], what: &str) -> PyResult<Vec<f64>> {
    let a = read(obj, name)?;
    if a.shape.len() != 1 || !lens.contains(&a.shape[0]) {
        let want: Vec<String> = lens.iter().map(|n| format!("({n},)")).collect();
        return Err(Error::shape(format!(
            "{name}: expected shape {} ({what}), got {}",
            want.join(" or "),
            fmt_shape(&a.shape)
        ))
        .into());
    }
    require_finite(&a, name)?;
    Ok(a.data)
}

/// The keywords of `tensions` and `is_feasible` after the pose, as given.
#[derive(Clone, Copy)]
pub(crate) struct StaticsArgs<'a, 'py> {
    pub mass: f64,
    pub t_min: Option<&'a Bound<'py, PyAny>>,
    pub t_max: Option<&'a Bound<'py, PyAny>>,
    pub com: Option<&'a Bound<'py, PyAny>>,
    pub external: Option<&'a Bound<'py, PyAny>>,
    pub gravity: f64,
}

impl Robot {
    /// One pose, shape `(dof,)`, finite.
    pub(crate) fn one_pose(&self, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let n = self.inner.dof();
        let what = format!("a {} pose", self.inner.model().name());
        vector(obj, "pose", &[n], &what)
    }

    /// The box (`polygon = None`: with `box_method`) or the polygon of the region at `pose`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn region_impl<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        length_bound: &Bound<'py, PyAny>,
        angle_bound: &Bound<'py, PyAny>,
        method: &str,
        box_method: Option<BoxMethod>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let method = parse_method(method)?;
        let x = self.one_pose(pose)?;
        let b = bounds(length_bound, angle_bound)?;
        if box_method.is_none() && self.inner.dof() != 2 {
            return Err(Error::value(format!(
                "error_polygon: defined for 2-DOF (planar point) robots, this one is {} with {} pose coordinates",
                self.inner.model().name(),
                self.inner.dof()
            ))
            .into());
        }
        let res = py.detach(|| {
            let rows = self.inner.error_rows(&x, method, &b)?;
            match box_method {
                None => rows.error_polygon(),
                Some(m) => rows.error_box_with(m),
            }
        });
        let v = res.map_err(|e| Error::region(e, "pose"))?;
        let k = v.len();
        to_numpy(py, v.into_iter().flatten().collect(), &[k, 2])
    }

    fn statics_params(&self, args: StaticsArgs<'_, '_>) -> PyResult<StaticsParams> {
        let (lo, cable_lo) = TensionLimit::read(args.t_min, "t_min", 0.0)?.split(0.0);
        let (hi, cable_hi) =
            TensionLimit::read(args.t_max, "t_max", f64::INFINITY)?.split(f64::INFINITY);
        let mut p = StaticsParams::new(args.mass, lo, hi);
        p.cable_t_min = cable_lo;
        p.cable_t_max = cable_hi;
        p.gravity = args.gravity;
        if let Some(c) = args.com {
            let v = vector(c, "com", &[2, 3], "centre of mass in the platform frame")?;
            p.com = Vector3::new(v[0], v[1], v.get(2).copied().unwrap_or(0.0));
        }
        if let Some(e) = args.external {
            let model = self.inner.model();
            let n = model.dof();
            let lens: Vec<usize> = if n == 6 { vec![6] } else { vec![n, 6] };
            let names = cdpm_analysis::statics::wrench_components(model).join(", ");
            let what = format!("[fx, fy, fz, mx, my, mz] or the model's [{names}]");
            let v = vector(e, "external", &lens, &what)?;
            if v.len() == 6 {
                p.external = Vector6::from_column_slice(&v);
            } else {
                let idx = model.twist_indices();
                for (k, val) in v.iter().enumerate() {
                    p.external[idx[k]] = *val;
                }
            }
        }
        Ok(p)
    }

    pub(crate) fn tensions_impl<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        args: StaticsArgs<'_, 'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let params = self.statics_params(args)?;
        let x = self.one_pose(pose)?;
        let t = py
            .detach(|| self.inner.tensions(&x, &params))
            .map_err(|e| Error::statics(e, "pose"))?;
        let m = t.len();
        to_numpy(py, t, &[m])
    }

    pub(crate) fn is_feasible_impl(
        &self,
        py: Python<'_>,
        pose: &Bound<'_, PyAny>,
        args: StaticsArgs<'_, '_>,
    ) -> PyResult<bool> {
        let params = self.statics_params(args)?;
        let x = self.one_pose(pose)?;
        Ok(py
            .detach(|| self.inner.is_feasible(&x, &params))
            .map_err(|e| Error::statics(e, "pose"))?)
    }
}

/// A tension limit argument: one value for every cable, or one per cable (cable order).
#[derive(Debug, Clone)]
pub(crate) enum TensionLimit {
    One(f64),
    PerCable(Vec<f64>),
}

impl TensionLimit {
    /// `obj` as a limit (`default` when not given). Read through numpy like every array
    /// argument, so a wrong shape or type is a `ShapeError` naming `name`, not pyo3's
    /// `TypeError` of a failed conversion.
    pub(crate) fn read(obj: Option<&Bound<'_, PyAny>>, name: &str, default: f64) -> PyResult<Self> {
        let Some(obj) = obj else {
            return Ok(TensionLimit::One(default));
        };
        let a = read(obj, name)?;
        match a.shape.as_slice() {
            // numpy reads a scalar as shape (1,); no robot has one cable.
            [] | [1] => Ok(TensionLimit::One(a.data[0])),
            [_] => Ok(TensionLimit::PerCable(a.data)),
            _ => Err(Error::shape(format!(
                "{name}: expected one value or shape (m,) (one per cable), got {}",
                fmt_shape(&a.shape)
            ))
            .into()),
        }
    }

    /// The common limit (`default` when per cable) and the per-cable ones (none when common):
    /// the parts of [`StaticsParams`]. A per-cable list overrides the robot file's limits.
    fn split(self, default: f64) -> (f64, Vec<Option<f64>>) {
        match self {
            TensionLimit::One(v) => (v, Vec::new()),
            TensionLimit::PerCable(v) => (default, v.into_iter().map(Some).collect()),
        }
    }
}

const METHODS: [&str; 3] = ["lengths", "angles", "fusion"];

/// The error regions of lengths, angles and fusion at every pose (the paper's Fig. 5).
///
/// Returns a dict of arrays, P = number of poses:
/// `poses` (P, dof); for each method `m` in lengths/angles/fusion: `m_box` (P, dof, 2),
/// `m_half_widths` (P, dof), `m_measure` (P,) (polygon area for 2-DOF robots, box volume
/// otherwise), `m_bounded` (P,) bool; `bounded` (P, 3) bool (columns lengths, angles,
/// fusion); `fusion_gain` (P,) fused measure / smaller single measure. NaN where a region is
/// not bounded (too few measurements, or kinematics undefined at that pose).
#[pyfunction]
#[pyo3(signature = (robot, poses, length_bound=None, angle_bound=None, *, box_method="auto"))]
#[pyo3(
    text_signature = "(robot, poses, length_bound=0.02, angle_bound=0.031415926535897934, *, box_method='auto')"
)]
pub fn workspace_map<'py>(
    py: Python<'py>,
    robot: &Robot,
    poses: &Bound<'py, PyAny>,
    length_bound: Option<&Bound<'py, PyAny>>,
    angle_bound: Option<&Bound<'py, PyAny>>,
    box_method: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let b = ErrorBounds {
        length: match length_bound {
            Some(o) => bound(o, "length_bound")?,
            None => [-0.02, 0.02],
        },
        angle: match angle_bound {
            Some(o) => bound(o, "angle_bound")?,
            None => ErrorBounds::paper().angle,
        },
    };
    let opts = MapOptions {
        box_method: self::box_method(box_method)?,
    };
    let (a, p, single) = robot.poses(poses, "poses")?;
    let n = robot.inner.dof();
    let inner: &DynRobot = &robot.inner;
    let entries = py
        .detach(|| inner.workspace_map(&a.data, &b, &opts))
        .map_err(|e| Error::region(e, "poses"))?;
    let d = PyDict::new(py);
    let lead = |item: &[usize]| batch_shape(p, single, item);
    d.set_item("poses", to_numpy(py, a.data.clone(), &lead(&[n]))?)?;
    let mut bounded_all = vec![false; 3 * p];
    for (j, name) in METHODS.iter().enumerate() {
        let mut bx = Vec::with_capacity(p * n * 2);
        let mut hw = Vec::with_capacity(p * n);
        let mut ms = Vec::with_capacity(p);
        let mut ok = Vec::with_capacity(p);
        for (k, e) in entries.iter().enumerate() {
            let s = match j {
                0 => &e.lengths,
                1 => &e.angles,
                _ => &e.fusion,
            };
            match s {
                RegionSummary::Bounded {
                    bbox,
                    half_widths,
                    measure,
                    ..
                } => {
                    bx.extend(bbox.iter().flatten());
                    hw.extend(half_widths);
                    ms.push(*measure);
                    ok.push(true);
                    bounded_all[3 * k + j] = true;
                }
                _ => {
                    bx.extend(std::iter::repeat_n(f64::NAN, 2 * n));
                    hw.extend(std::iter::repeat_n(f64::NAN, n));
                    ms.push(f64::NAN);
                    ok.push(false);
                }
            }
        }
        d.set_item(format!("{name}_box"), to_numpy(py, bx, &lead(&[n, 2]))?)?;
        d.set_item(
            format!("{name}_half_widths"),
            to_numpy(py, hw, &lead(&[n]))?,
        )?;
        d.set_item(format!("{name}_measure"), to_numpy(py, ms, &lead(&[]))?)?;
        d.set_item(format!("{name}_bounded"), to_numpy_of(py, ok, &lead(&[]))?)?;
    }
    d.set_item("bounded", to_numpy_of(py, bounded_all, &lead(&[3]))?)?;
    let gain = entries
        .iter()
        .map(|e| e.fusion_gain.unwrap_or(f64::NAN))
        .collect();
    d.set_item("fusion_gain", to_numpy(py, gain, &lead(&[]))?)?;
    Ok(d)
}

fn report_dict<'py>(py: Python<'py>, c: &Calibration, dof: usize) -> PyResult<Bound<'py, PyDict>> {
    let r = &c.report;
    let costs = [r.initial_cost, r.final_cost];
    let d = crate::reference::report_start(py, r.converged, r.iterations, costs)?;
    let h = r.cost_history.clone();
    let hl = h.len();
    d.set_item("cost_history", to_numpy(py, h, &[hl])?)?;
    d.set_item("residual_sigma", r.residual_sigma)?;
    let params = r.parameters.iter().map(|p| ParameterEntry {
        name: &p.name,
        kind: format!("{:?}", p.kind),
        cable: p.cable,
        nominal: p.nominal,
        estimate: p.estimate,
        std_dev: p.std_dev,
        observable: p.observable,
    });
    d.set_item("parameters", parameter_list(py, params)?)?;
    let fixed = PyList::empty(py);
    for f in &r.fixed {
        let e = PyDict::new(py);
        e.set_item("name", &f.name)?;
        e.set_item("reason", &f.reason)?;
        fixed.append(e)?;
    }
    d.set_item("fixed", fixed)?;
    crate::reference::set_observability_of!(py, &d, r)?;
    d.set_item("residuals", r.residuals)?;
    d.set_item("samples_used", r.samples_used)?;
    d.set_item("samples_dropped", r.samples_dropped)?;
    d.set_item("downweighted", r.downweighted)?;
    let s = r.poses.len() / dof.max(1);
    d.set_item("poses", to_numpy(py, r.poses.clone(), &[s, dof])?)?;
    Ok(d)
}

/// Self-calibration from a log of raw readings (NaN = missing): sensor offsets and
/// optionally anchors, anchor-frame rotations and a length scale, estimated together with
/// every pose. Returns `(calibrated_robot, report)`; the calibrated robot removes the
/// estimated sensor model from readings in `estimate`. With `reference=` (poses of a
/// marker, `(R, 7)` `x y z qx qy qz qw`, at `reference_times`), calibration against the
/// reference instead: offsets, attitude mount, reference frame, marker pose and clock
/// offset, fitted on the first `fit_fraction` of the samples by `times`.
#[pyfunction]
#[pyo3(signature = (robot, lengths=None, angles=None, *, length_offsets=true, angle_offsets=true, anchors=false, anchor_frames=false, length_scale=false, loss="huber", loss_threshold=3.0, max_iterations=50, cost_tolerance=1e-10, rank_tolerance=None, on_unobservable=None, x0=None, reference=None, reference_times=None, times=None, attitude=None, attitude_mount=true, marker_orientation=true, marker_position=true, clock_offset=true, fit_fraction=0.7, max_clock_offset=0.2, max_reference_gap=0.1))]
#[allow(clippy::too_many_arguments)]
pub fn calibrate<'py>(
    py: Python<'py>,
    robot: &Robot,
    lengths: Option<&Bound<'py, PyAny>>,
    angles: Option<&Bound<'py, PyAny>>,
    length_offsets: bool,
    angle_offsets: bool,
    anchors: bool,
    anchor_frames: bool,
    length_scale: bool,
    loss: &str,
    loss_threshold: f64,
    max_iterations: usize,
    cost_tolerance: f64,
    rank_tolerance: Option<f64>,
    on_unobservable: Option<&str>,
    x0: Option<&Bound<'py, PyAny>>,
    reference: Option<&Bound<'py, PyAny>>,
    reference_times: Option<&Bound<'py, PyAny>>,
    times: Option<&Bound<'py, PyAny>>,
    attitude: Option<&Bound<'py, PyAny>>,
    attitude_mount: bool,
    marker_orientation: bool,
    marker_position: bool,
    clock_offset: bool,
    fit_fraction: f64,
    max_clock_offset: f64,
    max_reference_gap: f64,
) -> PyResult<(Robot, Bound<'py, PyDict>)> {
    let samples = robot.samples(lengths, angles)?;
    if let Some(reference) = reference.filter(|r| !r.is_none()) {
        let self_only = [
            ("anchors", anchors),
            ("anchor_frames", anchor_frames),
            ("length_scale", length_scale),
            ("x0", x0.is_some_and(|x| !x.is_none())),
            ("loss", loss != "huber" || loss_threshold != 3.0),
        ];
        if let Some((name, _)) = self_only.iter().find(|(_, set)| *set) {
            return Err(Error::value(format!(
                "{name}: a self-calibration option; the reference calibration (reference=) estimates offsets, mount, frame, marker and clock offset by plain least squares"
            ))
            .into());
        }
        let defaults = ReferenceOptions::default();
        let options = ReferenceOptions {
            length_offsets,
            angle_offsets,
            attitude_mount,
            marker_orientation,
            marker_position,
            clock_offset,
            fit_fraction,
            max_clock_offset,
            max_reference_gap,
            max_iterations,
            cost_tolerance,
            rank_tolerance: rank_tolerance.unwrap_or(defaults.rank_tolerance),
            on_unobservable: crate::reference::on_unobservable(
                on_unobservable,
                OnUnobservable::Error,
            )?,
        };
        let args = crate::reference::ReferenceArgs {
            reference,
            reference_times,
            times,
            attitude,
            options,
        };
        return crate::reference::calibrate(py, robot, samples, args);
    }
    for (name, given) in [
        ("reference_times", reference_times),
        ("times", times),
        ("attitude", attitude),
    ] {
        if given.is_some_and(|g| !g.is_none()) {
            return Err(Error::value(format!(
                "{name}: only used with reference= (calibration against reference poses)"
            ))
            .into());
        }
    }
    let dof = robot.inner.dof();
    let x0 = match x0 {
        Some(o) => Some(vector(o, "x0", &[dof], "start pose of the first sample")?),
        None => None,
    };
    let opts = CalibrationOptions {
        length_offsets,
        angle_offsets,
        length_scale,
        anchors,
        anchor_frames,
        loss: crate::describe::parse_loss(loss, loss_threshold)?,
        max_iterations,
        cost_tolerance,
        rank_tolerance: rank_tolerance.unwrap_or(CalibrationOptions::default().rank_tolerance),
        on_unobservable: crate::reference::on_unobservable(on_unobservable, OnUnobservable::Fix)?,
        x0,
    };
    let desc: &RobotDescription = robot.inner.description();
    let data = LogData {
        samples: samples.n,
        lengths: samples.lengths.as_deref(),
        theta: samples.theta.as_deref(),
        phi: samples.phi.as_deref(),
    };
    let cal = py
        .detach(|| calibration::calibrate(desc, &data, &opts))
        .map_err(Error::calibration)?;
    let report = report_dict(py, &cal, dof)?;
    let inner = DynRobot::new(cal.robot).map_err(Error::from)?;
    Ok((Robot { inner }, report))
}
