//! First-order kinematics: `J1`, `K` (eqs. 3–5), `D_i` / `J2` (eqs. 7–16) and the combined
//! `A = diag(K, 1)⁻¹ [J1; J2]` (eqs. 17, 22), in twist coordinates `t = [ṗ; ω]`.

use nalgebra::{Matrix2x6, RealField, RowSVector, SMatrix, Vector3, Vector6};

use crate::error::{CoreError, Degeneracy, Measurement, Result};
use crate::kinematics::{CableGeometry, pulley_undefined};
use crate::model::{Pose, PoseModel};
use crate::robot::Robot;
use crate::sensors::{Mask, Method};
use crate::trig::atan2;

/// `A` of eq. (22) in the model's `N` coordinates, for every cable: row `i` of `length` is
/// `∂ρ_i/∂x`, `angle[i]` holds `∂θ_i/∂x` and `∂φ_i/∂x`. Orientation columns are in twist
/// coordinates (a small rotation δω in F).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jacobian<T: RealField + Copy, const M: usize, const N: usize> {
    pub length: SMatrix<T, M, N>,
    pub angle: [SMatrix<T, 2, N>; M],
}

/// `[d; s × d]`: the twist row of a quantity whose gradient with respect to `u_i` is `d`
/// (from `u̇ = ṗ + ω × s`, eq. 9–11).
#[inline]
fn twist_row<T: RealField + Copy>(s: &Vector3<T>, d: &Vector3<T>) -> Vector6<T> {
    let w = s.cross(d);
    Vector6::new(d.x, d.y, d.z, w.x, w.y, w.z)
}

