//! The fusion estimator of eqs. (19)–(20): Gauss–Newton on the normal equations
//! `(AᵀW²A) δ = AᵀW² r`, globalised by Levenberg–Marquardt damping when a step does not
//! reduce the cost, with orientation updated on the manifold (`Q ← exp([δω]×) Q`).
//!
//! Past the paper: where Gauss–Newton converges slowly — its rate is linear once the
//! residuals are not zero, and slow where the measurements fix the pose weakly, as the
//! angles alone fix CoGiRo's — the solver switches to Newton steps, whose matrix adds the
//! measurements' second derivatives weighted by their residuals
//! ([`SolverOptions::newton`]). The optimum is eq. (19)'s and the covariance
//! `(AᵀW²A)⁻¹` either way; `newton: false` is plain Gauss–Newton.
//!
//! Lengths-only, angles-only and fused estimates are the same solver with different
//! [`Method`] masks; a sample's [`Mask`](crate::Mask) drops its missing measurements.

use nalgebra::{RealField, SMatrix, convert};

use crate::error::{CoreError, Result};
use crate::linalg::{inverse, solve};
use crate::loss::Loss;
use crate::model::Pose;
use crate::normal::{Normal, Sample};
use crate::robot::Robot;
use crate::sensors::{Measurements, Method};

mod newton;
mod step;
use newton::{Hessians, Newton};
use step::{Damping, Factors, contracted, predicted_cost};

/// A solve that turns the platform by more than this (radians, 2°) from its start has come
/// from far: its minimum is checked against the cable-line start or the turned starts
/// whatever its cost ([`SolverOptions::restart_cost`]). Warm starts turn less (a sample at
/// 1 kHz turns a platform by well under a degree); wrong minima reached from far starts
/// can lie a few degrees from the start (FAST, 6 cables: `tests/fast_far_starts.rs`).
const FAR_TURN: f64 = 0.034_906_585_039_886_59;

