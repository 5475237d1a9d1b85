//! `cdpm.Robot`'s Python methods and the kinematics calls. Every computation is
//! `cdpm_analysis::DynRobot`'s; this file converts arrays (the type: `robot.rs`).

use std::path::PathBuf;

use cdpm_analysis::RobotDescription;
use cdpm_analysis::robot_file::ModelName;
use cdpm_core::{DEFAULT_SIGMA_ANGLE, DEFAULT_SIGMA_LENGTH};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::analysis::StaticsArgs;
use crate::arrays::{fmt_shape, read, require_finite, to_numpy};
use crate::describe::{RobotParts, json, parse_method};
use crate::errors::Error;
use crate::estimate::{Estimate, EstimatorArgs, PlatformArgs, SolveArgs, raises};
use crate::robot::Robot;
use crate::time_offset::TimeOffsetArgs;
use crate::tracking::TrackArgs;
use cdpm_analysis::statics::STANDARD_GRAVITY;

/// The paper's bounds (±0.02 m, ±1.8°) where none is given.
fn default_bounds<'py>(
    py: Python<'py>,
    length_bound: Option<&Bound<'py, PyAny>>,
    angle_bound: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let paper = cdpm_analysis::regions::ErrorBounds::paper();
    let l = match length_bound {
        Some(b) => b.clone(),
        None => paper.length[1].into_pyobject(py)?.into_any(),
    };
    let a = match angle_bound {
        Some(b) => b.clone(),
        None => paper.angle[1].into_pyobject(py)?.into_any(),
    };
    Ok((l, a))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Robot>()?;
    crate::add_private(m, wrap_pyfunction!(crate::describe::_json_default, m)?)?;
    crate::add_private(m, wrap_pyfunction!(crate::describe::_robot_from_json, m)?)?;
    Ok(())
}

#[pymethods]
impl Robot {
    /// The paper's robot shape: all cables meet at one point of the plane z = 0.
    /// `anchors` is (m, 2); pose (x, y).
    #[staticmethod]
    #[pyo3(signature = (anchors, anchor_frames=None, sigma_length=DEFAULT_SIGMA_LENGTH, sigma_angle=DEFAULT_SIGMA_ANGLE, name=None))]
    fn planar_point(
        anchors: &Bound<'_, PyAny>,
        anchor_frames: Option<&Bound<'_, PyAny>>,
        sigma_length: f64,
        sigma_angle: f64,
        name: Option<String>,
    ) -> PyResult<Self> {
        let parts = RobotParts {
            anchors,
            attachments: None,
            anchor_frames,
            sigma_length,
            sigma_angle,
            name,
            pulley_radius: None,
        };
        Self::from_parts(ModelName::PlanarPoint, parts)
    }

    /// A rigid body in the plane z = 0: `anchors` and `attachments` are (m, 2); pose
    /// (x, y, yaw).
    #[staticmethod]
    #[pyo3(signature = (anchors, attachments, anchor_frames=None, sigma_length=DEFAULT_SIGMA_LENGTH, sigma_angle=DEFAULT_SIGMA_ANGLE, name=None))]
    fn planar(
        anchors: &Bound<'_, PyAny>,
        attachments: &Bound<'_, PyAny>,
        anchor_frames: Option<&Bound<'_, PyAny>>,
        sigma_length: f64,
        sigma_angle: f64,
        name: Option<String>,
    ) -> PyResult<Self> {
        let parts = RobotParts {
            anchors,
            attachments: Some(attachments),
            anchor_frames,
            sigma_length,
            sigma_angle,
            name,
            pulley_radius: None,
        };
        Self::from_parts(ModelName::PlanarRigid, parts)
    }

