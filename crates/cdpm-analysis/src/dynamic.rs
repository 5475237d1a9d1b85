//! Robots whose cable count and pose model are known only at run time (robot files,
//! Python, the CLI). A [`DynRobot`] wraps a core `Robot<f64, M, N>` behind one trait
//! object, so the inner loops stay monomorphised: the dispatch happens once per batch.

use nalgebra::{DMatrix, Matrix3, SVector, Vector3};

#[cfg(doc)]
use cdpm_core::SolveReport;
use cdpm_core::{
    CoreError, FIT_PROBABILITY, Loss, Measurement, Measurements, Method, Pose, PoseModel, Robot,
    SolverOptions, Termination, cost_fits,
};

mod observability;
mod platform;
mod stream;

pub use platform::PlatformReadings;
pub use stream::FilterStream;

use crate::regions::{self, ErrorBounds, MapEntry, MapOptions, RegionError, RowSet};
use crate::robot_file::{RobotDescription, RobotFileError};
use crate::samples::Readings;
use crate::statics::{self, StaticsError, StaticsParams};
use crate::tracking::{FilterInput, FilterOutput};

pub use crate::robot_file::{MAX_CABLES, MIN_CABLES};

/// A batch of samples for [`DynRobot::estimate`]: their readings and how to solve them.
#[derive(Debug, Clone, Copy)]
pub struct BatchInput<'a> {
    pub readings: Readings<'a>,
    /// Initial pose: `N` values (one start for all), `S × N` (one per sample), or none
    /// (empty): no prior pose, each sample without a warm start is solved by
    /// [`Robot::solve_cold`].
    pub x0: &'a [f64],
    /// Start each sample from the previous converged estimate (the first from `x0`).
    pub warm_start: bool,
    pub method: Method,
    pub options: SolverOptions<f64>,
}

impl<'a> BatchInput<'a> {
    /// Fusion of `readings` from `x0`, each sample started from the previous estimate,
    /// with the default solver options: how calibration and the time-offset search solve
    /// their samples.
    pub fn fusion(readings: Readings<'a>, x0: &'a [f64]) -> Self {
        BatchInput {
            readings,
            x0,
            warm_start: true,
            method: Method::Fusion,
            options: SolverOptions::default(),
        }
    }
}

/// Index of a cable's measurement in the `[length, θ, φ]`-per-cable arrays of this module
/// (measurements, residuals, weights): `3 cable + k`, k = 0 length, 1 θ, 2 φ.
pub fn slot(cable: usize, m: Measurement) -> usize {
    3 * cable
        + match m {
            Measurement::Length => 0,
            Measurement::Theta => 1,
            Measurement::Phi => 2,
        }
}

/// Results of a batch, one entry per sample (`S × N` poses, `S × N × N` covariances).
/// A sample that failed has NaN pose, cost and covariance and its error in `errors`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BatchOutput {
    pub poses: Vec<f64>,
    pub termination: Vec<Option<Termination>>,
    pub iterations: Vec<u32>,
    pub cost: Vec<f64>,
    pub covariance: Vec<f64>,
    pub errors: Vec<Option<CoreError>>,
    /// Measurements the solve used (0 when the sample failed).
    pub measurements: Vec<u32>,
    /// Normalised residuals `w (z − h(x))` at the estimate ([`Robot::residuals`]), `S × M × 3`
    /// (`[length, θ, φ]` per cable, as [`DynRobot::measure`]); NaN for a measurement not in
    /// use and for every measurement of a failed sample.
    pub residuals: Vec<f64>,
    /// `S × 3` normalised attitude residuals (about the platform's x, y, z axes), NaN
    /// where the sample has no attitude reading in use or failed.
    pub attitude_residuals: Vec<f64>,
    /// `S × 2` normalised tilt residuals (roll, pitch), NaN as `attitude_residuals`.
    pub tilt_residuals: Vec<f64>,
    /// The final weights `ψ(e)/e` of the options' loss at the estimate
    /// ([`cdpm_core::Weights`], docs/conventions.md §Robust loss), laid out and NaN as
    /// `residuals`; 1 for the squared loss.
    pub weights: Vec<f64>,
    /// `S × 3` attitude and `S × 2` tilt weights, NaN as their residuals.
    pub attitude_weights: Vec<f64>,
    pub tilt_weights: Vec<f64>,
    /// The measurements the loss flags (weight below a 5σ residual's), laid out as
    /// `residuals`, then the attitude and tilt rows as theirs.
    pub flagged: Vec<bool>,
    pub attitude_flagged: Vec<bool>,
    pub tilt_flagged: Vec<bool>,
    /// Distinct minima that fit the sample, from a solve from nothing
    /// ([`cdpm_core::ColdSolve::minima`]: more than 1, the measurements admit other exact
    /// solutions); 0 for a warm-started or failed sample (no search was made).
    pub minima: Vec<u32>,
}

impl BatchOutput {
    /// Whether sample `k` converged (false for a `k` out of range).
    pub fn converged(&self, k: usize) -> bool {
        self.termination
            .get(k)
            .is_some_and(|t| t.is_some_and(|t| t.converged()))
    }

    /// [`SolveReport::fits`] of sample `k`, for a pose of `dof` degrees of freedom; false
    /// for a failed sample or a `k` out of range.
    pub fn fits(&self, k: usize, dof: usize, p: f64) -> bool {
        match (
            self.termination.get(k),
            self.cost.get(k),
            self.measurements.get(k),
        ) {
            (Some(Some(_)), Some(&c), Some(&m)) => cost_fits(c, m as usize, dof, p),
            _ => false,
        }
    }

