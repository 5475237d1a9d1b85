//! The normal equations of eq. (19) at one pose: `H = AᵀW²A`, `g = AᵀW²r`, `‖Wr‖²`.
//!
//! This is the solver's whole per-iteration cost, so it is written for speed rather than
//! reuse. The rows in use, their weights and their measured values are settled once per
//! sample ([`Sample`]); a row not in use has weight 0 and contributes exactly nothing. The
//! per-cable work — loop closure, lengths, angles, gradients, residuals — then runs as
//! branch-free loops over structure-of-arrays geometry, which the compiler vectorises, and
//! each cable's rows are summed in the 3-D space of `u_i` and folded into the model's `N`
//! coordinates once per cable. The public, general-purpose row visitor is
//! [`Robot::for_each_row`](crate::Robot::for_each_row); `tests/normal.rs` checks the
//! solver's steps against it.

use nalgebra::{RealField, SMatrix, SVector, Vector3, convert};

use crate::error::{CoreError, Measurement, Result};
use crate::kinematics::wrap_angle;
use crate::model::{Pose, PoseModel};
use crate::platform::PlatformSample;
use crate::robot::Robot;
use crate::sensors::{Measurements, Method};
use crate::trig::atan2;

mod cable_terms;
use cable_terms::{degenerate_rows, second_order};

const LENGTH: u8 = 1;
const THETA: u8 = 2;
const PHI: u8 = 4;

/// One checked sample, ready for repeated evaluation.
#[derive(Clone, Copy)]
pub(crate) struct Sample<T: RealField + Copy, const M: usize> {
    /// Per cable, the rows in use: the robot has the sensor, the method uses it, the
    /// sample carries it (bits `LENGTH | THETA | PHI`).
    pub rows: [u8; M],
    /// Weight `1/(ασ)` of each row (length, θ, φ), 0 where the row is not in use.
    pub w: [[T; M]; 3],
    /// Measured values of the rows in use (0 elsewhere); angles wrapped to (−π, π], so
    /// that a residual needs at most one 2π correction.
    pub z: [[T; M]; 3],
    /// Union of `rows`: the kinds of measurement in use at all.
    kinds: u8,
    /// The platform sensors' readings in use.
    pub platform: PlatformSample<T>,
    /// Number of measurements in use.
    pub used: usize,
    /// The cost that residuals of a few ulps of each measurement would give: below it,
    /// cost changes are rounding noise.
    pub floor: T,
}

/// `AᵀW²A`, `AᵀW²r` and `‖Wr‖²` at one pose.
#[derive(Clone, Copy)]
pub(crate) struct Normal<T: RealField + Copy, const N: usize> {
    /// The Gauss–Newton matrix `AᵀW²A`.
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
/// once per cable instead of once per row. The Newton matrix folds `S − T` instead, with
/// `T = Σ w² r ∇²_u h` the rows' second derivatives (computed in `normal_kinds`).
#[derive(Clone, Copy)]
struct CableSum<T> {
    /// Upper triangle of `S`: `[s00, s01, s02, s11, s12, s22]`.
    s: [T; 6],
    /// Upper triangle of `S − T`.
    sn: [T; 6],
    c: Vector3<T>,
}

impl<T: RealField + Copy, const M: usize> Sample<T, M> {
    /// No rows in use.
    pub(crate) fn empty() -> Self {
        Sample {
            rows: [0u8; M],
            kinds: 0,
            w: [[T::zero(); M]; 3],
            z: [[T::zero(); M]; 3],
            used: 0,
            floor: T::zero(),
            platform: PlatformSample::NONE,
        }
    }
}

impl<T: RealField + Copy, const N: usize> Normal<T, N> {
    pub(crate) fn zeros() -> Self {
        Normal {
            h: SMatrix::zeros(),
            g: SVector::zeros(),
            cost: T::zero(),
        }
    }

