//! The normal equations of eq. (19) at one pose: `H = AᵀW²A`, `g = AᵀW²r`, `‖Wr‖²`.
//!
//! This is the solver's whole per-iteration cost, so it is written for speed rather than
//! reuse: the rows in use are decided once per sample ([`Sample`]), the rotation is turned
//! into a matrix once per evaluation, each cable's geometry is computed once for its
//! length and angle rows, and each row is assembled straight in the model's `N`
//! coordinates. The public, general-purpose row visitor is
//! [`Robot::for_each_row`](crate::Robot::for_each_row); `tests/solver.rs` checks that both
//! give the same `H` and `g`.

use nalgebra::{Matrix3, RealField, SMatrix, SVector, Vector3, convert};

use crate::error::{CoreError, Degeneracy, Measurement, Result};
use crate::kinematics::wrap_angle;
use crate::model::{Pose, PoseModel};
use crate::robot::Robot;
use crate::sensors::{Measurements, Method};
use crate::trig::atan2;

const LENGTH: u8 = 1;
const THETA: u8 = 2;
const PHI: u8 = 4;

/// One checked sample, ready for repeated evaluation.
#[derive(Clone, Copy)]
pub(crate) struct Sample<'a, T: RealField + Copy, const M: usize> {
    pub z: &'a Measurements<T, M>,
    /// Per cable, the rows in use: the robot has the sensor, the method uses it, the
    /// sample carries it (bits `LENGTH | THETA | PHI`).
    rows: [u8; M],
    /// Number of measurements in use.
    pub used: usize,
    /// The cost that residuals of a few ulps of each measurement would give: below it,
    /// cost changes are rounding noise.
    pub floor: T,
}

/// `AᵀW²A`, `AᵀW²r` and `‖Wr‖²` at one pose.
#[derive(Clone, Copy)]
pub(crate) struct Normal<T: RealField + Copy, const N: usize> {
    pub h: SMatrix<T, N, N>,
    pub g: SVector<T, N>,
    pub cost: T,
}

/// One cable's share of the normal equations, accumulated in the 3-D space of `u_i`.
///
/// Every row of cable `i` is `B_i d` with `d` the gradient of the measurement with
/// respect to `u_i` and `B_i = [1; [s]×]` (from `u̇ = ṗ + ω × s`, eqs. 9–11, `s = Q r_i`).
/// So the cable adds `B S Bᵀ` to `H` and `B c` to `g`, with `S = Σ w² d dᵀ` (3 × 3) and
/// `c = Σ w² r d`: its rows cost a 3-D rank-one update each, and the 6-D algebra is done
/// once per cable instead of once per row.
#[derive(Clone, Copy)]
struct CableSum<T> {
    /// Upper triangle of `S`: `[s00, s01, s02, s11, s12, s22]`.
    s: [T; 6],
    c: Vector3<T>,
}

impl<T: RealField + Copy> CableSum<T> {
    #[inline(always)]
    fn new() -> Self {
        CableSum {
            s: [T::zero(); 6],
            c: Vector3::zeros(),
        }
    }

    /// Add the row with gradient `d`, weight `w` and residual `r`; returns `(w r)²`.
    #[inline(always)]
    fn add(&mut self, d: &Vector3<T>, w: T, r: T) -> T {
        let wd = d * w;
        let wr = w * r;
        self.s[0] += wd.x * wd.x;
        self.s[1] += wd.x * wd.y;
        self.s[2] += wd.x * wd.z;
        self.s[3] += wd.y * wd.y;
        self.s[4] += wd.y * wd.z;
        self.s[5] += wd.z * wd.z;
        self.c += wd * wr;
        wr * wr
    }
}