    /// The measurement of sample `k` with the largest |normalised residual|: cable, sensor
    /// and signed residual (`m` cables); `None` for a failed sample.
    pub fn worst_residual(&self, k: usize, m: usize) -> Option<(usize, Measurement, f64)> {
        let r = self.residuals.get(k * 3 * m..(k + 1) * 3 * m)?;
        let mut best: Option<(usize, Measurement, f64)> = None;
        for (j, &v) in r.iter().enumerate() {
            if v.is_finite() && best.is_none_or(|(_, _, b)| v.abs() > b.abs()) {
                best = Some((j / 3, Measurement::ALL[j % 3], v));
            }
        }
        best
    }
    /// Number of flagged measurements of sample `k` (cable measurements and platform rows).
    pub fn flagged_count(&self, k: usize, m: usize) -> usize {
        let count = |v: &[bool], n: usize| {
            v.get(k * n..(k + 1) * n)
                .map_or(0, |f| f.iter().filter(|&&f| f).count())
        };
        count(&self.flagged, 3 * m)
            + count(&self.attitude_flagged, 3)
            + count(&self.tilt_flagged, 2)
    }

    /// The first failed sample and its error.
    pub fn first_error(&self) -> Option<(usize, CoreError)> {
        self.errors
            .iter()
            .enumerate()
            .find_map(|(k, e)| e.map(|e| (k, e)))
    }
}

/// A shape problem with a batch's arrays.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{argument}: {message}")]
pub struct ShapeError {
    pub argument: &'static str,
    pub message: String,
}

/// The operations the front ends need, implemented once for every `Robot<f64, M, N>`.
trait RobotOps: Send + Sync {
    fn measure(&self, pose: &[f64], out: &mut [f64]) -> Result<(), CoreError>;
    fn measure_platform(&self, pose: &[f64]) -> Result<PlatformReadings, CoreError>;
    fn jacobian_rows(&self, pose: &[f64], method: Method) -> Result<Rows, CoreError>;
    fn estimate(&self, input: &BatchInput, out: &mut BatchOutput);
    fn filter(
        &self,
        input: &FilterInput,
        smoothed: bool,
        out: &mut FilterOutput,
    ) -> Result<(), CoreError>;
    fn tracking_bytes_per_sample(&self, smoothed: bool) -> usize;
    fn filter_stream(
        &self,
        x0: &[f64],
        options: cdpm_core::FilterOptions<f64>,
    ) -> Result<Box<dyn crate::tracking::FilterStep>, CoreError>;
    fn closed_form(
        &self,
        lengths: Option<[f64; 2]>,
        phi: Option<[f64; 2]>,
        prior: Option<&[f64]>,
    ) -> Result<[f64; 2], CoreError>;
    fn structure(&self, pose: &[f64]) -> Result<Structure, CoreError>;
    fn frames(&self) -> Vec<Matrix3<f64>>;
    fn geometry(&self) -> Geometry;
    fn error_rows(
        &self,
        pose: &[f64],
        method: Method,
        bounds: &ErrorBounds,
    ) -> regions::Result<RowSet>;
    fn workspace_map(
        &self,
        poses: &[f64],
        bounds: &ErrorBounds,
        opts: &MapOptions,
    ) -> regions::Result<Vec<MapEntry>>;
    fn tensions(&self, pose: &[f64], params: &StaticsParams) -> statics::Result<Vec<f64>>;
    fn is_feasible(&self, pose: &[f64], params: &StaticsParams) -> statics::Result<bool>;
}

/// The robot's geometry as built: anchors `a_i`, anchor frames `Q_Ai` (defaults resolved)
/// and attachments `r_i`, all in 3-D.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    pub anchors: Vec<Vector3<f64>>,
    pub frames: Vec<Matrix3<f64>>,
    pub attachments: Vec<Vector3<f64>>,
}

/// Rows of `A` (eq. 22) in use at one pose, with what each row measures and its weight.
#[derive(Debug, Clone, PartialEq)]
pub struct Rows {
    pub a: DMatrix<f64>,
    pub labels: Vec<(usize, Measurement)>,
    pub weights: Vec<f64>,
    pub predicted: Vec<f64>,
}

/// The geometry at a pose that statics needs: unit cable directions (of the straight part:
/// anchor or pulley tangent point → attachment)
/// and the attachment points in F relative to the platform origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Structure {
    pub directions: Vec<Vector3<f64>>,
    pub lever_arms: Vec<Vector3<f64>>,
    /// Where each cable's straight part starts, in F: the anchor, or the swivel pulley's
    /// tangent point (docs/conventions.md §Swivel pulleys).
    pub exits: Vec<Vector3<f64>>,
}

fn pose_of<const N: usize>(model: PoseModel, x: &[f64]) -> Result<Pose<f64>, CoreError> {
    let v = SVector::<f64, N>::from_column_slice(&x[..N]);
    Pose::from_coordinates(model, &v)
}

/// Appends the `3 × M` normalised residuals of `z` at `pose` (NaN where not in use, and all
/// NaN where they cannot be computed), and returns the platform's (attitude, then tilt; NaN
/// where not in use).
fn push_residuals<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    z: &Measurements<f64, M>,
    method: Method,
    pose: &Pose<f64>,
    out: &mut Vec<f64>,
) -> [f64; 5] {
    let Ok(r) = robot.residuals(z, method, pose) else {
        out.extend(std::iter::repeat_n(f64::NAN, 3 * M));
        return [f64::NAN; 5];
    };
    for i in 0..M {
        for m in Measurement::ALL {
            out.push(r.get(i, m).unwrap_or(f64::NAN));
        }
    }
    let mut platform = [f64::NAN; 5];
    if r.mask.attitude {
        platform[..3].copy_from_slice(&r.attitude);
    }
    if r.mask.tilt {
        platform[3..].copy_from_slice(&r.tilt);
    }
    platform
}

