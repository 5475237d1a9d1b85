//! The fixed-interval smoother (docs/conventions.md §Tracking filter): one
//! Rauch–Tung–Striebel pass backwards over the filter's own linearisations.
//!
//! For sample `k` followed by `j` in the same segment, with `P` the filter's posterior
//! covariance at `k`, `F = [[A, B], [0, 1]]` the transition to `j` and `P⁻` the prior at
//! `j`: the gain is `C = P Fᵀ (P⁻)⁻¹`, the smoothed error `C (x̂ⱼ ⊖ x⁻ⱼ)` is retracted
//! at the posterior, and `P̂ = P + C (P̂ⱼ − P⁻) Cᵀ`. The difference `⊖` is taken on the
//! manifold ([`Robot::local`]), as the filter's error state.

use cdpm_core::{Pose, Prediction, Robot};
use nalgebra::{DMatrix, DVector, SVector};

use super::FilterOutput;

/// What the backward pass keeps of a sample the filter estimated.
pub(crate) struct Kept<const N: usize> {
    pub pose: Pose<f64>,
    /// The prediction this sample corrected; `None` where a segment starts (the filter
    /// was (re-)initialised from a fused solve).
    pub prediction: Option<Prediction<f64, N>>,
}

/// A smoothed sample: pose, twist, and the `2N × 2N` covariance of both.
struct Smoothed {
    pose: Pose<f64>,
    twist: DVector<f64>,
    cov: DMatrix<f64>,
}

/// Smooth `out` (the filter's estimates) in place; `kept[k]` is `None` for a sample
/// without an estimate (refused, or no fix), which the chain steps over.
pub(crate) fn smooth<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    kept: &[Option<Kept<N>>],
    out: &mut FilterOutput,
) {
    let n2 = 2 * N;
    let mut later: Option<(usize, Smoothed)> = None;
    for k in (0..kept.len()).rev() {
        let Some(here) = &kept[k] else { continue };
        let filtered = Smoothed {
            pose: here.pose,
            twist: DVector::from_column_slice(&out.twists[k * N..(k + 1) * N]),
            cov: DMatrix::from_row_slice(n2, n2, &out.covariance[k * n2 * n2..(k + 1) * n2 * n2]),
        };
        let step = later.as_ref().and_then(|(j, next)| {
            let prediction = kept[*j].as_ref()?.prediction.as_ref()?;
            backward(robot, &filtered, prediction, next)
        });
        // The last sample of a segment (or one whose prior cannot be factored) keeps the
        // filter's estimate.
        let s = step.unwrap_or(filtered);
        out.poses[k * N..(k + 1) * N].copy_from_slice(robot.coordinates(&s.pose).as_slice());
        out.twists[k * N..(k + 1) * N].copy_from_slice(s.twist.as_slice());
        for r in 0..n2 {
            for c in 0..n2 {
                out.covariance[k * n2 * n2 + r * n2 + c] = s.cov[(r, c)];
            }
        }
        later = Some((k, s));
    }
}

/// One backward step from `next` (smoothed, at the sample whose prediction is `pred`) to
/// the filter's estimate `here` just before it. `None` when the prior covariance is not
/// positive definite.
fn backward<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    here: &Smoothed,
    pred: &Prediction<f64, N>,
    next: &Smoothed,
) -> Option<Smoothed> {
    let n2 = 2 * N;
    let mut prior = DMatrix::zeros(n2, n2);
    let mut f = DMatrix::identity(n2, n2);
    for r in 0..N {
        for c in 0..N {
            prior[(r, c)] = pred.prior.pose_covariance[(r, c)];
            prior[(r, N + c)] = pred.prior.cross_covariance[(r, c)];
            prior[(N + c, r)] = pred.prior.cross_covariance[(r, c)];
            prior[(N + r, N + c)] = pred.prior.twist_covariance[(r, c)];
            f[(r, c)] = pred.pose_transition[(r, c)];
            f[(r, N + c)] = pred.twist_transition[(r, c)];
        }
    }
    // C = P Fᵀ (P⁻)⁻¹, from (P⁻)⁻¹ F P with both P symmetric.
    let c = prior
        .clone()
        .cholesky()?
        .solve(&(&f * &here.cov))
        .transpose();
    let mut d = DVector::zeros(n2);
    d.rows_mut(0, N)
        .copy_from(&robot.local(&pred.prior.pose, &next.pose));
    for r in 0..N {
        d[N + r] = next.twist[r] - pred.prior.twist[r];
    }
    let delta = &c * d;
    let dpose = SVector::<f64, N>::from_fn(|r, _| delta[r]);
    let cov = &here.cov + &c * (&next.cov - prior) * c.transpose();
    let s = Smoothed {
        pose: robot.retract(&here.pose, &dpose),
        twist: &here.twist + delta.rows(N, N),
        cov: (&cov + cov.transpose()) * 0.5,
    };
    (s.pose.is_finite() && s.twist.iter().chain(s.cov.iter()).all(|v| v.is_finite())).then_some(s)
}
