//! `Robot.estimate` and `Robot.closed_form`: batch calls that convert the arrays once,
//! release the GIL, and let `DynRobot` loop over the samples.

use cdpm_analysis::Readings;
use std::borrow::Cow;

use cdpm_analysis::{BatchInput, BatchOutput, DynRobot};
use cdpm_core::{
    CoreError, DEFAULT_CAUCHY, DEFAULT_HUBER, Loss, Method, PoseModel, SolverOptions, Termination,
    cost_fits,
};
use pyo3::prelude::*;

use crate::arrays::{
    F64Array, batch, batch_shape, read, reject_inf, require_finite, require_positive, to_numpy,
    to_numpy_of,
};
use crate::describe::parse_method;
use crate::errors::{Error, Result};
use crate::robot::Robot;

/// The result of `Robot.estimate`: one entry per sample (the leading axis is dropped when
/// a single sample was given).
#[pyclass(module = "cdpm", frozen, name = "Estimate")]
pub struct Estimate {
    /// (N, dof) estimated poses; NaN where a sample failed.
    #[pyo3(get)]
    poses: Py<PyAny>,
    /// (N,) bool: the solver met a tolerance.
    #[pyo3(get)]
    converged: Py<PyAny>,
    /// (N,) int64 iterations taken.
    #[pyo3(get)]
    iterations: Py<PyAny>,
    /// (N,) final weighted cost ‖W (z − h(x))‖² of eq. (19).
    #[pyo3(get)]
    cost: Py<PyAny>,
    /// (N, dof, dof) pose covariance (AᵀW²A)⁻¹, orientation in twist coordinates.
    #[pyo3(get)]
    covariance: Py<PyAny>,
    /// (N,) bool: converged to a cost that noise at the robot's σ explains (χ² test at
    /// p = 0.999, `SolveReport::consistent`).
    #[pyo3(get)]
    consistent: Py<PyAny>,
    /// (N, M, 3) normalised residuals w (z − h(x)) at the estimate, [length, θ, φ] per
    /// cable; NaN for a measurement not in use and for a failed sample.
    #[pyo3(get)]
    residuals: Py<PyAny>,
    /// (N, 3) normalised attitude residuals (about the platform's x, y, z axes); NaN where
    /// a sample had no attitude reading in use or failed.
    #[pyo3(get)]
    attitude_residuals: Py<PyAny>,
    /// (N, 2) normalised tilt residuals (roll, pitch); NaN as `attitude_residuals`.
    #[pyo3(get)]
    tilt_residuals: Py<PyAny>,
    /// (N, M, 3) final weights ψ(e)/e of the loss at the estimate, laid out and NaN as
    /// `residuals` (1 for loss="squared"; docs/conventions.md §Robust loss).
    #[pyo3(get)]
    weights: Py<PyAny>,
    /// (N, M, 3) bool: the measurements the loss flags (weight below a 5σ residual's).
    #[pyo3(get)]
    flagged: Py<PyAny>,
    /// (N, 3) and (N, 2) weights of the attitude and tilt rows, NaN as their residuals.
    #[pyo3(get)]
    attitude_weights: Py<PyAny>,
    #[pyo3(get)]
    tilt_weights: Py<PyAny>,
    /// (N,) int64: distinct minima that fit a sample solved from nothing (no `x0`: the
    /// first sample, or every one without `warm_start`); more than 1 means the
    /// measurements admit other exact solutions (docs/conventions.md §Starts from
    /// nothing). 0 for a warm-started or failed sample.
    #[pyo3(get)]
    minima: Py<PyAny>,
    /// The loss used: "squared", "huber" or "cauchy".
    #[pyo3(get)]
    loss: &'static str,
    /// The estimator used.
    #[pyo3(get)]
    method: &'static str,
    termination: Vec<Option<Termination>>,
    errors: Vec<Option<CoreError>>,
    /// The batch's costs and measurement counts, for `fits`.
    costs: Vec<f64>,
    measurements: Vec<u32>,
    dof: usize,
    single: bool,
}

