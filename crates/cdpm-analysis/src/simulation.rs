//! Simulated logs of a cable robot: a trajectory of the platform and what its sensors read
//! along it, with the error sources of a real robot. The way to try cdpm without a robot
//! (`cdpm simulate` writes these samples to MCAP).
//!
//! The error model ([`ErrorModel`]) follows the paper's experiment (Sec. VI): lengths off by
//! about 1 cm (encoder initialisation, backlash), angles by about 2° (initialisation), plus
//! encoder quantisation, white noise, dropouts, and a vision-like ground truth with about
//! 1 mm of noise. A platform attitude sensor reads the true orientation turned by Gaussian
//! noise at its σ about the platform's axes (docs/conventions.md §Attitude and tilt).
//!
//! Everything is drawn from one seeded [`Rng`] in a fixed order, so a seed gives the same
//! samples on every platform.

mod errors;
mod path;

pub use errors::{ErrorModel, Rng, SensorOffsets};
pub use path::Trajectory;

use crate::{DynRobot, workspace};
use errors::SimulatedSensors;
use path::Path;

/// A parameter of the simulation that cannot be used, or a trajectory that the robot cannot
/// follow.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    /// A parameter out of its range (`name` is the field's name).
    #[error("{name} must be {expected}, got {value}")]
    Invalid {
        name: &'static str,
        expected: &'static str,
        value: f64,
    },
    /// The trajectory leaves the robot's model (a pose where a measurement is undefined).
    #[error("the trajectory leaves the robot's model: {0}")]
    Model(String),
    /// The attitude sensor's σ cannot be read from the robot file.
    #[error("attitude: give one σ or 3")]
    AttitudeSigma,
}

/// The motion and timing of a simulated log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// The path the platform follows.
    pub trajectory: Trajectory,
    /// Sample rate \[Hz\], in (0, 1e6].
    pub rate: f64,
    /// Number of samples.
    pub samples: u64,
    /// Period of one loop of the trajectory \[s\].
    pub period: f64,
    /// The trajectory's half-width \[m\]; `None`: a quarter of the anchors' span.
    pub amplitude: Option<f64>,
    /// The largest stamp difference \[s\] between lengths and angles when they are sent
    /// apart; `None` when they are sent together.
    pub split_jitter: Option<f64>,
}

/// One simulated sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedSample {
    /// Time since the start \[s\].
    pub time: f64,
    /// The true pose (the robot's pose array, docs/conventions.md §Pose models).
    pub pose: Vec<f64>,
    /// What the cable sensors read (`None`: no such sensor, or the reading was dropped).
    pub readings: Readings,
    /// The whole measurement message was lost.
    pub lost: bool,
    /// How much later than the lengths the angles are stamped \[s\] (split sending).
    pub angle_delay: f64,
    /// The ground truth's position, with the reference system's noise.
    pub truth_position: [f64; 3],
    /// The ground truth's orientation (x, y, z, w); exact.
    pub truth_quaternion: [f64; 4],
    /// The attitude sensor's reading (rotation vector of the sensor frame), `Some(None)`
    /// when its message was lost, `None` without an attitude sensor.
    pub attitude: Option<Option<[f64; 3]>>,
}

/// Cable readings of one sample, per cable.
#[derive(Debug, Clone, PartialEq)]
pub struct Readings {
    pub length: Vec<Option<f64>>,
    pub theta: Vec<Option<f64>>,
    pub phi: Vec<Option<f64>>,
}

/// Counts of what the simulation dropped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Dropped {
    /// Single readings left out of a message.
    pub joints: u64,
}

/// A simulation in progress: the robot, the motion, the sensors' state and the generator.
/// [`Simulation::next_sample`] draws the samples in order.
pub struct Simulation<'a> {
    robot: &'a DynRobot,
    motion: Motion,
    errors: ErrorModel,
    rng: Rng,
    sensors: SimulatedSensors,
    path: Path,
    attitude_sigma: Option<[f64; 3]>,
    next: u64,
    dropped: Dropped,
}

impl<'a> Simulation<'a> {
    /// Checks the parameters and draws the constant sensor offsets and the trajectory's way
    /// points.
    pub fn new(
        robot: &'a DynRobot,
        motion: Motion,
        errors: ErrorModel,
        seed: u64,
    ) -> Result<Self, SimulationError> {
        errors.check()?;
        let amplitude = check_motion(&motion, robot)?;
        let attitude_sigma = match &robot.description().attitude {
            Some(att) => Some(
                att.sigmas::<3>(crate::robot_file::DEFAULT_SIGMA_ATTITUDE)
                    .ok_or(SimulationError::AttitudeSigma)?,
            ),
            None => None,
        };
        let mut rng = Rng::new(seed);
        let sensors = SimulatedSensors::new(robot, &errors, &mut rng);
        let duration = motion.samples as f64 / motion.rate;
        let path = Path::new(
            motion.trajectory,
            workspace::workspace_centre(robot),
            amplitude,
            motion.period,
            duration,
            &mut rng,
        );
        Ok(Simulation {
            robot,
            motion,
            errors,
            rng,
            sensors,
            path,
            attitude_sigma,
            next: 0,
            dropped: Dropped::default(),
        })
    }