/// Samples per rayon task of an independent batch: below this, splitting costs more than
/// it saves.
const PARALLEL_MIN_SAMPLES: usize = 8;

/// One solved sample of a batch, before it is appended to the [`BatchOutput`].
struct Solved<const M: usize, const N: usize> {
    result: Result<(Pose<f64>, cdpm_core::SolveReport<f64, N>), CoreError>,
    coordinates: SVector<f64, N>,
    residuals: Vec<f64>,
    platform_residuals: [f64; 5],
    /// [`BatchOutput::minima`] of the sample.
    minima: u32,
}

/// Solves sample `k` of `input` from `start`.
fn solve_sample<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    input: &BatchInput,
    k: usize,
    start: Result<Option<Pose<f64>>, CoreError>,
) -> Solved<M, N> {
    let z = input.readings.at(robot, k);
    let mut minima = 0;
    let result = start.and_then(|start| match start {
        Some(s) => robot.solve(&z, input.method, &s, &input.options),
        None => robot.solve_cold(&z, input.method, &input.options).map(|c| {
            minima = c.minima as u32;
            (c.pose, c.report)
        }),
    });
    let mut residuals = Vec::with_capacity(3 * M);
    let mut platform_residuals = [f64::NAN; 5];
    let coordinates = match &result {
        Ok((pose, _)) => {
            platform_residuals = push_residuals(robot, &z, input.method, pose, &mut residuals);
            robot.coordinates(pose)
        }
        Err(_) => {
            residuals.extend(std::iter::repeat_n(f64::NAN, 3 * M));
            SVector::repeat(f64::NAN)
        }
    };
    Solved {
        result,
        coordinates,
        residuals,
        platform_residuals,
        minima,
    }
}

/// The weight `loss` gives each normalised residual (NaN stays NaN) and its flag.
fn push_weights(
    loss: &Loss<f64>,
    residuals: &[f64],
    weights: &mut Vec<f64>,
    flags: &mut Vec<bool>,
) {
    for &e in residuals {
        let w = if e.is_finite() {
            loss.weight(e)
        } else {
            f64::NAN
        };
        weights.push(w);
        flags.push(e.is_finite() && loss.flags(w));
    }
}

/// Appends one solved sample to `out`.
fn push_solved<const M: usize, const N: usize>(
    out: &mut BatchOutput,
    loss: &Loss<f64>,
    s: Solved<M, N>,
) {
    push_weights(loss, &s.residuals, &mut out.weights, &mut out.flagged);
    push_weights(
        loss,
        &s.platform_residuals[..3],
        &mut out.attitude_weights,
        &mut out.attitude_flagged,
    );
    push_weights(
        loss,
        &s.platform_residuals[3..],
        &mut out.tilt_weights,
        &mut out.tilt_flagged,
    );
    out.residuals.extend(s.residuals);
    out.attitude_residuals
        .extend_from_slice(&s.platform_residuals[..3]);
    out.tilt_residuals
        .extend_from_slice(&s.platform_residuals[3..]);
    out.poses.extend(s.coordinates.iter());
    out.minima.push(if s.result.is_ok() { s.minima } else { 0 });
    match s.result {
        Ok((_, report)) => {
            out.measurements.push(report.measurements as u32);
            out.termination.push(Some(report.termination));
            out.iterations.push(report.iterations as u32);
            out.cost.push(report.cost);
            match report.covariance {
                Some(c) => out.covariance.extend(c.transpose().iter()),
                None => out.covariance.extend(std::iter::repeat_n(f64::NAN, N * N)),
            }
            out.errors.push(None);
        }
        Err(e) => {
            out.measurements.push(0);
            out.termination.push(None);
            out.iterations.push(0);
            out.cost.push(f64::NAN);
            out.covariance.extend(std::iter::repeat_n(f64::NAN, N * N));
            out.errors.push(Some(e));
        }
    }
}

impl<const M: usize, const N: usize> RobotOps for Robot<f64, M, N> {
    fn filter(
        &self,
        input: &FilterInput,
        smoothed: bool,
        out: &mut FilterOutput,
    ) -> Result<(), CoreError> {
        crate::tracking::run(self, input, smoothed, out)
    }

    fn tracking_bytes_per_sample(&self, smoothed: bool) -> usize {
        crate::tracking::bytes_per_sample::<M, N>(smoothed)
    }

    fn filter_stream(
        &self,
        x0: &[f64],
        options: cdpm_core::FilterOptions<f64>,
    ) -> Result<Box<dyn crate::tracking::FilterStep>, CoreError> {
        Ok(Box::new(crate::tracking::Stepper::new(self, x0, options)?))
    }

    fn measure(&self, pose: &[f64], out: &mut [f64]) -> Result<(), CoreError> {
        let p = pose_of::<N>(self.model(), pose)?;
        // As `Robot::measure`: beyond the reach the lengths overflow to inf.
        if p.position.norm() > self.reach() {
            return Err(CoreError::PoseOutOfRange);
        }
        let l = self.lengths(&p);
        let a = self.angles(&p)?;
        for i in 0..M {
            out[3 * i] = l[i];
            out[3 * i + 1] = a[i][0];
            out[3 * i + 2] = a[i][1];
        }
        Ok(())
    }

    fn measure_platform(&self, pose: &[f64]) -> Result<PlatformReadings, CoreError> {
        platform::readings(self, &pose_of::<N>(self.model(), pose)?)
    }

