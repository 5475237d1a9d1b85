//! The platform sensors of a [`DynRobot`] (docs/conventions.md §Attitude and tilt): what
//! they read at a pose, their σ, and the sensor that a batch's attitude or tilt readings
//! bring along when the robot file has none.

use cdpm_core::{CoreError, PlatformSensor, Pose, PoseModel, Robot};

use super::{AnyError, DynRobot, ShapeError};
use crate::robot_file::{PlatformSensorDescription, RobotFileError, Sigmas};

/// What a robot's platform sensors read at one pose; `None` for a sensor it does not have.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlatformReadings {
    /// The attitude sensor's reading: the rotation vector of its frame in F, radians.
    pub attitude: Option<[f64; 3]>,
    /// The inclinometer's roll and pitch, radians.
    pub tilt: Option<[f64; 2]>,
}

/// The readings of `robot`'s platform sensors at `pose`.
pub(super) fn readings<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
) -> Result<PlatformReadings, CoreError> {
    let attitude = robot.attitude_sensor().map(|a| {
        let v = a.reading(&pose.orientation);
        [v.x, v.y, v.z]
    });
    let tilt = match robot.tilt_sensor() {
        // The core's threshold for an undefined roll (the sensor's x axis vertical).
        Some(t) => Some(
            t.reading(&pose.orientation, f64::EPSILON * f64::EPSILON)
                .ok_or(CoreError::PlatformMeasurement {
                    sensor: PlatformSensor::Tilt,
                })?
                .0,
        ),
        None => None,
    };
    Ok(PlatformReadings { attitude, tilt })
}

/// `S × K` readings of one platform sensor, or a shape error naming the argument.
fn check_len(
    a: Option<&[f64]>,
    samples: usize,
    k: usize,
    argument: &'static str,
) -> Result<(), ShapeError> {
    match a {
        Some(a) if a.len() != samples * k => Err(ShapeError {
            argument,
            message: format!(
                "expected {samples} samples × {k} values = {}, got {}",
                samples * k,
                a.len()
            ),
        }),
        _ => Ok(()),
    }
}

impl DynRobot {
    /// Whether the robot has an attitude sensor (the robot file's `attitude` section).
    pub fn has_attitude(&self) -> bool {
        self.desc.attitude.is_some()
    }

    /// Whether the robot has an inclinometer (the robot file's `tilt` section).
    pub fn has_tilt(&self) -> bool {
        self.desc.tilt.is_some()
    }

    /// What the platform sensors read at `pose` (ideal: no noise); `None` for a sensor
    /// the robot does not have.
    pub fn measure_platform(&self, pose: &[f64]) -> Result<PlatformReadings, AnyError> {
        self.check_pose(pose, "pose")?;
        Ok(self.ops.measure_platform(pose)?)
    }

    /// [`DynRobot::measure_platform`] of a batch of `S × N` poses: `S × 3` attitude and
    /// `S × 2` tilt readings, `None` for a sensor the robot does not have. A failure names
    /// the sample.
    #[allow(clippy::type_complexity)]
    pub fn measure_platform_batch(
        &self,
        poses: &[f64],
    ) -> Result<(Option<Vec<f64>>, Option<Vec<f64>>), (usize, AnyError)> {
        let n = self.dof();
        if !poses.len().is_multiple_of(n) {
            let e = ShapeError {
                argument: "poses",
                message: format!(
                    "expected a multiple of {n} coordinates, got {}",
                    poses.len()
                ),
            };
            return Err((0, e.into()));
        }
        let s = poses.len() / n;
        let mut attitude = self.has_attitude().then(|| Vec::with_capacity(3 * s));
        let mut tilt = self.has_tilt().then(|| Vec::with_capacity(2 * s));
        for (k, x) in poses.chunks_exact(n).enumerate() {
            let r = self.ops.measure_platform(x).map_err(|e| (k, e.into()))?;
            if let (Some(out), Some(v)) = (attitude.as_mut(), r.attitude) {
                out.extend(v);
            }
            if let (Some(out), Some(v)) = (tilt.as_mut(), r.tilt) {
                out.extend(v);
            }
        }
        Ok((attitude, tilt))
    }

    /// The same robot with these platform σ \[rad\]: `sigma_attitude` one value or three
    /// (about the platform's x, y, z axes), `sigma_tilt` one or two (roll, pitch). A sensor
    /// the robot does not have is added with the identity mount; `None` keeps a sensor as
    /// it is (or absent). Spatial rigid bodies only.
    pub fn with_platform_sigmas(
        &self,
        sigma_attitude: Option<&[f64]>,
        sigma_tilt: Option<&[f64]>,
    ) -> Result<Self, RobotFileError> {
        let sigmas = |s: &[f64]| match s {
            [v] => Sigmas::One(*v),
            _ => Sigmas::PerAxis(s.to_vec()),
        };
        let mut d = self.desc.clone();
        for (section, sigma) in [(&mut d.attitude, sigma_attitude), (&mut d.tilt, sigma_tilt)] {
            if let Some(sigma) = sigma.map(sigmas) {
                section
                    .get_or_insert_with(PlatformSensorDescription::default)
                    .sigma = Some(sigma);
            }
        }
        DynRobot::new(d)
    }

    /// The robot a batch with these platform arrays runs on: `None` when it is this one
    /// (no platform arrays, or the robot has each sensor they read), else this robot with
    /// the missing sensors added (default σ, identity mount). Shapes are checked, and a
    /// model without an orientation in space is refused.
    pub(super) fn for_platform_arrays(
        &self,
        samples: usize,
        attitude: Option<&[f64]>,
        tilt: Option<&[f64]>,
    ) -> Result<Option<Self>, ShapeError> {
        if attitude.is_none() && tilt.is_none() {
            return Ok(None);
        }
        let argument = if attitude.is_some() {
            "attitude"
        } else {
            "tilt"
        };
        if self.model() != PoseModel::SpatialRigid {
            return Err(ShapeError {
                argument,
                message: format!(
                    "a {} robot has no orientation in space: platform attitude and tilt \
                     readings need a spatial_rigid robot",
                    self.model().name()
                ),
            });
        }
        check_len(attitude, samples, 3, "attitude")?;
        check_len(tilt, samples, 2, "tilt")?;
        let add_attitude = attitude.is_some() && !self.has_attitude();
        let add_tilt = tilt.is_some() && !self.has_tilt();
        if !add_attitude && !add_tilt {
            return Ok(None);
        }
        // The description's own sections are kept; a missing one gets the default σ
        // (`sigma` absent) and the identity mount.
        let mut d = self.desc.clone();
        if add_attitude {
            d.attitude = Some(PlatformSensorDescription::default());
        }
        if add_tilt {
            d.tilt = Some(PlatformSensorDescription::default());
        }
        DynRobot::new(d).map(Some).map_err(|e| ShapeError {
            argument,
            message: e.to_string(),
        })
    }
}
