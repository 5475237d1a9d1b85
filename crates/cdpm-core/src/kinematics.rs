//! Inverse kinematics `h(x)`: the loop closure (8), lengths (1) and angles (6).

use nalgebra::{RealField, Vector3};

use crate::error::{CoreError, Degeneracy, Measurement, Result};
use crate::model::Pose;
use crate::pulley::PulleyWrap;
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
    /// The measured length without its offset: `ρ_i = ‖u_i‖` (1) for a point anchor,
    /// `r β + |B − E|` for a swivel pulley (NaN where the pulley is undefined).
    pub rho: T,
    /// The pulley radius `r` (0: a point anchor, today's eq. 1 and 6).
    pub radius: T,
    /// The pulley's wrap (`None` for a point anchor, or where the pulley is undefined).
    pub pulley: Option<PulleyWrap<T>>,
}

impl<T: RealField + Copy> CableGeometry<T> {
    /// θ = atan2(u_y, u_z) (6), or `None` where it is undefined.
    #[inline]
    pub fn theta(&self, tiny: T) -> Option<T> {
        (self.v.y * self.v.y + self.v.z * self.v.z > tiny).then(|| atan2(self.v.y, self.v.z))
    }
    /// φ = atan2(d_x, d_z) (6) of the direction `d` of the cable's straight part (`u_i`
    /// for a point anchor), or `None` where it is undefined.
    #[inline]
    pub fn phi(&self, tiny: T) -> Option<T> {
        if self.radius > T::zero() {
            let (phi, den) = self.pulley?.phi();
            return (den * self.rho * self.rho > tiny).then_some(phi);
        }
        (self.v.x * self.v.x + self.v.z * self.v.z > tiny).then(|| atan2(self.v.x, self.v.z))
    }

    /// True where the measurements are defined as far as the pulley is concerned (always
    /// for a point anchor).
    #[inline]
    pub fn pulley_defined(&self) -> bool {
        self.radius == T::zero() || self.pulley.is_some()
    }

    /// Unit direction of the cable's straight part, from the anchor (or the pulley's
    /// tangent point) toward the attachment, in F: the direction of its tension. `None`
    /// for a zero-length cable or an undefined pulley.
    pub fn direction(&self, frame: &nalgebra::Matrix3<T>) -> Option<Vector3<T>> {
        match self.pulley {
            Some(w) => Some(frame * w.direction()),
            None if self.radius == T::zero() && self.rho > T::zero() => Some(self.u / self.rho),
            None => None,
        }
    }
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// The geometry of cable `i` at `pose`; an error for a cable `i ≥ M`.
    pub fn cable(&self, i: usize, pose: &Pose<T>) -> Result<CableGeometry<T>> {
        if i >= M {
            return Err(CoreError::CableIndex {
                cable: i,
                cables: M,
            });
        }
        Ok(self.geometry(i, pose))
    }

    /// [`Robot::cable`] for an index known to be in range.
    #[inline]
    pub(crate) fn geometry(&self, i: usize, pose: &Pose<T>) -> CableGeometry<T> {
        // Point models have r_i = 0 and Q = 1: skip the rotation on the hot path.
        let s = if self.model().is_point() {
            Vector3::zeros()
        } else {
            pose.orientation * self.attachments()[i]
        };
        let u = pose.position + s - self.anchors()[i];
        let v = self.anchor_frames()[i].tr_mul(&u);
        let radius = self.pulley_radii()[i];
        if radius == T::zero() {
            return CableGeometry {
                s,
                u,
                v,
                rho: u.norm(),
                radius,
                pulley: None,
            };
        }
        let pulley = PulleyWrap::new(&v, radius, self.tiny_sq());
        CableGeometry {
            s,
            u,
            v,
            rho: pulley.map_or(T::zero() / T::zero(), |w| w.length(radius)),
            radius,
            pulley,
        }
    }

    /// Cable lengths ρ (eq. 1; conventions: Swivel pulleys), NaN for a pulley cable whose
    /// pulley is undefined at `pose`.
    pub fn lengths(&self, pose: &Pose<T>) -> [T; M] {
        let mut out = [T::zero(); M];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.geometry(i, pose).rho;
        }
        out
    }

    /// Cable angles `[θ_i, φ_i]` (eq. 6). An angle whose cable direction lies in the
    /// sensor's blind plane is an error, not a silent zero.
    pub fn angles(&self, pose: &Pose<T>) -> Result<[[T; 2]; M]> {
        let tiny = self.tiny_sq();
        let mut out = [[T::zero(); 2]; M];
        for (i, o) in out.iter_mut().enumerate() {
            let g = self.geometry(i, pose);
            let undefined = CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::AngleUndefined,
            };
            if !g.pulley_defined() {
                return Err(pulley_undefined(i));
            }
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

    /// `h(x)`: every measurement the robot's sensors would read at `pose`, the platform's
    /// attitude and tilt included, with the mask set to the sensors the robot has. A pose
    /// beyond the robot's reach ([`REACH`](crate::REACH)) is an error: its lengths would
    /// overflow or mean nothing.
    pub fn measure(&self, pose: &Pose<T>) -> Result<Measurements<T, M>> {
        if !pose.is_finite() {
            return Err(CoreError::NonFinitePose);
        }
        if pose.position.norm() > self.reach() {
            return Err(CoreError::PoseOutOfRange);
        }
        let tiny = self.tiny_sq();
        let mut z = Measurements::empty();
        z.mask = Mask::NONE;
        for i in 0..M {
            let g = self.geometry(i, pose);
            let sensors = self.sensors()[i];
            if !g.pulley_defined() {
                return Err(pulley_undefined(i));
            }
            let undefined = CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::AngleUndefined,
            };
            if sensors.length.is_some() {
                z.set_unchecked(i, Measurement::Length, g.rho);
            }
            if sensors.theta.is_some() {
                z.set_unchecked(i, Measurement::Theta, g.theta(tiny).ok_or(undefined)?);
            }
            if sensors.phi.is_some() {
                z.set_unchecked(i, Measurement::Phi, g.phi(tiny).ok_or(undefined)?);
            }
            // A finite pose whose orientation is far from unit (a `UnitQuaternion` built
            // unchecked) can still overflow `Q r_i`: never hand out an infinite length.
            // Within reach a length is at most the reach plus the layout's size.
            if !(g.rho.is_finite() && g.rho <= self.reach() + self.reach()) {
                return Err(CoreError::PoseOutOfRange);
            }
        }
        if let Some(a) = self.attitude_sensor() {
            let r = a.reading(&pose.orientation);
            z.set_attitude([r.x, r.y, r.z]);
        }
        if let Some(t) = self.tilt_sensor() {
            let tiny = T::default_epsilon() * T::default_epsilon();
            let (tilt, _) =
                t.reading(&pose.orientation, tiny)
                    .ok_or(CoreError::PlatformMeasurement {
                        sensor: crate::error::PlatformSensor::Tilt,
                    })?;
            z.set_tilt(tilt);
        }
        Ok(z)
    }
}

/// The error of a pulley cable whose pulley is undefined at the pose.
pub(crate) fn pulley_undefined(cable: usize) -> CoreError {
    CoreError::DegenerateGeometry {
        cable,
        kind: Degeneracy::PulleyUndefined,
    }
}
