//! A tracking filter across samples (conventions: Tracking filter): an error-state Kalman
//! filter over the pose (on the manifold for rigid bodies) and its twist, with a
//! constant-velocity process model and the same measurement rows as the fusion.
//!
//! Each sample is solved on its own by [`Robot::solve`]; the platform, though, is a body
//! that moves smoothly, so the previous samples say much about this one. The filter
//! predicts the pose from its twist, gates each measurement against the prediction (χ²
//! test of its innovation), and folds the accepted rows in. It starts from a fused solve
//! and restarts from one when it has lost track.

mod step;

use nalgebra::{RealField, SMatrix, SVector, convert};

use crate::error::{CoreError, Measurement, Result};
use crate::model::Pose;
use crate::robot::Robot;
use crate::sensors::{Mask, Measurements, Method};
use crate::solver::SolverOptions;

/// Default σ of the linear acceleration in the process model, m/s².
pub const DEFAULT_LINEAR_ACCELERATION: f64 = 1.0;
/// Default σ of the angular acceleration in the process model, rad/s².
pub const DEFAULT_ANGULAR_ACCELERATION: f64 = 1.0;
/// Default probability of the innovation gate: a measurement whose noise is its σ is
/// rejected with probability 1e-4.
pub const DEFAULT_GATE_PROBABILITY: f64 = 0.9999;

/// The process noise of the constant-velocity model (conventions: Tracking filter): the
/// acceleration is white noise of spectral density `σ² · 1 s` per coordinate, so the
/// twist's standard deviation grows by `σ · √(t · 1 s)` over `t` seconds without
/// measurements. `linear` in m/s² (position coordinates), `angular` in rad/s² (rotation
/// coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise<T> {
    pub linear: T,
    pub angular: T,
}

/// How the filter runs. [`Default`]: fusion, process noise
/// [`DEFAULT_LINEAR_ACCELERATION`] / [`DEFAULT_ANGULAR_ACCELERATION`], gate at
/// [`DEFAULT_GATE_PROBABILITY`], re-initialisation after 5 lost samples, an initial twist
/// σ of 1 m/s and 1 rad/s, the solver's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOptions<T> {
    /// Which measurements the filter uses (as [`Robot::solve`]).
    pub method: Method,
    pub process_noise: ProcessNoise<T>,
    /// Probability of the χ² gate on each measurement's normalised innovation (χ²(1) per
    /// cable measurement, χ²(3) for an attitude reading, χ²(2) for a tilt reading); `None`
    /// accepts every measurement.
    pub gate_probability: Option<T>,
    /// A sample is lost when more than half of its measurements are rejected; this many
    /// lost samples in a row re-initialise the filter from a fused solve (at least 1).
    pub reinit_after: usize,
    /// σ of the twist at (re-)initialisation, m/s and rad/s: a fused solve gives the pose
    /// and its covariance, nothing about the velocity.
    pub initial_twist: ProcessNoise<T>,
    /// Options of the fused solves that (re-)initialise the filter.
    pub solver: SolverOptions<T>,
}

impl<T: RealField + Copy> Default for FilterOptions<T> {
    fn default() -> Self {
        FilterOptions {
            method: Method::Fusion,
            process_noise: ProcessNoise {
                linear: convert(DEFAULT_LINEAR_ACCELERATION),
                angular: convert(DEFAULT_ANGULAR_ACCELERATION),
            },
            gate_probability: Some(convert(DEFAULT_GATE_PROBABILITY)),
            reinit_after: 5,
            initial_twist: ProcessNoise {
                linear: T::one(),
                angular: T::one(),
            },
            solver: SolverOptions::default(),
        }
    }
}

/// What an update did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FilterStatus {
    /// No estimate yet: the fused solve that starts the filter failed on every sample so
    /// far (too few measurements, no convergence, or a cost the σ do not explain). The
    /// report's pose, twist and covariances are NaN.
    NoFix,
    /// This sample's fused solve started the filter.
    Initialised,
    /// A prediction corrected by this sample's accepted measurements (none: prediction only).
    Tracking,
    /// The filter had lost track ([`FilterOptions::reinit_after`]) and restarted from
    /// this sample's fused solve.
    Reinitialised,
}

