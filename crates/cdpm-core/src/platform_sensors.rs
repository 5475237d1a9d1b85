//! The platform sensors' models (docs/conventions.md §Attitude and tilt): what an attitude
//! sensor and a two-axis inclinometer read at one platform orientation, their residuals and
//! derivatives. [`crate::platform`] turns them into rows of the fusion (eq. 19).

use nalgebra::{Matrix3, RealField, Rotation3, SMatrix, UnitQuaternion, Vector3};

use crate::trig::atan2;

/// An attitude sensor on the platform: σ about each of the platform's axes (radians) and
/// the mounting rotation (sensor to platform).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSensor<T: RealField + Copy> {
    pub sigma: [T; 3],
    pub mount: UnitQuaternion<T>,
}

/// A two-axis inclinometer on the platform: σ of roll and pitch (radians) and the
/// mounting rotation (sensor to platform).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltSensor<T: RealField + Copy> {
    pub sigma: [T; 2],
    pub mount: UnitQuaternion<T>,
}

/// `[v]×`, the cross-product matrix.
#[inline]
fn hat<T: RealField + Copy>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -v.z, v.y, v.z, z, -v.x, -v.y, v.x, z)
}

/// The rotation vector of the unit quaternion `(w, v)` and the coefficient of `[e]×²` in the
/// inverse right Jacobian of SO(3) there:
/// `J_r⁻¹(e) = 1 + ½[e]× + (1/θ² − (1 + cos θ)/(2θ sin θ)) [e]×²`.
///
/// Both from the quaternion's half angle, without `sin_cos`: with `w ≥ 0` (the sign flipped
/// otherwise, the same rotation), `cos(θ/2) = w` and `sin(θ/2) = |v|`, so `θ = 2 atan2(|v|, w)`,
/// `e = θ v/|v|` (nalgebra's `scaled_axis`) and `(1 + cos θ)/(2θ sin θ) = w/(2θ |v|)`. That cut
/// the instructions of the fused solves with an attitude sensor (`docs/performance.md`, Four
/// cables); `tests/platform.rs` compares it with `scaled_axis` and the `sin_cos` formula.
/// Below θ² = 1e-8 the coefficient is its series, 1/12 + θ²/720.
#[inline]
fn log_and_coefficient<T: RealField + Copy>(q: &UnitQuaternion<T>) -> (Vector3<T>, T) {
    let (w, v) = (q.scalar(), q.vector().into_owned());
    let (w, v) = if w < T::zero() { (-w, -v) } else { (w, v) };
    let n2 = v.norm_squared();
    let series = |t2: T| {
        nalgebra::convert::<f64, T>(1.0 / 12.0) + t2 * nalgebra::convert::<f64, T>(1.0 / 720.0)
    };
    if n2 == T::zero() {
        return (Vector3::zeros(), series(T::zero()));
    }
    let n = n2.sqrt();
    let t = (T::one() + T::one()) * atan2(n, w);
    let e = v * (t / n);
    let t2 = t * t;
    let c = if t2 < nalgebra::convert::<f64, T>(1e-8) {
        series(t2)
    } else {
        T::one() / t2 - w / ((T::one() + T::one()) * t * n)
    };
    (e, c)
}

impl<T: RealField + Copy> AttitudeSensor<T> {
    /// The reading at platform orientation `q`: the rotation vector of `Q M`.
    pub fn reading(&self, q: &UnitQuaternion<T>) -> Vector3<T> {
        (q * self.mount).scaled_axis()
    }

    /// The measured platform orientation `R_m = R_s Mᵀ` from a reading.
    pub fn platform_from_reading(&self, reading: &Vector3<T>) -> UnitQuaternion<T> {
        UnitQuaternion::from_scaled_axis(*reading) * self.mount.inverse()
    }

    /// The residual `e = log(R_mᵀ Q)` and its derivative with respect to a small rotation
    /// `δω` in F (`Q ← exp([δω]×) Q`): `J_r⁻¹(e) Qᵀ`.
    pub fn residual(
        &self,
        measured: &UnitQuaternion<T>,
        q: &UnitQuaternion<T>,
    ) -> (Vector3<T>, Matrix3<T>) {
        let (e, c) = log_and_coefficient(&(measured.inverse() * q));
        // [e]×² = e eᵀ − θ² 1: J_r⁻¹ = (1 − c θ²) 1 + ½[e]× + c e eᵀ.
        let half = e * nalgebra::convert::<f64, T>(0.5);
        let ce = e * c;
        let d = T::one() - c * e.norm_squared();
        let jr_inv = Matrix3::new(
            d + ce.x * e.x,
            ce.x * e.y - half.z,
            ce.x * e.z + half.y,
            ce.y * e.x + half.z,
            d + ce.y * e.y,
            ce.y * e.z - half.x,
            ce.z * e.x - half.y,
            ce.z * e.y + half.x,
            d + ce.z * e.z,
        );
        let qt = q.inverse().to_rotation_matrix().into_inner();
        (e, jr_inv * qt)
    }
}

impl<T: RealField + Copy> TiltSensor<T> {
    /// Roll and pitch of the sensor at platform orientation `q`, and their derivatives
    /// with respect to a small rotation `δω` in F. `None` where roll is undefined (the
    /// sensor's x axis vertical).
    pub fn reading(&self, q: &UnitQuaternion<T>, tiny: T) -> Option<([T; 2], SMatrix<T, 2, 3>)> {
        let r: Rotation3<T> = (q * self.mount).to_rotation_matrix();
        let rt = r.inverse().into_inner();
        let a: Vector3<T> = rt.column(2).into_owned();
        let n2 = a.y * a.y + a.z * a.z;
        if n2 <= tiny {
            return None;
        }
        let n = n2.sqrt();
        let roll = atan2(a.y, a.z);
        let pitch = atan2(-a.x, n);
        // da/dδω = Rᵀ [e_Z]× (Qᵀ turns by −δω: a ← Rᵀ (e_Z + e_Z × δω)).
        let da = rt * hat(&Vector3::z());
        let g_roll = Vector3::new(T::zero(), a.z / n2, -a.y / n2);
        // |a| = 1: d pitch = −n da_x + a_x (a_y da_y + a_z da_z)/n.
        let g_pitch = Vector3::new(-n, a.x * a.y / n, a.x * a.z / n);
        let mut j = SMatrix::<T, 2, 3>::zeros();
        j.set_row(0, &(g_roll.transpose() * da));
        j.set_row(1, &(g_pitch.transpose() * da));
        Some(([roll, pitch], j))
    }
}
