//! The readings of a batch of samples as row-major arrays, and a sample of them as the core's
//! measurements: one type and one conversion for the per-sample estimators
//! ([`crate::dynamic`]) and the tracking filter and smoother ([`crate::tracking`]).

use cdpm_core::{Measurement, Measurements, Robot};

/// The readings of `S` samples, each array row-major and optional; NaN marks a missing
/// reading of that sample. The same readings serve [`DynRobot::estimate`],
/// [`DynRobot::filter`] and [`DynRobot::smooth`].
///
/// [`DynRobot::estimate`]: crate::DynRobot::estimate
/// [`DynRobot::filter`]: crate::DynRobot::filter
/// [`DynRobot::smooth`]: crate::DynRobot::smooth
#[derive(Debug, Clone, Copy, Default)]
pub struct Readings<'a> {
    /// Number of samples `S`.
    pub samples: usize,
    /// `S × M` lengths, or none.
    pub lengths: Option<&'a [f64]>,
    /// `S × M` angles θ, or none (planar robots have none).
    pub theta: Option<&'a [f64]>,
    /// `S × M` angles φ, or none.
    pub phi: Option<&'a [f64]>,
    /// `S × 3` attitude readings, or none: rotation vectors of the attitude sensor's frame
    /// in F, the platform's measured orientation for the default (identity) mount
    /// (docs/conventions.md §Attitude and tilt). A robot without an attitude sensor is
    /// given one with the default σ ([`crate::robot_file::DEFAULT_SIGMA_ATTITUDE`]) and
    /// the identity mount; spatial rigid bodies only.
    pub attitude: Option<&'a [f64]>,
    /// `S × 2` inclinometer readings (roll, pitch), or none; as `attitude`, with
    /// [`crate::robot_file::DEFAULT_SIGMA_TILT`].
    pub tilt: Option<&'a [f64]>,
}

impl Readings<'_> {
    /// Sample `k` as core measurements (NaN: missing). The arrays' shapes are checked
    /// before (`k < S`).
    pub(crate) fn at<const M: usize, const N: usize>(
        &self,
        robot: &Robot<f64, M, N>,
        k: usize,
    ) -> Measurements<f64, M> {
        let mut z = Measurements::empty();
        let planar = robot.model().is_planar();
        for (arr, m) in [
            (self.lengths, Measurement::Length),
            (if planar { None } else { self.theta }, Measurement::Theta),
            (self.phi, Measurement::Phi),
        ] {
            if let Some(a) = arr {
                for i in 0..M {
                    // Cannot fail: i < M.
                    let _ = z.set(i, m, a[k * M + i]);
                }
            }
        }
        if let Some(a) = self.attitude {
            z.set_attitude([a[3 * k], a[3 * k + 1], a[3 * k + 2]]);
        }
        if let Some(t) = self.tilt {
            z.set_tilt([t[2 * k], t[2 * k + 1]]);
        }
        // NaN is "missing" at this boundary (conventions: Measurements; a per-sample mask drops missing values).
        z.mask_non_finite();
        z
    }
}
