//! Simulated 1 kHz logs for the tracking filter and smoother: a smooth motion, the robot's
//! measurements with Gaussian noise at its σ, dropouts, and the three estimators' position
//! errors against the truth.

#![allow(dead_code)]

use cdpm_analysis::Readings;
use cdpm_analysis::{BatchInput, DynRobot, FilterInput, RobotDescription};
use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{FilterOptions, Method, Pose, PoseModel, SolverOptions};

pub const COGIRO: &str = include_str!("../../../../robots/cogiro.toml");
pub const PAPER: &str = include_str!("../../../../robots/paper_planar.toml");

pub fn robot(text: &str) -> DynRobot {
    DynRobot::new(RobotDescription::from_toml_str(text, "robot").unwrap()).unwrap()
}

#[path = "../../../cdpm-core/tests/support/rng.rs"]
mod rng;
pub use rng::XorshiftStar as Rng;
#[path = "../../../cdpm-core/tests/support/motion.rs"]
mod motion;
pub use motion::Parabola;

/// A motion: position and rotation vector as functions of time, in a pose model.
pub trait Motion {
    fn pose(&self, t: f64) -> Pose<f64>;
}

impl Motion for Parabola {
    fn pose(&self, t: f64) -> Pose<f64> {
        Parabola::pose(self, t)
    }
}

/// Sinusoids: position `c + A sin(2π f t + φ)` per axis, rotation vector `R sin(2π g t)`
/// per axis: peak accelerations `A (2π f)²` and `R (2π g)²`.
pub struct Sway {
    pub centre: Vector3<f64>,
    pub amplitude: Vector3<f64>,
    pub frequency: Vector3<f64>,
    pub phase: Vector3<f64>,
    pub turn: Vector3<f64>,
    pub turn_frequency: f64,
}

impl Motion for Sway {
    fn pose(&self, t: f64) -> Pose<f64> {
        let tau = 2.0 * std::f64::consts::PI;
        let p = Vector3::from_fn(|k, _| {
            self.centre[k] + self.amplitude[k] * (tau * self.frequency[k] * t + self.phase[k]).sin()
        });
        let w = self.turn * (tau * self.turn_frequency * t).sin();
        Pose::new(p, UnitQuaternion::from_scaled_axis(w))
    }
}

pub fn coordinates(model: PoseModel, pose: &Pose<f64>) -> Vec<f64> {
    let v = pose.coordinates::<6>(PoseModel::SpatialRigid).unwrap();
    match model {
        PoseModel::PlanarPoint => vec![v[0], v[1]],
        PoseModel::SpatialPoint => vec![v[0], v[1], v[2]],
        PoseModel::PlanarRigid => vec![v[0], v[1], v[5]],
        PoseModel::SpatialRigid => v.iter().copied().collect(),
    }
}

/// A simulated log: `S × M` arrays (NaN where a reading dropped out), times, the truth.
pub struct Log {
    pub samples: usize,
    pub lengths: Vec<f64>,
    pub theta: Option<Vec<f64>>,
    pub phi: Vec<f64>,
    pub times: Vec<f64>,
    pub truth: Vec<Vec<f64>>,
}

/// Dropouts: each reading is lost with probability `p_drop`, and every sample in `gap`
/// carries nothing.
pub struct Dropouts {
    pub p_drop: f64,
    pub gap: std::ops::Range<usize>,
}

pub fn simulate(
    robot: &DynRobot,
    motion: &dyn Motion,
    samples: usize,
    period: f64,
    drop: &Dropouts,
    seed: u64,
) -> Log {
    let d = robot.description();
    let m = robot.cables();
    let planar = robot.model().is_planar();
    let mut rng = Rng(seed);
    let mut log = Log {
        samples,
        lengths: Vec::with_capacity(samples * m),
        theta: (!planar).then(|| Vec::with_capacity(samples * m)),
        phi: Vec::with_capacity(samples * m),
        times: Vec::with_capacity(samples),
        truth: Vec::with_capacity(samples),
    };
    for k in 0..samples {
        let t = k as f64 * period;
        let x = coordinates(robot.model(), &motion.pose(t));
        let h = robot.measure(&x).unwrap();
        let gap = drop.gap.contains(&k);
        for i in 0..m {
            let noisy = |v: f64, s: f64, rng: &mut Rng| {
                let lost = gap || rng.uniform() < drop.p_drop;
                if lost { f64::NAN } else { v + s * rng.normal() }
            };
            log.lengths.push(noisy(h[3 * i], d.sigma_length, &mut rng));
            if let Some(th) = log.theta.as_mut() {
                th.push(noisy(h[3 * i + 1], d.sigma_angle, &mut rng));
            }
            log.phi.push(noisy(h[3 * i + 2], d.sigma_angle, &mut rng));
        }
        log.times.push(t);
        log.truth.push(x);
    }
    log
}

