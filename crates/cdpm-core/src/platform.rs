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

use nalgebra::{RealField, SMatrix, SVector, UnitQuaternion, Vector3};

use crate::error::{CoreError, PlatformSensor, Result};
use crate::kinematics::wrap_angle;
use crate::model::Pose;
use crate::robot::Robot;
use crate::sensors::Measurements;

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
        self.for_each_platform_row(ps, q, |r, a| {
            out.r[out.rows] = r;
            out.a.set_row(out.rows, &a.transpose());
            out.rows += 1;
        })?;
        Ok(out)
    }

    /// Visit the weighted platform rows of a checked sample at orientation `q` (attitude,
    /// then tilt): `f(r, a)` with `r = w (z − h)` (angles wrapped) and `a = w ∂h/∂δω`. The
    /// one home of the rows, for `platform_rows_at` and the solver's normal
    /// equations, which sum them without storing them.
    #[inline(always)]
    fn for_each_platform_row(
        &self,
        ps: &PlatformSample<T>,
        q: &UnitQuaternion<T>,
        mut f: impl FnMut(T, Vector3<T>),
    ) -> Result<()> {
        if let (Some((measured, w)), Some(sensor)) = (ps.attitude, self.attitude_sensor()) {
            let (e, j) = sensor.residual(&measured, q);
            for k in 0..3 {
                // e plays h − z: the residual z − h is −e.
                f(-w[k] * e[k], j.row(k).transpose() * w[k]);
            }
        }
        if let (Some((z, w)), Some(sensor)) = (ps.tilt, self.tilt_sensor()) {
            let tiny = T::default_epsilon() * T::default_epsilon();
            let (h, j) = sensor
                .reading(q, tiny)
                .ok_or(CoreError::PlatformMeasurement {
                    sensor: PlatformSensor::Tilt,
                })?;
            for k in 0..2 {
                f(w[k] * wrap_angle(z[k] - h[k]), j.row(k).transpose() * w[k]);
            }
        }
        Ok(())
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
        // The upper triangle of the rotation block, mirrored once at the end (`h` is
        // symmetric on entry).
        self.for_each_platform_row(ps, &pose.orientation, |r, a| {
            for x in 0..3 {
                g[3 + x] += a[x] * r;
                for y in x..3 {
                    h[(3 + x, 3 + y)] += a[x] * a[y];
                }
            }
            *cost += r * r;
        })?;
        for x in 0..3 {
            for y in 0..x {
                h[(3 + x, 3 + y)] = h[(3 + y, 3 + x)];
            }
        }
        Ok(())
    }
}
