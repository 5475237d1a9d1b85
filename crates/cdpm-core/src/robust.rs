//! Robust fusion (conventions: Robust loss): eq. (19) with each normalised residual's
//! square replaced by a [`Loss`], minimised by iteratively reweighted Gauss–Newton. A cable
//! that slipped or an encoder that jumped then pulls the estimate by a bounded amount
//! (Huber) or hardly at all (Cauchy), and its final weight flags it.
//!
//! The least-squares solve itself is untouched: [`Robot::solve`] hands a robust loss to
//! [`Robot::solve_robust`], which starts from the least-squares solution and reweights at
//! every iteration.

use nalgebra::{RealField, SMatrix, SVector, convert};

use crate::error::{Measurement, Result};
use crate::kinematics::wrap_angle;
use crate::linalg::{inverse, ldl, solve};
use crate::loss::Loss;
use crate::model::Pose;
use crate::platform::PlatformSample;
use crate::residuals::Residuals;
use crate::robot::Robot;
use crate::sensors::{Mask, Measurements, Method, best_in_use, per_measurement};
use crate::solver::{SolveReport, SolverOptions, Termination};

per_measurement! {
    /// The IRLS weight `ψ(e)/e` of each measurement in use at a pose, in (0, 1], laid out as
    /// [`Residuals`]; and which of them the loss flags ([`Loss::flags`]: a weight below that
    /// of a 5σ residual).
    pub struct Weights {
        mask: "Which weights are in use (the residuals' mask); the others are 1.",
        /// The measurements flagged as outliers; a platform sensor is flagged when one of its
        /// rows is.
        flagged: Mask<M>,
    }
}

impl<T: RealField + Copy, const M: usize> Weights<T, M> {
    /// The weights `loss` gives the normalised residuals `r`.
    pub fn of(loss: &Loss<T>, r: &Residuals<T, M>) -> Self {
        let w = |e: &T| loss.weight(*e);
        let mut out = Weights {
            length: r.length.each_ref().map(w),
            theta: r.theta.each_ref().map(w),
            phi: r.phi.each_ref().map(w),
            attitude: r.attitude.each_ref().map(w),
            tilt: r.tilt.each_ref().map(w),
            mask: r.mask,
            flagged: Mask::NONE,
        };
        for m in Measurement::ALL {
            for i in 0..M {
                let used = r.mask.get(i, m);
                let flagged = used && loss.flags(out.row(m)[i]);
                out.flagged.set_unchecked(i, m, flagged);
                // Weights not in use are those of a zero residual: 1.
                if !used {
                    out.row_mut(m)[i] = T::one();
                }
            }
        }
        out.flagged.attitude = r.mask.attitude && out.attitude.iter().any(|&w| loss.flags(w));
        out.flagged.tilt = r.mask.tilt && out.tilt.iter().any(|&w| loss.flags(w));
        out
    }

    /// The weight of measurement `m` of cable `i`, if it is in use.
    pub fn get(&self, i: usize, m: Measurement) -> Option<T> {
        self.mask.get(i, m).then(|| self.row(m)[i])
    }

    /// The cable measurement in use with the lowest weight, and that weight.
    pub fn lowest(&self) -> Option<(usize, Measurement, T)> {
        best_in_use(&self.mask, |m| *self.row(m), |w: T, b: T| w < b)
    }

    /// Number of flagged measurements (cable measurements and platform sensors).
    pub fn flagged_count(&self) -> usize {
        let f = &self.flagged;
        let cables = (0..M)
            .map(|i| usize::from(f.length[i]) + usize::from(f.theta[i]) + usize::from(f.phi[i]))
            .sum::<usize>();
        cables + usize::from(f.attitude) + usize::from(f.tilt)
    }

    /// `Σ 2ρ(e)` of the residuals in use: the robust cost.
    fn cost(loss: &Loss<T>, r: &Residuals<T, M>) -> T {
        let mut c = T::zero();
        for i in 0..M {
            for m in Measurement::ALL {
                if let Some(e) = r.get(i, m) {
                    c += loss.cost(e);
                }
            }
        }
        if r.mask.attitude {
            c += r.attitude.iter().fold(T::zero(), |a, &e| a + loss.cost(e));
        }
        if r.mask.tilt {
            c += r.tilt.iter().fold(T::zero(), |a, &e| a + loss.cost(e));
        }
        c
    }
}

/// The robust cost of one pose and its quadratic models: `g = Σ ψ(e) b` (`b` the row of
/// `W A`), the Gauss–Newton matrix of the robust cost `Σ max(ρ″(e), 0) b bᵀ` and the IRLS
/// matrix `Σ (ψ(e)/e) b bᵀ`.
struct Eval<T: RealField + Copy, const N: usize> {
    cost: T,
    g: SVector<T, N>,
    newton: SMatrix<T, N, N>,
    irls: SMatrix<T, N, N>,
}