#[pymethods]
impl Estimate {
    /// Why each sample stopped: "step_tolerance", "cost_tolerance", "max_iterations",
    /// "no_descent", "singular", "diverged", or "error" (see `errors`). Built on access.
    #[getter]
    fn termination(&self) -> Vec<&'static str> {
        self.termination
            .iter()
            .map(|t| t.map_or("error", |t| t.name()))
            .collect()
    }

    /// (N,) bool: the cost is at most the p-quantile of χ² with (measurements − dof)
    /// degrees of freedom; false for a failed sample.
    #[pyo3(signature = (p = 0.999))]
    fn fits<'py>(&self, py: Python<'py>, p: f64) -> PyResult<Bound<'py, PyAny>> {
        if !(p > 0.0 && p < 1.0) {
            return Err(Error::value(format!("p: must lie in (0, 1), got {p}")).into());
        }
        let fits: Vec<bool> = (0..self.costs.len())
            .map(|k| {
                self.termination[k].is_some()
                    && cost_fits(self.costs[k], self.measurements[k] as usize, self.dof, p)
            })
            .collect();
        to_numpy_of(py, fits, &batch_shape(self.costs.len(), self.single, &[]))
    }

    /// The error message of each failed sample (None where it was solved).
    #[getter]
    fn errors(&self) -> Vec<Option<String>> {
        self.errors
            .iter()
            .map(|e| e.map(|e| e.to_string()))
            .collect()
    }

    fn __len__(&self) -> usize {
        if self.single {
            1
        } else {
            self.termination.len()
        }
    }

    fn __repr__(&self) -> String {
        let n = self.termination.len();
        let ok = self
            .termination
            .iter()
            .filter(|t| t.is_some_and(|t| t.converged()))
            .count();
        let failed = self.errors.iter().filter(|e| e.is_some()).count();
        format!(
            "<cdpm.Estimate {} of {n} samples: {ok} converged, {failed} failed>",
            self.method
        )
    }
}

/// What to do with samples that cannot be solved.
pub(crate) fn raises(on_error: &str) -> Result<bool> {
    match on_error {
        "raise" => Ok(true),
        "nan" => Ok(false),
        _ => Err(Error::value(format!(
            "on_error: expected 'raise' or 'nan', got {on_error:?}"
        ))),
    }
}

/// Measurements of a batch, split into the `S × M` arrays `BatchInput` takes.
pub(crate) struct Samples {
    pub n: usize,
    pub single: bool,
    pub lengths: Option<Vec<f64>>,
    pub theta: Option<Vec<f64>>,
    pub phi: Option<Vec<f64>>,
    /// `S × 3` attitude and `S × 2` tilt readings.
    pub attitude: Option<Vec<f64>>,
    pub tilt: Option<Vec<f64>>,
}

impl Samples {
    /// The arrays as the analysis crate's estimators and filter take them.
    pub(crate) fn readings(&self) -> Readings<'_> {
        Readings {
            samples: self.n,
            lengths: self.lengths.as_deref(),
            theta: self.theta.as_deref(),
            phi: self.phi.as_deref(),
            attitude: self.attitude.as_deref(),
            tilt: self.tilt.as_deref(),
        }
    }
}

/// The platform-sensor arguments every estimator takes: readings and σ overrides.
#[derive(Clone, Copy, Default)]
pub(crate) struct PlatformArgs<'a, 'py> {
    pub attitude: Option<&'a Bound<'py, PyAny>>,
    pub tilt: Option<&'a Bound<'py, PyAny>>,
    pub sigma_attitude: Option<&'a Bound<'py, PyAny>>,
    pub sigma_tilt: Option<&'a Bound<'py, PyAny>>,
}

/// The keywords `estimate`, `filter` and `smooth` share, as given: the measurement arrays,
/// the start, the estimator, σ overrides and what to do with samples that cannot be solved.
#[derive(Clone, Copy)]
pub(crate) struct EstimatorArgs<'a, 'py> {
    pub lengths: Option<&'a Bound<'py, PyAny>>,
    pub angles: Option<&'a Bound<'py, PyAny>>,
    pub x0: Option<&'a Bound<'py, PyAny>>,
    pub method: &'a str,
    pub sigma_length: Option<f64>,
    pub sigma_angle: Option<f64>,
    pub on_error: &'a str,
    pub platform: PlatformArgs<'a, 'py>,
}

