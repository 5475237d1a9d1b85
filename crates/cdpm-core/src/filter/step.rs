//! The filter's prediction and correction (conventions: Tracking filter).
//!
//! The state is the pose and its twist in the model's `N` coordinates, with the error of
//! the pose in twist coordinates (a small rotation `δω` in F, `Q ← exp([δω]×) Q`, as the
//! solver steps). Measurements depend on the pose only, `H = [A 0]` with `A` the rows of
//! eq. (22), so the correction is done in information form on the pose block
//! (`P_pp⁺ = (P_pp⁻¹ + AᵀW²A)⁻¹`) and carried to the twist through the cross-covariance:
//! `N × N` algebra only, whatever the number of measurements.

use nalgebra::{Matrix3, RealField, SMatrix, SVector, UnitQuaternion, Vector3, convert};

use super::{Filter, FilterState};
use crate::chi2::chi2_quantile;
use crate::error::{Measurement, Result};
use crate::kinematics::wrap_angle;
use crate::linalg::{inverse, ldl, solve};
use crate::model::PoseModel;
use crate::sensors::{Mask, Measurements};

/// The linearised prediction of one step: the error-state transition `[[A, B], [0, 1]]`
/// (pose, twist) over `dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Transition<T: RealField + Copy, const N: usize> {
    pub a: SMatrix<T, N, N>,
    pub b: SMatrix<T, N, N>,
}

/// The outcome of a correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Correction<T: RealField + Copy, const M: usize, const N: usize> {
    /// `None` when the prior or posterior information matrix is not positive definite.
    pub posterior: Option<FilterState<T, N>>,
    /// Measurements present in the sample (accepted or rejected).
    pub in_use: usize,
    pub used: usize,
    pub rejected: Mask<M>,
    pub rejected_count: usize,
}

impl<T: RealField + Copy, const M: usize, const N: usize> Correction<T, M, N> {
    pub fn empty() -> Self {
        Correction {
            posterior: None,
            in_use: 0,
            used: 0,
            rejected: Mask::NONE,
            rejected_count: 0,
        }
    }
}

/// The information the accepted rows add: `Y = AᵀW²A`, `g = AᵀW²r`.
struct Rows<T: RealField + Copy, const N: usize> {
    y: SMatrix<T, N, N>,
    g: SVector<T, N>,
}

impl<T: RealField + Copy, const N: usize> Rows<T, N> {
    /// Gate a block of `K` weighted rows (`r = w (z − h)`, `a = w ∂h/∂x`, rows of the
    /// model's coordinates) against the prior covariance `pp`: its normalised innovation
    /// `rᵀ (a P aᵀ + 1)⁻¹ r` against the χ²(K) quantile. Accepted rows are added; returns
    /// whether the block was accepted.
    fn gate<const K: usize>(
        &mut self,
        r: &SVector<T, K>,
        a: &SMatrix<T, K, N>,
        pp: &SMatrix<T, N, N>,
        threshold: Option<T>,
    ) -> bool {
        if let Some(thr) = threshold {
            let s = a * pp * a.transpose() + SMatrix::<T, K, K>::identity();
            let mut l = SMatrix::<T, K, K>::zeros();
            // S ≥ 1 is positive definite whenever P is: a failed factor is a broken prior,
            // which the correction reports by itself.
            if ldl(&s, &mut l) && r.dot(&solve(&l, r)) > thr {
                return false;
            }
        }
        self.y += a.transpose() * a;
        self.g += a.transpose() * r;
        true
    }
}

/// `exp([φ]×)` and the first-order left Jacobian `1 + ½[φ]×` of SO(3).
fn rotation_and_jacobian<T: RealField + Copy>(phi: &Vector3<T>) -> (Matrix3<T>, Matrix3<T>) {
    let r = UnitQuaternion::from_scaled_axis(*phi)
        .to_rotation_matrix()
        .into_inner();
    let h = phi * convert::<f64, T>(0.5);
    let z = T::zero();
    let k = Matrix3::new(z, -h.z, h.y, h.z, z, -h.x, -h.y, h.x, z);
    (r, Matrix3::identity() + k)
}

