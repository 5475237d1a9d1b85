//! Inverse kinematics `h(x)`: the loop closure (8), lengths (1) and angles (6).

use nalgebra::{RealField, Vector3};

use crate::error::{CoreError, Degeneracy, Measurement, Result};
use crate::model::Pose;
use crate::robot::Robot;
use crate::sensors::{Mask, Measurements};
use crate::trig::atan2;

/// Wrap an angle to (−π, π] (conventions: Measurements; angle residuals are wrapped before weighting).
#[inline]
pub fn wrap_angle<T: RealField + Copy>(a: T) -> T {
    let pi = T::pi();
    let two_pi = T::two_pi();
    if a > -pi && a <= pi {
        return a;
    }
    let mut r = a - two_pi * ((a + pi) / two_pi).floor();
    // (a + π) mod 2π lies in [0, 2π); shift to (−π, π].
    if r <= -pi {
        r += two_pi;
    }
    r
}

/// The geometry of one cable at one pose: everything the measurements and their
/// Jacobian rows are made of.
#[derive(Debug, Clone, Copy)]
pub struct CableGeometry<T: RealField + Copy> {
    /// `Q r_i`: the attachment relative to the platform origin, in F.
    pub s: Vector3<T>,
    /// `u_i = p + Q r_i − a_i` (8), in F.
    pub u: Vector3<T>,
    /// `u_i` in the anchor frame: `Q_Aiᵀ u_i`.
    pub v: Vector3<T>,
    /// `ρ_i = ‖u_i‖` (1).
    pub rho: T,
}

impl<T: RealField + Copy> CableGeometry<T> {
    /// θ = atan2(u_y, u_z) (6), or `None` where it is undefined.
    #[inline]
    pub fn theta(&self, tiny: T) -> Option<T> {
        (self.v.y * self.v.y + self.v.z * self.v.z > tiny).then(|| atan2(self.v.y, self.v.z))
    }
    /// φ = atan2(u_x, u_z) (6), or `None` where it is undefined.
    #[inline]
    pub fn phi(&self, tiny: T) -> Option<T> {
        (self.v.x * self.v.x + self.v.z * self.v.z > tiny).then(|| atan2(self.v.x, self.v.z))
    }
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// The geometry of cable `i` at `pose`.
    #[inline]
    pub fn cable(&self, i: usize, pose: &Pose<T>) -> CableGeometry<T> {
        // Point models have r_i = 0 and Q = 1: skip the rotation on the hot path.
        let s = if self.model().is_point() {
            Vector3::zeros()
        } else {
            pose.orientation * self.attachments()[i]
        };
        let u = pose.position + s - self.anchors()[i];
        let v = self.anchor_frames()[i].tr_mul(&u);
        CableGeometry {
            s,
            u,
            v,
            rho: u.norm(),
        }
    }

    /// Cable lengths ρ (eq. 1).
    pub fn lengths(&self, pose: &Pose<T>) -> [T; M] {
        let mut out = [T::zero(); M];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.cable(i, pose).rho;
        }
        out
    }

    /// Cable angles `[θ_i, φ_i]` (eq. 6). An angle whose cable direction lies in the
    /// sensor's blind plane is an error, not a silent zero.
    pub fn angles(&self, pose: &Pose<T>) -> Result<[[T; 2]; M]> {
        let tiny = self.tiny_sq();
        let mut out = [[T::zero(); 2]; M];
        for (i, o) in out.iter_mut().enumerate() {
            let g = self.cable(i, pose);
            let undefined = CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::AngleUndefined,
            };
            // θ of a planar robot is identically 0 (the cable stays in the plane): report it as such.
            o[0] = if self.model().is_planar() {
                T::zero()
            } else {
                g.theta(tiny).ok_or(undefined)?
            };
            o[1] = g.phi(tiny).ok_or(undefined)?;
        }
        Ok(out)
    }

    /// `h(x)`: every measurement the robot's sensors would read at `pose`, with the mask
    /// set to the sensors the robot has.
    pub fn measure(&self, pose: &Pose<T>) -> Result<Measurements<T, M>> {
        if !pose.is_finite() {
            return Err(CoreError::NonFinitePose);
        }
        let tiny = self.tiny_sq();
        let mut z = Measurements::empty();
        z.mask = Mask::NONE;
        for i in 0..M {
            let g = self.cable(i, pose);
            let sensors = self.sensors()[i];
            let undefined = CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::AngleUndefined,
            };
            if sensors.length.is_some() {
                z.set(i, Measurement::Length, g.rho);
            }
            if sensors.theta.is_some() {
                z.set(i, Measurement::Theta, g.theta(tiny).ok_or(undefined)?);
            }
            if sensors.phi.is_some() {
                z.set(i, Measurement::Phi, g.phi(tiny).ok_or(undefined)?);
            }
        }
        Ok(z)
    }
}