/// The solver keywords of `estimate`.
#[derive(Clone, Copy)]
pub(crate) struct SolveArgs<'a> {
    pub max_iter: usize,
    pub tol: Option<f64>,
    pub cost_tol: Option<f64>,
    pub newton: bool,
    pub warm_start: bool,
    pub loss: &'a str,
    pub loss_scale: Option<f64>,
}

/// A σ argument: one value or `k` (`[rad]`), each finite and > 0.
fn sigmas(obj: Option<&Bound<'_, PyAny>>, name: &str, k: usize) -> PyResult<Option<Vec<f64>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let a = read(obj, name)?;
    if !(a.shape.is_empty() || a.shape == [1] || a.shape == [k]) {
        return Err(Error::shape(format!(
            "{name}: expected one value or {k}, got shape {}",
            crate::arrays::fmt_shape(&a.shape)
        ))
        .into());
    }
    for v in &a.data {
        require_positive(*v, name)?;
    }
    Ok(Some(a.data))
}

/// The measurement arguments every estimator takes (`estimate`, `filter`, `smooth`),
/// converted once: the method, the sample arrays, and the robot with `sigma_length` /
/// `sigma_angle` in place of its file's σ.
pub(crate) struct MeasurementArgs<'a> {
    pub method: Method,
    pub samples: Samples,
    pub robot: Cow<'a, DynRobot>,
    /// Which arrays were given, for error messages ("lengths, angles").
    pub names: &'static str,
}