impl FilterStatus {
    /// Lower-case name, for logs and reports.
    pub const fn name(self) -> &'static str {
        match self {
            FilterStatus::NoFix => "no_fix",
            FilterStatus::Initialised => "initialised",
            FilterStatus::Tracking => "tracking",
            FilterStatus::Reinitialised => "reinitialised",
        }
    }
}

/// The filter's Gaussian over pose and twist at one time, in the model's coordinates
/// (orientation and angular velocity in twist coordinates, conventions: Pose models):
/// its state between samples, an update's estimate and a prediction's prior.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterState<T: RealField + Copy, const N: usize> {
    /// The sample's time, seconds.
    pub time: T,
    pub pose: Pose<T>,
    /// The twist `[ṗ; ω]` (ω in F) in the model's `N` coordinates.
    pub twist: SVector<T, N>,
    /// Covariance of the pose error (`δ` of [`Pose::retract_model`]).
    pub pose_covariance: SMatrix<T, N, N>,
    pub twist_covariance: SMatrix<T, N, N>,
    /// Cross-covariance: rows pose, columns twist.
    pub cross_covariance: SMatrix<T, N, N>,
}

/// The filter's estimate after one sample and what went into it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterReport<T: RealField + Copy, const M: usize, const N: usize> {
    pub status: FilterStatus,
    /// The estimate (NaN without a fix).
    pub state: FilterState<T, N>,
    /// Measurements folded into the estimate.
    pub used: usize,
    /// Measurements the innovation gate rejected (platform sensors: `attitude`, `tilt`).
    pub rejected: Mask<M>,
    /// Number of rejected measurements (an attitude reading counts 3, a tilt reading 2).
    pub rejected_count: usize,
    /// Lost samples in a row so far (see [`FilterOptions::reinit_after`]).
    pub lost_run: usize,
}

/// The prediction that an update corrected (conventions: Tracking filter), for a smoother
/// run over the reports afterwards: the prior at the sample's time and the error-state
/// transition `[[A, B], [0, 1]]` that carried the previous sample's posterior error
/// (pose, twist) to it, linearised at that posterior.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction<T: RealField + Copy, const N: usize> {
    /// The prior at the sample's time.
    pub prior: FilterState<T, N>,
    /// `A`: the previous pose error's part in the predicted pose error.
    pub pose_transition: SMatrix<T, N, N>,
    /// `B`: the previous twist error's part in the predicted pose error.
    pub twist_transition: SMatrix<T, N, N>,
}

/// The tracking filter: one [`Filter::update`] per sample, allocation-free.
///
/// ```
/// use cdpm_core::{Filter, FilterOptions, FilterStatus, Pose, Robot};
/// use nalgebra::Vector3;
/// let robot = Robot::<f64, 2, 2>::planar_point([[0.0, 0.0], [1.0, 0.0]]).unwrap();
/// let start = Pose::from_position(Vector3::new(0.5, -0.5, 0.0));
/// let mut filter = Filter::new(robot, FilterOptions::default(), start).unwrap();
/// for k in 0..10 {
///     let t = k as f64 * 1e-3;
///     let truth = Pose::from_position(Vector3::new(0.5 + 0.1 * t, -0.3, 0.0));
///     let z = robot.measure(&truth).unwrap();
///     let report = filter.update(&z, t).unwrap();
///     assert_ne!(report.status, FilterStatus::NoFix);
/// }
/// ```
#[derive(Debug, Clone, Copy)]
pub struct Filter<T: RealField + Copy, const M: usize, const N: usize> {
    robot: Robot<T, M, N>,
    options: FilterOptions<T>,
    start: Pose<T>,
    state: Option<FilterState<T, N>>,
    lost_run: usize,
    prediction: Option<Prediction<T, N>>,
}

