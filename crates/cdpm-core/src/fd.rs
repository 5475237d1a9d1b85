//! A finite-difference check of the analytic Jacobian, as `levenberg-marquardt`'s
//! `differentiate_numerically`: central differences of `h` along the model's coordinates,
//! with orientation perturbed on the manifold so that the result is in twist coordinates.

use nalgebra::{RealField, SMatrix, SVector};

use crate::error::Result;
use crate::jacobian::Jacobian;
use crate::kinematics::wrap_angle;
use crate::model::Pose;
use crate::robot::Robot;

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// `∂h/∂x` by central differences with step `step` (1e-6 suits f64 at metre scale).
    pub fn jacobian_numerical(&self, pose: &Pose<T>, step: T) -> Result<Jacobian<T, M, N>> {
        let mut jac = Jacobian {
            length: SMatrix::zeros(),
            angle: [SMatrix::zeros(); M],
        };
        let two = T::one() + T::one();
        for k in 0..N {
            let mut e = SVector::<T, N>::zeros();
            e[k] = step;
            let plus = pose.retract_model_unchecked(self.model(), &e);
            let minus = pose.retract_model_unchecked(self.model(), &(-e));
            let (lp, lm) = (self.lengths(&plus), self.lengths(&minus));
            let (ap, am) = (self.angles(&plus)?, self.angles(&minus)?);
            for i in 0..M {
                jac.length[(i, k)] = (lp[i] - lm[i]) / (two * step);
                for a in 0..2 {
                    jac.angle[i][(a, k)] = wrap_angle(ap[i][a] - am[i][a]) / (two * step);
                }
            }
        }
        Ok(jac)
    }
}