/// Stopping rules and limits of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions<T> {
    /// Maximum number of iterations (each one evaluates `h` and `A` once).
    pub max_iterations: usize,
    /// Converged when the distance to the optimum is below `step_tolerance · (1 + ‖p‖)`:
    /// the Gauss–Newton step `δ` itself is that short, or two successive steps contract
    /// by θ < 1/2 with `θ/(1 − θ) · ‖δ‖` below it (the remaining distance after `δ`).
    pub step_tolerance: T,
    /// Converged when an accepted step lowers the cost by at most `cost_tolerance · cost`.
    pub cost_tolerance: T,
    /// Restart rule for rigid bodies (conventions: Estimation, restarts). A converged
    /// minimum is *suspect* when its cost exceeds `restart_cost · (measurements used)` —
    /// it does not fit the measurements to their σ: at the true pose with Gaussian noise of
    /// standard deviation σ the cost is χ²-distributed with (used − N) degrees of freedom,
    /// so the default factor 2 flags about one true minimum in 10⁴ (fused 8-cable robot),
    /// where a factor 1 would flag one in seven — and, converged or not and whatever its
    /// cost, when the solve turned the platform by more than 2° from its start
    /// (`FAR_TURN`): a threshold on the
    /// cost scales with the σ the user passes (σ ten times too large makes a wrong minimum
    /// look like a fit), the turn does not. A suspect minimum is compared with others, and
    /// the lowest cost is kept (an order that no common scale of the σ changes):
    /// - when the estimator uses the angles of two cables or more, the minimum from the
    ///   cable-line start of [`Robot::solve_cold`] (the angles fix each cable's direction;
    ///   the pose fitted to those lines does not depend on the start): the angle sensors
    ///   discriminate between the solutions of the forward kinematics;
    /// - without the angles (or when the lowest minimum still does not fit), the minima
    ///   from the start turned by ±45° about each axis of F; all six after a far turn, else
    ///   until one fits.
    ///
    /// Warm solves neither turn far nor miss the fit, so they cost one solve as before.
    /// What restarts buy from far starts on CoGiRo: `examples/cogiro_convergence.rs`,
    /// results in `docs/performance.md`. `None` disables restarts (a bounded worst-case
    /// time for hard real-time loops).
    pub restart_cost: Option<T>,
    /// Newton steps where Gauss–Newton is slow (default `true`). Gauss–Newton converges
    /// only linearly when the residuals are not zero, at a rate that grows with the noise
    /// and with how weakly the measurements fix the pose: angles-only estimates of CoGiRo
    /// gain about tenfold per iteration at 0.01 rad of angle noise. Once two successive
    /// steps contract by less than 0.03 (`NEWTON_THETA`), steps that leave the residuals
    /// at the noise level — the step lowers the cost by at most a quarter and what remains
    /// is at most 4 × the measurements — are computed with the Hessian of eq. (19),
    /// `AᵀW²A − Σ w² r ∇²h` (the second derivatives of the measurements weighted by
    /// their residuals; [`NormalEquations::hessian`](crate::NormalEquations)), where it
    /// is positive definite, and converge quadratically. Newton steps that contract less
    /// than the Gauss–Newton steps before them or raise the cost are retried as
    /// Gauss–Newton steps, and two in a row end Newton steps for the run — unless
    /// Gauss–Newton contracts by more than half per step, too slowly to finish alone: then
    /// they stay on, or come back once — so the switch costs at most a couple of iterations
    /// over Gauss–Newton where Gauss–Newton converges. Fast Gauss–Newton solves (fused,
    /// lengths only) never pay for the second derivatives; the iterations saved are in
    /// `docs/performance.md` (Newton steps). The optimum is the same and the covariance is
    /// always `(AᵀW²A)⁻¹`; `false` is plain Gauss–Newton, as in the paper.
    pub newton: bool,
    /// Converged, in addition, when the Gauss–Newton step is shorter than `sigma_tolerance`
    /// standard deviations of the estimate: its norm under the covariance `(AᵀW²A)⁻¹`,
    /// `√(δᵀ AᵀW²A δ)`, at most this. That bounds the step of every coordinate by this
    /// fraction of its own σ (`|δ_j| ≤ √(δᵀ AᵀW²A δ) · σ_j`), whatever the units and the
    /// noise level, where `step_tolerance` iterates far below the noise. The step is still
    /// taken, so the pose ends closer than that. `None` (the default): the step and cost
    /// tolerances only; [`SolverOptions::real_time`] uses [`REAL_TIME_SIGMA_TOLERANCE`].
    pub sigma_tolerance: Option<T>,
    /// The loss on each normalised residual (default [`Loss::Squared`], eq. (19)). Huber or
    /// Cauchy solve by iteratively reweighted Gauss–Newton from the least-squares solution
    /// ([`Robot::solve_robust`], conventions: Robust loss).
    pub loss: Loss<T>,
}

/// [`SolverOptions::sigma_tolerance`] of [`SolverOptions::real_time`]: a step of at most a
/// tenth of the estimate's σ ends the solve. What it saves and what it costs in accuracy is
/// measured in `docs/performance.md` (Tracker, stopping rule).
pub const REAL_TIME_SIGMA_TOLERANCE: f64 = 0.1;

impl<T: RealField + Copy> Default for SolverOptions<T> {
    /// 50 iterations; step tolerance `√ε` (MINPACK's `xtol`: 1.5e-8 in f64, 3.5e-4 in
    /// f32) — the last step is still taken, so the pose is within that distance of the
    /// optimum (typically much closer); cost tolerance `100 ε`; restarts above
    /// 2 × measurements.
    fn default() -> Self {
        let eps = T::default_epsilon();
        SolverOptions {
            max_iterations: 50,
            step_tolerance: eps.sqrt(),
            cost_tolerance: eps * convert::<f64, T>(100.0),
            restart_cost: Some(convert::<f64, T>(2.0)),
            newton: true,
            sigma_tolerance: None,
            loss: Loss::Squared,
        }
    }
}