/// Step halvings tried along each direction before it counts as failed.
const HALVINGS: usize = 8;

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// Solve eq. (19) with the robust loss of `options.loss` (conventions: Robust loss):
    /// the least-squares solve of [`Robot::solve`] (restarts included), then iteratively
    /// reweighted Gauss–Newton on the robust cost `Σ 2ρ(e)` from that pose. Each iteration
    /// recomputes the weights at the current pose and steps with the robust cost's
    /// Gauss–Newton matrix `Σ max(ρ″, 0) b bᵀ` where it is positive definite — Huber's
    /// outliers then pull with their constant force only, which converges in a few
    /// iterations where the plain IRLS matrix `Σ w b bᵀ` (`w = ψ(e)/e`, the fallback)
    /// converges linearly, and slowly for a measurement the others check weakly; a step
    /// that does not lower the robust cost is halved, then replaced by the IRLS step. At
    /// most `max_iterations` iterations; the tolerances as [`Robot::solve`]'s.
    /// [`Loss::Squared`] is [`Robot::solve`].
    ///
    /// The report's `cost` is the robust cost at the final pose (eq. (19)'s for the squared
    /// loss), so [`SolveReport::fits`] tests it against χ² as it would the squared cost: a
    /// redescending loss (Cauchy) still fits with a gross outlier, Huber's linear tail may
    /// not. `covariance` is `(AᵀW̃²A)⁻¹` with `W̃ = W diag(√w)`, the final weights held
    /// fixed: the covariance without the downweighted measurements' share. `iterations`
    /// and `restarts` count the least-squares solve's too.
    ///
    /// Returns the final weights (at the final pose) with the flagged measurements.
    pub fn solve_robust(
        &self,
        z: &Measurements<T, M>,
        method: Method,
        initial: &Pose<T>,
        options: &SolverOptions<T>,
    ) -> Result<(Pose<T>, SolveReport<T, N>, Weights<T, M>)> {
        self.check_options(options)?;
        let loss = options.loss;
        let squared = SolverOptions {
            loss: Loss::Squared,
            ..*options
        };
        let (mut pose, mut report) = self.solve(z, method, initial, &squared)?;
        if loss != Loss::Squared && report.converged() {
            let platform = self.platform_sample(z)?;
            let eval = |pose: &Pose<T>| self.robust_eval(z, method, &loss, &platform, pose);
            let mut cur = eval(&pose)?;
            let mut iterations = 0;
            let mut factor = SMatrix::<T, N, N>::zeros();
            let termination = loop {
                if iterations == options.max_iterations {
                    break Termination::MaxIterations;
                }
                iterations += 1;
                let tolerance = options.step_tolerance * (T::one() + pose.position.norm());
                let mut accepted = None;
                let mut smallest = None;
                for matrix in [&cur.newton, &cur.irls] {
                    if !ldl(matrix, &mut factor) {
                        continue;
                    }
                    let delta = solve(&factor, &cur.g);
                    let step = delta.norm();
                    smallest.get_or_insert(step);
                    if step <= tolerance {
                        // Converged: the step is within the tolerance of the optimum.
                        accepted = Some((self.retract(&pose, &delta), None, step));
                        break;
                    }
                    let mut alpha = T::one();
                    for _ in 0..HALVINGS {
                        let candidate = self.retract(&pose, &(delta * alpha));
                        if let Ok(next) = eval(&candidate)
                            && next.cost < cur.cost
                        {
                            accepted = Some((candidate, Some(next), step * alpha));
                            break;
                        }
                        alpha *= convert::<f64, T>(0.5);
                    }
                    if accepted.is_some() {
                        break;
                    }
                }
                match accepted {
                    None if smallest.is_none() => break Termination::Singular,
                    None => break Termination::NoDescent,
                    Some((next_pose, None, _)) => {
                        pose = next_pose;
                        cur = eval(&pose)?;
                        break Termination::StepTolerance;
                    }
                    Some((next_pose, Some(next), step)) => {
                        let decrease = cur.cost - next.cost;
                        pose = next_pose;
                        cur = next;
                        if step <= tolerance {
                            break Termination::StepTolerance;
                        }
                        if decrease <= options.cost_tolerance * cur.cost {
                            break Termination::CostTolerance;
                        }
                    }
                }
            };
            let covariance = ldl(&cur.irls, &mut factor).then(|| inverse(&factor));
            let restarts = report.restarts;
            let total = report.iterations + iterations;
            report = self.finish_robust(pose, cur.cost, termination, covariance, report);
            report.iterations = total;
            report.restarts = restarts;
        }
        let residuals = self.residuals(z, method, &pose)?;
        if loss != Loss::Squared {
            report.cost = Weights::cost(&loss, &residuals);
        }
        if !report.cost.is_finite() {
            report.termination = Termination::Diverged;
        }
        Ok((pose, report, Weights::of(&loss, &residuals)))
    }

    /// The report of a robust solve that ended at `pose`, as the least-squares solve's.
    fn finish_robust(
        &self,
        pose: Pose<T>,
        cost: T,
        termination: Termination,
        covariance: Option<SMatrix<T, N, N>>,
        ls: SolveReport<T, N>,
    ) -> SolveReport<T, N> {
        let diverged =
            !pose.is_finite() || !cost.is_finite() || pose.position.norm() > self.reach();
        let termination = if diverged {
            Termination::Diverged
        } else if covariance.is_none() && termination.converged() {
            Termination::Singular
        } else {
            termination
        };
        SolveReport {
            termination,
            cost,
            covariance,
            ..ls
        }
    }

    /// [`Eval`] at `pose`: the rows of [`Robot::for_each_row`] and the platform rows, with
    /// the weights of `loss`. Errors for a pose where a row in use is undefined.
    fn robust_eval(
        &self,
        z: &Measurements<T, M>,
        method: Method,
        loss: &Loss<T>,
        platform: &PlatformSample<T>,
        pose: &Pose<T>,
    ) -> Result<Eval<T, N>> {
        let mut out = Eval {
            cost: T::zero(),
            g: SVector::zeros(),
            newton: SMatrix::zeros(),
            irls: SMatrix::zeros(),
        };
        let mut add = |e: T, b: &SVector<T, N>| {
            out.cost += loss.cost(e);
            out.g += b * (loss.weight(e) * e);
            let bb = b * b.transpose();
            out.newton += bb * loss.curvature(e).max(T::zero());
            out.irls += bb * loss.weight(e);
        };
        self.for_each_row(pose, method, &z.mask, |i, m, h, w, row| {
            let r = z.value_unchecked(i, m) - h;
            let r = if m == Measurement::Length {
                r
            } else {
                wrap_angle(r)
            };
            add(w * r, &(row.transpose() * w));
        })?;
        if N == 6 && platform.rows() > 0 {
            // Platform rows are in the rotation coordinates, the spatial rigid body's 3–5.
            let rows = self.platform_rows_at(platform, &pose.orientation)?;
            for k in 0..rows.rows {
                let mut b = SVector::<T, N>::zeros();
                for c in 0..3 {
                    b[3 + c] = rows.a[(k, c)];
                }
                add(rows.r[k], &b);
            }
        }
        Ok(out)
    }
}

