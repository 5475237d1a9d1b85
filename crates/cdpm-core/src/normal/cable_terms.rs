//! Pieces of the per-cable pass of `Robot::normal_kinds`: the lever arms before it, the
//! rows' second derivatives inside it, the degeneracy check after it. All are inlined into
//! the pass, so that its loop over the cables still vectorises.

use nalgebra::{Matrix3, RealField};

use super::{LENGTH, PHI, THETA};
use crate::error::{CoreError, Degeneracy, Result};
use crate::model::Pose;
use crate::robot::Robot;

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// `s_i = Q r_i` of every cable, as structure of arrays (left zero for a point
    /// platform).
    #[inline(always)]
    pub(super) fn lever_arms(&self, pose: &Pose<T>, s: &mut [[T; M]; 3]) {
        if !self.model().is_point() {
            let l = self.lanes();
            let q: Matrix3<T> = pose.orientation.to_rotation_matrix().into_inner();
            for i in 0..M {
                let (rx, ry, rz) = (l.r[0][i], l.r[1][i], l.r[2][i]);
                for (k, sk) in s.iter_mut().enumerate() {
                    sk[i] = q[(k, 0)] * rx + q[(k, 1)] * ry + q[(k, 2)] * rz;
                }
            }
        }
    }
}

/// One cable's `T = Σ w² r ∇²_u h` over its rows, upper triangle in the order of the pass's
/// `sum` (the Newton matrix folds `S − T`). For the length ∇²ρ = (1 − ûûᵀ)/ρ; for an angle
/// ψ = atan2(y, z) in its plane, ∇²ψ = −(∇ψ mᵀ + m ∇ψᵀ) with m = (y e_y + z e_z)/(y² + z²)
/// the radial direction over the distance (e_y, e_z the plane's axes in F).
///
/// `u` is the cable vector in F, `v = Q_Aᵀ u`, `lanes[k][i]` the columns of cable `i`'s `Q_A`,
/// `inv` = `[1/ρ, 1/(v_y² + v_z²), 1/(v_x² + v_z²)]`, `wr` = `[w_ρ² r_ρ, w_θ r_θ, w_φ r_φ]`
/// and `b` = `[w_θ ∇θ, w_φ ∇φ]` (so that `wr · b` carries w² r for every row).
#[inline(always)]
pub(super) fn second_order<
    T: RealField + Copy,
    const M: usize,
    const LEN: bool,
    const TH: bool,
    const PH: bool,
>(
    u: [T; 3],
    v: [T; 3],
    (lanes, i): (&[[T; M]; 9], usize),
    inv: [T; 3],
    wr: [T; 3],
    b: [&[T; 3]; 2],
) -> [T; 6] {
    let zero = T::zero();
    let q = |k: usize| lanes[k][i];
    let [vx, vy, vz] = v;
    let [inv_rho, inv_t, inv_p] = inv;
    let [kl, at, ap] = wr;
    let [bt, bp] = b;
    let uh = [u[0] * inv_rho, u[1] * inv_rho, u[2] * inv_rho];
    let mt = if TH {
        [
            (q(3) * vy + q(6) * vz) * inv_t,
            (q(4) * vy + q(7) * vz) * inv_t,
            (q(5) * vy + q(8) * vz) * inv_t,
        ]
    } else {
        [zero; 3]
    };
    let mp = if PH {
        [
            (q(0) * vx + q(6) * vz) * inv_p,
            (q(1) * vx + q(7) * vz) * inv_p,
            (q(2) * vx + q(8) * vz) * inv_p,
        ]
    } else {
        [zero; 3]
    };
    let kl = if LEN { kl * inv_rho } else { zero };
    let mut t = [zero; 6];
    let mut k = 0;
    for x in 0..3 {
        for y in x..3 {
            let mut tk =
                -at * (bt[x] * mt[y] + mt[x] * bt[y]) - ap * (bp[x] * mp[y] + mp[x] * bp[y]);
            if LEN {
                let eye = if x == y { kl } else { zero };
                tk += eye - kl * uh[x] * uh[y];
            }
            t[k] = tk;
            k += 1;
        }
    }
    t
}

/// The first cable whose rows in use lie on degenerate geometry, as an error: a length row
/// of a zero-length cable, an angle row whose angle is undefined (`den_*` at most `tiny`).
#[inline(always)]
pub(super) fn degenerate_rows<
    T: RealField + Copy,
    const M: usize,
    const TH: bool,
    const PH: bool,
>(
    rows: &[u8; M],
    tiny: T,
    rho2: &[T; M],
    den_theta: &[T; M],
    den_phi: &[T; M],
) -> Result<()> {
    for i in 0..M {
        let bits = rows[i];
        if bits & LENGTH != 0 && rho2[i] <= tiny {
            return Err(CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::ZeroLengthCable,
            });
        }
        if (TH && bits & THETA != 0 && den_theta[i] <= tiny)
            || (PH && bits & PHI != 0 && den_phi[i] <= tiny)
        {
            return Err(CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::AngleUndefined,
            });
        }
    }
    Ok(())
}
