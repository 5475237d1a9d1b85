//! Platform sensors (conventions: Attitude and tilt): an attitude sensor (AHRS/IMU
//! orientation) and a two-axis inclinometer, rows of the same weighted least squares as
//! the cables' (eq. 19), for the spatial rigid body.
//!
//! Both sensors are mounted on the platform with a fixed rotation `M` (sensor coordinates
//! to platform coordinates). The attitude sensor reads its own orientation in F,
//! `R_s = Q M`, as a rotation vector; its residual is `e = log(R_mᵀ Q)` with
//! `R_m = R_s Mᵀ` the measured platform orientation (3 rows, about the platform's axes).
//! The inclinometer reads roll and pitch of its own frame from gravity: with
//! `a = Mᵀ Qᵀ e_Z` the up direction in sensor coordinates, `roll = atan2(a_y, a_z)` and
//! `pitch = atan2(−a_x, √(a_y² + a_z²))` (2 rows; the z–y–x Euler angles' roll and pitch).

use nalgebra::{Matrix3, RealField, Rotation3, SMatrix, SVector, UnitQuaternion, Vector3};

use crate::error::{CoreError, PlatformSensor, Result};
use crate::kinematics::wrap_angle;
use crate::model::Pose;
use crate::robot::Robot;
use crate::sensors::Measurements;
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

/// The inverse right Jacobian of SO(3) at `e`: `log(exp(e) exp(δ)) ≈ e + J_r⁻¹(e) δ`,
/// `J_r⁻¹ = 1 + ½[e]× + (1/θ² − (1 + cos θ)/(2θ sin θ)) [e]×²` (series below 1e-4 rad).
fn right_jacobian_inverse<T: RealField + Copy>(e: &Vector3<T>) -> Matrix3<T> {
    let k = hat(e);
    let t2 = e.norm_squared();
    let half = nalgebra::convert::<f64, T>(0.5);
    let c = if t2 < nalgebra::convert::<f64, T>(1e-8) {
        // The coefficient's series: 1/12 + θ²/720.
        nalgebra::convert::<f64, T>(1.0 / 12.0) + t2 * nalgebra::convert::<f64, T>(1.0 / 720.0)
    } else {
        let t = t2.sqrt();
        let (s, co) = t.sin_cos();
        T::one() / t2 - (T::one() + co) / (t * s * (T::one() + T::one()))
    };
    Matrix3::identity() + k * half + k * k * c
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
        let e = (measured.inverse() * q).scaled_axis();
        let qt = q.inverse().to_rotation_matrix().into_inner();
        (e, right_jacobian_inverse(&e) * qt)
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

/// The rows of the platform sensors of one sample, in the twist's rotation coordinates:
/// up to 3 attitude and 2 tilt rows. Row `k` has weighted residual `r[k]` (`w (z − h)`,
/// angles wrapped) and weighted gradient `a[k]` (`w ∂h/∂δω`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformRows<T: RealField + Copy> {
    pub rows: usize,
    pub r: SVector<T, 5>,
    pub a: SMatrix<T, 5, 3>,
}

/// The platform readings of one sample, checked and ready for repeated evaluation: the
/// measured platform orientation `R_m` and the tilt, with their weights `1/(α_ψ σ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlatformSample<T: RealField + Copy> {
    pub attitude: Option<(UnitQuaternion<T>, [T; 3])>,
    pub tilt: Option<([T; 2], [T; 2])>,
}

impl<T: RealField + Copy> PlatformSample<T> {
    pub const NONE: Self = PlatformSample {
        attitude: None,
        tilt: None,
    };