impl Log {
    /// The log's readings (cables only).
    pub fn readings(&self) -> Readings<'_> {
        Readings {
            samples: self.samples,
            lengths: Some(&self.lengths),
            theta: self.theta.as_deref(),
            phi: Some(&self.phi),
            attitude: None,
            tilt: None,
        }
    }

    pub fn filter_input<'a>(&'a self, options: FilterOptions<f64>) -> FilterInput<'a> {
        FilterInput {
            readings: self.readings(),
            times: &self.times,
            x0: &self.truth[0],
            options,
        }
    }

    /// Per-sample fusion, warm-started from the previous estimate (NaN where it failed).
    pub fn fused(&self, robot: &DynRobot) -> Vec<f64> {
        let input = BatchInput {
            readings: self.readings(),
            x0: &self.truth[0],
            warm_start: true,
            method: Method::Fusion,
            options: SolverOptions::default(),
        };
        robot.estimate(&input).unwrap().poses
    }

    /// Rms position error of `poses` (`S × N`) over the samples in `range`, and how many
    /// had no estimate (NaN; left out of the rms).
    pub fn position_rms(
        &self,
        poses: &[f64],
        dof: usize,
        dims: usize,
        range: std::ops::Range<usize>,
    ) -> (f64, usize) {
        let (mut sum, mut n, mut missing) = (0.0, 0, 0);
        for k in range {
            let e: f64 = (0..dims)
                .map(|c| (poses[k * dof + c] - self.truth[k][c]).powi(2))
                .sum();
            if e.is_finite() {
                sum += e;
                n += 1;
            } else {
                missing += 1;
            }
        }
        ((sum / n as f64).sqrt(), missing)
    }
}

/// The study's motion for a robot: CoGiRo sways 0.4, 0.3, 0.1 m at 0.5, 0.4, 0.6 Hz and
/// turns 0.05–0.15 rad at 0.3 Hz; the planar robot sways 0.2, 0.1 m at 0.6, 0.5 Hz.
pub fn study_motion(robot: &DynRobot) -> Sway {
    if robot.model().is_planar() {
        Sway {
            centre: Vector3::new(0.5, -0.6, 0.0),
            amplitude: Vector3::new(0.2, 0.1, 0.0),
            frequency: Vector3::new(0.6, 0.5, 0.0),
            phase: Vector3::new(0.0, 1.0, 0.0),
            turn: Vector3::zeros(),
            turn_frequency: 0.0,
        }
    } else {
        Sway {
            centre: Vector3::new(0.0, 0.0, 1.5),
            amplitude: Vector3::new(0.4, 0.3, 0.1),
            frequency: Vector3::new(0.5, 0.4, 0.6),
            phase: Vector3::new(0.0, 1.0, 2.0),
            turn: Vector3::new(0.05, 0.05, 0.15),
            turn_frequency: 0.3,
        }
    }
}

/// Rms position errors of the three estimators on one simulated log.
pub struct Study {
    pub peak_acceleration: f64,
    pub fused: f64,
    pub filter: f64,
    pub smoother: f64,
}

/// Simulate `seconds` at 1 kHz (1 % of readings lost, a 50 ms gap at 40 % of the log) and
/// compare the estimators over the samples that the fusion solved, after the first 0.1 s.
pub fn study_cases(text: &str, seconds: f64, options: FilterOptions<f64>, seed: u64) -> Study {
    let robot = robot(text);
    let motion = study_motion(&robot);
    let samples = (seconds * 1000.0).round() as usize;
    let gap_at = samples * 2 / 5;
    let drop = Dropouts {
        p_drop: 0.01,
        gap: gap_at..gap_at + 50,
    };
    let log = simulate(&robot, &motion, samples, 1e-3, &drop, seed);
    let fused = log.fused(&robot);
    let input = log.filter_input(options);
    let filtered = robot.filter(&input).unwrap();
    let smoothed = robot.smooth(&input).unwrap();
    let (n, dims) = (robot.dof(), if robot.model().is_planar() { 2 } else { 3 });
    let solved: Vec<usize> = (100..samples)
        .filter(|&k| fused[k * n].is_finite())
        .collect();
    let rms = |p: &[f64]| {
        let s: f64 = solved
            .iter()
            .map(|&k| {
                (0..dims)
                    .map(|c| (p[k * n + c] - log.truth[k][c]).powi(2))
                    .sum::<f64>()
            })
            .sum();
        (s / solved.len() as f64).sqrt()
    };
    let tau = 2.0 * std::f64::consts::PI;
    let peak = (0..3)
        .map(|k| (motion.amplitude[k] * (tau * motion.frequency[k]).powi(2)).powi(2))
        .sum::<f64>()
        .sqrt();
    Study {
        peak_acceleration: peak,
        fused: rms(&fused),
        filter: rms(&filtered.poses),
        smoother: rms(&smoothed.poses),
    }
}