impl<T: RealField + Copy, const M: usize, const N: usize> Filter<T, M, N> {
    /// A filter that starts at its first sample from a fused solve begun at `start`.
    /// [`CoreError::InvalidOptions`] for a process noise or initial twist σ that is not
    /// finite and > 0, a gate probability outside (0, 1), `reinit_after` = 0, or solver
    /// options [`Robot::solve`] refuses; [`CoreError::NonFinitePose`] for `start`.
    pub fn new(robot: Robot<T, M, N>, options: FilterOptions<T>, start: Pose<T>) -> Result<Self> {
        let pos = |t: T| t.is_finite() && t > T::zero();
        let o = &options;
        let s = &o.solver;
        if !pos(o.process_noise.linear)
            || !pos(o.process_noise.angular)
            || !pos(o.initial_twist.linear)
            || !pos(o.initial_twist.angular)
            || o.gate_probability
                .is_some_and(|p| !(p > T::zero() && p < T::one()))
            || o.reinit_after == 0
            || s.max_iterations == 0
            || !pos(s.step_tolerance)
            || !pos(s.cost_tolerance)
            || s.restart_cost.is_some_and(|c| !pos(c))
        {
            return Err(CoreError::InvalidOptions);
        }
        if !start.is_finite() {
            return Err(CoreError::NonFinitePose);
        }
        Ok(Filter {
            robot,
            options,
            start,
            state: None,
            lost_run: 0,
            prediction: None,
        })
    }

    pub fn robot(&self) -> &Robot<T, M, N> {
        &self.robot
    }

    pub fn options(&self) -> &FilterOptions<T> {
        &self.options
    }

    /// The prediction that the last [`Filter::update`] corrected; `None` when that update
    /// started or restarted the filter, found no fix, or returned an error (a smoother
    /// starts a new segment there).
    pub fn prediction(&self) -> Option<&Prediction<T, N>> {
        self.prediction.as_ref()
    }

    /// Forget the state: the next sample starts the filter again from a fused solve begun
    /// at `start`.
    pub fn reset(&mut self, start: Pose<T>) -> Result<()> {
        if !start.is_finite() {
            return Err(CoreError::NonFinitePose);
        }
        self.start = start;
        self.state = None;
        self.lost_run = 0;
        self.prediction = None;
        Ok(())
    }

    /// Fold in the sample `z` taken at time `t` (seconds; steps may be irregular, and two
    /// samples may share a time). A measurement that is NaN or whose mask bit is clear is
    /// missing; a sample with none is a prediction. Errors: [`CoreError::InvalidTime`] for
    /// a `t` that is not finite or earlier than the previous sample's (the state is kept),
    /// [`CoreError::MeasurementOutOfRange`] for a negative or impossible length,
    /// [`CoreError::DegenerateGeometry`] for a cable in use on degenerate geometry at the
    /// predicted pose.
    pub fn update(&mut self, z: &Measurements<T, M>, t: T) -> Result<FilterReport<T, M, N>> {
        self.prediction = None;
        if !t.is_finite() || self.state.is_some_and(|s| t < s.time) {
            return Err(CoreError::InvalidTime);
        }
        let mut zc = *z;
        zc.mask_non_finite();
        self.check_lengths(&zc)?;
        let Some(state) = self.state else {
            let start = self.start;
            return Ok(self.initialise(&zc, t, &start, FilterStatus::Initialised));
        };
        let (prior, f) = self.predict(&state, t);
        // A gap so long that the prediction overflows keeps nothing of the old state: start
        // again from a solve of this sample begun at the last estimate (NoFix, state kept,
        // if that fails), never a non-finite estimate reported as tracking.
        if !prior.is_finite() {
            return Ok(self.initialise(&zc, t, &state.pose, FilterStatus::Reinitialised));
        }
        let step = self.correct(&prior, &zc)?;
        let lost = step.posterior.is_none() || 2 * step.rejected_count > step.in_use;
        self.lost_run = if lost { self.lost_run + 1 } else { 0 };
        if self.lost_run >= self.options.reinit_after || step.posterior.is_none() {
            let r = self.initialise(&zc, t, &prior.pose, FilterStatus::Reinitialised);
            if r.status == FilterStatus::Reinitialised {
                return Ok(r);
            }
        }
        // A posterior that could not be formed (a covariance no longer positive definite)
        // falls back to the prediction, flagged as a lost sample.
        let post = step.posterior.unwrap_or(prior);
        self.state = Some(post);
        self.prediction = Some(Prediction {
            prior,
            pose_transition: f.a,
            twist_transition: f.b,
        });
        Ok(self.report(FilterStatus::Tracking, &post, &step))
    }

