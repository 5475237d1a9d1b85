//! The normal equations of eq. (19) for robots with swivel-pulley cables (conventions:
//! Swivel pulleys). Each cable's rows come from its [`CableGeometry`](crate::CableGeometry)
//! and the translation part of [`Robot::value_and_row`](crate::Robot) — the same code as the
//! public Jacobian — and are summed in the 3-D space of `u_i` like the point-anchor path's,
//! so the fold into the model's coordinates is shared. Robots without pulleys never come
//! here: their path in `normal.rs` stays as it is.

use nalgebra::{RealField, SMatrix};

use crate::error::{Measurement, Result};
use crate::model::Pose;
use crate::normal::{Normal, Sample, wrap_once};
use crate::robot::Robot;

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// `AᵀW²A`, `AᵀW²r` and `‖Wr‖²` at `pose` for a robot with pulleys (Gauss–Newton
    /// matrix only).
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
        for i in 0..M {
            let g = self.geometry(i, pose);
            for k in 0..3 {
                s[k][i] = g.s[k];
            }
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
                        sum[j][i] += b[x] * b[y];
                        j += 1;
                    }
                    c[x][i] += b[x] * a;
                }
                cost[i] += a * a;
            }
        }
        let mut unused = SMatrix::<T, N, N>::zeros();
        self.fold_cables::<false>(out, &mut unused, &s, &sum, &sum, &c, &cost);
        Ok(())
    }
}
