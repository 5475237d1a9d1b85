//! The tracking tests' platform motion (the core's filter tests and the analysis crate's
//! filter, stream and smoother tests). Included by `#[path]`.

#![allow(dead_code)]

use cdpm_core::Pose;
use cdpm_core::nalgebra::{UnitQuaternion, Vector3};

/// A constant-acceleration motion: position `p0 + v0 t + a t²/2`, orientation turning about
/// a fixed axis by `w0 t + α t²/2`.
#[derive(Debug, Clone, Copy)]
pub struct Parabola {
    pub p0: Vector3<f64>,
    pub v0: Vector3<f64>,
    pub a: Vector3<f64>,
    pub q0: UnitQuaternion<f64>,
    pub axis: Vector3<f64>,
    pub w0: f64,
    pub alpha: f64,
}

impl Parabola {
    /// A motion inside CoGiRo's workspace: 1 m/s² and 0.5 rad/s² from 0.2 m/s and 0.1 rad/s.
    pub fn cogiro() -> Self {
        Parabola {
            p0: Vector3::new(-0.3, 0.2, 1.2),
            v0: Vector3::new(0.2, -0.1, 0.0),
            a: Vector3::new(1.0, -0.6, 0.3),
            q0: UnitQuaternion::from_euler_angles(0.02, -0.01, 0.05),
            axis: Vector3::new(0.3, -0.2, 1.0).normalize(),
            w0: 0.1,
            alpha: 0.5,
        }
    }

    /// The pose at time `t`, seconds.
    pub fn pose(&self, t: f64) -> Pose<f64> {
        let turn = self.axis * (self.w0 * t + 0.5 * self.alpha * t * t);
        Pose::new(
            self.p0 + self.v0 * t + self.a * (0.5 * t * t),
            UnitQuaternion::from_scaled_axis(turn) * self.q0,
        )
    }
}