impl<T: RealField + Copy, const N: usize> Normal<T, N> {
    /// Add `B S Bᵀ` and `B c` in the model's coordinates (upper triangle of `H`). `N` is a
    /// constant after monomorphisation: the match costs nothing and no index is out of range.
    #[inline(always)]
    fn fold(&mut self, model: PoseModel, s: &Vector3<T>, acc: &CableSum<T>) {
        let [s00, s01, s02, s11, s12, s22] = acc.s;
        let c = &acc.c;
        let h = &mut self.h;
        let g = &mut self.g;
        match N {
            2 => {
                h[(0, 0)] += s00;
                h[(0, 1)] += s01;
                h[(1, 1)] += s11;
                g[0] += c.x;
                g[1] += c.y;
            }
            3 if model == PoseModel::PlanarRigid => {
                // Third row of B: b = (−s_y, s_x, 0), since (s × d)_z = s_x d_y − s_y d_x.
                let (bx, by) = (-s.y, s.x);
                h[(0, 0)] += s00;
                h[(0, 1)] += s01;
                h[(1, 1)] += s11;
                let sb0 = s00 * bx + s01 * by;
                let sb1 = s01 * bx + s11 * by;
                h[(0, 2)] += sb0;
                h[(1, 2)] += sb1;
                h[(2, 2)] += bx * sb0 + by * sb1;
                g[0] += c.x;
                g[1] += c.y;
                g[2] += bx * c.x + by * c.y;
            }
            3 => {
                h[(0, 0)] += s00;
                h[(0, 1)] += s01;
                h[(0, 2)] += s02;
                h[(1, 1)] += s11;
                h[(1, 2)] += s12;
                h[(2, 2)] += s22;
                g[0] += c.x;
                g[1] += c.y;
                g[2] += c.z;
            }
            6 => {
                // K = [s]×. Columns of K S are s × S_j; the position–rotation block of
                // B S Bᵀ is S Kᵀ = (K S)ᵀ and the rotation block is K S Kᵀ.
                let sm = Matrix3::new(s00, s01, s02, s01, s11, s12, s02, s12, s22);
                let ks = Matrix3::from_columns(&[
                    s.cross(&sm.column(0).into_owned()),
                    s.cross(&sm.column(1).into_owned()),
                    s.cross(&sm.column(2).into_owned()),
                ]);
                // K S Kᵀ = K (K S)ᵀ: column j is s × (row j of K S).
                let kskt = Matrix3::from_columns(&[
                    s.cross(&ks.row(0).transpose()),
                    s.cross(&ks.row(1).transpose()),
                    s.cross(&ks.row(2).transpose()),
                ]);
                for col in 0..3 {
                    for row in 0..=col {
                        h[(row, col)] += sm[(row, col)];
                        h[(row + 3, col + 3)] += kskt[(row, col)];
                    }
                    for row in 0..3 {
                        // Upper-right block (p rows, ω columns): (S Kᵀ)[row, col] = (K S)[col, row].
                        h[(row, col + 3)] += ks[(col, row)];
                    }
                }
                let w = s.cross(c);
                for k in 0..3 {
                    g[k] += c[k];
                    g[k + 3] += w[k];
                }
            }
            // Robot constructors only accept N ∈ {2, 3, 6}.
            _ => {}
        }
    }
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// Check a sample before solving: every measurement in use finite, and enough of them.
    pub(crate) fn sample<'a>(
        &self,
        z: &'a Measurements<T, M>,
        method: Method,
    ) -> Result<Sample<'a, T, M>> {
        let mut rows = [0u8; M];
        let mut used = 0;
        let mut floor = T::zero();
        let four_eps = T::default_epsilon() * convert::<f64, T>(4.0);
        for (i, bits) in rows.iter_mut().enumerate() {
            for (k, m) in Measurement::ALL.into_iter().enumerate() {
                let w = self.weight_fast(i, k);
                if w == T::zero() || !method.uses(m) || !z.mask.get(i, m) {
                    continue;
                }
                let v = z.value(i, m);
                if !v.is_finite() {
                    return Err(CoreError::NonFiniteMeasurement {
                        cable: i,
                        measurement: m,
                    });
                }
                *bits |= 1 << k;
                used += 1;
                let ulps = w * four_eps * (T::one() + v.abs());
                floor += ulps * ulps;
            }
        }
        if used < N {
            return Err(CoreError::TooFewMeasurements {
                available: used,
                required: N,
            });
        }
        Ok(Sample {
            z,
            rows,
            used,
            floor,
        })
    }

    /// The normal equations at `pose` (eqs. 19–20, 22), angle residuals wrapped (SPEC).
    pub(crate) fn normal(&self, sample: &Sample<'_, T, M>, pose: &Pose<T>) -> Result<Normal<T, N>> {
        let model = self.model();
        let rigid = !model.is_point();
        let tiny = self.tiny_sq();
        let rot: Matrix3<T> = if rigid {
            pose.orientation.to_rotation_matrix().into_inner()
        } else {
            Matrix3::identity()
        };
        let mut out = Normal {
            h: SMatrix::zeros(),
            g: SVector::zeros(),
            cost: T::zero(),
        };
        let z = sample.z;
        for i in 0..M {
            let bits = sample.rows[i];
            if bits == 0 {
                continue;
            }
            let s = if rigid {
                rot * self.attachments()[i]
            } else {
                Vector3::zeros()
            };
            // Loop closure (8).
            let u = pose.position + s - self.anchors()[i];
            let mut acc = CableSum::new();
            if bits & LENGTH != 0 {
                let rho2 = u.norm_squared();
                if rho2 <= tiny {
                    return Err(CoreError::DegenerateGeometry {
                        cable: i,
                        kind: Degeneracy::ZeroLengthCable,
                    });
                }
                // ρ (1) and dρ/dt = c_iᵀ t / ρ_i (eqs. 2–5).
                let rho = rho2.sqrt();
                let d = u * rho.recip();
                out.cost += acc.add(&d, self.weight_fast(i, 0), z.length[i] - rho);
            }
            if bits & (THETA | PHI) == 0 {
                out.fold(model, &s, &acc);
                continue;
            }
            let q = &self.anchor_frames()[i];
            let v = q.tr_mul(&u);
            let undefined = CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::AngleUndefined,
            };
            if bits & THETA != 0 {
                // θ = atan2(uy, uz) (6); its row of G_i (eq. 7), rotated into F (eq. 13).
                let den2 = v.y * v.y + v.z * v.z;
                if den2 <= tiny {
                    return Err(undefined);
                }
                let inv = den2.recip();
                let d = (q.column(1) * v.z - q.column(2) * v.y) * inv;
                let r = wrap_angle(z.theta[i] - atan2(v.y, v.z));
                out.cost += acc.add(&d, self.weight_fast(i, 1), r);
            }
            if bits & PHI != 0 {
                // φ = atan2(ux, uz) (6).
                let den2 = v.x * v.x + v.z * v.z;
                if den2 <= tiny {
                    return Err(undefined);
                }
                let inv = den2.recip();
                let d = (q.column(0) * v.z - q.column(2) * v.x) * inv;
                let r = wrap_angle(z.phi[i] - atan2(v.x, v.z));
                out.cost += acc.add(&d, self.weight_fast(i, 2), r);
            }
            out.fold(model, &s, &acc);
        }
        for c in 0..N {
            for r in 0..c {
                out.h[(c, r)] = out.h[(r, c)];
            }
        }
        Ok(out)
    }
}
