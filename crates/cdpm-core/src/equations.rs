//! The normal equations of eq. (19) at a given pose, for users who build their own
//! estimators on cdpm's kinematics (a prior, a MAP filter, a custom stopping rule).

use nalgebra::{RealField, SMatrix, SVector};

use crate::error::{CoreError, Result};
use crate::model::Pose;
use crate::robot::Robot;
use crate::sensors::{Measurements, Method};

/// The weighted least-squares problem of eq. (19) linearised at one pose, in the model's
/// coordinates (orientation in twist coordinates, stepped by `Q ← exp([δω]×) Q` as in
/// [`Pose::retract`]). With `cost(δ) = ‖W (z − h(x ⊕ δ))‖²`:
/// `cost(δ) ≈ cost − 2 gradientᵀ δ + δᵀ hessian δ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalEquations<T: RealField + Copy, const N: usize> {
    /// `AᵀW²A`: the information matrix of the estimate (its inverse is the covariance of
    /// [`SolveReport`](crate::SolveReport)) and Gauss–Newton's normal matrix.
    pub information: SMatrix<T, N, N>,
    /// `AᵀW²A − Σ w² r ∇²h`: half the Hessian of the cost, the second derivatives of the
    /// measurements weighted by their residuals included (Newton's normal matrix).
    pub hessian: SMatrix<T, N, N>,
    /// `AᵀW² r` with `r = z − h(x)` (angles wrapped): minus half the cost's gradient.
    pub gradient: SVector<T, N>,
    /// `‖W r‖²`.
    pub cost: T,
    /// Number of measurements in use.
    pub measurements: usize,
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// The normal equations at `pose` for the measurements `method` uses and `z` carries.
    /// Errors as [`Robot::solve`] for the sample, and for a pose that is not finite or
    /// puts a cable in use on degenerate geometry.
    pub fn normal_equations(
        &self,
        z: &Measurements<T, M>,
        method: Method,
        pose: &Pose<T>,
    ) -> Result<NormalEquations<T, N>> {
        if !pose.is_finite() {
            return Err(CoreError::NonFinitePose);
        }
        let sample = self.sample(z, method)?;
        let mut hessian = SMatrix::zeros();
        let mut normal = crate::normal::Normal::zeros();
        self.normal(&sample, pose, &mut normal, Some(&mut hessian))?;
        Ok(NormalEquations {
            information: normal.h,
            hessian,
            gradient: normal.g,
            cost: normal.cost,
            measurements: sample.used,
        })
    }
}
