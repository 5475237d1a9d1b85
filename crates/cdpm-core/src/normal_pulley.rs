//! The normal equations of eq. (19) for robots with swivel-pulley cables (conventions:
//! Swivel pulleys). Each cable's rows come from its [`CableGeometry`](crate::CableGeometry)
//! and the translation part of [`Robot::value_and_row`](crate::Robot) — the same code as the
//! public Jacobian — and are summed in the 3-D space of `u_i` like the point-anchor path's;
//! the rigid body folds each cable into its coordinates at once ([`Rigid`]), the other
//! models share the point-anchor path's fold. Robots without pulleys never come here: their
//! path in `normal.rs` stays as it is.

use nalgebra::{RealField, SMatrix};

use crate::error::{Measurement, Result};
use crate::model::Pose;
use crate::normal::{Normal, Sample, wrap_once};
use crate::robot::Robot;

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// `AᵀW²A`, `AᵀW²r` and `‖Wr‖²` at `pose` for a robot with pulleys (Gauss–Newton
    /// matrix only). For the rigid body (`N` = 6) each cable is folded into the model's
    /// coordinates as soon as its rows are summed ([`Rigid`]), in scalar code: the
    /// structure-of-arrays fold of `normal.rs` (`fold_cables`), which pays off for the
    /// vectorised point-anchor pass, cost more instructions here (`docs/performance.md`,
    /// Four cables).
    #[allow(clippy::needless_range_loop)]
    pub(crate) fn normal_pulley(
        &self,
        sample: &Sample<T, M>,
        pose: &Pose<T>,
        out: &mut Normal<T, N>,
    ) -> Result<()> {
        let zero = T::zero();
        let (pi, two_pi) = (T::pi(), T::two_pi());
        let tiny = self.tiny_sq();
        let mut s = [[zero; M]; 3];
        let mut sum = [[zero; M]; 6];
        let mut c = [[zero; M]; 3];
        let mut cost = [zero; M];
        let mut rigid = Rigid::zeros();
        for i in 0..M {
            let g = self.geometry(i, pose);
            for k in 0..3 {
                s[k][i] = g.s[k];
            }
            // This cable's `[S upper triangle, c, cost]` (see `CableSum` in `normal.rs`).
            let mut acc = [zero; 10];
            for (k, m) in Measurement::ALL.into_iter().enumerate() {
                if sample.rows[i] & (1 << k) == 0 {
                    continue;
                }
                let (h, d) = self.value_and_gradient(i, &g, m, tiny)?;
                let w = sample.w[k][i];
                let r = sample.z[k][i] - h;
                let a = w * if k == 0 { r } else { wrap_once(r, pi, two_pi) };
                let b = [w * d.x, w * d.y, w * d.z];
                let mut j = 0;
                for x in 0..3 {
                    for y in x..3 {
                        acc[j] += b[x] * b[y];
                        j += 1;
                    }
                    acc[6 + x] += b[x] * a;
                }
                acc[9] += a * a;
            }
            if N == 6 {
                rigid.add([g.s.x, g.s.y, g.s.z], &acc);
                continue;
            }
            for j in 0..6 {
                sum[j][i] = acc[j];
            }
            for x in 0..3 {
                c[x][i] = acc[6 + x];
            }
            cost[i] = acc[9];
        }
        if N == 6 {
            rigid.write(out);
            return Ok(());
        }
        let mut unused = SMatrix::<T, N, N>::zeros();
        self.fold_cables::<false>(out, &mut unused, &s, &sum, &sum, &c, &cost);
        Ok(())
    }
}

/// The rigid body's normal equations summed cable by cable: `B S Bᵀ` and `B c` with
/// `B = [1; K]`, `K = [s]×` (see `CableSum` in `normal.rs`), upper triangle of `H`.
struct Rigid<T> {
    h: [[T; 6]; 6],
    g: [T; 6],
    cost: T,
}

impl<T: RealField + Copy> Rigid<T> {
    fn zeros() -> Self {
        Rigid {
            h: [[T::zero(); 6]; 6],
            g: [T::zero(); 6],
            cost: T::zero(),
        }
    }

    /// Write the whole of `out` (`N` = 6).
    #[inline(always)]
    fn write<const N: usize>(&self, out: &mut Normal<T, N>) {
        for r in 0..6 {
            for col in r..6 {
                out.h[(r, col)] = self.h[r][col];
                out.h[(col, r)] = self.h[r][col];
            }
            out.g[r] = self.g[r];
        }
        out.cost = self.cost;
    }

    /// Add one cable with lever arm `s` and sums `terms` = `[S upper triangle, c, cost]`.
    #[inline(always)]
    fn add(&mut self, s: [T; 3], terms: &[T; 10]) {
        let [s00, s01, s02, s11, s12, s22, cx, cy, cz, cost] = *terms;
        let [sx, sy, sz] = s;
        let m = [[s00, s01, s02], [s01, s11, s12], [s02, s12, s22]];
        // Rows of K S.
        let mut ks = [[T::zero(); 3]; 3];
        for k in 0..3 {
            ks[0][k] = sy * m[2][k] - sz * m[1][k];
            ks[1][k] = sz * m[0][k] - sx * m[2][k];
            ks[2][k] = sx * m[1][k] - sy * m[0][k];
        }
        let h = &mut self.h;
        for r in 0..3 {
            for col in r..3 {
                h[r][col] += m[r][col];
            }
            // Upper-right block: (S Kᵀ)(r, k) = (K S)(k, r).
            for k in 0..3 {
                h[r][k + 3] += ks[k][r];
            }
        }
        // (K S Kᵀ)(r, col) = row r of K S dotted with row col of K.
        for r in 0..3 {
            let v = &ks[r];
            let kr = [
                sy * v[2] - sz * v[1],
                sz * v[0] - sx * v[2],
                sx * v[1] - sy * v[0],
            ];
            for col in r..3 {
                h[r + 3][col + 3] += kr[col];
            }
        }
        let g = &mut self.g;
        g[0] += cx;
        g[1] += cy;
        g[2] += cz;
        g[3] += sy * cz - sz * cy;
        g[4] += sz * cx - sx * cz;
        g[5] += sx * cy - sy * cx;
        self.cost += cost;
    }
}