    /// Add `B S Bᵀ` and `B c` in the model's coordinates (upper triangle of `H`), for the
    /// models with `N` ∈ {2, 3} (the Newton matrix's share is [`fold_newton`]); the rigid
    /// body has [`fold_rigid`]. `N` is a constant after monomorphisation: the matches cost nothing
    /// and no index is out of range.
    #[inline(always)]
    fn fold(&mut self, model: PoseModel, s: &Vector3<T>, acc: &CableSum<T>) {
        fold_h(&mut self.h, model, s, &acc.s);
        let c = &acc.c;
        let g = &mut self.g;
        match N {
            2 => {
                g[0] += c.x;
                g[1] += c.y;
            }
            3 if model == PoseModel::PlanarRigid => {
                g[0] += c.x;
                g[1] += c.y;
                g[2] += s.x * c.y - s.y * c.x;
            }
            3 => {
                g[0] += c.x;
                g[1] += c.y;
                g[2] += c.z;
            }
            _ => {}
        }
    }
}

/// The Newton matrix's share of a cable for the models with `N` ∈ {2, 3}: `B (S − T) Bᵀ`,
/// less the turn's own curvature for the planar rigid body (see [`fold_rigid`]; its zz
/// entry is `c_z s_z − c·s` with `s_z = 0`).
#[inline(always)]
fn fold_newton<T: RealField + Copy, const N: usize>(
    hn: &mut SMatrix<T, N, N>,
    model: PoseModel,
    s: &Vector3<T>,
    acc: &CableSum<T>,
) {
    fold_h(hn, model, s, &acc.sn);
    if N == 3 && model == PoseModel::PlanarRigid {
        hn[(2, 2)] += s.x * acc.c.x + s.y * acc.c.y;
    }
}

/// `h += B S Bᵀ` (upper triangle) for the models with `N` ∈ {2, 3}.
#[inline(always)]
fn fold_h<T: RealField + Copy, const N: usize>(
    h: &mut SMatrix<T, N, N>,
    model: PoseModel,
    s: &Vector3<T>,
    acc: &[T; 6],
) {
    let [s00, s01, s02, s11, s12, s22] = *acc;
    match N {
        2 => {
            h[(0, 0)] += s00;
            h[(0, 1)] += s01;
            h[(1, 1)] += s11;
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
        }
        3 => {
            h[(0, 0)] += s00;
            h[(0, 1)] += s01;
            h[(0, 2)] += s02;
            h[(1, 1)] += s11;
            h[(1, 2)] += s12;
            h[(2, 2)] += s22;
        }
        // Robot constructors only accept N ∈ {2, 3, 6}; 6 is `fold_rigid`.
        _ => {}
    }
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// Check a sample before solving: every measurement in use finite, and enough of them.
    pub(crate) fn sample(&self, z: &Measurements<T, M>, method: Method) -> Result<Sample<T, M>> {
        let mut out = Sample::empty();
        self.sample_into(z, method, &mut out)?;
        Ok(out)
    }

    /// `sample` into `out` (all of it is written): the solver's sample is built
    /// where it stays, not copied out of a `Result`.
    #[inline(always)]
    pub(crate) fn sample_into(
        &self,
        z: &Measurements<T, M>,
        method: Method,
        out: &mut Sample<T, M>,
    ) -> Result<()> {
        *out = Sample::empty();
        out.platform = self.platform_sample(z)?;
        let four_eps = T::default_epsilon() * convert::<f64, T>(4.0);
        for i in 0..M {
            for (k, m) in Measurement::ALL.into_iter().enumerate() {
                let w = self.weight_fast(i, k);
                if w == T::zero() || !method.uses(m) || !z.mask.get(i, m) {
                    continue;
                }
                let v = z.value_unchecked(i, m);
                if !v.is_finite() {
                    return Err(CoreError::NonFiniteMeasurement {
                        cable: i,
                        measurement: m,
                    });
                }
                // A negative length, or one whose squared residual would overflow, is no
                // reading of this robot.
                if k == 0 && (v < T::zero() || v > self.reach()) {
                    return Err(CoreError::MeasurementOutOfRange {
                        cable: i,
                        measurement: m,
                    });
                }
                out.rows[i] |= 1 << k;
                out.kinds |= 1 << k;
                out.w[k][i] = w;
                out.z[k][i] = if k == 0 { v } else { wrap_angle(v) };
                out.used += 1;
                let ulps = w * four_eps * (T::one() + v.abs());
                out.floor += ulps * ulps;
            }
        }
        out.used += out.platform.rows();
        if out.used < N {
            return Err(CoreError::TooFewMeasurements {
                available: out.used,
                required: N,
            });
        }
        Ok(())
    }

    /// The normal equations at `pose` (eqs. 19–20, 22), angle residuals wrapped (conventions: Measurements).
    /// With `newton`, also the Newton matrix there: the Hessian of ½‖Wr‖²,
    /// `AᵀW²A − Σ w² r ∇²h`, with the second derivatives taken along the manifold step.
    /// Both are written into out-parameters rather than returned: the solver keeps two sets
    /// and swaps references, instead of moving ~350-byte values around each evaluation.
    pub(crate) fn normal(
        &self,
        sample: &Sample<T, M>,
        pose: &Pose<T>,
        out: &mut Normal<T, N>,
        newton: Option<&mut SMatrix<T, N, N>>,
    ) -> Result<()> {
        match newton {
            Some(hn) => self.normal_for::<true>(sample, pose, out, hn),
            None => self.normal_for::<false>(sample, pose, out, &mut SMatrix::zeros()),
        }
    }

    #[inline(always)]
    fn normal_for<const SO: bool>(
        &self,
        sample: &Sample<T, M>,
        pose: &Pose<T>,
        out: &mut Normal<T, N>,
        hn: &mut SMatrix<T, N, N>,
    ) -> Result<()> {
        self.normal_cables::<SO>(sample, pose, out, hn)?;
        if sample.platform.rows() > 0 {
            // No second derivatives of the platform rows: they enter the Newton matrix as
            // Gauss–Newton terms (and the solver takes no Newton steps with them).
            let mut unused = T::zero();
            let mut g = out.g;
            self.add_platform(
                &sample.platform,
                pose,
                &mut out.h,
                &mut out.g,
                &mut out.cost,
            )?;
            if SO {
                self.add_platform(&sample.platform, pose, hn, &mut g, &mut unused)?;
            }
        }
        Ok(())
    }

    #[inline(always)]
    fn normal_cables<const SO: bool>(
        &self,
        sample: &Sample<T, M>,
        pose: &Pose<T>,
        out: &mut Normal<T, N>,
        hn: &mut SMatrix<T, N, N>,
    ) -> Result<()> {
        if self.has_pulleys() {
            // No second derivatives of pulley cables: the Newton matrix is Gauss–Newton's
            // (and the solver takes no Newton steps on pulley robots).
            self.normal_pulley(sample, pose, out)?;
            if SO {
                *hn = out.h;
            }
            return Ok(());
        }
        // One specialisation per combination of kinds in use: a lengths-only solve or a
        // planar robot (no θ) does none of the work of the measurements it lacks.
        match sample.kinds {
            1 => self.normal_kinds::<true, false, false, SO>(sample, pose, out, hn),
            2 => self.normal_kinds::<false, true, false, SO>(sample, pose, out, hn),
            3 => self.normal_kinds::<true, true, false, SO>(sample, pose, out, hn),
            4 => self.normal_kinds::<false, false, true, SO>(sample, pose, out, hn),
            5 => self.normal_kinds::<true, false, true, SO>(sample, pose, out, hn),
            6 => self.normal_kinds::<false, true, true, SO>(sample, pose, out, hn),
            _ => self.normal_kinds::<true, true, true, SO>(sample, pose, out, hn),
        }
    }

    // Index loops over the cables on purpose: every array is indexed by the same `i`,
    // which is the shape the vectoriser needs.
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn normal_kinds<const LEN: bool, const TH: bool, const PH: bool, const SO: bool>(
        &self,
        sample: &Sample<T, M>,
        pose: &Pose<T>,
        out: &mut Normal<T, N>,
        hn: &mut SMatrix<T, N, N>,
    ) -> Result<()> {
        let tiny = self.tiny_sq();
        let l = self.lanes();
        let zero = T::zero();
        let pi = T::pi();
        let two_pi = T::two_pi();

        // s_i = Q r_i, then the loop closure (8): u_i = p + s_i − a_i.
        let mut s = [[zero; M]; 3];
        self.lever_arms(pose, &mut s);
        let p = pose.position;
        // Per cable: the 3-D sums S = Σ w² d dᵀ (upper triangle) and c = Σ w² r d of its
        // rows, and its cost; d is the row's gradient with respect to u_i.
        let mut sum = [[zero; M]; 6];
        let mut sumn = [[zero; M]; 6];
        let mut c = [[zero; M]; 3];
        let mut cost = [zero; M];
        let mut rho2 = [zero; M];
        let mut den_theta = [zero; M];
        let mut den_phi = [zero; M];
        for i in 0..M {
            let ux = p.x + s[0][i] - l.a[0][i];
            let uy = p.y + s[1][i] - l.a[1][i];
            let uz = p.z + s[2][i] - l.a[2][i];
            // u in the anchor frame: Q_Aᵀ u (columns of Q_A dotted with u).
            let q = |k: usize| l.q[k][i];
            let vx = q(0) * ux + q(1) * uy + q(2) * uz;
            let vy = q(3) * ux + q(4) * uy + q(5) * uz;
            let vz = q(6) * ux + q(7) * uy + q(8) * uz;
            let r2 = ux * ux + uy * uy + uz * uz;
            let dt2 = vy * vy + vz * vz;
            let dp2 = vx * vx + vz * vz;
            rho2[i] = r2;
            // Only kept for the kinds in use, so that a lengths-only solve skips Q_Aᵀ u.
            if TH {
                den_theta[i] = dt2;
            }
            if PH {
                den_phi[i] = dp2;
            }
            // Degenerate rows in use are reported after the loop; here they only must not
            // poison the sums (their weight may be 0, and 0 · ∞ is NaN).
            let rho = r2.sqrt();
            let inv_rho = if r2 > tiny { rho.recip() } else { zero };
            let inv_t = if dt2 > tiny { dt2.recip() } else { zero };
            let inv_p = if dp2 > tiny { dp2.recip() } else { zero };
            // Weighted gradients b = w d and weighted residuals a = w r of the three rows;
            // kinds not in use are compiled out.
            let (mut al, mut at, mut ap) = (zero, zero, zero);
            let (mut bl, mut bt, mut bp) = ([zero; 3], [zero; 3], [zero; 3]);
            if LEN {
                // Length (1) and dρ/du = u/ρ (eqs. 2–5).
                let wl = sample.w[0][i];
                al = wl * (sample.z[0][i] - rho);
                let f = wl * inv_rho;
                bl = [ux * f, uy * f, uz * f];
            }
            // θ = atan2(uy, uz), φ = atan2(ux, uz) (6); rows of G_i (eq. 7) rotated into F
            // (eq. 13): dθ/du = (Q_A e_y uz − Q_A e_z uy)/(uy² + uz²), likewise for φ.
            // Written out twice on purpose: a shared closure stops the loop vectorising
            // (measured: 1.8× the instructions).
            if TH {
                let wt = sample.w[1][i];
                at = wt * wrap_once(sample.z[1][i] - atan2(vy, vz), pi, two_pi);
                let f = wt * inv_t;
                bt = [
                    (q(3) * vz - q(6) * vy) * f,
                    (q(4) * vz - q(7) * vy) * f,
                    (q(5) * vz - q(8) * vy) * f,
                ];
            }
            if PH {
                let wp = sample.w[2][i];
                ap = wp * wrap_once(sample.z[2][i] - atan2(vx, vz), pi, two_pi);
                let f = wp * inv_p;
                bp = [
                    (q(0) * vz - q(6) * vx) * f,
                    (q(1) * vz - q(7) * vx) * f,
                    (q(2) * vz - q(8) * vx) * f,
                ];
            }
            let mut k = 0;
            for x in 0..3 {
                for y in x..3 {
                    sum[k][i] = bl[x] * bl[y] + bt[x] * bt[y] + bp[x] * bp[y];
                    k += 1;
                }
                c[x][i] = bl[x] * al + bt[x] * at + bp[x] * ap;
            }
            if SO {
                let t = second_order::<T, M, LEN, TH, PH>(
                    [ux, uy, uz],
                    [vx, vy, vz],
                    (&l.q, i),
                    [inv_rho, inv_t, inv_p],
                    [al * sample.w[0][i], at, ap],
                    [&bt, &bp],
                );
                for k in 0..6 {
                    sumn[k][i] = sum[k][i] - t[k];
                }
            }
            cost[i] = al * al + at * at + ap * ap;
        }
        // Rows in use on degenerate geometry are errors, named by cable.
        degenerate_rows::<T, M, TH, PH>(&sample.rows, tiny, &rho2, &den_theta, &den_phi)?;
        self.fold_cables::<SO>(out, hn, &s, &sum, &sumn, &c, &cost);
        Ok(())
    }

    /// Fold the cables' 3-D sums into the normal equations (and the Newton matrix with
    /// `SO`), writing every entry of `out` (and of `hn`).
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    #[inline(always)]
    pub(crate) fn fold_cables<const SO: bool>(
        &self,
        out: &mut Normal<T, N>,
        hn: &mut SMatrix<T, N, N>,
        s: &[[T; M]; 3],
        sum: &[[T; M]; 6],
        sumn: &[[T; M]; 6],
        c: &[[T; M]; 3],
        cost: &[T; M],
    ) {
        let model = self.model();
        if N == 6 {
            // Writes every entry of `out` (and of `hn`).
            fold_rigid::<T, M, N, SO>(out, hn, s, sum, sumn, c, cost);
            return;
        }
        // The folds below accumulate.
        *out = Normal::zeros();
        if SO {
            *hn = SMatrix::zeros();
        }
        for i in 0..M {
            out.cost += cost[i];
            let acc = CableSum {
                s: [
                    sum[0][i], sum[1][i], sum[2][i], sum[3][i], sum[4][i], sum[5][i],
                ],
                sn: [
                    sumn[0][i], sumn[1][i], sumn[2][i], sumn[3][i], sumn[4][i], sumn[5][i],
                ],
                c: Vector3::new(c[0][i], c[1][i], c[2][i]),
            };
            let si = Vector3::new(s[0][i], s[1][i], s[2][i]);
            out.fold(model, &si, &acc);
            if SO {
                fold_newton(hn, model, &si, &acc);
            }
        }
        for c in 0..N {
            for r in 0..c {
                out.h[(c, r)] = out.h[(r, c)];
                if SO {
                    hn[(c, r)] = hn[(r, c)];
                }
            }
        }
    }
}

/// The fold of [`Normal::fold`] for the spatial rigid body, over all cables at once: the
/// per-cable products `K S`, `K S Kᵀ` and `s × c` (`K = [s]×`) are computed as arrays —
/// branch-free loops the compiler vectorises — and only then summed over the cables.
///
/// The Newton matrix folds `S − T` the same way and adds the turn's own curvature: the
/// rows are `dᵀ u` with `u = p + exp([δω]×) s − a`, whose second derivative in `δω` at 0 is
/// `½(d sᵀ + s dᵀ) − (d·s) 1`, so the cable subtracts `E = ½(c sᵀ + s cᵀ) − (c·s) 1` from
/// the rotation block.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn fold_rigid<T: RealField + Copy, const M: usize, const N: usize, const SO: bool>(
    out: &mut Normal<T, N>,
    hn: &mut SMatrix<T, N, N>,
    s: &[[T; M]; 3],
    sum: &[[T; M]; 6],
    sumn: &[[T; M]; 6],
    c: &[[T; M]; 3],
    cost: &[T; M],
) {
    let zero = T::zero();
    let half = convert::<f64, T>(0.5);
    rigid_h(&mut out.h, s, sum, None);
    let mut w = [[zero; M]; 3];
    for i in 0..M {
        let (sx, sy, sz) = (s[0][i], s[1][i], s[2][i]);
        let (cx, cy, cz) = (c[0][i], c[1][i], c[2][i]);
        w[0][i] = sy * cz - sz * cy;
        w[1][i] = sz * cx - sx * cz;
        w[2][i] = sx * cy - sy * cx;
    }
    if SO {
        // E's upper triangle, per cable.
        let mut e = [[zero; M]; 6];
        for i in 0..M {
            let sv = [s[0][i], s[1][i], s[2][i]];
            let cv = [c[0][i], c[1][i], c[2][i]];
            let dot = sv[0] * cv[0] + sv[1] * cv[1] + sv[2] * cv[2];
            let mut j = 0;
            for r in 0..3 {
                for col in r..3 {
                    let eye = if r == col { dot } else { zero };
                    e[j][i] = half * (cv[r] * sv[col] + sv[r] * cv[col]) - eye;
                    j += 1;
                }
            }
        }
        rigid_h(hn, s, sumn, Some(&e));
    }
    out.cost = total(cost);
    for r in 0..3 {
        out.g[r] = total(&c[r]);
        out.g[r + 3] = total(&w[r]);
    }
}