impl<T: RealField + Copy> SolverOptions<T> {
    /// The preset for a control loop (the [`Tracker`](crate::Tracker)'s default): no
    /// restarts and at most [`REAL_TIME_ITERATIONS`] iterations, so that a solve evaluates
    /// the measurements and their Jacobian at most `REAL_TIME_ITERATIONS + 1` times; the
    /// tolerances as [`Default`]. Warm solves at 1 kHz take 2–4 iterations
    /// (`docs/performance.md`); a sample that needs more is reported as not converged.
    pub fn real_time() -> Self {
        SolverOptions {
            max_iterations: REAL_TIME_ITERATIONS,
            restart_cost: None,
            sigma_tolerance: Some(convert::<f64, T>(REAL_TIME_SIGMA_TOLERANCE)),
            ..Self::default()
        }
    }
}

/// The iteration limit of [`SolverOptions::real_time`].
pub const REAL_TIME_ITERATIONS: usize = 10;

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Termination {
    /// The last accepted step was below the step tolerance.
    StepTolerance,
    /// The cost stopped decreasing (relative change below the cost tolerance).
    CostTolerance,
    /// The iteration limit was reached before a tolerance was met.
    MaxIterations,
    /// No step along any damping lowered the cost: a local minimum the tolerances could
    /// not confirm, or a pose where the model breaks down (e.g. a cable through its anchor).
    NoDescent,
    /// The solver stopped where the measurements do not determine the pose (singular
    /// normal matrix at the final pose); there is no covariance.
    Singular,
    /// The cost or the pose stopped being finite, or the pose left the robot's reach
    /// ([`REACH`](crate::REACH) times the size of its anchor layout): measurements no pose
    /// of this robot explains (two parallel angle rays meet at infinity), or a start too
    /// far away. Never a result.
    Diverged,
}

impl Termination {
    /// True for the terminations that mean "this is a minimum of eq. (19)".
    pub const fn converged(self) -> bool {
        matches!(
            self,
            Termination::StepTolerance | Termination::CostTolerance
        )
    }

    /// Lower-case name, for logs and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Termination::StepTolerance => "step_tolerance",
            Termination::CostTolerance => "cost_tolerance",
            Termination::MaxIterations => "max_iterations",
            Termination::NoDescent => "no_descent",
            Termination::Singular => "singular",
            Termination::Diverged => "diverged",
        }
    }
}

/// What the solver did: the report of levenberg-marquardt-style solvers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport<T: RealField + Copy, const N: usize> {
    /// Why it stopped.
    pub termination: Termination,
    /// Iterations taken (evaluations of `h` and `A` after the initial one).
    pub iterations: usize,
    /// Final weighted cost `‖W (z − h(x))‖²` of eq. (19).
    pub cost: T,
    /// Number of measurements used.
    pub measurements: usize,
    /// Restarts taken (see [`SolverOptions::restart_cost`]), or the starts a solve from
    /// nothing refined when a [`Tracker`](crate::Tracker) recovered; `iterations` counts
    /// all of them.
    pub restarts: usize,
    /// Pose covariance estimate `(AᵀW²A)⁻¹` at the final pose, in the model's coordinates
    /// (orientation in twist coordinates). `None` when the normal matrix is singular there.
    pub covariance: Option<SMatrix<T, N, N>>,
}

/// The χ² test of [`SolveReport::fits`] for a cost of `measurements` measurements and a
/// pose of `dof` degrees of freedom, for front ends that keep reports as arrays.
pub fn cost_fits<T: RealField + Copy>(cost: T, measurements: usize, dof: usize, p: T) -> bool {
    if !cost.is_finite() {
        return false;
    }
    match measurements.checked_sub(dof) {
        Some(0) | None => true,
        Some(k) => cost <= crate::chi2::chi2_quantile(k, p),
    }
}