/// The definitions checked against each other: `w = ψ/e` and `ρ″ = ψ′` with `ψ = ρ′`.
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_and_costs_match_their_definitions() {
        let h = Loss::<f64>::huber();
        assert_eq!(h.weight(1.0), 1.0);
        assert!((h.weight(-2.69) - 0.5).abs() < 1e-12);
        assert!((h.cost(3.0) - (2.0 * 1.345 * 3.0 - 1.345 * 1.345)).abs() < 1e-12);
        let c = Loss::<f64>::cauchy();
        assert!((c.weight(2.385) - 0.5).abs() < 1e-12);
        // ψ = ρ′ and w = ψ/e, by central differences of ρ = cost/2.
        for loss in [h, c] {
            for e in [-7.0, -1.0, 0.3, 1.345, 2.0, 9.0] {
                let d = 1e-6;
                let psi = (loss.cost(e + d) - loss.cost(e - d)) / (4.0 * d);
                assert!((psi / e - loss.weight(e)).abs() < 1e-6, "{loss:?} at {e}");
                if (e.abs() - 1.345f64).abs() < 1e-3 {
                    continue; // Huber's kink
                }
                let psi = |x: f64| loss.weight(x) * x;
                let curvature = (psi(e + d) - psi(e - d)) / (2.0 * d);
                assert!(
                    (curvature - loss.curvature(e)).abs() < 1e-6,
                    "{loss:?} at {e}"
                );
            }
        }
        assert!(!Loss::Huber(0.0).is_valid() && !Loss::Cauchy(f64::NAN).is_valid());
        assert!(h.flags(h.weight(5.01)) && !h.flags(h.weight(4.99)));
        assert!(!Loss::<f64>::Squared.flags(1.0));
    }
}