impl Robot {
    pub(crate) fn measurement_args(
        &self,
        args: &EstimatorArgs<'_, '_>,
    ) -> PyResult<MeasurementArgs<'_>> {
        let method = parse_method(args.method)?;
        let (sigma_length, sigma_angle, platform) =
            (args.sigma_length, args.sigma_angle, args.platform);
        let lengths = args.lengths.filter(|o| !o.is_none());
        let angles = args.angles.filter(|o| !o.is_none());
        match method {
            Method::Lengths if lengths.is_none() => {
                return Err(Error::value("lengths: method='lengths' needs lengths").into());
            }
            Method::Angles if angles.is_none() => {
                return Err(Error::value("angles: method='angles' needs angles").into());
            }
            _ => {}
        }
        self.check_platform_model(&platform)?;
        let mut samples = self.samples(lengths, angles)?;
        self.platform_samples(&platform, &mut samples)?;
        let mut robot = if sigma_length.is_some() || sigma_angle.is_some() {
            for (name, v) in [("sigma_length", sigma_length), ("sigma_angle", sigma_angle)] {
                if let Some(v) = v {
                    require_positive(v, name)?;
                }
            }
            Cow::Owned(
                self.inner
                    .with_sigmas(sigma_length, sigma_angle)
                    .map_err(|e| Error::value(e.to_string()))?,
            )
        } else {
            Cow::Borrowed(&self.inner)
        };
        let sa = sigmas(platform.sigma_attitude, "sigma_attitude", 3)?;
        let st = sigmas(platform.sigma_tilt, "sigma_tilt", 2)?;
        if sa.is_some() || st.is_some() {
            robot = Cow::Owned(
                robot
                    .with_platform_sigmas(sa.as_deref(), st.as_deref())
                    .map_err(|e| Error::value(e.to_string()))?,
            );
        }
        let names = match (lengths.is_some(), angles.is_some()) {
            (true, true) => "lengths, angles",
            (true, false) => "lengths",
            _ => "angles",
        };
        Ok(MeasurementArgs {
            method,
            samples,
            robot,
            names,
        })
    }

    pub(crate) fn samples(
        &self,
        lengths: Option<&Bound<'_, PyAny>>,
        angles: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Samples> {
        let m = self.inner.cables();
        let planar = self.inner.model().is_planar();
        let mut seen: Option<(usize, bool, &str)> = None;
        let mut agree = |n: usize, single: bool, name: &'static str| -> Result<()> {
            match seen {
                Some((n0, s0, first)) if n0 != n || s0 != single => Err(Error::shape(format!(
                    "{name}: {} samples given but {first} has {}",
                    if single {
                        "a single sample".to_string()
                    } else {
                        n.to_string()
                    },
                    if s0 {
                        "a single sample".to_string()
                    } else {
                        n0.to_string()
                    }
                ))),
                _ => {
                    seen = Some((n, single, name));
                    Ok(())
                }
            }
        };
        let mut out = Samples {
            n: 0,
            single: false,
            lengths: None,
            theta: None,
            phi: None,
            attitude: None,
            tilt: None,
        };
        if let Some(obj) = lengths {
            let a = read(obj, "lengths")?;
            let (n, single) = batch(
                &a,
                &[m],
                "lengths",
                &format!("{m} cable lengths per sample"),
            )?;
            reject_inf(&a, "lengths")?;
            agree(n, single, "lengths")?;
            out.lengths = Some(a.data);
        }
        if let Some(obj) = angles {
            let a = read(obj, "angles")?;
            if planar {
                let (n, single) = batch(&a, &[m], "angles", &format!("{m} angles phi per sample"))?;
                reject_inf(&a, "angles")?;
                agree(n, single, "angles")?;
                out.phi = Some(a.data);
            } else {
                let (n, single) = batch(
                    &a,
                    &[m, 2],
                    "angles",
                    &format!("(theta, phi) of {m} cables per sample"),
                )?;
                reject_inf(&a, "angles")?;
                agree(n, single, "angles")?;
                out.theta = Some(a.data.iter().step_by(2).copied().collect());
                out.phi = Some(a.data.iter().skip(1).step_by(2).copied().collect());
            }
        }
        let Some((n, single, _)) = seen else {
            return Err(Error::value("lengths, angles: give at least one of them").into());
        };
        out.n = n;
        out.single = single;
        Ok(out)
    }

    /// Platform readings and σ need a body with an orientation in space.
    fn check_platform_model(&self, p: &PlatformArgs<'_, '_>) -> Result<()> {
        let model = self.inner.model();
        if model == PoseModel::SpatialRigid {
            return Ok(());
        }
        let given = [
            ("attitude", p.attitude),
            ("tilt", p.tilt),
            ("sigma_attitude", p.sigma_attitude),
            ("sigma_tilt", p.sigma_tilt),
        ];
        match given.iter().find(|(_, o)| o.is_some_and(|o| !o.is_none())) {
            Some((name, _)) => Err(Error::value(format!(
                "{name}: a {} robot has no orientation in space; platform attitude and tilt \
                 sensors need a spatial_rigid robot (Robot.spatial with attachments)",
                model.name()
            ))),
            None => Ok(()),
        }
    }

    /// The `(N, 3)` attitude and `(N, 2)` tilt readings (NaN: missing), with as many
    /// samples as the cable arrays.
    fn platform_samples(&self, p: &PlatformArgs<'_, '_>, out: &mut Samples) -> PyResult<()> {
        for (obj, name, k, what) in [
            (p.attitude, "attitude", 3, "a rotation vector per sample"),
            (p.tilt, "tilt", 2, "roll, pitch per sample"),
        ] {
            let Some(obj) = obj.filter(|o| !o.is_none()) else {
                continue;
            };
            let a = read(obj, name)?;
            let (n, single) = batch(&a, &[k], name, what)?;
            reject_inf(&a, name)?;
            if n != out.n || single != out.single {
                let count = |n: usize, single: bool| {
                    if single {
                        "a single sample".to_string()
                    } else {
                        format!("{n} samples")
                    }
                };
                return Err(Error::shape(format!(
                    "{name}: {} given but the cable arrays have {}",
                    count(n, single),
                    count(out.n, out.single)
                ))
                .into());
            }
            if k == 3 {
                out.attitude = Some(a.data);
            } else {
                out.tilt = Some(a.data);
            }
        }
        Ok(())
    }

    /// `x0` as `dof` or `S × dof` values (None: the robot's default start).
    pub(crate) fn start(&self, x0: Option<&Bound<'_, PyAny>>, n: usize) -> PyResult<Vec<f64>> {
        let dof = self.inner.dof();
        let Some(obj) = x0 else {
            return Ok(self.inner.default_initial_pose());
        };
        let a: F64Array = read(obj, "x0")?;
        let ok = a.shape == [dof] || a.shape == [n, dof];
        if !ok {
            return Err(Error::shape(format!(
                "x0: expected shape ({dof},) or ({n}, {dof}) for {n} samples of a {} robot, got {}",
                self.inner.model().name(),
                crate::arrays::fmt_shape(&a.shape)
            ))
            .into());
        }
        require_finite(&a, "x0")?;
        Ok(a.data)
    }
}

