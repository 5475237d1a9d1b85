//! ZYX (yaw–pitch–roll) Euler angles and their rate map `S` of eq. (18).
//!
//! [`YawPitchRoll`] names its angles: yaw about Z, then pitch about the new Y, then roll about
//! the new X, so `Q = R_z(yaw) R_y(pitch) R_x(roll)` (docs/conventions.md §Euler angles).
//! Named fields because both neighbours use the same letters differently: nalgebra's
//! `Rotation3::from_euler_angles` takes `(roll, pitch, yaw)`, and θ, φ are the cable angles
//! here. The free functions take and return the vector `[yaw, pitch, roll]` (eq. 18's
//! `e = [ψ, θ, φ]`). The solver never uses Euler angles (it updates on the manifold); they
//! are here for users whose controllers do.

use nalgebra::{Matrix3, RealField, Rotation3, Vector3};

/// ZYX Euler angles \[rad\]: `Q = R_z(yaw) R_y(pitch) R_x(roll)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct YawPitchRoll<T> {
    /// About Z of F, first.
    pub yaw: T,
    /// About the Y axis after the yaw, in [−π/2, π/2] from [`YawPitchRoll::from_rotation`].
    pub pitch: T,
    /// About the X axis after yaw and pitch, last.
    pub roll: T,
}

impl<T: RealField + Copy> YawPitchRoll<T> {
    /// The angles in the order of the name (nalgebra's `from_euler_angles` takes them the
    /// other way round).
    pub const fn new(yaw: T, pitch: T, roll: T) -> Self {
        YawPitchRoll { yaw, pitch, roll }
    }

    /// The vector `[yaw, pitch, roll]` (eq. 18's `e`).
    pub fn from_vector(e: &Vector3<T>) -> Self {
        Self::new(e[0], e[1], e[2])
    }

    /// `[yaw, pitch, roll]`.
    pub fn to_vector(&self) -> Vector3<T> {
        Vector3::new(self.yaw, self.pitch, self.roll)
    }

    /// The angles of a rotation, pitch in [−π/2, π/2] (at ±π/2, gimbal lock: yaw and roll
    /// share one angle and the split is arbitrary).
    pub fn from_rotation(r: &Rotation3<T>) -> Self {
        let m = r.matrix();
        let pitch = (-m[(2, 0)]).clamp(-T::one(), T::one()).asin();
        let yaw = m[(1, 0)].atan2(m[(0, 0)]);
        let roll = m[(2, 1)].atan2(m[(2, 2)]);
        Self::new(yaw, pitch, roll)
    }

    /// `R_z(yaw) R_y(pitch) R_x(roll)`.
    pub fn to_rotation(&self) -> Rotation3<T> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), self.pitch)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.roll)
    }

    /// `S` with `ω = S · [yaw˙, pitch˙, roll˙]`, ω the angular velocity in F (eq. 18).
    /// Users who parametrise orientation by these angles get their Jacobian as
    /// `A · diag(1, S)`.
    pub fn rate_map(&self) -> Matrix3<T> {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let z = T::zero();
        // Columns: ẑ, R_z ŷ, R_z R_y x̂ — the axes that yaw, pitch and roll turn about, in F.
        Matrix3::new(z, -sy, cy * cp, z, cy, sy * cp, T::one(), z, -sp)
    }
}

/// [`YawPitchRoll::rate_map`] of `e = [yaw, pitch, roll]`: `ω = S(e) ė` (eq. 18).
pub fn euler_rate_map<T: RealField + Copy>(e: &Vector3<T>) -> Matrix3<T> {
    YawPitchRoll::from_vector(e).rate_map()
}

/// [`YawPitchRoll::to_rotation`] of `e = [yaw, pitch, roll]`.
pub fn euler_zyx_to_rotation<T: RealField + Copy>(e: &Vector3<T>) -> Rotation3<T> {
    YawPitchRoll::from_vector(e).to_rotation()
}

/// [`YawPitchRoll::from_rotation`] as the vector `[yaw, pitch, roll]`.
pub fn rotation_to_euler_zyx<T: RealField + Copy>(r: &Rotation3<T>) -> Vector3<T> {
    YawPitchRoll::from_rotation(r).to_vector()
}