/// `Σ B S Bᵀ` over the cables for the rigid body (the whole symmetric matrix), less `Σ E`
/// in the rotation block when given.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn rigid_h<T: RealField + Copy, const M: usize, const N: usize>(
    h: &mut SMatrix<T, N, N>,
    s: &[[T; M]; 3],
    sum: &[[T; M]; 6],
    minus: Option<&[[T; M]; 6]>,
) {
    let zero = T::zero();
    // KS[3 r + k][i] = (K S)(r, k); KSK[j][i] = (K S Kᵀ) upper triangle.
    let mut ks = [[zero; M]; 9];
    let mut ksk = [[zero; M]; 6];
    for i in 0..M {
        let (sx, sy, sz) = (s[0][i], s[1][i], s[2][i]);
        // S(r, k) from the upper triangle [s00, s01, s02, s11, s12, s22].
        let m = |r: usize, k: usize| {
            let (a, b) = if r <= k { (r, k) } else { (k, r) };
            sum[a * 3 + b - a * (a + 1) / 2][i]
        };
        let mut row = [[zero; 3]; 3];
        for k in 0..3 {
            row[0][k] = sy * m(2, k) - sz * m(1, k);
            row[1][k] = sz * m(0, k) - sx * m(2, k);
            row[2][k] = sx * m(1, k) - sy * m(0, k);
        }
        for r in 0..3 {
            for k in 0..3 {
                ks[3 * r + k][i] = row[r][k];
            }
        }
        // (K S Kᵀ)(r, col) = row r of K S dotted with row col of K.
        let kr = |col: usize, v: &[T; 3]| match col {
            0 => sy * v[2] - sz * v[1],
            1 => sz * v[0] - sx * v[2],
            _ => sx * v[1] - sy * v[0],
        };
        let mut j = 0;
        for r in 0..3 {
            for col in r..3 {
                ksk[j][i] = kr(col, &row[r]) - minus.map_or(zero, |e| e[j][i]);
                j += 1;
            }
        }
    }
    let mut j = 0;
    for r in 0..3 {
        for col in r..3 {
            let v = total(&sum[j]);
            h[(r, col)] = v;
            h[(col, r)] = v;
            let v = total(&ksk[j]);
            h[(r + 3, col + 3)] = v;
            h[(col + 3, r + 3)] = v;
            j += 1;
        }
    }
    for r in 0..3 {
        for k in 0..3 {
            // Upper-right block (p rows, ω columns): (S Kᵀ)(r, k) = (K S)(k, r).
            let v = total(&ks[3 * k + r]);
            h[(r, k + 3)] = v;
            h[(k + 3, r)] = v;
        }
    }
}

#[inline(always)]
fn total<T: RealField + Copy, const M: usize>(a: &[T; M]) -> T {
    a.iter().fold(T::zero(), |acc, &x| acc + x)
}

/// `r` wrapped to (−π, π] when it lies in (−2π, 2π] — a difference of two wrapped angles.
#[inline(always)]
pub(crate) fn wrap_once<T: RealField + Copy>(r: T, pi: T, two_pi: T) -> T {
    let r = if r > pi { r - two_pi } else { r };
    if r <= -pi { r + two_pi } else { r }
}
