//! The sensors' error model, its seeded generator, and the simulated cable sensors.

use serde::Serialize;

use super::{Readings, SimulationError};
use crate::DynRobot;

/// The sensor and ground-truth error model. Defaults follow the paper's Sec. VI.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ErrorModel {
    /// σ of each cable's constant length offset at encoder initialisation (m).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.01))]
    pub length_offset: f64,
    /// Backlash: the length reads ±half of this depending on the direction of motion (m).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.004))]
    pub backlash: f64,
    /// σ of the white noise on lengths (m).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.0005))]
    pub length_noise: f64,
    /// Length encoder resolution (quantisation step, m); 0 for none.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.0001))]
    pub length_resolution: f64,
    /// σ of each angle sensor's constant offset at initialisation, in rad (default 2°).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.0349))]
    pub angle_offset: f64,
    /// σ of the white noise on angles, in rad (default 0.1°).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.00175))]
    pub angle_noise: f64,
    /// Angle encoder resolution, in rad (default 12 bits per turn); 0 for none.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = std::f64::consts::TAU / 4096.0))]
    pub angle_resolution: f64,
    /// Probability that one joint is left out of a message.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.002))]
    pub joint_dropout: f64,
    /// Probability that a whole message is lost.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.001))]
    pub message_dropout: f64,
    /// σ of the ground-truth position noise of the vision system (m).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.001))]
    pub truth_noise: f64,
    /// σ of the attitude sensor's noise about each platform axis, in rad; default: the σ of
    /// the robot file's attitude sensor.
    #[cfg_attr(feature = "clap", arg(long))]
    pub attitude_noise: Option<f64>,
}

impl Default for ErrorModel {
    fn default() -> Self {
        ErrorModel {
            length_offset: 0.01,
            backlash: 0.004,
            length_noise: 0.0005,
            length_resolution: 0.0001,
            angle_offset: 0.0349,
            angle_noise: 0.00175,
            angle_resolution: std::f64::consts::TAU / 4096.0,
            joint_dropout: 0.002,
            message_dropout: 0.001,
            truth_noise: 0.001,
            attitude_noise: None,
        }
    }
}

impl ErrorModel {
    /// No error at all.
    pub fn none() -> Self {
        ErrorModel {
            length_offset: 0.0,
            backlash: 0.0,
            length_noise: 0.0,
            length_resolution: 0.0,
            angle_offset: 0.0,
            angle_noise: 0.0,
            angle_resolution: 0.0,
            joint_dropout: 0.0,
            message_dropout: 0.0,
            truth_noise: 0.0,
            attitude_noise: Some(0.0),
        }
    }

    /// Every σ and step finite and ≥ 0, every probability in [0, 1].
    pub fn check(&self) -> Result<(), SimulationError> {
        let v = [
            ("length_offset", self.length_offset),
            ("backlash", self.backlash),
            ("length_noise", self.length_noise),
            ("length_resolution", self.length_resolution),
            ("angle_offset", self.angle_offset),
            ("angle_noise", self.angle_noise),
            ("angle_resolution", self.angle_resolution),
            ("truth_noise", self.truth_noise),
            ("attitude_noise", self.attitude_noise.unwrap_or(0.0)),
        ];
        for (name, value) in v {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SimulationError::Invalid {
                    name,
                    expected: "≥ 0",
                    value,
                });
            }
        }
        for (name, value) in [
            ("joint_dropout", self.joint_dropout),
            ("message_dropout", self.message_dropout),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(SimulationError::Invalid {
                    name,
                    expected: "a probability in [0, 1]",
                    value,
                });
            }
        }
        Ok(())
    }
}

/// A small seeded generator (SplitMix64) and normal deviates (Box–Muller): the stream
/// depends only on the seed, on every platform.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    /// The generator of `seed`.
    pub fn new(seed: u64) -> Self {
        Rng {
            state: seed ^ 0x5DEE_CE66_D1CE_4E5B,
            spare: None,
        }
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

/// Constant offsets of the simulated sensors, per cable [m, rad].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SensorOffsets {
    pub length: Vec<f64>,
    pub theta: Vec<f64>,
    pub phi: Vec<f64>,
}

fn quantise(v: f64, step: f64) -> f64 {
    if step > 0.0 {
        (v / step).round() * step
    } else {
        v
    }
}

/// The simulated sensors' state: the robot's sensors, the error model, the constant
/// offsets drawn at the start, and the backlash's direction of motion per cable.
pub(super) struct SimulatedSensors {
    sensors: Vec<cdpm_core::CableSensors<f64>>,
    errors: ErrorModel,
    planar: bool,
    pub(super) offsets: SensorOffsets,
    prev_len: Option<Vec<f64>>,
    direction: Vec<f64>,
}

impl SimulatedSensors {
    pub(super) fn new(robot: &DynRobot, errors: &ErrorModel, rng: &mut Rng) -> Self {
        let m = robot.cables();
        let mut draw = |sd: f64| -> Vec<f64> { (0..m).map(|_| sd * rng.normal()).collect() };
        let offsets = SensorOffsets {
            length: draw(errors.length_offset),
            theta: draw(errors.angle_offset),
            phi: draw(errors.angle_offset),
        };
        SimulatedSensors {
            sensors: (0..m)
                .map(|i| robot.description().cable_sensors(i))
                .collect(),
            errors: errors.clone(),
            planar: robot.model().is_planar(),
            offsets,
            prev_len: None,
            direction: vec![1.0; m],
        }
    }

    /// The readings of the true measurements `h` (`[length, θ, φ]` per cable): offsets,
    /// backlash, noise, quantisation, dropped joints (their count is returned).
    pub(super) fn read(&mut self, h: &[f64], rng: &mut Rng) -> (Readings, u64) {
        let (e, m) = (&self.errors, self.sensors.len());
        // Backlash: the reading lags by half the dead band in the direction of motion.
        let lens: Vec<f64> = (0..m).map(|i| h[3 * i]).collect();
        if let Some(p) = &self.prev_len {
            for i in 0..m {
                let d = lens[i] - p[i];
                if d.abs() > 1e-9 {
                    self.direction[i] = d.signum();
                }
            }
        }
        self.prev_len = Some(lens);
        let mut r = Readings {
            length: vec![None; m],
            theta: vec![None; m],
            phi: vec![None; m],
        };
        let mut dropped = 0;
        let o = &self.offsets;
        for i in 0..m {
            let mut drop = || rng.uniform() < e.joint_dropout;
            let (dl, dth, dph) = (drop(), drop(), drop());
            let s = &self.sensors[i];
            if s.length.is_some() {
                if dl {
                    dropped += 1;
                } else {
                    let v = h[3 * i] + o.length[i] - 0.5 * e.backlash * self.direction[i]
                        + e.length_noise * rng.normal();
                    r.length[i] = Some(quantise(v, e.length_resolution));
                }
            }
            if s.theta.is_some() && !self.planar {
                if dth {
                    dropped += 1;
                } else {
                    let v = h[3 * i + 1] + o.theta[i] + e.angle_noise * rng.normal();
                    r.theta[i] = Some(quantise(v, e.angle_resolution));
                }
            }
            if s.phi.is_some() {
                if dph {
                    dropped += 1;
                } else {
                    let v = h[3 * i + 2] + o.phi[i] + e.angle_noise * rng.normal();
                    r.phi[i] = Some(quantise(v, e.angle_resolution));
                }
            }
        }
        (r, dropped)
    }
}