    /// A negative length or one beyond the robot's reach is no reading of this robot.
    fn check_lengths(&self, z: &Measurements<T, M>) -> Result<()> {
        for i in 0..M {
            let v = z.length[i];
            if z.mask.length[i] && (v < T::zero() || v > self.robot.reach()) {
                return Err(CoreError::MeasurementOutOfRange {
                    cable: i,
                    measurement: Measurement::Length,
                });
            }
        }
        Ok(())
    }

    /// (Re-)initialise from a fused solve of `z` begun at `start`: a converged solve whose
    /// cost the σ explain gives the pose and its covariance, the twist is zero with the
    /// initial σ. Anything else is [`FilterStatus::NoFix`] for a first start, and leaves
    /// the state alone for a restart.
    fn initialise(
        &mut self,
        z: &Measurements<T, M>,
        t: T,
        start: &Pose<T>,
        status: FilterStatus,
    ) -> FilterReport<T, M, N> {
        let solved = self
            .robot
            .solve(z, self.options.method, start, &self.options.solver)
            .ok()
            .filter(|(_, r)| r.consistent());
        let step = step::Correction::empty();
        let Some((pose, cov)) = solved.and_then(|(p, r)| r.covariance.map(|c| (p, c))) else {
            return self.report(FilterStatus::NoFix, &FilterState::nan(t), &step);
        };
        let mut vv = SMatrix::<T, N, N>::zeros();
        let idx = self.robot.model().twist_indices();
        for k in 0..N {
            let s = if idx[k] < 3 {
                self.options.initial_twist.linear
            } else {
                self.options.initial_twist.angular
            };
            vv[(k, k)] = s * s;
        }
        let state = FilterState {
            time: t,
            pose,
            twist: SVector::zeros(),
            pose_covariance: cov,
            cross_covariance: SMatrix::zeros(),
            twist_covariance: vv,
        };
        self.state = Some(state);
        self.lost_run = 0;
        let used = self
            .robot
            .residuals(z, self.options.method, &pose)
            .map(|r| count(&r.mask))
            .unwrap_or(0);
        let mut rep = self.report(status, &state, &step);
        rep.used = used;
        rep
    }

    fn report(
        &self,
        status: FilterStatus,
        s: &FilterState<T, N>,
        step: &step::Correction<T, M, N>,
    ) -> FilterReport<T, M, N> {
        FilterReport {
            status,
            state: *s,
            used: step.used,
            rejected: step.rejected,
            rejected_count: step.rejected_count,
            lost_run: if status == FilterStatus::Tracking {
                self.lost_run
            } else {
                0
            },
        }
    }
}

/// Number of measurements a mask marks (an attitude reading counts 3, tilt 2).
fn count<const M: usize>(m: &Mask<M>) -> usize {
    let c = |a: &[bool; M]| a.iter().filter(|&&b| b).count();
    c(&m.length) + c(&m.theta) + c(&m.phi) + 3 * usize::from(m.attitude) + 2 * usize::from(m.tilt)
}

impl<T: RealField + Copy, const N: usize> FilterState<T, N> {
    fn is_finite(&self) -> bool {
        let f = |m: &SMatrix<T, N, N>| m.iter().all(|v| v.is_finite());
        self.pose.is_finite()
            && self.twist.iter().all(|v| v.is_finite())
            && f(&self.pose_covariance)
            && f(&self.cross_covariance)
            && f(&self.twist_covariance)
    }

    fn nan(time: T) -> Self {
        let nan = T::zero() / T::zero();
        FilterState {
            time,
            pose: Pose {
                position: nalgebra::Vector3::repeat(nan),
                orientation: nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                    nan, nan, nan, nan,
                )),
            },
            twist: SVector::repeat(nan),
            pose_covariance: SMatrix::repeat(nan),
            cross_covariance: SMatrix::repeat(nan),
            twist_covariance: SMatrix::repeat(nan),
        }
    }
}