    fn jacobian_rows(&self, pose: &[f64], method: Method) -> Result<Rows, CoreError> {
        let p = pose_of::<N>(self.model(), pose)?;
        if p.position.norm() > self.reach() {
            return Err(CoreError::PoseOutOfRange);
        }
        let mut data = Vec::with_capacity(3 * M * N);
        let mut labels = Vec::new();
        let mut weights = Vec::new();
        let mut predicted = Vec::new();
        self.for_each_row(&p, method, &cdpm_core::Mask::ALL, |i, m, h, w, row| {
            data.extend(row.iter().copied());
            labels.push((i, m));
            weights.push(w);
            predicted.push(h);
        })?;
        let a = DMatrix::from_row_slice(labels.len(), N, &data);
        Ok(Rows {
            a,
            labels,
            weights,
            predicted,
        })
    }

    fn estimate(&self, input: &BatchInput, out: &mut BatchOutput) {
        let per_sample_x0 =
            input.x0.len() == input.readings.samples * N && input.readings.samples > 1;
        // The start of a sample without a warm start: `x0`, or none (a cold solve).
        let cold = |k: usize| {
            if input.x0.is_empty() {
                return Ok(None);
            }
            let off = if per_sample_x0 { k * N } else { 0 };
            pose_of::<N>(self.model(), &input.x0[off..off + N]).map(Some)
        };
        if !input.warm_start {
            // Independent samples: solved on every core. Each sample's arithmetic is the same
            // as on one thread, and `collect` keeps the order, so the output is bit-identical.
            use rayon::prelude::*;
            let solved: Vec<_> = (0..input.readings.samples)
                .into_par_iter()
                .with_min_len(PARALLEL_MIN_SAMPLES)
                .map(|k| solve_sample(self, input, k, cold(k)))
                .collect();
            for s in solved {
                push_solved(out, &input.options.loss, s);
            }
            return;
        }
        // A warm-started sequence: each start is the previous converged estimate.
        let mut last_good: Option<Pose<f64>> = None;
        for k in 0..input.readings.samples {
            let start = last_good.map_or_else(|| cold(k), |p| Ok(Some(p)));
            let s = solve_sample(self, input, k, start);
            if let Ok((pose, report)) = &s.result
                && report.converged()
            {
                last_good = Some(*pose);
            }
            push_solved(out, &input.options.loss, s);
        }
    }

    fn closed_form(
        &self,
        lengths: Option<[f64; 2]>,
        phi: Option<[f64; 2]>,
        prior: Option<&[f64]>,
    ) -> Result<[f64; 2], CoreError> {
        if self.model() != PoseModel::PlanarPoint {
            return Err(CoreError::InvalidOptions);
        }
        // The closed forms live on Robot<T, M, 2>, and a planar point robot has N = 2: this
        // robot is that type, which `Any` confirms without rebuilding it.
        let r = (self as &dyn std::any::Any)
            .downcast_ref::<Robot<f64, M, 2>>()
            .ok_or(CoreError::InvalidOptions)?;
        let prior = match prior {
            Some(p) => Some(pose_of::<2>(PoseModel::PlanarPoint, p)?),
            None => None,
        };
        let pose = match (lengths, phi) {
            (Some(l), _) => r.circle_intersection(0, 1, l[0], l[1], prior.as_ref())?,
            (None, Some(a)) => r.line_intersection(0, 1, a[0], a[1])?,
            (None, None) => {
                return Err(CoreError::TooFewMeasurements {
                    available: 0,
                    required: 2,
                });
            }
        };
        Ok([pose.position.x, pose.position.y])
    }

    fn geometry(&self) -> Geometry {
        Geometry {
            anchors: self.anchors().to_vec(),
            frames: self.anchor_frames().to_vec(),
            attachments: self.attachments().to_vec(),
        }
    }

    fn structure(&self, pose: &[f64]) -> Result<Structure, CoreError> {
        let p = pose_of::<N>(self.model(), pose)?;
        let mut directions = Vec::with_capacity(M);
        let mut lever_arms = Vec::with_capacity(M);
        let mut exits = Vec::with_capacity(M);
        for i in 0..M {
            let g = self.cable(i, &p)?;
            if !g.pulley_defined() {
                return Err(CoreError::DegenerateGeometry {
                    cable: i,
                    kind: cdpm_core::Degeneracy::PulleyUndefined,
                });
            }
            if g.rho <= f64::EPSILON {
                return Err(CoreError::DegenerateGeometry {
                    cable: i,
                    kind: cdpm_core::Degeneracy::ZeroLengthCable,
                });
            }
            // The straight part's direction (docs/conventions.md §Swivel pulleys).
            let d = g.direction(&self.anchor_frames()[i]).unwrap_or(g.u / g.rho);
            // A pulley's straight part ends at the attachment `a + u` and is `free` long.
            let a = self.anchors()[i];
            exits.push(g.pulley.map_or(a, |w| a + g.u - d * w.free));
            directions.push(d);
            lever_arms.push(g.s);
        }
        Ok(Structure {
            directions,
            lever_arms,
            exits,
        })
    }

    fn frames(&self) -> Vec<Matrix3<f64>> {
        self.anchor_frames().to_vec()
    }

    fn error_rows(
        &self,
        pose: &[f64],
        method: Method,
        bounds: &ErrorBounds,
    ) -> regions::Result<RowSet> {
        let p = pose_of::<N>(self.model(), pose)?;
        regions::robot_rows(self, &p, method, bounds)
    }

    fn workspace_map(
        &self,
        poses: &[f64],
        bounds: &ErrorBounds,
        opts: &MapOptions,
    ) -> regions::Result<Vec<MapEntry>> {
        let poses = poses
            .chunks_exact(N)
            .map(|x| pose_of::<N>(self.model(), x))
            .collect::<Result<Vec<_>, _>>()?;
        regions::workspace_map(self, &poses, bounds, opts)
    }