/// `loss=` and `loss_scale=` of `Robot.estimate`: the threshold in units of σ, by default
/// the core's (Huber 1.345, Cauchy 2.385).
fn loss_of(name: &str, scale: Option<f64>) -> PyResult<Loss<f64>> {
    if let Some(k) = scale {
        require_positive(k, "loss_scale")?;
    }
    let default = match name {
        "cauchy" => DEFAULT_CAUCHY,
        _ => DEFAULT_HUBER,
    };
    Ok(crate::describe::parse_loss(name, scale.unwrap_or(default))?)
}

fn sample_context(names: &str, k: usize, single: bool) -> String {
    if single {
        names.to_string()
    } else {
        format!("{names} (sample {k})")
    }
}

/// The bodies of `Robot.estimate` and `Robot.closed_form` (their signatures are in
/// `robot_methods.rs`, pyo3 allowing one `#[pymethods]` block per class).
impl Robot {
    pub(crate) fn estimate_impl(
        &self,
        py: Python<'_>,
        given: EstimatorArgs<'_, '_>,
        solve: SolveArgs<'_>,
    ) -> PyResult<Estimate> {
        let raise = raises(given.on_error)?;
        let args = self.measurement_args(&given)?;
        let (method_name, s) = (args.method, &args.samples);
        // No x0: no prior pose (a cold solve), not the default start.
        let x0 = match given.x0 {
            Some(_) => self.start(given.x0, s.n)?,
            None => Vec::new(),
        };
        let defaults = SolverOptions::<f64>::default();
        let mut options = defaults;
        if solve.max_iter == 0 {
            return Err(Error::value("max_iter: must be at least 1").into());
        }
        options.max_iterations = solve.max_iter;
        options.newton = solve.newton;
        options.loss = loss_of(solve.loss, solve.loss_scale)?;
        for (name, v, slot) in [
            ("tol", solve.tol, &mut options.step_tolerance),
            ("cost_tol", solve.cost_tol, &mut options.cost_tolerance),
        ] {
            if let Some(v) = v {
                require_positive(v, name)?;
                *slot = v;
            }
        }
        let robot = args.robot.as_ref();
        let input = BatchInput {
            readings: s.readings(),
            x0: &x0,
            warm_start: solve.warm_start,
            method: method_name,
            options,
        };
        let out: BatchOutput = py.detach(|| robot.estimate(&input)).map_err(Error::from)?;
        if let Some((k, e)) = out.first_error().filter(|_| raise) {
            return Err(Error::core(e, &sample_context(args.names, k, s.single)).into());
        }
        let dof = self.inner.dof();
        let with = |item: &[usize]| batch_shape(s.n, s.single, item);
        let converged: Vec<bool> = (0..s.n).map(|k| out.converged(k)).collect();
        let consistent: Vec<bool> = (0..s.n).map(|k| robot.consistent(&out, k)).collect();
        let m = self.inner.cables();
        let iterations: Vec<i64> = out.iterations.iter().map(|&i| i64::from(i)).collect();
        let minima: Vec<i64> = out.minima.iter().map(|&i| i64::from(i)).collect();
        Ok(Estimate {
            poses: to_numpy(py, out.poses, &with(&[dof]))?.unbind(),
            converged: to_numpy_of(py, converged, &with(&[]))?.unbind(),
            iterations: to_numpy_of(py, iterations, &with(&[]))?.unbind(),
            cost: to_numpy(py, out.cost.clone(), &with(&[]))?.unbind(),
            covariance: to_numpy(py, out.covariance, &with(&[dof, dof]))?.unbind(),
            consistent: to_numpy_of(py, consistent, &with(&[]))?.unbind(),
            residuals: to_numpy(py, out.residuals, &with(&[m, 3]))?.unbind(),
            attitude_residuals: to_numpy(py, out.attitude_residuals, &with(&[3]))?.unbind(),
            tilt_residuals: to_numpy(py, out.tilt_residuals, &with(&[2]))?.unbind(),
            weights: to_numpy(py, out.weights, &with(&[m, 3]))?.unbind(),
            flagged: to_numpy_of(py, out.flagged, &with(&[m, 3]))?.unbind(),
            attitude_weights: to_numpy(py, out.attitude_weights, &with(&[3]))?.unbind(),
            tilt_weights: to_numpy(py, out.tilt_weights, &with(&[2]))?.unbind(),
            minima: to_numpy_of(py, minima, &with(&[]))?.unbind(),
            loss: match options.loss {
                Loss::Squared => "squared",
                Loss::Huber(_) => "huber",
                Loss::Cauchy(_) => "cauchy",
            },
            method: method_name.name(),
            termination: out.termination,
            errors: out.errors,
            costs: out.cost,
            measurements: out.measurements,
            dof,
            single: s.single,
        })
    }