/// The probability of the χ² test of [`SolveReport::consistent`]: a true minimum whose σ
/// are the real noise fails it once in a thousand samples.
pub const FIT_PROBABILITY: f64 = 0.999;

impl<T: RealField + Copy, const N: usize> SolveReport<T, N> {
    /// True when the pose is a minimum of eq. (19) to the requested tolerances. A minimum
    /// is not necessarily the answer: see [`SolveReport::consistent`].
    pub fn converged(&self) -> bool {
        self.termination.converged()
    }

    /// Converged, and to a cost that noise at the robot's σ explains:
    /// [`SolveReport::fits`] at [`FIT_PROBABILITY`]. False for a wrong local minimum
    /// (reached from a start far in orientation), for measurements that the robot
    /// description does not match, for a slack cable or a jumped encoder
    /// ([`Robot::residuals`] tells which), and for σ set well below the real noise.
    pub fn consistent(&self) -> bool {
        self.converged() && self.fits(convert::<f64, T>(FIT_PROBABILITY))
    }

    /// Whether the final cost is what noise at the robot's σ explains: at most the
    /// `p`-quantile of χ² with (measurements − N) degrees of freedom (conventions:
    /// Estimation). With σ a standard deviation, a true minimum fails this with probability
    /// `1 − p`; a wrong local minimum, measurements that the robot description does not
    /// match, or σ set below the real noise fail it far more often. With no redundant
    /// measurement (as many as degrees of freedom) nothing can be told, and it is true.
    /// A non-finite cost never fits.
    pub fn fits(&self, p: T) -> bool {
        cost_fits(self.cost, self.measurements, N, p)
    }
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// Solve eq. (19) from `initial` (normally the previous pose: a warm start).
    ///
    /// Errors are for inputs that cannot be solved at all (non-finite or too few
    /// measurements, a singular problem at the start, a degenerate initial pose); a solve
    /// that runs but does not converge returns `Ok` with the reason in the report.
    pub fn solve(
        &self,
        z: &Measurements<T, M>,
        method: Method,
        initial: &Pose<T>,
        options: &SolverOptions<T>,
    ) -> Result<(Pose<T>, SolveReport<T, N>)> {
        if options.loss != Loss::Squared {
            return self
                .solve_robust(z, method, initial, options)
                .map(|(pose, report, _)| (pose, report));
        }
        self.check_options(options)?;
        if !initial.is_finite() {
            return Err(CoreError::NonFinitePose);
        }
        // Built in place: moving the checked sample out of a `Result` is a copy.
        let mut sample = Sample::empty();
        self.sample_into(z, method, &mut sample)?;
        let sample = &sample;
        let threshold = match options.restart_cost {
            Some(c) if !self.model().is_point() => c * convert::<f64, T>(sample.used as f64),
            // Returned as is: no copy of the report through `?` (real-time solves).
            _ => return self.solve_from(sample, initial, options),
        };
        let first = self.solve_from(sample, initial, options)?;
        // Suspect minima (conventions: Estimation, restarts): those that do not fit, and
        // every minimum the solve turned far to reach, whatever the σ.
        let far = initial.orientation.angle_to(&first.0.orientation) > convert(FAR_TURN);
        if !far && (!first.1.converged() || first.1.cost <= threshold) {
            return Ok(first);
        }
        let mut best = first;
        let mut iterations = best.1.iterations;
        let mut restarts = 0;
        let mut consider = |candidate: Result<(Pose<T>, SolveReport<T, N>)>,
                            best: &mut (Pose<T>, SolveReport<T, N>)| {
            // A start that is degenerate or singular is simply not a better candidate.
            let Ok(candidate) = candidate else { return };
            iterations += candidate.1.iterations;
            let lower = !best.1.converged() || candidate.1.cost < best.1.cost;
            if candidate.1.converged() && lower {
                *best = candidate;
            }
        };
        // The angles choose: the cable-line start is the measurements' own estimate of the
        // pose, whatever the start.
        let lines = self.start_from_lines(z, method);
        if let Some(start) = &lines {
            restarts += 1;
            consider(self.solve_from(sample, start, options), &mut best);
        }
        // Without the angles (or when even the lines' minimum does not fit), the start
        // turned by ±45° about each axis; a far solve without the angles tries them all.
        let turns = !best.1.converged() || best.1.cost > threshold || (far && lines.is_none());
        let quarter = T::frac_pi_4();
        let axes: &[usize] = if self.model().is_planar() {
            &[2]
        } else {
            &[0, 1, 2]
        };
        'restart: for &axis in axes.iter().filter(|_| turns) {
            for sign in [T::one(), -T::one()] {
                let mut w = nalgebra::Vector3::zeros();
                w[axis] = sign * quarter;
                let start = initial.retract(&nalgebra::Vector3::zeros(), &w);
                restarts += 1;
                consider(self.solve_from(sample, &start, options), &mut best);
                if !far && best.1.cost <= threshold {
                    break 'restart;
                }
            }
        }
        best.1.iterations = iterations;
        best.1.restarts = restarts;
        Ok(best)
    }

    /// One Gauss–Newton/Levenberg–Marquardt run from `initial`, on a checked sample.
    pub(crate) fn solve_from(
        &self,
        sample: &Sample<T, M>,
        initial: &Pose<T>,
        options: &SolverOptions<T>,
    ) -> Result<(Pose<T>, SolveReport<T, N>)> {
        let floor = sample.floor;
        let mut pose = *initial;
        // The start is evaluated without second derivatives: they are only used once
        // Gauss–Newton has shown that it is slow (`NEWTON_THETA`), and from a warm start
        // several σ away Gauss–Newton's step is the better one (measured on CoGiRo).
        // `cur` is the current pose's, `next` the candidate's; an accepted step swaps the
        // references, not the values.
        let (mut normal_a, mut normal_b) = (Normal::zeros(), Normal::zeros());
        let (mut cur, mut next) = (&mut normal_a, &mut normal_b);
        self.normal(sample, &pose, cur, None)?;
        let mut hessians = Hessians::new();
        let mut factors = Factors::new();
        let model = self.model();
        let mut damping = Damping::none();
        let mut iterations = 0;
        // Norm of the last accepted undamped step, for the contraction test.
        let mut last_step: Option<T> = None;
        // Whether the steps from the current pose use the Newton matrix.
        let mut newton_base = false;
        // Pulley cables and platform sensors have no second derivatives here: Gauss–Newton
        // throughout.
        let mut switch = Newton::new(
            sample.used,
            options.newton && !self.has_pulleys() && sample.platform.rows() == 0,
        );
        let termination = loop {
            if let Some(end) = stop_before_step(cur.cost, floor, iterations, options) {
                break end;
            }
            iterations += 1;
            let newton = hessians.current();
            let Some(chol) = factors.step_factor(cur, newton, &mut newton_base, damping) else {
                if damping.is_none() && iterations == 1 {
                    // Singular at the start: the measurements in use cannot fix the pose.
                    return Err(CoreError::SingularNormalMatrix);
                }
                if !damping.raise() {
                    break Termination::NoDescent;
                }
                continue;
            };
            let delta = solve(chol, &cur.g);
            let step = delta.norm();
            let tolerance = options.step_tolerance * (T::one() + pose.position.norm());
            // δᵀg = δᵀ(AᵀW²A)δ for the undamped step (and larger when damped): the squared
            // step in the estimate's standard deviations.
            let within_sigma = options
                .sigma_tolerance
                .is_some_and(|t| delta.dot(&cur.g) <= t * t);
            let small_step = step <= tolerance || within_sigma;
            let contracted = last_step.is_some_and(|prev| contracted(prev, step, tolerance));
            if (small_step || contracted) && damping.is_none() {
                // Take the step without another evaluation. Cost and covariance stay those
                // of the linearisation point, one converged step away (the cost by the
                // model's prediction).
                pose = pose.retract_model_unchecked(model, &delta);
                cur.cost = predicted_cost(cur, &delta, newton_base);
                break Termination::StepTolerance;
            }
            let candidate = pose.retract_model_unchecked(model, &delta);
            switch.after_step(step, tolerance, last_step);
            let second = switch.second_order(delta.dot(&cur.g), cur.cost);
            // A step onto a degenerate pose (a cable through its anchor) is a failed step.
            let evaluated = self
                .normal(
                    sample,
                    &candidate,
                    next,
                    second.then(|| hessians.candidate()),
                )
                .is_ok()
                && next.cost.is_finite();
            match evaluated.then_some(next.cost) {
                Some(next_cost) if next_cost <= cur.cost => {
                    let decrease = cur.cost - next_cost;
                    pose = candidate;
                    core::mem::swap(&mut cur, &mut next);
                    hessians.accept(second);
                    factors.pose_changed();
                    last_step = damping.is_none().then_some(step);
                    switch.accepted(newton_base && damping.is_none());
                    let lightly_damped = damping.is_light();
                    damping.lower();
                    if small_step && lightly_damped {
                        break Termination::StepTolerance;
                    }
                    if decrease <= options.cost_tolerance * cur.cost + floor {
                        break Termination::CostTolerance;
                    }
                }
                Some(next_cost)
                    if next_cost - cur.cost <= options.cost_tolerance * cur.cost + floor =>
                {
                    // The cost is flat to rounding: in f32 a converged solve ends here.
                    break Termination::CostTolerance;
                }
                _ if newton_base && damping.is_none() => {
                    // A Newton step that raises the cost: retried as an undamped
                    // Gauss–Newton step from this pose (damping Newton's matrix costs
                    // several evaluations where Gauss–Newton's step is good).
                    switch.failed();
                    hessians.forget_current();
                }
                _ => {
                    if !damping.raise() {
                        break Termination::NoDescent;
                    }
                }
            }
        };
        let covariance = factors.final_gn(cur).map(inverse);
        Ok(self.finish(sample, pose, cur.cost, termination, iterations, covariance))
    }

    /// The report of a solve that ended at `pose`: a pose that is not finite or out of the
    /// robot's reach is a divergence, a converged pose without covariance is singular.
    fn finish(
        &self,
        sample: &Sample<T, M>,
        pose: Pose<T>,
        cost: T,
        termination: Termination,
        iterations: usize,
        covariance: Option<SMatrix<T, N, N>>,
    ) -> (Pose<T>, SolveReport<T, N>) {
        let diverged =
            !pose.is_finite() || !cost.is_finite() || pose.position.norm() > self.reach();
        let termination = if diverged {
            Termination::Diverged
        } else if covariance.is_none() && termination.converged() {
            Termination::Singular
        } else {
            termination
        };
        let report = SolveReport {
            termination,
            iterations,
            cost,
            measurements: sample.used,
            restarts: 0,
            covariance,
        };
        (pose, report)
    }
}

/// Why a solve ends before its next step, if it does: a cost that is not finite, residuals
/// at rounding level (nothing left to fit), or the iteration limit.
#[inline]
fn stop_before_step<T: RealField + Copy>(
    cost: T,
    floor: T,
    iterations: usize,
    options: &SolverOptions<T>,
) -> Option<Termination> {
    if !cost.is_finite() {
        Some(Termination::Diverged)
    } else if cost <= floor {
        Some(Termination::CostTolerance)
    } else if iterations == options.max_iterations {
        Some(Termination::MaxIterations)
    } else {
        None
    }
}