    fn tensions(&self, pose: &[f64], params: &StaticsParams) -> statics::Result<Vec<f64>> {
        statics::tensions(self, &pose_of::<N>(self.model(), pose)?, params)
    }

    fn is_feasible(&self, pose: &[f64], params: &StaticsParams) -> statics::Result<bool> {
        statics::is_feasible(self, &pose_of::<N>(self.model(), pose)?, params)
    }
}

/// A robot read from a description, of any supported cable count and pose model.
pub struct DynRobot {
    desc: RobotDescription,
    ops: Box<dyn RobotOps>,
    warnings: Vec<String>,
}

impl AsRef<RobotDescription> for DynRobot {
    fn as_ref(&self) -> &RobotDescription {
        &self.desc
    }
}

impl std::fmt::Debug for DynRobot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DynRobot")
            .field("description", &self.desc)
            .finish()
    }
}

impl Clone for DynRobot {
    fn clone(&self) -> Self {
        // The description was validated and checked when `self` was built: rebuilding the
        // core robot cannot fail, and the observability verdict is the same.
        DynRobot {
            desc: self.desc.clone(),
            ops: build_ops(&self.desc).expect("a valid description rebuilds"),
            warnings: self.warnings.clone(),
        }
    }
}

fn build<const M: usize, const N: usize>(
    desc: &RobotDescription,
) -> Result<Box<dyn RobotOps>, CoreError> {
    let model = PoseModel::from(desc.model);
    let lift = |v: &[f64]| match v.len() {
        2 => Vector3::new(v[0], v[1], 0.0),
        _ => Vector3::new(v[0], v[1], v[2]),
    };
    let mut anchors = [Vector3::zeros(); M];
    let mut attachments = [Vector3::zeros(); M];
    let mut sensors = [cdpm_core::CableSensors {
        length: None,
        theta: None,
        phi: None,
    }; M];
    let mut frames = [Matrix3::identity(); M];
    let custom_frames = desc.cables.iter().any(|c| c.frame.is_some());
    let defaults = {
        for (i, c) in desc.cables.iter().enumerate() {
            anchors[i] = lift(&c.anchor);
        }
        cdpm_core::default_anchor_frames(&anchors, model.is_planar())
    };
    for (i, c) in desc.cables.iter().enumerate() {
        if let Some(a) = &c.attachment {
            attachments[i] = lift(a);
        }
        frames[i] = match c.frame {
            Some(rows) => Matrix3::from_fn(|r, col| rows[r][col]),
            None => defaults[i],
        };
        sensors[i] = desc.cable_sensors(i);
    }
    let mut radii = [0.0; M];
    for (r, c) in radii.iter_mut().zip(&desc.cables) {
        *r = c.pulley_radius.unwrap_or(0.0);
    }
    let attitude = desc.attitude.as_ref().map(|a| cdpm_core::AttitudeSensor {
        sigma: a
            .sigmas::<3>(crate::robot_file::DEFAULT_SIGMA_ATTITUDE)
            .unwrap_or([f64::NAN; 3]),
        mount: a.mount_rotation(),
    });
    let tilt = desc.tilt.as_ref().map(|t| cdpm_core::TiltSensor {
        sigma: t
            .sigmas::<2>(crate::robot_file::DEFAULT_SIGMA_TILT)
            .unwrap_or([f64::NAN; 2]),
        mount: t.mount_rotation(),
    });
    let robot =
        Robot::<f64, M, N>::new(model, anchors, attachments, custom_frames.then_some(frames))?
            .with_sensors(sensors)?
            .with_alpha(desc.alpha_length, desc.alpha_angle)?
            .with_pulleys(radii)?
            .with_attitude(attitude)?
            .with_tilt(tilt)?;
    Ok(Box::new(robot))
}

macro_rules! dispatch_m {
    ($desc:expr, $n:literal, $($m:literal)*) => {
        match $desc.cables.len() {
            $($m => build::<$m, $n>($desc),)*
            _ => unreachable!("cable count validated against MIN_CABLES..=MAX_CABLES"),
        }
    };
}

/// The core robot of a validated description, monomorphised for its cable count and DOF.
fn build_ops(desc: &RobotDescription) -> Result<Box<dyn RobotOps>, CoreError> {
    match desc.dof() {
        2 => dispatch_m!(desc, 2, 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16),
        3 => dispatch_m!(desc, 3, 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16),
        _ => dispatch_m!(desc, 6, 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16),
    }
}

impl DynRobot {
    /// Build from a description: validate it, build the core robot and check that its
    /// sensors determine the pose (docs/conventions.md §Observability). Geometry that no
    /// estimator can use is an error naming the file, the field and the line; geometry
    /// that only some estimators cannot use is kept in [`Self::warnings`].
    pub fn new(desc: RobotDescription) -> Result<Self, RobotFileError> {
        desc.validate()?;
        let ops = build_ops(&desc).map_err(|e| desc.locate_core_error(e))?;
        let warnings = observability::check(&desc, ops.as_ref())?;
        Ok(DynRobot {
            desc,
            ops,
            warnings,
        })
    }

    /// What the load-time check found degenerate for some estimators (e.g. "lengths
    /// only cannot determine the pose: …"); empty for a well-posed robot. The CLI prints
    /// these, Python raises them as warnings.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The description this robot was built from.
    pub fn description(&self) -> &RobotDescription {
        &self.desc
    }
    /// Number of cables `M`.
    pub fn cables(&self) -> usize {
        self.desc.cables.len()
    }
    /// Degrees of freedom `N`.
    pub fn dof(&self) -> usize {
        self.desc.dof()
    }
    /// The pose model.
    pub fn model(&self) -> PoseModel {
        self.desc.model.into()
    }

