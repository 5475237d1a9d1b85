//! The pieces of one fusion solve's iteration: Levenberg–Marquardt's damping and the
//! Cholesky factors of the step matrices (see the loop in `Robot::solve_from`).

use nalgebra::{RealField, SMatrix, SVector, convert};

use crate::linalg::ldl;
use crate::normal::Normal;

/// Levenberg–Marquardt's λ: zero (plain Gauss–Newton) until a step fails.
#[derive(Clone, Copy)]
pub(super) struct Damping<T>(T);

impl<T: RealField + Copy> Damping<T> {
    /// Past this λ a step is too short to lower the cost in floating point.
    const MAX: f64 = 1e16;

    pub(super) fn none() -> Self {
        Damping(T::zero())
    }

    pub(super) fn lambda(self) -> T {
        self.0
    }

    pub(super) fn is_none(self) -> bool {
        self.0 == T::zero()
    }

    /// A short step under heavy damping says nothing about convergence.
    pub(super) fn is_light(self) -> bool {
        self.0 <= convert(1e-3)
    }

    /// After a failed step; `false` once λ passes [`Self::MAX`] (no descent left).
    pub(super) fn raise(&mut self) -> bool {
        self.0 = if self.is_none() {
            convert(1e-4)
        } else {
            self.0 * convert(10.0)
        };
        self.0 <= convert(Self::MAX)
    }

    /// After an accepted step: back towards Gauss–Newton.
    pub(super) fn lower(&mut self) {
        self.0 = if self.0 < convert(1e-8) {
            T::zero()
        } else {
            self.0 / convert(10.0)
        };
    }
}

/// The Cholesky factors of one solve: of the Gauss–Newton matrix `H` at the current pose
/// (valid while `gn_valid`; it also gives the covariance), and of a Newton or damped
/// matrix. Factoring `H` once per pose saves the refactorisations of rejected steps. The
/// second buffer is made on first use: most warm solves take neither kind of step.
pub(super) struct Factors<T: RealField + Copy, const N: usize> {
    gn: SMatrix<T, N, N>,
    other: Option<SMatrix<T, N, N>>,
    gn_valid: bool,
}

impl<T: RealField + Copy, const N: usize> Factors<T, N> {
    pub(super) fn new() -> Self {
        Factors {
            gn: SMatrix::zeros(),
            other: None,
            gn_valid: false,
        }
    }

    /// The current pose changed: its `H` is not factored yet.
    pub(super) fn pose_changed(&mut self) {
        self.gn_valid = false;
    }

    /// The factor of this iteration's step matrix, or `None` when that matrix is not
    /// positive definite. Undamped: the Newton matrix `newton` where it is given and
    /// positive definite (then `*newton_base` is set), else `H`. Damped: the base of the
    /// last undamped attempt with Marquardt's scaling (λ · diag H), which keeps the damping
    /// unit-consistent across the metre and radian coordinates of a pose.
    #[inline(always)]
    pub(super) fn step_factor(
        &mut self,
        cur: &Normal<T, N>,
        newton: Option<&SMatrix<T, N, N>>,
        newton_base: &mut bool,
        damping: Damping<T>,
    ) -> Option<&SMatrix<T, N, N>> {
        if damping.is_none() {
            if let Some(hn) = newton {
                let other = self.other.get_or_insert(SMatrix::zeros());
                *newton_base = ldl(hn, other);
                if *newton_base {
                    return Some(other);
                }
            } else {
                *newton_base = false;
            }
            if !self.gn_valid {
                self.gn_valid = ldl(&cur.h, &mut self.gn);
            }
            return self.gn_valid.then_some(&self.gn);
        }
        let mut damped = match newton {
            Some(hn) if *newton_base => *hn,
            _ => cur.h,
        };
        let floor = cur.h.diagonal().max() * T::default_epsilon();
        for k in 0..N {
            damped[(k, k)] += damping.lambda() * cur.h[(k, k)].max(floor);
        }
        let other = self.other.get_or_insert(SMatrix::zeros());
        ldl(&damped, other).then_some(other)
    }

    /// The factor of `H` at the final pose (for the covariance), if positive definite.
    pub(super) fn final_gn(&mut self, cur: &Normal<T, N>) -> Option<&SMatrix<T, N, N>> {
        if !self.gn_valid {
            self.gn_valid = ldl(&cur.h, &mut self.gn);
        }
        self.gn_valid.then_some(&self.gn)
    }
}

/// The cost after a final step `delta` taken without another evaluation: the linearised
/// residuals `‖W(r − Aδ)‖² = cost − 2gᵀδ + δᵀHδ` (`H = AᵀW²A`), which is `cost − gᵀδ` for a
/// Gauss–Newton step; a Newton step's own model is not a sum of squares and predicts the
/// cost less well.
pub(super) fn predicted_cost<T: RealField + Copy, const N: usize>(
    cur: &Normal<T, N>,
    delta: &SVector<T, N>,
    newton_step: bool,
) -> T {
    let gd = delta.dot(&cur.g);
    let predicted = if newton_step {
        cur.cost - (gd + gd) + delta.dot(&(cur.h * delta))
    } else {
        cur.cost - gd
    };
    predicted.max(T::zero())
}

/// Contraction test (Hairer & Wanner, Solving ODEs II, §IV.8): successive Gauss–Newton
/// steps that shrink by θ < 1/2 put the optimum within θ/(1 − θ)·‖δ‖ of `pose + δ`. Below
/// `tolerance`, the step of norm `step` is the last one, which saves the evaluation that
/// would only confirm it.
pub(super) fn contracted<T: RealField + Copy>(previous: T, step: T, tolerance: T) -> bool {
    let theta = step / previous;
    theta < convert(0.5) && theta * step <= (T::one() - theta) * tolerance
}