    pub(crate) fn closed_form_impl<'py>(
        &self,
        py: Python<'py>,
        lengths: Option<&Bound<'py, PyAny>>,
        angles: Option<&Bound<'py, PyAny>>,
        prior: Option<&Bound<'py, PyAny>>,
        raise: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        if self.inner.model() != PoseModel::PlanarPoint {
            return Err(Error::value(format!(
                "robot: closed forms exist for planar_point robots, not {}",
                self.inner.model().name()
            ))
            .into());
        }
        let lengths = lengths.filter(|o| !o.is_none());
        let angles = angles.filter(|o| !o.is_none());
        let s = self.samples(lengths, angles)?;
        let prior = prior
            .filter(|o| !o.is_none())
            .map(|p| self.start(Some(p), s.n))
            .transpose()?;
        let m = self.inner.cables();
        let pair = |a: &Option<Vec<f64>>, k: usize| {
            a.as_ref()
                .map(|v| [v[k * m], v[k * m + 1]])
                .filter(|p| p.iter().all(|x| x.is_finite()))
        };
        let solve = || -> std::result::Result<Vec<f64>, (usize, Error)> {
            let mut out = Vec::with_capacity(2 * s.n);
            for k in 0..s.n {
                let pk = prior.as_ref().map(|p| {
                    if p.len() == 2 {
                        &p[..]
                    } else {
                        &p[2 * k..2 * k + 2]
                    }
                });
                let (l, a) = (pair(&s.lengths, k), pair(&s.phi, k));
                let r = match (l, a) {
                    (None, None) => Err(Error::new(
                        crate::errors::Kind::Solve,
                        "no sample has both lengths or both angles of cables 0 and 1",
                    )),
                    _ => self
                        .inner
                        .closed_form(l, a, pk)
                        .map_err(|e| Error::any(e, "")),
                };
                match r {
                    Ok(p) => out.extend(p),
                    Err(e) if raise => return Err((k, e)),
                    Err(_) => out.extend([f64::NAN; 2]),
                }
            }
            Ok(out)
        };
        let out = py.detach(solve).map_err(|(k, e)| {
            let msg = e.message.trim_start_matches(": ").to_string();
            Error::new(
                e.kind,
                format!("{}: {msg}", sample_context("lengths/angles", k, s.single)),
            )
        })?;
        to_numpy(py, out, &batch_shape(s.n, s.single, &[2]))
    }
}
