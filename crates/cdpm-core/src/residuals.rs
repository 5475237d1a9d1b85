//! Normalised residuals of one sample at a pose: which measurement does not fit.

use nalgebra::RealField;

use crate::error::{CoreError, Measurement, Result};
use crate::kinematics::wrap_angle;
use crate::model::Pose;
use crate::robot::Robot;
use crate::sensors::{Mask, Measurements, Method, best_in_use, per_measurement};

per_measurement! {
    /// `w (z − h(x))` per cable and measurement (angles wrapped, conventions: Measurements),
    /// for the measurements in use: the robot has the sensor, the method uses it and the
    /// sample carries it. With σ a standard deviation, each is about N(0, 1) at the true pose;
    /// a slack or slipping cable, or an encoder that jumped, shows as one large value.
    pub struct Residuals { mask: "Which residuals are in use; the others are zero." }
}

impl<T: RealField + Copy, const M: usize> Residuals<T, M> {
    /// The normalised residual of measurement `m` of cable `i`, if it is in use.
    pub fn get(&self, i: usize, m: Measurement) -> Option<T> {
        self.mask.get(i, m).then(|| self.row(m)[i])
    }

    /// The cable measurement in use with the largest |normalised residual|: the cable and
    /// sensor that fits worst, and its signed residual (platform sensors not included).
    pub fn worst(&self) -> Option<(usize, Measurement, T)> {
        best_in_use(&self.mask, |m| *self.row(m), |r: T, b: T| r.abs() > b.abs())
    }

    /// `Σ r²`: the cost of eq. (19) at the pose.
    pub fn cost(&self) -> T {
        let mut c = T::zero();
        for i in 0..M {
            for m in Measurement::ALL {
                if let Some(r) = self.get(i, m) {
                    c += r * r;
                }
            }
        }
        if self.mask.attitude {
            c += self.attitude.iter().fold(T::zero(), |a, &r| a + r * r);
        }
        if self.mask.tilt {
            c += self.tilt.iter().fold(T::zero(), |a, &r| a + r * r);
        }
        c
    }
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// The normalised residuals of `z` at `pose` for the measurements `method` uses, e.g. at
    /// the estimate a solve returned. Errors for a non-finite pose or measurement in use, and
    /// for an angle in use that is undefined at `pose`.
    pub fn residuals(
        &self,
        z: &Measurements<T, M>,
        method: Method,
        pose: &Pose<T>,
    ) -> Result<Residuals<T, M>> {
        let h = self.measure(pose)?;
        let mut out = Residuals {
            length: [T::zero(); M],
            theta: [T::zero(); M],
            phi: [T::zero(); M],
            attitude: [T::zero(); 3],
            tilt: [T::zero(); 2],
            mask: Mask::NONE,
        };
        for i in 0..M {
            for m in Measurement::ALL {
                let Some(w) = self.weight(i, m) else { continue };
                if !method.uses(m) || !z.mask.get(i, m) {
                    continue;
                }
                let v = z.value_unchecked(i, m);
                if !v.is_finite() {
                    return Err(CoreError::NonFiniteMeasurement {
                        cable: i,
                        measurement: m,
                    });
                }
                let r = v - h.value_unchecked(i, m);
                let r = if m == Measurement::Length {
                    r
                } else {
                    wrap_angle(r)
                };
                out.row_mut(m)[i] = w * r;
                out.mask.set_unchecked(i, m, true);
            }
        }
        let ps = self.platform_sample(z)?;
        let rows = self.platform_rows_at(&ps, &pose.orientation)?;
        let mut k = 0;
        if ps.attitude.is_some() {
            out.attitude = [rows.r[0], rows.r[1], rows.r[2]];
            out.mask.attitude = true;
            k = 3;
        }
        if ps.tilt.is_some() {
            out.tilt = [rows.r[k], rows.r[k + 1]];
            out.mask.tilt = true;
        }
        Ok(out)
    }
}