impl<T: RealField + Copy, const M: usize, const N: usize> Filter<T, M, N> {
    /// The error-state transition over `dt` at twist `v`. Positions and planar turns
    /// integrate exactly (`A = 1`, `B = dt`); the spatial rotation, `Q' = exp([ω dt]×) Q`,
    /// turns its error by `exp([ω dt]×)` and takes the twist's through the left Jacobian,
    /// to first order in `ω dt`.
    pub(crate) fn transition(&self, v: &SVector<T, N>, dt: T) -> Transition<T, N> {
        let mut a = SMatrix::<T, N, N>::identity();
        let mut b = SMatrix::<T, N, N>::identity() * dt;
        if self.robot.model() == PoseModel::SpatialRigid && N == 6 {
            let (r, j) = rotation_and_jacobian(&(Vector3::new(v[3], v[4], v[5]) * dt));
            for x in 0..3 {
                for y in 0..3 {
                    a[(3 + x, 3 + y)] = r[(x, y)];
                    b[(3 + x, 3 + y)] = j[(x, y)] * dt;
                }
            }
        }
        Transition { a, b }
    }

    /// The constant-velocity prediction of `s` to time `t`: `x ← x ⊕ v dt`, `P ← F P Fᵀ + Q`
    /// with white-noise acceleration of density `σ² · 1 s` per coordinate:
    /// `Q = q [[dt³/3, dt²/2], [dt²/2, dt]]`.
    /// Also returns the transition it used (`A = 1`, `B = 0` for a step of zero length).
    pub(crate) fn predict(
        &self,
        s: &FilterState<T, N>,
        t: T,
    ) -> (FilterState<T, N>, Transition<T, N>) {
        let dt = t - s.time;
        if dt <= T::zero() {
            let f = Transition {
                a: SMatrix::identity(),
                b: SMatrix::zeros(),
            };
            return (FilterState { time: t, ..*s }, f);
        }
        let f = self.transition(&s.twist, dt);
        let (a, b) = (f.a, f.b);
        let (spp, spv, svv) = (s.pose_covariance, s.cross_covariance, s.twist_covariance);
        let mut pp = a * spp * a.transpose()
            + a * spv * b.transpose()
            + b * spv.transpose() * a.transpose()
            + b * svv * b.transpose();
        let mut pv = a * spv + b * svv;
        let mut vv = svv;
        let idx = self.robot.model().twist_indices();
        let pn = self.options.process_noise;
        let (two, three) = (convert::<f64, T>(2.0), convert::<f64, T>(3.0));
        for k in 0..N {
            let sigma = if idx[k] < 3 { pn.linear } else { pn.angular };
            let q = sigma * sigma;
            pp[(k, k)] += q * dt * dt * dt / three;
            pv[(k, k)] += q * dt * dt / two;
            vv[(k, k)] += q * dt;
        }
        let prior = FilterState {
            time: t,
            pose: self.robot.retract(&s.pose, &(s.twist * dt)),
            twist: s.twist,
            pose_covariance: symmetric(&pp),
            cross_covariance: pv,
            twist_covariance: vv,
        };
        (prior, f)
    }

    /// Gate the sample's measurements against the prediction and fold the accepted ones in.
    pub(crate) fn correct(
        &self,
        prior: &FilterState<T, N>,
        z: &Measurements<T, M>,
    ) -> Result<Correction<T, M, N>> {
        let gate = |k: usize| self.options.gate_probability.map(|p| chi2_quantile(k, p));
        let (thr1, thr2, thr3) = (gate(1), gate(2), gate(3));
        let mut rows = Rows {
            y: SMatrix::zeros(),
            g: SVector::zeros(),
        };
        let mut out = Correction::empty();
        let pp = prior.pose_covariance;
        self.robot.for_each_row(
            &prior.pose,
            self.options.method,
            &z.mask,
            |i, m, h, w, a| {
                let v = z.value_unchecked(i, m);
                let r = if m == Measurement::Length {
                    v - h
                } else {
                    wrap_angle(v - h)
                };
                out.in_use += 1;
                let ok = rows.gate(&SVector::<T, 1>::new(w * r), &(a * w), &pp, thr1);
                if ok {
                    out.used += 1;
                } else {
                    out.rejected.set_unchecked(i, m, true);
                    out.rejected_count += 1;
                }
            },
        )?;
        if N == 6 {
            let ps = self.robot.platform_sample(z)?;
            let pr = self.robot.platform_rows_at(&ps, &prior.pose.orientation)?;
            let block = |first: usize| {
                // The rotation columns are the spatial rigid body's coordinates 3–5.
                let mut a = SMatrix::<T, 3, N>::zeros();
                let mut r = SVector::<T, 3>::zeros();
                for k in 0..3.min(pr.rows - first) {
                    r[k] = pr.r[first + k];
                    for x in 0..3 {
                        a[(k, 3 + x)] = pr.a[(first + k, x)];
                    }
                }
                (r, a)
            };
            let mut first = 0;
            if ps.attitude.is_some() {
                let (r, a) = block(0);
                out.in_use += 3;
                if rows.gate(&r, &a, &pp, thr3) {
                    out.used += 3;
                } else {
                    out.rejected.attitude = true;
                    out.rejected_count += 3;
                }
                first = 3;
            }
            if ps.tilt.is_some() {
                let (r3, a3) = block(first);
                let r = SVector::<T, 2>::new(r3[0], r3[1]);
                let a: SMatrix<T, 2, N> = a3.fixed_rows::<2>(0).into_owned();
                out.in_use += 2;
                if rows.gate(&r, &a, &pp, thr2) {
                    out.used += 2;
                } else {
                    out.rejected.tilt = true;
                    out.rejected_count += 2;
                }
            }
        }
        out.posterior = if out.used == 0 {
            Some(*prior)
        } else {
            posterior(prior, &rows, &self.robot)
        };
        Ok(out)
    }
}