    /// Number of rows.
    pub fn rows(&self) -> usize {
        3 * usize::from(self.attitude.is_some()) + 2 * usize::from(self.tilt.is_some())
    }
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// The platform readings of `z` in use: the robot has the sensor and the sample carries
    /// it (every method uses them). Errors for a reading in use that is not finite.
    pub(crate) fn platform_sample(&self, z: &Measurements<T, M>) -> Result<PlatformSample<T>> {
        let alpha = self.alpha().1;
        let mut out = PlatformSample::NONE;
        if let Some(a) = self.attitude_sensor().filter(|_| z.mask.attitude) {
            if z.attitude.iter().any(|v| !v.is_finite()) {
                return Err(CoreError::PlatformMeasurement {
                    sensor: PlatformSensor::Attitude,
                });
            }
            let reading = Vector3::new(z.attitude[0], z.attitude[1], z.attitude[2]);
            let w = a.sigma.map(|s| T::one() / (alpha * s));
            out.attitude = Some((a.platform_from_reading(&reading), w));
        }
        if let Some(t) = self.tilt_sensor().filter(|_| z.mask.tilt) {
            if z.tilt.iter().any(|v| !v.is_finite()) {
                return Err(CoreError::PlatformMeasurement {
                    sensor: PlatformSensor::Tilt,
                });
            }
            let w = t.sigma.map(|s| T::one() / (alpha * s));
            out.tilt = Some(([wrap_angle(z.tilt[0]), wrap_angle(z.tilt[1])], w));
        }
        Ok(out)
    }

    /// The weighted platform rows of a checked sample at orientation `q`.
    pub(crate) fn platform_rows_at(
        &self,
        ps: &PlatformSample<T>,
        q: &UnitQuaternion<T>,
    ) -> Result<PlatformRows<T>> {
        let mut out = PlatformRows {
            rows: 0,
            r: SVector::zeros(),
            a: SMatrix::zeros(),
        };
        if let (Some((measured, w)), Some(sensor)) = (ps.attitude, self.attitude_sensor()) {
            let (e, j) = sensor.residual(&measured, q);
            for k in 0..3 {
                // e plays h − z: the residual z − h is −e.
                out.r[k] = -w[k] * e[k];
                out.a.set_row(k, &(j.row(k) * w[k]));
            }
            out.rows = 3;
        }
        if let (Some((z, w)), Some(sensor)) = (ps.tilt, self.tilt_sensor()) {
            let tiny = T::default_epsilon() * T::default_epsilon();
            let (h, j) = sensor
                .reading(q, tiny)
                .ok_or(CoreError::PlatformMeasurement {
                    sensor: PlatformSensor::Tilt,
                })?;
            for k in 0..2 {
                let row = out.rows + k;
                out.r[row] = w[k] * wrap_angle(z[k] - h[k]);
                out.a.set_row(row, &(j.row(k) * w[k]));
            }
            out.rows += 2;
        }
        Ok(out)
    }

    /// The weighted platform rows (attitude, then tilt) of sample `z` at `pose`: `w (z − h)`
    /// and `w ∂h/∂δω` for the rotation `δω` in F (the last three of the spatial rigid
    /// body's twist coordinates). No rows when the robot or the sample has no platform
    /// sensor.
    pub fn platform_rows(&self, z: &Measurements<T, M>, pose: &Pose<T>) -> Result<PlatformRows<T>> {
        if !pose.is_finite() {
            return Err(CoreError::NonFinitePose);
        }
        let ps = self.platform_sample(z)?;
        self.platform_rows_at(&ps, &pose.orientation)
    }

    /// Add the platform rows to normal equations in the model's coordinates (the spatial
    /// rigid body's: rotation in coordinates 3–5).
    pub(crate) fn add_platform(
        &self,
        ps: &PlatformSample<T>,
        pose: &Pose<T>,
        h: &mut SMatrix<T, N, N>,
        g: &mut SVector<T, N>,
        cost: &mut T,
    ) -> Result<()> {
        if N != 6 {
            return Ok(());
        }
        let rows = self.platform_rows_at(ps, &pose.orientation)?;
        for k in 0..rows.rows {
            for x in 0..3 {
                g[3 + x] += rows.a[(k, x)] * rows.r[k];
                for y in 0..3 {
                    h[(3 + x, 3 + y)] += rows.a[(k, x)] * rows.a[(k, y)];
                }
            }
            *cost += rows.r[k] * rows.r[k];
        }
        Ok(())
    }
}
