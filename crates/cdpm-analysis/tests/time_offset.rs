//! The time offset between the length and the angle stream: found within its σ, its σ
//! matching the scatter over noise draws, and logs that cannot tell it refused.

use cdpm_analysis::time_offset::{TimeOffsetError, TimeOffsetInput};
use cdpm_analysis::{DynRobot, RobotDescription};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

const COGIRO: &str = include_str!("../../../robots/cogiro.toml");

/// CoGiRo moving about its centre at up to about 1 m/s.
fn pose(t: f64) -> Vec<f64> {
    vec![
        1.0 * (1.1 * t).sin(),
        0.8 * (0.9 * t).cos(),
        2.0 + 0.3 * (1.3 * t).sin(),
        0.05 * (0.7 * t).sin(),
        0.04 * (0.8 * t).cos(),
        0.1 * (0.6 * t).sin(),
    ]
}

struct Log {
    length_times: Vec<f64>,
    lengths: Vec<f64>,
    angle_times: Vec<f64>,
    theta: Vec<f64>,
    phi: Vec<f64>,
}

/// Lengths at 100 Hz; angles at 90 Hz, read at `t` and stamped `t + tau`; noise at the
/// robot file's σ (1 cm, 2°).
fn log(robot: &DynRobot, tau: f64, seed: u64, moving: bool) -> Log {
    let mut rng = StdRng::seed_from_u64(seed);
    let (len_noise, ang_noise) = (
        Normal::new(0.0, 0.01).unwrap(),
        Normal::new(0.0, 0.0349).unwrap(),
    );
    let at = |t: f64| if moving { pose(t) } else { pose(0.0) };
    let mut out = Log {
        length_times: Vec::new(),
        lengths: Vec::new(),
        angle_times: Vec::new(),
        theta: Vec::new(),
        phi: Vec::new(),
    };
    for k in 0..400 {
        let t = k as f64 / 100.0;
        let h = robot.measure(&at(t)).unwrap();
        out.length_times.push(t);
        out.lengths
            .extend((0..8).map(|i| h[3 * i] + len_noise.sample(&mut rng)));
    }
    for k in 0..360 {
        let t = k as f64 / 90.0;
        let h = robot.measure(&at(t)).unwrap();
        out.angle_times.push(t + tau);
        out.theta
            .extend((0..8).map(|i| h[3 * i + 1] + ang_noise.sample(&mut rng)));
        out.phi
            .extend((0..8).map(|i| h[3 * i + 2] + ang_noise.sample(&mut rng)));
    }
    out
}

fn input(l: &Log, max_offset: f64) -> TimeOffsetInput<'_> {
    TimeOffsetInput {
        length_times: &l.length_times,
        lengths: &l.lengths,
        angle_times: &l.angle_times,
        theta: Some(&l.theta),
        phi: Some(&l.phi),
        max_offset,
    }
}

fn cogiro() -> DynRobot {
    DynRobot::new(RobotDescription::from_toml_str(COGIRO, "cogiro").unwrap()).unwrap()
}

/// Over 5 noise draws of a 23 ms offset: each estimate within 4 σ of the truth, and the
/// reported σ consistent with the scatter (a χ² of 5 draws exceeds 20.5 with probability
/// 0.001 when the σ are right; σ a third too small would make the sum twice as large).
#[test]
fn the_offset_is_found_within_its_sigma() {
    let robot = cogiro();
    let tau = 0.023;
    let mut chi2 = 0.0;
    for seed in 0..5 {
        let l = log(&robot, tau, seed, true);
        let r = robot.time_offset(&input(&l, 0.1)).unwrap();
        let z = (r.offset - tau) / r.sigma;
        assert!(z.abs() < 4.0, "seed {seed}: {r:?}");
        assert!(r.sigma > 1e-5 && r.sigma < 0.01, "{r:?}");
        chi2 += z * z;
    }
    assert!(chi2 < 20.5, "χ² of 5 draws {chi2}");
}

#[test]
fn a_platform_at_rest_does_not_tell_the_offset() {
    let robot = cogiro();
    let l = log(&robot, 0.02, 1, false);
    match robot.time_offset(&input(&l, 0.1)) {
        Err(TimeOffsetError::Flat) | Err(TimeOffsetError::AtTheEdge { .. }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_offset_beyond_the_range_is_refused() {
    let robot = cogiro();
    let l = log(&robot, 0.2, 1, true);
    assert!(matches!(
        robot.time_offset(&input(&l, 0.05)),
        Err(TimeOffsetError::AtTheEdge { .. })
    ));
}

#[test]
fn bad_inputs_are_refused() {
    let robot = cogiro();
    let mut l = log(&robot, 0.0, 1, true);
    assert!(matches!(
        robot.time_offset(&input(&l, 0.0)),
        Err(TimeOffsetError::Input(_))
    ));
    assert!(matches!(
        robot.time_offset(&input(&l, 10.0)),
        Err(TimeOffsetError::TooFewSamples(0))
    ));
    l.angle_times[5] = l.angle_times[4];
    assert!(matches!(
        robot.time_offset(&input(&l, 0.1)),
        Err(TimeOffsetError::Input(_))
    ));
}