    fn check_pose(&self, pose: &[f64], argument: &'static str) -> Result<(), ShapeError> {
        if pose.len() != self.dof() {
            return Err(ShapeError {
                argument,
                message: format!(
                    "a {} pose has {} coordinates, got {}",
                    self.model().name(),
                    self.dof(),
                    pose.len()
                ),
            });
        }
        Ok(())
    }

    /// `h(x)` for every cable: `[ρ_i, θ_i, φ_i]` per cable (M × 3, row-major).
    pub fn measure(&self, pose: &[f64]) -> Result<Vec<f64>, AnyError> {
        self.check_pose(pose, "pose")?;
        let mut out = vec![0.0; 3 * self.cables()];
        self.ops.measure(pose, &mut out)?;
        Ok(out)
    }

    /// `h(x)` of a batch: `poses` is `S × N`, `out` receives `S × M × 3` values
    /// (`[ρ_i, θ_i, φ_i]` per cable). A failure names the sample.
    pub fn measure_batch(&self, poses: &[f64], out: &mut [f64]) -> Result<(), (usize, AnyError)> {
        let (n, m) = (self.dof(), self.cables());
        if !poses.len().is_multiple_of(n) || out.len() != poses.len() / n * 3 * m {
            let e = ShapeError {
                argument: "poses",
                message: format!(
                    "expected a multiple of {n} coordinates with room for 3 × {m} values each"
                ),
            };
            return Err((0, e.into()));
        }
        for (k, (x, o)) in poses
            .chunks_exact(n)
            .zip(out.chunks_exact_mut(3 * m))
            .enumerate()
        {
            self.ops.measure(x, o).map_err(|e| (k, e.into()))?;
        }
        Ok(())
    }

    /// Anchor-frame orientations `Q_Ai` in use (the defaults of `docs/conventions.md` where the
    /// description gives none).
    pub fn anchor_frames(&self) -> Vec<Matrix3<f64>> {
        self.ops.frames()
    }