/// Gather the model's columns out of a twist row.
#[inline]
pub(crate) fn project<T: RealField + Copy, const N: usize>(
    model: PoseModel,
    row: &Vector6<T>,
) -> RowSVector<T, N> {
    let idx = model.twist_indices();
    let mut out = RowSVector::<T, N>::zeros();
    for k in 0..N {
        out[k] = row[idx[k]];
    }
    out
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// Value and twist row of measurement `m` of cable `i` from its geometry.
    #[inline]
    pub(crate) fn value_and_row(
        &self,
        i: usize,
        g: &CableGeometry<T>,
        m: Measurement,
        tiny: T,
    ) -> Result<(T, Vector6<T>)> {
        let (h, d) = self.value_and_gradient(i, g, m, tiny)?;
        Ok((h, twist_row(&g.s, &d)))
    }

    /// Value of measurement `m` of cable `i` and its gradient with respect to `u_i` in F:
    /// the translation part of its twist row, all the normal equations need (they fold
    /// the lever arm once per cable).
    #[inline]
    pub(crate) fn value_and_gradient(
        &self,
        i: usize,
        g: &CableGeometry<T>,
        m: Measurement,
        tiny: T,
    ) -> Result<(T, Vector3<T>)> {
        if g.radius > T::zero() {
            return self.pulley_gradient(i, g, m, tiny);
        }
        let v = g.v;
        match m {
            Measurement::Length => {
                if g.rho * g.rho <= tiny {
                    return Err(CoreError::DegenerateGeometry {
                        cable: i,
                        kind: Degeneracy::ZeroLengthCable,
                    });
                }
                // dρ/dt = c_iᵀ t / ρ_i (eqs. 2–5).
                Ok((g.rho, g.u / g.rho))
            }
            Measurement::Theta | Measurement::Phi => {
                let (num, den2) = if m == Measurement::Theta {
                    (v.y, v.y * v.y + v.z * v.z)
                } else {
                    (v.x, v.x * v.x + v.z * v.z)
                };
                if den2 <= tiny {
                    return Err(CoreError::DegenerateGeometry {
                        cable: i,
                        kind: Degeneracy::AngleUndefined,
                    });
                }
                // One row of G_i (eq. 7), in the anchor frame, then rotated into F (eq. 13).
                let z = T::zero();
                let ga = if m == Measurement::Theta {
                    Vector3::new(z, v.z / den2, -v.y / den2)
                } else {
                    Vector3::new(v.z / den2, z, -v.x / den2)
                };
                Ok((atan2(num, v.z), self.anchor_frames()[i] * ga))
            }
        }
    }

    /// Value and gradient with respect to `u_i` of measurement `m` of a swivel-pulley cable
    /// (conventions: Swivel pulleys): gradients in the anchor frame from [`PulleyWrap`],
    /// rotated into F.
    #[inline]
    fn pulley_gradient(
        &self,
        i: usize,
        g: &CableGeometry<T>,
        m: Measurement,
        tiny: T,
    ) -> Result<(T, Vector3<T>)> {
        let w = g.pulley.ok_or_else(|| pulley_undefined(i))?;
        let (h, ga) = match m {
            Measurement::Length => (g.rho, w.length_gradient()),
            Measurement::Theta => (atan2(g.v.y, g.v.z), w.theta_gradient()),
            Measurement::Phi => {
                let (phi, den, gradient) = w.phi_and_gradient();
                if den * g.rho * g.rho <= tiny {
                    return Err(CoreError::DegenerateGeometry {
                        cable: i,
                        kind: Degeneracy::AngleUndefined,
                    });
                }
                (phi, gradient)
            }
        };
        Ok((h, self.anchor_frames()[i] * ga))
    }

    /// `J1` (eqs. 4–5, rows `c_iᵀ = [u_iᵀ, ((Q r_i) × u_i)ᵀ]`) and the diagonal of `K`
    /// (the lengths), in full twist coordinates. A pulley cable's row is `ρ_i` times its
    /// length row, `u_i` replaced by `ρ_i d_i` (`d_i` the direction of the straight part),
    /// so that `K⁻¹ J1` stays `dρ/dt`; it is NaN where the pulley is undefined.
    pub fn length_jacobian(&self, pose: &Pose<T>) -> (SMatrix<T, M, 6>, [T; M]) {
        let mut j1 = SMatrix::<T, M, 6>::zeros();
        let mut k = [T::zero(); M];
        for (i, ki) in k.iter_mut().enumerate() {
            let g = self.geometry(i, pose);
            let u = if g.radius > T::zero() {
                g.direction(&self.anchor_frames()[i])
                    .map_or(Vector3::repeat(T::zero() / T::zero()), |d| d * g.rho)
            } else {
                g.u
            };
            let c = twist_row(&g.s, &u);
            j1.set_row(i, &c.transpose());
            *ki = g.rho;
        }
        (j1, k)
    }

    /// The blocks `D_i` of `J2` (eqs. 12–13, 16), in full twist coordinates.
    pub fn angle_jacobian(&self, pose: &Pose<T>) -> Result<[Matrix2x6<T>; M]> {
        let tiny = self.tiny_sq();
        let mut out = [Matrix2x6::zeros(); M];
        for (i, d) in out.iter_mut().enumerate() {
            let g = self.geometry(i, pose);
            let (_, rt) = self.value_and_row(i, &g, Measurement::Theta, tiny)?;
            let (_, rp) = self.value_and_row(i, &g, Measurement::Phi, tiny)?;
            d.set_row(0, &rt.transpose());
            d.set_row(1, &rp.transpose());
        }
        Ok(out)
    }

    /// `A` (eq. 22) for every measurement of every cable, in the model's coordinates.
    /// Planar robots get a zero θ row (θ is identically zero in the plane).
    pub fn jacobian(&self, pose: &Pose<T>) -> Result<Jacobian<T, M, N>> {
        let tiny = self.tiny_sq();
        let model = self.model();
        let mut jac: Jacobian<T, M, N> = Jacobian {
            length: SMatrix::zeros(),
            angle: [SMatrix::zeros(); M],
        };
        for i in 0..M {
            let g = self.geometry(i, pose);
            let (_, r) = self.value_and_row(i, &g, Measurement::Length, tiny)?;
            jac.length.set_row(i, &project(model, &r));
            if !model.is_planar() {
                let (_, r) = self.value_and_row(i, &g, Measurement::Theta, tiny)?;
                jac.angle[i].set_row(0, &project(model, &r));
            }
            let (_, r) = self.value_and_row(i, &g, Measurement::Phi, tiny)?;
            jac.angle[i].set_row(1, &project(model, &r));
        }
        Ok(jac)
    }

    /// Visit the rows of `A` (eq. 22) of the measurements in use — those the robot has, the
    /// method uses and `mask` marks present — in cable order, length then θ then φ.
    /// The callback gets the cable, the measurement, its predicted value `h_k(x)`, its
    /// weight `1/(ασ)` (eq. 20) and its row. Returns the number of rows visited.
    pub fn for_each_row<F>(
        &self,
        pose: &Pose<T>,
        method: Method,
        mask: &Mask<M>,
        mut f: F,
    ) -> Result<usize>
    where
        F: FnMut(usize, Measurement, T, T, &RowSVector<T, N>),
    {
        let tiny = self.tiny_sq();
        let mut rows = 0;
        for i in 0..M {
            let g = self.geometry(i, pose);
            for (k, m) in Measurement::ALL.into_iter().enumerate() {
                let w = self.weight_fast(i, k);
                if w == T::zero() || !method.uses(m) || !mask.get(i, m) {
                    continue;
                }
                let (h, r) = self.value_and_row(i, &g, m, tiny)?;
                f(i, m, h, w, &project(self.model(), &r));
                rows += 1;
            }
        }
        Ok(rows)
    }
}
