//! Samples of row-major batch arrays as the core's measurements: one conversion for the
//! per-sample estimators ([`crate::dynamic`]) and the tracking filter ([`crate::tracking`]).

use cdpm_core::{Measurement, Measurements, Robot};

/// Sample `k` of row-major `S × M` arrays as core measurements (NaN: missing).
pub(crate) fn measurements_at<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    lengths: Option<&[f64]>,
    theta: Option<&[f64]>,
    phi: Option<&[f64]>,
    k: usize,
) -> Measurements<f64, M> {
    let mut z = Measurements::empty();
    let planar = robot.model().is_planar();
    for (arr, m) in [
        (lengths, Measurement::Length),
        (if planar { None } else { theta }, Measurement::Theta),
        (phi, Measurement::Phi),
    ] {
        if let Some(a) = arr {
            for i in 0..M {
                // Cannot fail: i < M.
                let _ = z.set(i, m, a[k * M + i]);
            }
        }
    }
    // NaN is "missing" at this boundary (conventions: Measurements; a per-sample mask drops missing values).
    z.mask_non_finite();
    z
}
