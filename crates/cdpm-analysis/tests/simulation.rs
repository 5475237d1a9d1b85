//! The simulated logs: reproducible per seed, exact without errors, and noisy at the
//! error model's σ.

use cdpm_analysis::simulation::{ErrorModel, Motion, Simulation, SimulationError, Trajectory};
use cdpm_analysis::{DynRobot, RobotDescription};

const COGIRO: &str = include_str!("../../../robots/cogiro.toml");

fn cogiro() -> DynRobot {
    DynRobot::new(RobotDescription::from_toml_str(COGIRO, "cogiro").unwrap()).unwrap()
}

fn motion(samples: u64) -> Motion {
    Motion {
        trajectory: Trajectory::Lissajous,
        rate: 100.0,
        samples,
        period: 30.0,
        amplitude: None,
        split_jitter: None,
    }
}

fn run(
    robot: &DynRobot,
    errors: ErrorModel,
    seed: u64,
    samples: u64,
) -> Vec<cdpm_analysis::simulation::SimulatedSample> {
    let mut sim = Simulation::new(robot, motion(samples), errors, seed).unwrap();
    std::iter::from_fn(|| sim.next_sample())
        .map(|s| s.unwrap())
        .collect()
}

#[test]
fn a_seed_gives_the_same_samples() {
    let robot = cogiro();
    let a = run(&robot, ErrorModel::default(), 3, 300);
    assert_eq!(a, run(&robot, ErrorModel::default(), 3, 300));
    assert_ne!(a, run(&robot, ErrorModel::default(), 4, 300));
}

#[test]
fn without_errors_the_readings_are_the_model() {
    let robot = cogiro();
    for s in run(&robot, ErrorModel::none(), 1, 200) {
        let h = robot.measure(&s.pose).unwrap();
        assert!(!s.lost);
        for i in 0..8 {
            assert_eq!(s.readings.length[i], Some(h[3 * i]));
            assert_eq!(s.readings.theta[i], Some(h[3 * i + 1]));
            assert_eq!(s.readings.phi[i], Some(h[3 * i + 2]));
        }
        assert_eq!(s.truth_position, [s.pose[0], s.pose[1], s.pose[2]]);
    }
}

/// White length noise alone: the readings' errors have mean 0 and the model's σ (within
/// 5 % over 16 000 readings: the standard error of a σ estimate is σ/√(2n) = 0.6 %).
#[test]
fn length_noise_has_its_sigma() {
    let robot = cogiro();
    let errors = ErrorModel {
        length_noise: 0.002,
        ..ErrorModel::none()
    };
    let mut e = Vec::new();
    for s in run(&robot, errors, 9, 2000) {
        let h = robot.measure(&s.pose).unwrap();
        e.extend((0..8).map(|i| s.readings.length[i].unwrap() - h[3 * i]));
    }
    let n = e.len() as f64;
    let mean = e.iter().sum::<f64>() / n;
    let sd = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 4.0 * 0.002 / n.sqrt(), "{mean}");
    assert!((sd / 0.002 - 1.0).abs() < 0.05, "{sd}");
}

#[test]
fn bad_parameters_are_named() {
    let robot = cogiro();
    let bad_rate = Motion {
        rate: 0.0,
        ..motion(10)
    };
    let e = Simulation::new(&robot, bad_rate, ErrorModel::default(), 1)
        .err()
        .unwrap();
    assert!(
        matches!(e, SimulationError::Invalid { name: "rate", .. }),
        "{e}"
    );
    let bad_noise = ErrorModel {
        angle_noise: f64::NAN,
        ..ErrorModel::default()
    };
    let e = Simulation::new(&robot, motion(10), bad_noise, 1)
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            SimulationError::Invalid {
                name: "angle_noise",
                ..
            }
        ),
        "{e}"
    );
}
