//! Monte Carlo consistency of the covariances cdpm reports (docs/covariance.md): draw
//! measurements with Gaussian noise of exactly the σ the solver weighs them by, estimate,
//! and compare the error with the reported covariance through the normalised estimation
//! error squared, `NEES = eᵀ P⁻¹ e`.
//!
//! `e` is in the covariance's coordinates (docs/conventions.md §Pose models): the position
//! error, and for rigid bodies the rotation `δω` in F with `Q_est = exp([δω]×) Q_true`, i.e.
//! the rotation vector of `Q_est Q_trueᵀ` (the planar rigid body keeps its z component).
//! With a consistent covariance the mean of `K` independent NEES of an `n`-dof estimate is
//! distributed as `χ²(K n) / K`.

#![allow(dead_code)]

use cdpm_core::nalgebra::{Cholesky, SMatrix, SVector, UnitQuaternion, Vector3};
use cdpm_core::{
    Filter, FilterOptions, FilterStatus, Measurement, Measurements, Method, Pose, Robot,
    SolverOptions, chi2_quantile,
};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

/// Two-sided probability of the consistency bounds.
pub const BOUND_PROBABILITY: f64 = 0.95;

/// The two-sided 95 % bounds of the mean of `k` independent χ²(`n`) variables:
/// the 2.5 % and 97.5 % quantiles of χ²(k n), divided by `k`.
pub fn mean_bounds(k: usize, n: usize) -> (f64, f64) {
    let tail = (1.0 - BOUND_PROBABILITY) / 2.0;
    let kf = k as f64;
    (
        chi2_quantile(k * n, tail) / kf,
        chi2_quantile(k * n, 1.0 - tail) / kf,
    )
}

/// The regularised lower incomplete gamma function `P(a, x)` by its power series
/// `P = x^a e^{-x} / Γ(a+1) · Σ x^j / ((a+1)…(a+j))`, summed in f64 with the prefactor
/// in logarithms (Stirling's series for ln Γ): an independent check of the χ² quantiles,
/// the χ²(ν) CDF at `x` being `P(ν/2, x/2)`.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    // ln Γ(a + 1) by Stirling's series, exact to f64 rounding for a ≥ 10.
    let z = a + 1.0;
    let ln_gamma = (z - 0.5) * z.ln() - z + 0.5 * std::f64::consts::TAU.ln() + 1.0 / (12.0 * z)
        - 1.0 / (360.0 * z.powi(3))
        + 1.0 / (1260.0 * z.powi(5));
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut j = 1.0;
    while term > 1e-17 * sum {
        term *= x / (a + j);
        sum += term;
        j += 1.0;
    }
    (a * x.ln() - x - ln_gamma + sum.ln()).exp()
}

/// One line of the table: a robot, a pose, a method, and what the Monte Carlo gave.
#[derive(Debug, Clone)]
pub struct Row {
    pub model: &'static str,
    pub robot: &'static str,
    pub pose: &'static str,
    pub method: &'static str,
    pub k: usize,
    /// Samples that gave a pose with a covariance (converged, non-singular).
    pub solved: usize,
    /// Samples whose solve returned an error, did not converge, or had no covariance.
    pub errors: usize,
    pub not_converged: usize,
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Row {
    pub fn consistent(&self) -> bool {
        self.solved == self.k && self.mean >= self.lo && self.mean <= self.hi
    }

    /// A Markdown table row.
    pub fn markdown(&self) -> String {
        format!(
            "| {} | {} | {} | {} | {} | {} / {} | {:.3} | [{:.3}, {:.3}] | {} |",
            self.model,
            self.robot,
            self.pose,
            self.method,
            self.k,
            self.errors,
            self.not_converged,
            self.mean,
            self.lo,
            self.hi,
            if self.consistent() { "yes" } else { "no" },
        )
    }
}

/// The σ the solver divides measurement `m` of cable `i` by: `α σ` (eq. 20).
fn sigma<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    i: usize,
    m: Measurement,
) -> Option<f64> {
    robot.weight(i, m).map(|w| 1.0 / w)
}

fn normal(rng: &mut StdRng) -> f64 {
    StandardNormal.sample(rng)
}