    /// The constant offsets drawn for this run, per cable, in the sense of the robot file's
    /// `length_offset` / `theta_offset` / `phi_offset` (reading = model + offset): what a
    /// calibration of the log should find, up to the backlash's mean.
    pub fn offsets(&self) -> &SensorOffsets {
        &self.sensors.offsets
    }

    /// What was dropped so far.
    pub fn dropped(&self) -> Dropped {
        self.dropped
    }

    /// The σ of the attitude sensor per platform axis (the robot file's, which its messages
    /// claim; [`ErrorModel::attitude_noise`] may set other noise), if the robot has one.
    pub fn attitude_sigma(&self) -> Option<[f64; 3]> {
        self.attitude_sigma
    }

    /// The log's duration \[s\].
    pub fn duration(&self) -> f64 {
        self.motion.samples as f64 / self.motion.rate
    }

    /// The next sample, `None` after the last.
    pub fn next_sample(&mut self) -> Option<Result<SimulatedSample, SimulationError>> {
        if self.next == self.motion.samples {
            return None;
        }
        let k = self.next;
        self.next += 1;
        Some(self.sample(k))
    }

    fn sample(&mut self, k: u64) -> Result<SimulatedSample, SimulationError> {
        let robot = self.robot;
        let model = robot.model();
        let time = k as f64 / self.motion.rate;
        let pose = self.path.pose(model, time);
        let h = robot
            .measure(&pose)
            .map_err(|e| SimulationError::Model(e.to_string()))?;
        let (readings, dropped) = self.sensors.read(&h, &mut self.rng);
        self.dropped.joints += dropped;
        let lost = self.rng.uniform() < self.errors.message_dropout;
        let angle_delay = match self.motion.split_jitter {
            Some(j) => self.rng.uniform() * j.max(0.0),
            None => 0.0,
        };
        let (p, truth_quaternion) = crate::pose_array::position_quaternion(model, &pose);
        let mut truth_position = [0.0; 3];
        for (j, v) in truth_position.iter_mut().enumerate() {
            *v = p[j]
                + if model.is_planar() && j == 2 {
                    0.0
                } else {
                    self.errors.truth_noise * self.rng.normal()
                };
        }
        // Drawn after everything else: robots without an attitude sensor keep their logs.
        let attitude = match self.attitude_sigma {
            Some(sigma) => {
                let noise = self.errors.attitude_noise.map_or(sigma, |s| [s; 3]);
                Some(self.attitude(&pose, noise)?)
            }
            None => None,
        };
        Ok(SimulatedSample {
            time,
            pose,
            readings,
            lost,
            angle_delay,
            truth_position,
            truth_quaternion,
            attitude,
        })
    }

    /// The attitude reading at the true pose `x`, turned by Gaussian noise about the
    /// platform's axes (the residual's axes); `None` when the message is lost.
    fn attitude(
        &mut self,
        x: &[f64],
        sigma: [f64; 3],
    ) -> Result<Option<[f64; 3]>, SimulationError> {
        let e: [f64; 3] = std::array::from_fn(|k| sigma[k] * self.rng.normal());
        if self.rng.uniform() < self.errors.message_dropout {
            return Ok(None);
        }
        // The platform turned by exp(ε) in its own frame: Q exp(ε).
        let q =
            nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::new(x[3], x[4], x[5]))
                * nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::from(e));
        let mut turned = x.to_vec();
        turned[3..6].copy_from_slice(q.scaled_axis().as_slice());
        let reading = self
            .robot
            .measure_platform(&turned)
            .map_err(|err| {
                SimulationError::Model(format!("the attitude sensor cannot read: {err}"))
            })?
            .attitude
            .ok_or_else(|| SimulationError::Model("the robot has no attitude sensor".into()))?;
        Ok(Some(reading))
    }
}

/// Checks the motion; returns the trajectory's amplitude \[m\].
fn check_motion(m: &Motion, robot: &DynRobot) -> Result<f64, SimulationError> {
    let invalid = |name, expected, value| SimulationError::Invalid {
        name,
        expected,
        value,
    };
    if !(m.rate.is_finite() && m.rate > 0.0 && m.rate <= 1e6) {
        return Err(invalid("rate", "in (0, 1e6] Hz", m.rate));
    }
    if !(m.period.is_finite() && m.period > 0.0) {
        return Err(invalid("period", "> 0", m.period));
    }
    if let Some(j) = m.split_jitter
        && !(j.is_finite() && j >= 0.0)
    {
        return Err(invalid("split_jitter", "≥ 0", j));
    }
    let amp = m
        .amplitude
        .unwrap_or_else(|| workspace::workspace_scale(robot));
    if !(amp.is_finite() && amp >= 0.0) {
        return Err(invalid("amplitude", "≥ 0", amp));
    }
    Ok(amp)
}