    /// A spatial robot: `anchors` is (m, 3). Without `attachments` a point robot (pose
    /// x, y, z); with (m, 3) `attachments` a 6-DOF rigid body (position, rotation vector).
    /// `pulley_radius` [m], one value or one per cable: swivel pulleys at the anchors
    /// (docs/conventions.md §Swivel pulleys; 0 is a point anchor).
    #[staticmethod]
    #[pyo3(signature = (anchors, attachments=None, anchor_frames=None, sigma_length=DEFAULT_SIGMA_LENGTH, sigma_angle=DEFAULT_SIGMA_ANGLE, name=None, *, pulley_radius=None))]
    #[allow(clippy::too_many_arguments)]
    fn spatial(
        anchors: &Bound<'_, PyAny>,
        attachments: Option<&Bound<'_, PyAny>>,
        anchor_frames: Option<&Bound<'_, PyAny>>,
        sigma_length: f64,
        sigma_angle: f64,
        name: Option<String>,
        pulley_radius: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = if attachments.is_some() {
            ModelName::SpatialRigid
        } else {
            ModelName::SpatialPoint
        };
        let parts = RobotParts {
            anchors,
            attachments,
            anchor_frames,
            sigma_length,
            sigma_angle,
            name,
            pulley_radius,
        };
        Self::from_parts(model, parts)
    }

