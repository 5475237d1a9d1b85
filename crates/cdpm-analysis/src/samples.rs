//! Samples of row-major batch arrays as the core's measurements: one conversion for the
//! per-sample estimators ([`crate::dynamic`]) and the tracking filter ([`crate::tracking`]).

use cdpm_core::{Measurement, Measurements, Robot};

/// The platform sensors' readings of a batch: `S × 3` attitude rotation vectors and `S × 2`
/// tilt (roll, pitch), each optional (docs/conventions.md §Attitude and tilt).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PlatformArrays<'a> {
    pub attitude: Option<&'a [f64]>,
    pub tilt: Option<&'a [f64]>,
}

/// Sample `k` of row-major `S × M` arrays (and the platform's `S × 3`, `S × 2`) as core
/// measurements (NaN: missing).
pub(crate) fn measurements_at<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    lengths: Option<&[f64]>,
    theta: Option<&[f64]>,
    phi: Option<&[f64]>,
    platform: PlatformArrays,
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
    if let Some(a) = platform.attitude {
        z.set_attitude([a[3 * k], a[3 * k + 1], a[3 * k + 2]]);
    }
    if let Some(t) = platform.tilt {
        z.set_tilt([t[2 * k], t[2 * k + 1]]);
    }
    // NaN is "missing" at this boundary (conventions: Measurements; a per-sample mask drops missing values).
    z.mask_non_finite();
    z
}