/// The robot's measurements at `truth` with Gaussian noise of the solver's σ on every
/// one. The attitude sensor's σ is about the platform's axes (docs/conventions.md
/// §Attitude and tilt): the sensor reads `Q exp([n]×) M` with `n_k ~ N(0, (α σ_k)²)`.
pub fn noisy<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    truth: &Pose<f64>,
    rng: &mut StdRng,
) -> Measurements<f64, M> {
    let mut z = robot.measure(truth).expect("the truth is measurable");
    for i in 0..M {
        if let Some(s) = sigma(robot, i, Measurement::Length) {
            z.length[i] += s * normal(rng);
        }
        if let Some(s) = sigma(robot, i, Measurement::Theta) {
            z.theta[i] += s * normal(rng);
        }
        if let Some(s) = sigma(robot, i, Measurement::Phi) {
            z.phi[i] += s * normal(rng);
        }
    }
    if let Some(a) = robot.attitude_sensor() {
        let alpha = robot.alpha().1;
        let n = Vector3::from_fn(|k, _| alpha * a.sigma[k] * normal(rng));
        let read = truth.orientation * UnitQuaternion::from_scaled_axis(n) * a.mount;
        let r = read.scaled_axis();
        z.set_attitude([r.x, r.y, r.z]);
    }
    z
}

/// The error of `estimate` in the covariance's coordinates (module docs), written from
/// docs/conventions.md rather than with `Robot::local`.
pub fn error<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    truth: &Pose<f64>,
    estimate: &Pose<f64>,
) -> SVector<f64, N> {
    let dp = estimate.position - truth.position;
    let dw = (estimate.orientation * truth.orientation.inverse()).scaled_axis();
    let twist = [dp.x, dp.y, dp.z, dw.x, dw.y, dw.z];
    let idx = robot.model().twist_indices();
    SVector::from_fn(|k, _| twist[idx[k]])
}

/// `eᵀ P⁻¹ e`; `None` when `P` is not positive definite.
pub fn nees<const N: usize>(e: &SVector<f64, N>, p: &SMatrix<f64, N, N>) -> Option<f64> {
    let c = Cholesky::new(*p)?;
    Some(e.dot(&c.solve(e)))
}

/// What to study: a robot under a name, a pose under a name.
pub struct Case<'a, const M: usize, const N: usize> {
    pub robot: &'a Robot<f64, M, N>,
    pub robot_name: &'static str,
    pub pose_name: &'static str,
    pub truth: Pose<f64>,
}

/// `k` noisy samples at the case's pose, each solved by `method` from the true pose with
/// the default options; mean NEES over those that gave a covariance.
pub fn solver_row<const M: usize, const N: usize>(
    case: &Case<'_, M, N>,
    method: Method,
    k: usize,
    seed: u64,
) -> Row {
    let mut rng = StdRng::seed_from_u64(seed);
    let options = SolverOptions::default();
    let mut sum = 0.0;
    let (mut solved, mut errors, mut not_converged) = (0, 0, 0);
    for _ in 0..k {
        let z = noisy(case.robot, &case.truth, &mut rng);
        let Ok((pose, report)) = case.robot.solve(&z, method, &case.truth, &options) else {
            errors += 1;
            continue;
        };
        let Some(p) = report.covariance.filter(|_| report.converged()) else {
            not_converged += 1;
            continue;
        };
        if let Some(v) = nees(&error(case.robot, &case.truth, &pose), &p) {
            sum += v;
            solved += 1;
        }
    }
    let (lo, hi) = mean_bounds(k, N);
    Row {
        model: case.robot.model().name(),
        robot: case.robot_name,
        pose: case.pose_name,
        method: method.name(),
        k,
        solved,
        errors,
        not_converged,
        mean: sum / solved.max(1) as f64,
        lo,
        hi,
    }
}

/// Samples after the initialisation (0.1 s at 100 Hz) in which the twist's initial σ
/// still shows in the pose covariance.
pub const SETTLE: usize = 10;

/// The filter's NEES over `runs` independent runs of `steps` samples every `dt` seconds.
#[derive(Debug, Clone)]
pub struct FilterRow {
    pub model: &'static str,
    pub robot: &'static str,
    pub runs: usize,
    pub steps: usize,
    pub dt: f64,
    /// Updates that did not track (re-initialisations, no fix, errors), over all runs.
    pub not_tracking: usize,
    /// Mean NEES over the runs at each step.
    pub per_step: Vec<f64>,
    /// Bounds of one step's mean over `runs` independent runs.
    pub lo: f64,
    pub hi: f64,
}

impl FilterRow {
    /// Fraction of the steps from [`SETTLE`] on whose run-averaged NEES lies within the
    /// bounds (0.95 expected of a consistent filter; the steps of one run are correlated,
    /// so this is a summary, not a test of its own).
    pub fn inside(&self) -> f64 {
        let s = &self.per_step[SETTLE.min(self.per_step.len() - 1)..];
        let n = s.iter().filter(|v| **v >= self.lo && **v <= self.hi);
        n.count() as f64 / s.len() as f64
    }