/// The correction in information form on the pose block (see the module's doc).
fn posterior<T: RealField + Copy, const M: usize, const N: usize>(
    prior: &FilterState<T, N>,
    rows: &Rows<T, N>,
    robot: &crate::robot::Robot<T, M, N>,
) -> Option<FilterState<T, N>> {
    let mut l = SMatrix::<T, N, N>::zeros();
    let (ppp, ppv, pvv) = (
        prior.pose_covariance,
        prior.cross_covariance,
        prior.twist_covariance,
    );
    if !ldl(&ppp, &mut l) {
        return None;
    }
    let lambda = inverse(&l);
    if !ldl(&(lambda + rows.y), &mut l) {
        return None;
    }
    let pp = inverse(&l);
    let delta = solve(&l, &rows.g);
    // The twist moves with the pose through their correlation: G = P_vp P_pp⁻¹.
    let gain = ppv.transpose() * lambda;
    let vv = pvv - gain * (ppp - pp) * gain.transpose();
    let state = FilterState {
        time: prior.time,
        pose: robot.retract(&prior.pose, &delta),
        twist: prior.twist + gain * delta,
        pose_covariance: symmetric(&pp),
        cross_covariance: pp * lambda * ppv,
        twist_covariance: symmetric(&vv),
    };
    (state.pose.is_finite() && state.twist.iter().all(|v| v.is_finite())).then_some(state)
}

fn symmetric<T: RealField + Copy, const N: usize>(m: &SMatrix<T, N, N>) -> SMatrix<T, N, N> {
    (m + m.transpose()) * convert::<f64, T>(0.5)
}

#[cfg(test)]
mod tests {
    use nalgebra::{SVector, UnitQuaternion, Vector3};

    use super::super::{Filter, FilterOptions};
    use crate::catalog;
    use crate::model::Pose;

    /// The error-state transition against finite differences of the prediction itself:
    /// perturb the pose error and the twist, predict, and take the error of the result.
    #[test]
    fn transition_matches_finite_differences() {
        let robot = catalog::cogiro::<f64>().unwrap();
        let pose = Pose::new(
            Vector3::new(0.1, -0.2, 1.3),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
        );
        let f = Filter::new(robot, FilterOptions::default(), pose).unwrap();
        let v = SVector::<f64, 6>::new(0.3, -0.2, 0.1, 0.8, -0.5, 1.2);
        let dt = 0.01;
        let tr = f.transition(&v, dt);
        let ahead = robot.retract(&pose, &(v * dt));
        // The error of `p` relative to `ahead` in twist coordinates: position difference
        // and log(Q Q̄ᵀ) (the solver's left perturbation).
        let error = |p: &Pose<f64>| {
            let w = (p.orientation * ahead.orientation.inverse()).scaled_axis();
            let d = p.position - ahead.position;
            SVector::<f64, 6>::new(d.x, d.y, d.z, w.x, w.y, w.z)
        };
        let h = 1e-6;
        for j in 0..12 {
            let mut e = SVector::<f64, 6>::zeros();
            let mut dv = SVector::<f64, 6>::zeros();
            if j < 6 {
                e[j] = h;
            } else {
                dv[j - 6] = h;
            }
            let moved = robot.retract(&robot.retract(&pose, &e), &((v + dv) * dt));
            let fd = error(&moved) / h;
            let col = if j < 6 {
                tr.a.column(j).into_owned()
            } else {
                tr.b.column(j - 6).into_owned()
            };
            // The left Jacobian is first order in |ω dt| = 0.015: its neglected term is
            // |ω dt|²/6 of dt.
            let tol = if j < 6 {
                1e-6
            } else {
                dt * 0.015f64.powi(2) / 6.0 * 2.0 + 1e-8
            };
            assert!((fd - col).norm() < tol, "column {j}: {fd} vs {col}");
        }
    }
}