    /// A start for the solver when the caller has none: identity orientation at the
    /// centroid of the anchors, lowered (against gravity: −Y planar, −Z spatial) by the
    /// anchors' largest distance to that centroid when they all sit at one height (the
    /// paper's robot: `(d/2, −d/2)`), since the platform hangs below them.
    pub fn default_initial_pose(&self) -> Vec<f64> {
        let planar = self.model().is_planar();
        let up = if planar { 1 } else { 2 };
        let pts: Vec<&Vec<f64>> = self.desc.cables.iter().map(|c| &c.anchor).collect();
        let dim = pts[0].len();
        let mut c = vec![0.0; dim];
        for p in &pts {
            for (ck, pk) in c.iter_mut().zip(p.iter()) {
                *ck += pk / pts.len() as f64;
            }
        }
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[up]), hi.max(p[up]))
            });
        let span = pts
            .iter()
            .map(|p| {
                p.iter()
                    .zip(&c)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        if hi - lo <= 1e-9 * span.max(f64::MIN_POSITIVE) {
            c[up] -= span;
        }
        let mut x = vec![0.0; self.dof()];
        match self.model() {
            PoseModel::PlanarPoint | PoseModel::PlanarRigid => x[..2].copy_from_slice(&c[..2]),
            PoseModel::SpatialPoint | PoseModel::SpatialRigid => x[..3].copy_from_slice(&c[..3]),
        }
        x
    }

    /// Rows of `A` (eq. 22) of the measurements the robot has and `method` uses.
    pub fn jacobian(&self, pose: &[f64], method: Method) -> Result<Rows, AnyError> {
        self.check_pose(pose, "pose")?;
        Ok(self.ops.jacobian_rows(pose, method)?)
    }

    /// Anchors, anchor frames (defaults resolved) and attachments, in 3-D.
    pub fn geometry(&self) -> Geometry {
        self.ops.geometry()
    }

    /// The cable directions and lever arms at `pose` (for statics).
    pub fn structure(&self, pose: &[f64]) -> Result<Structure, AnyError> {
        self.check_pose(pose, "pose")?;
        Ok(self.ops.structure(pose)?)
    }

    /// The row set of eq. (21) at `pose`: rows of the sensors `method` uses, bounds from
    /// `bounds` ([`regions::robot_rows`]). `Method::Fusion` is the intersection of the two
    /// single-sensor regions.
    pub fn error_rows(
        &self,
        pose: &[f64],
        method: Method,
        bounds: &ErrorBounds,
    ) -> Result<RowSet, RegionError> {
        self.check_pose(pose, "pose")
            .map_err(|e| RegionError::Dimension(e.to_string()))?;
        self.ops.error_rows(pose, method, bounds)
    }

    /// [`regions::workspace_map`] over `poses` (`S × N`, row-major).
    pub fn workspace_map(
        &self,
        poses: &[f64],
        bounds: &ErrorBounds,
        opts: &MapOptions,
    ) -> Result<Vec<MapEntry>, RegionError> {
        if !poses.len().is_multiple_of(self.dof()) {
            return Err(RegionError::Dimension(format!(
                "poses: expected a multiple of {} coordinates, got {}",
                self.dof(),
                poses.len()
            )));
        }
        self.ops.workspace_map(poses, bounds, opts)
    }

    /// [`statics::tensions`] at `pose`, with [`Self::statics_params`]' limits.
    pub fn tensions(&self, pose: &[f64], params: &StaticsParams) -> Result<Vec<f64>, StaticsError> {
        self.check_pose(pose, "pose")
            .map_err(|e| StaticsError::InvalidParameter(e.to_string()))?;
        self.ops.tensions(pose, &self.statics_params(params))
    }

    /// [`statics::is_feasible`] at `pose`, with [`Self::statics_params`]' limits.
    pub fn is_feasible(&self, pose: &[f64], params: &StaticsParams) -> Result<bool, StaticsError> {
        self.check_pose(pose, "pose")
            .map_err(|e| StaticsError::InvalidParameter(e.to_string()))?;
        self.ops.is_feasible(pose, &self.statics_params(params))
    }

    /// `params` with the robot file's per-cable tension limits (`t_min`, `t_max` of each
    /// `[[cable]]`) for the cables that `params` gives none of its own: a cable's limit is
    /// the one of `params.cable_t_min` / `cable_t_max`, else the file's, else the common
    /// pair.
    pub fn statics_params(&self, params: &StaticsParams) -> StaticsParams {
        let mut p = params.clone();
        let m = self.cables();
        let cables = &self.desc.cables;
        for (list, file) in [
            (
                &mut p.cable_t_min,
                cables.iter().map(|c| c.t_min).collect::<Vec<_>>(),
            ),
            (&mut p.cable_t_max, cables.iter().map(|c| c.t_max).collect()),
        ] {
            if file.iter().all(Option::is_none) || !(list.is_empty() || list.len() == m) {
                // Nothing to add, or a wrong count that `cable_limits` reports.
                continue;
            }
            if list.is_empty() {
                *list = vec![None; m];
            }
            for (own, f) in list.iter_mut().zip(file) {
                *own = own.or(f);
            }
        }
        p
    }

    /// Each of `[lengths, theta, phi]` (row-major `samples × M`) is absent or whole.
    pub(crate) fn check_cable_arrays(
        &self,
        samples: usize,
        arrays: [Option<&[f64]>; 3],
    ) -> Result<(), ShapeError> {
        let m = self.cables();
        for (arr, name) in arrays.into_iter().zip(["lengths", "theta", "phi"]) {
            if let Some(a) = arr
                && a.len() != samples * m
            {
                return Err(ShapeError {
                    argument: name,
                    message: format!(
                        "expected {samples} samples × {m} cables = {} values, got {}",
                        samples * m,
                        a.len()
                    ),
                });
            }
        }
        Ok(())
    }

    /// Solve eq. (19) for every sample of a batch. Per-sample failures are recorded in the
    /// output, not raised: the caller chooses. Shapes are checked first.
    pub fn estimate(&self, input: &BatchInput) -> Result<BatchOutput, ShapeError> {
        let (s, m, n) = (input.readings.samples, self.cables(), self.dof());
        self.check_cable_arrays(
            s,
            [
                input.readings.lengths,
                input.readings.theta,
                input.readings.phi,
            ],
        )?;
        if !input.x0.is_empty() && input.x0.len() != n && input.x0.len() != s * n {
            return Err(ShapeError {
                argument: "x0",
                message: format!(
                    "expected {n} or {s} × {n} values (or none), got {}",
                    input.x0.len()
                ),
            });
        }
        let with_sensors =
            self.for_platform_arrays(s, input.readings.attitude, input.readings.tilt)?;
        if let Some(robot) = &with_sensors {
            return robot.estimate(input);
        }
        // The sensor model of the description (offsets, scale): solve with corrected readings.
        let corrected;
        let input = if self.desc.has_sensor_corrections() {
            corrected = self.correct_measurements(
                input.readings.lengths,
                input.readings.theta,
                input.readings.phi,
            );
            &BatchInput {
                readings: Readings {
                    lengths: corrected.lengths.as_deref(),
                    theta: corrected.theta.as_deref(),
                    phi: corrected.phi.as_deref(),
                    ..input.readings
                },
                ..*input
            }
        } else {
            input
        };
        let mut out = BatchOutput {
            poses: Vec::with_capacity(s * n),
            termination: Vec::with_capacity(s),
            iterations: Vec::with_capacity(s),
            cost: Vec::with_capacity(s),
            covariance: Vec::with_capacity(s * n * n),
            errors: Vec::with_capacity(s),
            measurements: Vec::with_capacity(s),
            residuals: Vec::with_capacity(s * 3 * m),
            attitude_residuals: Vec::with_capacity(s * 3),
            tilt_residuals: Vec::with_capacity(s * 2),
            weights: Vec::with_capacity(s * 3 * m),
            attitude_weights: Vec::with_capacity(s * 3),
            tilt_weights: Vec::with_capacity(s * 2),
            flagged: Vec::with_capacity(s * 3 * m),
            attitude_flagged: Vec::with_capacity(s * 3),
            tilt_flagged: Vec::with_capacity(s * 2),
            minima: Vec::with_capacity(s),
        };
        self.ops.estimate(input, &mut out);
        Ok(out)
    }

    /// Run the tracking filter (docs/conventions.md §Tracking filter) through a batch.
    /// Shapes are checked first; options the filter refuses and a non-finite `x0` are
    /// errors; per-sample refusals are recorded in the output. The description's sensor
    /// model is removed from the readings first, as in [`DynRobot::estimate`].
    pub fn filter(&self, input: &FilterInput) -> Result<FilterOutput, AnyError> {
        self.track(input, false)
    }

    /// Run the tracking filter through a batch, then the fixed-interval smoother
    /// backwards over it (docs/conventions.md §Tracking filter): each estimate given every
    /// sample of its segment. Status, `used` and `rejected` are the filter's; the checks
    /// are [`DynRobot::filter`]'s.
    pub fn smooth(&self, input: &FilterInput) -> Result<FilterOutput, AnyError> {
        self.track(input, true)
    }

    /// The memory [`DynRobot::filter`] (`smoothed` false) or [`DynRobot::smooth`] holds
    /// per sample of a batch, in bytes: its [`FilterOutput`] and, for the smoother, what the
    /// backward pass keeps of each sample until it runs. The input arrays are the caller's.
    pub fn tracking_bytes_per_sample(&self, smoothed: bool) -> usize {
        self.ops.tracking_bytes_per_sample(smoothed)
    }

    fn track(&self, input: &FilterInput, smoothed: bool) -> Result<FilterOutput, AnyError> {
        self.check_filter_shapes(input)?;
        self.check_pose(input.x0, "x0")?;
        let s = input.readings.samples;
        if let Some(robot) =
            self.for_platform_arrays(s, input.readings.attitude, input.readings.tilt)?
        {
            return robot.track(input, smoothed);
        }
        let mut corrected = None;
        let input = self.filter_input_corrected(input, &mut corrected);
        let mut out = FilterOutput::default();
        self.ops.filter(&input, smoothed, &mut out)?;
        Ok(out)
    }

    /// Whether sample `k` of `out` (from [`DynRobot::estimate`] on this robot) has a cost
    /// that noise at the robot's σ explains: [`SolveReport::fits`] at probability `p`.
    /// False for a failed sample.
    pub fn fits(&self, out: &BatchOutput, k: usize, p: f64) -> bool {
        out.fits(k, self.dof(), p)
    }

    /// Whether sample `k` of `out` converged to a cost that noise at the robot's σ
    /// explains: [`SolveReport::consistent`].
    pub fn consistent(&self, out: &BatchOutput, k: usize) -> bool {
        out.converged(k) && self.fits(out, k, FIT_PROBABILITY)
    }

    /// Remove the description's sensor model (`length_offset`, `theta_offset`, `phi_offset`,
    /// `length_scale`) from raw readings (row-major `S × M`, NaN stays NaN):
    /// `ρ = (raw − length_offset) / length_scale`, `ψ = raw − ψ_offset`.
    /// [`DynRobot::estimate`] applies it itself; [`DynRobot::measure`] stays the ideal `h(x)`.
    pub fn correct_measurements(
        &self,
        lengths: Option<&[f64]>,
        theta: Option<&[f64]>,
        phi: Option<&[f64]>,
    ) -> Corrected {
        self.sensor_model(lengths, theta, phi, true)
    }

    /// The inverse of [`DynRobot::correct_measurements`]: what sensors with this
    /// description's offsets and scale read for ideal values `h(x)` (for simulation).
    pub fn apply_sensor_model(
        &self,
        lengths: Option<&[f64]>,
        theta: Option<&[f64]>,
        phi: Option<&[f64]>,
    ) -> Corrected {
        self.sensor_model(lengths, theta, phi, false)
    }

    fn sensor_model(
        &self,
        lengths: Option<&[f64]>,
        theta: Option<&[f64]>,
        phi: Option<&[f64]>,
        correct: bool,
    ) -> Corrected {
        let m = self.cables();
        let scale = self.desc.length_scale.unwrap_or(1.0);
        let map = |a: Option<&[f64]>, off: &dyn Fn(usize) -> Option<f64>, len: bool| {
            a.map(|a| {
                a.iter()
                    .enumerate()
                    .map(|(j, &v)| {
                        let o = off(j % m).unwrap_or(0.0);
                        match (len, correct) {
                            (true, true) => (v - o) / scale,
                            (true, false) => scale * v + o,
                            (false, true) => v - o,
                            (false, false) => v + o,
                        }
                    })
                    .collect()
            })
        };
        let c = &self.desc.cables;
        Corrected {
            lengths: map(lengths, &|i| c[i].length_offset, true),
            theta: map(theta, &|i| c[i].theta_offset, false),
            phi: map(phi, &|i| c[i].phi_offset, false),
        }
    }

    /// Closed-form pose of the planar point robot from the first two cables' lengths
    /// (two circles; branch nearest `prior`, else below the anchors) or, without lengths,
    /// their angles (two lines).
    pub fn closed_form(
        &self,
        lengths: Option<[f64; 2]>,
        phi: Option<[f64; 2]>,
        prior: Option<&[f64]>,
    ) -> Result<[f64; 2], AnyError> {
        if self.model() != PoseModel::PlanarPoint {
            return Err(ShapeError {
                argument: "robot",
                message: format!(
                    "closed forms exist for the planar_point model, not {}",
                    self.model().name()
                ),
            }
            .into());
        }
        Ok(self.ops.closed_form(lengths, phi, prior)?)
    }

    /// The same robot with new default σ (every sensor it has).
    pub fn with_sigmas(
        &self,
        sigma_length: Option<f64>,
        sigma_angle: Option<f64>,
    ) -> Result<Self, RobotFileError> {
        let mut d = self.desc.clone();
        if let Some(s) = sigma_length {
            d.sigma_length = s;
            d.cables.iter_mut().for_each(|c| c.sigma_length = None);
        }
        if let Some(s) = sigma_angle {
            d.sigma_angle = s;
            d.cables.iter_mut().for_each(|c| {
                c.sigma_theta = None;
                c.sigma_phi = None;
            });
        }
        DynRobot::new(d)
    }
}

/// Readings with a sensor model removed or applied (see [`DynRobot::correct_measurements`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Corrected {
    pub lengths: Option<Vec<f64>>,
    pub theta: Option<Vec<f64>>,
    pub phi: Option<Vec<f64>>,
}

/// Either a shape problem or a core error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnyError {
    #[error(transparent)]
    Shape(#[from] ShapeError),
    #[error(transparent)]
    Core(#[from] CoreError),
}