    /// The lowest run-averaged NEES of the steps 1 to [`SETTLE`] − 1, after the
    /// initialisation.
    pub fn early_min(&self) -> f64 {
        let end = SETTLE.min(self.per_step.len());
        self.per_step[1.min(end)..end]
            .iter()
            .fold(f64::INFINITY, |a, b| a.min(*b))
    }

    /// Mean of the per-step means from step `from` on.
    pub fn mean_from(&self, from: usize) -> f64 {
        let s = &self.per_step[from..];
        s.iter().sum::<f64>() / s.len() as f64
    }

    pub fn last(&self) -> f64 {
        *self.per_step.last().expect("at least one step")
    }

    pub fn markdown(&self) -> String {
        let last = self.last();
        format!(
            "| {} | {} | {} × {} @ {} Hz | {} | {:.3} | {:.3} | {:.3} | [{:.3}, {:.3}] | {} | {:.0} % |",
            self.model,
            self.robot,
            self.runs,
            self.steps,
            (1.0 / self.dt).round(),
            self.not_tracking,
            self.early_min(),
            self.mean_from(SETTLE),
            last,
            self.lo,
            self.hi,
            if last >= self.lo && last <= self.hi {
                "yes"
            } else {
                "no"
            },
            100.0 * self.inside(),
        )
    }
}

/// One step of the filter's process model (docs/conventions.md §Tracking filter) on the
/// truth: constant velocity plus white acceleration of spectral density `σ² · 1 s` per
/// coordinate, drawn from its exact covariance `σ² [[dt³/3, dt²/2], [dt²/2, dt]]`.
pub fn propagate<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    options: &FilterOptions<f64>,
    pose: &Pose<f64>,
    twist: &mut SVector<f64, N>,
    dt: f64,
    rng: &mut StdRng,
) -> Pose<f64> {
    let idx = robot.model().twist_indices();
    let mut step = *twist * dt;
    for k in 0..N {
        let s = if idx[k] < 3 {
            options.process_noise.linear
        } else {
            options.process_noise.angular
        };
        // Cholesky factor of the 2 × 2 covariance above.
        let a = (dt.powi(3) / 3.0).sqrt();
        let (g1, g2) = (normal(rng), normal(rng));
        step[k] += s * a * g1;
        twist[k] += s * (dt * dt / 2.0 / a * g1 + (dt / 4.0).sqrt() * g2);
    }
    robot.retract(pose, &step)
}

/// `runs` trajectories from the case's pose of the filter's own process model at its
/// default settings; NEES of the pose part of each report that tracks (updates that do
/// not are counted in `not_tracking` and left out of the means).
pub fn filter_row<const M: usize, const N: usize>(
    case: &Case<'_, M, N>,
    runs: usize,
    steps: usize,
    dt: f64,
    seed: u64,
) -> FilterRow {
    let options = FilterOptions::default();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut counts = vec![0usize; steps];
    let mut sums = vec![0.0; steps];
    let mut not_tracking = 0;
    for _ in 0..runs {
        let mut filter = Filter::new(*case.robot, options, case.truth).expect("valid options");
        let mut truth = case.truth;
        // The platform starts at rest; the filter's initial twist σ covers that, and by
        // the end of a run the measurements have replaced that prior.
        let mut twist = SVector::<f64, N>::zeros();
        for j in 0..steps {
            if j > 0 {
                truth = propagate(case.robot, &options, &truth, &mut twist, dt, &mut rng);
            }
            let z = noisy(case.robot, &truth, &mut rng);
            let report = filter.update(&z, j as f64 * dt);
            let ok = matches!(
                report.as_ref().map(|r| r.status),
                Ok(FilterStatus::Tracking) | Ok(FilterStatus::Initialised)
            );
            let value = report.ok().and_then(|r| {
                nees(
                    &error(case.robot, &truth, &r.state.pose),
                    &r.state.pose_covariance,
                )
            });
            match value.filter(|_| ok) {
                Some(v) => {
                    sums[j] += v;
                    counts[j] += 1;
                }
                None => not_tracking += 1,
            }
        }
    }
    let (lo, hi) = mean_bounds(runs, N);
    FilterRow {
        model: case.robot.model().name(),
        robot: case.robot_name,
        runs,
        steps,
        dt,
        not_tracking,
        per_step: sums
            .iter()
            .zip(&counts)
            .map(|(s, c)| s / (*c).max(1) as f64)
            .collect(),
        lo,
        hi,
    }
}