    /// Read a robot file (the TOML format of the CLI), or a built-in robot as
    /// `"builtin:<name>"` (as the CLI's `--robot`).
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        let desc = cdpm_log::robot::description(&path).map_err(Error::log)?;
        Self::from_description(desc)
    }

    /// A built-in robot: "paper_planar", "cogiro" or "four_cable_pulleys" (the CLI's
    /// `builtin:<name>`).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        Self::from_toml(PathBuf::from(format!("builtin:{name}")))
    }

    /// The names that [`Robot::builtin`] takes.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        cdpm_log::robot::BUILTIN_NAMES.to_vec()
    }

    /// Parse robot-file TOML text.
    #[staticmethod]
    fn from_toml_str(text: &str) -> PyResult<Self> {
        let desc = RobotDescription::from_toml_str(text, "robot").map_err(Error::from)?;
        Self::from_description(desc)
    }

    /// A robot from a dict of the robot-file format (lists or numpy arrays as values).
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Self> {
        let kw = PyDict::new(py);
        kw.set_item(
            "default",
            wrap_pyfunction!(crate::describe::_json_default, py)?,
        )?;
        let text: String = json(py)?.call_method("dumps", (d,), Some(&kw))?.extract()?;
        let desc = RobotDescription::from_json_str(&text, "robot").map_err(Error::from)?;
        Self::from_description(desc)
    }

    /// Write the robot file (TOML), atomically.
    fn to_toml(&self, path: PathBuf) -> PyResult<()> {
        self.inner
            .description()
            .to_toml_file(&path)
            .map_err(Error::from)?;
        Ok(())
    }

    /// The robot file as TOML text.
    fn to_toml_str(&self) -> String {
        self.inner.description().to_toml_string()
    }

    /// The robot-file format as a dict (what `from_dict` reads).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json(py)?.call_method1("loads", (self.inner.description().to_json_string(),))
    }

    /// The same robot with new σ on every sensor (None keeps the current ones).
    #[pyo3(signature = (sigma_length=None, sigma_angle=None))]
    fn with_sigmas(&self, sigma_length: Option<f64>, sigma_angle: Option<f64>) -> PyResult<Self> {
        let inner = self
            .inner
            .with_sigmas(sigma_length, sigma_angle)
            .map_err(|e| Error::value(e.to_string()))?;
        Ok(Robot { inner })
    }

    /// `"planar_point"`, `"planar_rigid"`, `"spatial_point"` or `"spatial_rigid"`.
    #[getter]
    fn model(&self) -> &'static str {
        self.inner.model().name()
    }
    /// Degrees of freedom of a pose.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    /// Number of cables m.
    #[getter]
    fn cables(&self) -> usize {
        self.inner.cables()
    }
    #[getter]
    fn name(&self) -> Option<String> {
        self.inner.description().name.clone()
    }
    /// Default σ of the length sensors [m].
    #[getter]
    fn sigma_length(&self) -> f64 {
        self.inner.description().sigma_length
    }
    /// Default σ of the angle sensors [rad].
    #[getter]
    fn sigma_angle(&self) -> f64 {
        self.inner.description().sigma_angle
    }
    /// (m, 2) or (m, 3) anchor points in F.
    #[getter]
    fn anchors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = &self.inner.description().cables;
        let dim = c[0].anchor.len();
        to_numpy(
            py,
            c.iter().flat_map(|c| c.anchor.clone()).collect(),
            &[c.len(), dim],
        )
    }
    /// (m, 2) or (m, 3) attachment points in the platform frame (zero for point robots).
    #[getter]
    fn attachments<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = &self.inner.description().cables;
        let dim = c[0].anchor.len();
        let data = c
            .iter()
            .flat_map(|c| c.attachment.clone().unwrap_or_else(|| vec![0.0; dim]))
            .collect();
        to_numpy(py, data, &[c.len(), dim])
    }
    /// (m, 3, 3) anchor-frame rotations Q_Ai (columns = the frame's axes in F).
    #[getter]
    fn anchor_frames<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let f = self.inner.anchor_frames();
        let data = f
            .iter()
            .flat_map(|q| (0..3).flat_map(move |r| (0..3).map(move |c| q[(r, c)])))
            .collect();
        to_numpy(py, data, &[f.len(), 3, 3])
    }
    /// (m,) swivel-pulley radius of every cable [m] (0: a point anchor).
    #[getter]
    fn pulley_radius<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = &self.inner.description().cables;
        let r = c.iter().map(|c| c.pulley_radius.unwrap_or(0.0)).collect();
        to_numpy(py, r, &[c.len()])
    }
    /// The robot file has an attitude sensor (`measure` then returns its readings).
    #[getter]
    fn has_attitude(&self) -> bool {
        self.inner.has_attitude()
    }
    /// The robot file has an inclinometer (`measure` then returns its readings).
    #[getter]
    fn has_tilt(&self) -> bool {
        self.inner.has_tilt()
    }
    /// A start below the anchors' centroid (the filter's start when no `x0` is given).
    #[getter]
    fn default_x0<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, self.inner.default_initial_pose(), &[self.inner.dof()])
    }

    /// Cable lengths ρ (eq. 1): (N, m) for (N, dof) poses, (m,) for one pose.
    fn lengths<'py>(
        &self,
        py: Python<'py>,
        poses: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.measure_with_platform(py, poses, false)?.0.lengths(py)
    }

    /// Cable angles (eq. 6): (N, m, 2) as (θ, φ) for spatial robots, (N, m) φ for planar ones.
    fn angles<'py>(
        &self,
        py: Python<'py>,
        poses: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.measure_with_platform(py, poses, false)?.0.angles(py)
    }

    /// `(lengths(poses), angles(poses))` in one pass. A robot with platform sensors
    /// (`has_attitude`, `has_tilt`) returns `(lengths, angles, attitude, tilt)`: attitude
    /// (N, 3) rotation vectors of the sensor's frame, tilt (N, 2) roll and pitch, NaN
    /// (missing) for the sensor it does not have. `estimate(lengths, angles, attitude=…,
    /// tilt=…)` takes them back.
    fn measure<'py>(
        &self,
        py: Python<'py>,
        poses: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let platform = self.inner.has_attitude() || self.inner.has_tilt();
        let (h, (att, tilt)) = self.measure_with_platform(py, poses, platform)?;
        let (l, a) = (h.lengths(py)?, h.angles(py)?);
        if !platform {
            return PyTuple::new(py, [l, a]);
        }
        // NaN, the convention for a missing reading, keeps every element an array.
        let opt = |v: Option<Vec<f64>>, k: usize| {
            let v = v.unwrap_or_else(|| vec![f64::NAN; h.n * k]);
            to_numpy(py, v, &h.shape(&[k]))
        };
        PyTuple::new(py, [l, a, opt(att, 3)?, opt(tilt, 2)?])
    }

    /// `A` of eq. (22) at one pose: one row per measurement the robot has and `method`
    /// uses (cable by cable: length, θ, φ), `dof` columns in twist coordinates.
    #[pyo3(signature = (pose, method="fusion"))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        method: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let method = parse_method(method)?;
        let a = read(pose, "pose")?;
        let n = self.inner.dof();
        if a.shape != [n] {
            return Err(Error::shape(format!(
                "pose: expected shape ({n},) for a {} pose, got {}",
                self.inner.model().name(),
                fmt_shape(&a.shape)
            ))
            .into());
        }
        require_finite(&a, "pose")?;
        let rows = self
            .inner
            .jacobian(&a.data, method)
            .map_err(|e| Error::any(e, "pose"))?;
        let r = rows.a.nrows();
        let data = (0..r)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| rows.a[(i, j)])
            .collect();
        to_numpy(py, data, &[r, n])
    }

    /// Solve eq. (19) for every sample: weighted least squares of lengths and/or angles
    /// (NaN = missing), Gauss–Newton with Levenberg–Marquardt damping, and Newton steps
    /// where Gauss–Newton converges slowly (`newton=False`: plain Gauss–Newton). Returns
    /// an `Estimate`.
    ///
    /// `attitude` (N, 3): the attitude sensor's readings, rotation vectors of its frame in
    /// F (the platform's measured orientation for the default mount); `tilt` (N, 2): the
    /// inclinometer's roll and pitch [rad]. NaN marks a missing reading. A robot whose file
    /// has no such sensor is given one with the default σ (0.5° attitude, 0.1° tilt) and
    /// the identity mount; `sigma_attitude` (one value or 3, about the platform's x, y, z)
    /// and `sigma_tilt` (one or 2) replace the σ [rad]. Spatial rigid bodies only.
    ///
    /// `x0` (dof,) or (N, dof): the start. None: no prior pose; the first sample (every
    /// sample with `warm_start=False`, and a sample after a failed one) is solved from
    /// starts built from its measurements (cable lines, multilateration; up to 21 solves,
    /// the best fitting minimum kept), the others warm-started.
    ///
    /// `loss`: "squared" (eq. 19), "huber" or "cauchy" — a robust loss on each normalised
    /// residual, solved by iteratively reweighted Gauss–Newton from the least-squares pose;
    /// `loss_scale` its threshold in units of σ (default 1.345 for Huber, 2.385 for
    /// Cauchy). The result's `weights` are each measurement's final weight and `flagged`
    /// those below a 5σ residual's weight (docs/conventions.md §Robust loss).
    #[pyo3(signature = (lengths=None, angles=None, *, attitude=None, tilt=None, x0=None, method="fusion", sigma_length=None, sigma_angle=None, sigma_attitude=None, sigma_tilt=None, max_iter=50, tol=None, cost_tol=None, newton=true, warm_start=true, on_error="raise", loss="squared", loss_scale=None))]
    #[allow(clippy::too_many_arguments)]
    fn estimate(
        &self,
        py: Python<'_>,
        lengths: Option<&Bound<'_, PyAny>>,
        angles: Option<&Bound<'_, PyAny>>,
        attitude: Option<&Bound<'_, PyAny>>,
        tilt: Option<&Bound<'_, PyAny>>,
        x0: Option<&Bound<'_, PyAny>>,
        method: &str,
        sigma_length: Option<f64>,
        sigma_angle: Option<f64>,
        sigma_attitude: Option<&Bound<'_, PyAny>>,
        sigma_tilt: Option<&Bound<'_, PyAny>>,
        max_iter: usize,
        tol: Option<f64>,
        cost_tol: Option<f64>,
        newton: bool,
        warm_start: bool,
        on_error: &str,
        loss: &str,
        loss_scale: Option<f64>,
    ) -> PyResult<Estimate> {
        let given = EstimatorArgs {
            lengths,
            angles,
            x0,
            method,
            sigma_length,
            sigma_angle,
            on_error,
            platform: PlatformArgs {
                attitude,
                tilt,
                sigma_attitude,
                sigma_tilt,
            },
        };
        let solve = SolveArgs {
            max_iter,
            tol,
            cost_tol,
            newton,
            warm_start,
            loss,
            loss_scale,
        };
        self.estimate_impl(py, given, solve)
    }

    /// Track the pose through the samples with the tracking filter (docs/conventions.md
    /// §Tracking filter): an error-state Kalman filter over pose and velocity with a
    /// constant-velocity model, the same measurements as `estimate`, each gated by a χ²
    /// test of its innovation. `times` (N,) seconds, not decreasing; `process_noise` σ of
    /// the acceleration, a float or (m/s², rad/s²), default (1, 1). Returns a dict of
    /// `poses` (N, dof), `velocities` (N, dof), `covariances` (N, 2 dof, 2 dof) of
    /// [pose error; velocity], `rejected` (N, M, 3) bool, `rejected_attitude` and
    /// `rejected_tilt` (N,) bool, `used` (N,), `status` and `errors` (lists of N).
    /// `attitude`, `tilt`, `sigma_attitude` and `sigma_tilt` as in `estimate`.
    #[pyo3(signature = (lengths=None, angles=None, *, times, attitude=None, tilt=None, x0=None, method="fusion", sigma_length=None, sigma_angle=None, sigma_attitude=None, sigma_tilt=None, process_noise=None, gate_probability=Some(0.9999), reinit_after=5, on_error="raise"),
        // pyo3 renders the `Some(0.9999)` default as `...`; say the value.
        text_signature = "(self, /, lengths=None, angles=None, *, times, attitude=None, tilt=None, x0=None, method='fusion', sigma_length=None, sigma_angle=None, sigma_attitude=None, sigma_tilt=None, process_noise=None, gate_probability=0.9999, reinit_after=5, on_error='raise')")]
    #[allow(clippy::too_many_arguments)]
    fn filter<'py>(
        &self,
        py: Python<'py>,
        lengths: Option<&Bound<'py, PyAny>>,
        angles: Option<&Bound<'py, PyAny>>,
        times: &Bound<'py, PyAny>,
        attitude: Option<&Bound<'py, PyAny>>,
        tilt: Option<&Bound<'py, PyAny>>,
        x0: Option<&Bound<'py, PyAny>>,
        method: &str,
        sigma_length: Option<f64>,
        sigma_angle: Option<f64>,
        sigma_attitude: Option<&Bound<'py, PyAny>>,
        sigma_tilt: Option<&Bound<'py, PyAny>>,
        process_noise: Option<&Bound<'py, PyAny>>,
        gate_probability: Option<f64>,
        reinit_after: usize,
        on_error: &str,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let given = EstimatorArgs {
            lengths,
            angles,
            x0,
            method,
            sigma_length,
            sigma_angle,
            on_error,
            platform: PlatformArgs {
                attitude,
                tilt,
                sigma_attitude,
                sigma_tilt,
            },
        };
        let track = TrackArgs {
            times,
            process_noise,
            gate_probability,
            reinit_after,
        };
        self.filter_impl(py, given, track, false)
    }

    /// The constant time offset τ between the length and the angle stream of a log
    /// (docs/conventions.md §Time offset between streams): an angle stamped t was read at
    /// length time t − τ. `lengths` (S_L, m) at `length_times` (S_L,), `angles` (S_A, m, 2)
    /// or (S_A, m) planar at `angle_times` (S_A,), seconds, increasing; |τ| ≤ `max_offset`.
    /// Returns `offset`, `sigma` [s], `cost`, `samples`, `evaluations`.
    #[pyo3(signature = (lengths, angles, *, length_times, angle_times, max_offset=0.1))]
    fn time_offset<'py>(
        &self,
        py: Python<'py>,
        lengths: &Bound<'py, PyAny>,
        angles: &Bound<'py, PyAny>,
        length_times: &Bound<'py, PyAny>,
        angle_times: &Bound<'py, PyAny>,
        max_offset: f64,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let args = TimeOffsetArgs {
            lengths,
            angles,
            length_times,
            angle_times,
            max_offset,
        };
        self.time_offset_impl(py, args)
    }

    /// The fixed-interval smoother (docs/conventions.md §Tracking filter): `filter` run
    /// forwards, then one Rauch–Tung–Striebel pass backwards over its linearisations, so
    /// each estimate uses every sample of its segment (a re-initialisation starts a new
    /// one). Same arguments and result as `filter`; `status`, `used` and `rejected` are the
    /// filter's.
    #[pyo3(signature = (lengths=None, angles=None, *, times, attitude=None, tilt=None, x0=None, method="fusion", sigma_length=None, sigma_angle=None, sigma_attitude=None, sigma_tilt=None, process_noise=None, gate_probability=Some(0.9999), reinit_after=5, on_error="raise"),
        // pyo3 renders the `Some(0.9999)` default as `...`; say the value.
        text_signature = "(self, /, lengths=None, angles=None, *, times, attitude=None, tilt=None, x0=None, method='fusion', sigma_length=None, sigma_angle=None, sigma_attitude=None, sigma_tilt=None, process_noise=None, gate_probability=0.9999, reinit_after=5, on_error='raise')")]
    #[allow(clippy::too_many_arguments)]
    fn smooth<'py>(
        &self,
        py: Python<'py>,
        lengths: Option<&Bound<'py, PyAny>>,
        angles: Option<&Bound<'py, PyAny>>,
        times: &Bound<'py, PyAny>,
        attitude: Option<&Bound<'py, PyAny>>,
        tilt: Option<&Bound<'py, PyAny>>,
        x0: Option<&Bound<'py, PyAny>>,
        method: &str,
        sigma_length: Option<f64>,
        sigma_angle: Option<f64>,
        sigma_attitude: Option<&Bound<'py, PyAny>>,
        sigma_tilt: Option<&Bound<'py, PyAny>>,
        process_noise: Option<&Bound<'py, PyAny>>,
        gate_probability: Option<f64>,
        reinit_after: usize,
        on_error: &str,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let given = EstimatorArgs {
            lengths,
            angles,
            x0,
            method,
            sigma_length,
            sigma_angle,
            on_error,
            platform: PlatformArgs {
                attitude,
                tilt,
                sigma_attitude,
                sigma_tilt,
            },
        };
        let track = TrackArgs {
            times,
            process_noise,
            gate_probability,
            reinit_after,
        };
        self.filter_impl(py, given, track, true)
    }

    /// Closed-form pose of the planar point robot from its first two cables: two-circle
    /// intersection of the lengths (the branch nearest `prior`, else below the anchors)
    /// or, for samples without both lengths, two-line intersection of the angles.
    #[pyo3(signature = (lengths=None, angles=None, *, prior=None, on_error="raise"))]
    fn closed_form<'py>(
        &self,
        py: Python<'py>,
        lengths: Option<&Bound<'py, PyAny>>,
        angles: Option<&Bound<'py, PyAny>>,
        prior: Option<&Bound<'py, PyAny>>,
        on_error: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.closed_form_impl(py, lengths, angles, prior, raises(on_error)?)
    }

    /// Bounding box `[lo, hi]` (dof, 2) of the linearised pose-error region of eq. (21) at
    /// `pose`, for measurement errors within `length_bound` [m] and `angle_bound` [rad]
    /// (a number b for ±b, or a pair (lo, hi)); orientation in twist coordinates.
    /// `box_method`: "auto" (the exact polygon for 2-DOF robots, LPs otherwise) or "lp"
    /// (clarabel LPs for every model); both give the same box.
    #[pyo3(signature = (pose, length_bound=None, angle_bound=None, method="fusion", *, box_method="auto"))]
    #[pyo3(
        text_signature = "($self, pose, length_bound=0.02, angle_bound=0.031415926535897934, method='fusion', *, box_method='auto')"
    )]
    fn error_box<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        length_bound: Option<&Bound<'py, PyAny>>,
        angle_bound: Option<&Bound<'py, PyAny>>,
        method: &str,
        box_method: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (l, a) = default_bounds(py, length_bound, angle_bound)?;
        let m = crate::analysis::box_method(box_method)?;
        self.region_impl(py, pose, &l, &a, method, Some(m))
    }

    /// The exact error region of eq. (21) of a 2-DOF (planar point) robot at `pose`: its
    /// vertices (V, 2), counter-clockwise.
    #[pyo3(signature = (pose, length_bound=None, angle_bound=None, method="fusion"))]
    #[pyo3(
        text_signature = "($self, pose, length_bound=0.02, angle_bound=0.031415926535897934, method='fusion')"
    )]
    fn error_polygon<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        length_bound: Option<&Bound<'py, PyAny>>,
        angle_bound: Option<&Bound<'py, PyAny>>,
        method: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (l, a) = default_bounds(py, length_bound, angle_bound)?;
        self.region_impl(py, pose, &l, &a, method, None)
    }

    /// Minimum-2-norm cable tensions (m,) [N] within `[t_min, t_max]` holding the platform of
    /// `mass` [kg] at `pose` against gravity (−Y planar, −Z spatial) and an `external`
    /// wrench in F (`[f; m]`, or the model's components). `com`: centre of mass in the
    /// platform frame. `t_min`, `t_max`: one value for every cable, or one per cable; a
    /// cable with `t_min` / `t_max` in the robot file has those unless given per cable here.
    /// An infeasible pose raises `InfeasiblePoseError` (see its `reason`).
    #[pyo3(signature = (pose, mass, t_min=None, t_max=None, com=None, external=None, gravity=STANDARD_GRAVITY))]
    #[allow(clippy::too_many_arguments)]
    fn tensions<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        mass: f64,
        t_min: Option<&Bound<'py, PyAny>>,
        t_max: Option<&Bound<'py, PyAny>>,
        com: Option<&Bound<'py, PyAny>>,
        external: Option<&Bound<'py, PyAny>>,
        gravity: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let args = StaticsArgs {
            mass,
            t_min,
            t_max,
            com,
            external,
            gravity,
        };
        self.tensions_impl(py, pose, args)
    }

    /// Whether tensions within `[t_min, t_max]` hold the platform at `pose` (see `tensions`).
    #[pyo3(signature = (pose, mass, t_min=None, t_max=None, com=None, external=None, gravity=STANDARD_GRAVITY))]
    #[allow(clippy::too_many_arguments)]
    fn is_feasible(
        &self,
        py: Python<'_>,
        pose: &Bound<'_, PyAny>,
        mass: f64,
        t_min: Option<&Bound<'_, PyAny>>,
        t_max: Option<&Bound<'_, PyAny>>,
        com: Option<&Bound<'_, PyAny>>,
        external: Option<&Bound<'_, PyAny>>,
        gravity: f64,
    ) -> PyResult<bool> {
        let args = StaticsArgs {
            mass,
            t_min,
            t_max,
            com,
            external,
            gravity,
        };
        self.is_feasible_impl(py, pose, args)
    }

    fn __repr__(&self) -> String {
        let name = self
            .inner
            .description()
            .name
            .as_deref()
            .map(|n| format!(" {n:?}"))
            .unwrap_or_default();
        format!(
            "<cdpm.Robot{name} {} with {} cables>",
            self.inner.model().name(),
            self.inner.cables()
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Robot>()
            .is_ok_and(|o| o.get().inner.description() == self.inner.description())
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py.import("cdpm._cdpm")?.getattr("_robot_from_json")?;
        let args = PyTuple::new(py, [self.inner.description().to_json_string()])?;
        PyTuple::new(py, [f.into_any(), args.into_any()])
    }
}
