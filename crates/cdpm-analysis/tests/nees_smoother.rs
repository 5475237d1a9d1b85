//! Monte Carlo consistency of the smoother's pose covariance (docs/covariance.md), as
//! `cdpm-core`'s `tests/nees.rs` checks the solver's and the filter's: CoGiRo moving by the
//! filter's own process model, `DynRobot::smooth` over each run, and the NEES of the
//! smoothed pose against the χ² bounds of the mean over independent runs.

#[path = "../../cdpm-core/tests/nees/sim.rs"]
mod sim;

use cdpm_analysis::Readings;
use cdpm_analysis::{DynRobot, FilterInput, RobotDescription};
use cdpm_core::nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};
use cdpm_core::{FilterOptions, FilterStatus, Pose, Robot, catalog};
use rand::SeedableRng;
use rand::rngs::StdRng;
use sim::{error, mean_bounds, nees, noisy, propagate};

const COGIRO: &str = include_str!("../../../robots/cogiro.toml");
const RUNS: usize = 1000;
const STEPS: usize = 40;
const DT: f64 = 0.01;
const N: usize = 6;

/// The robot file's CoGiRo as a core robot with the file's σ, for the truth and the noise.
fn core_robot() -> Robot<f64, 8, 6> {
    catalog::cogiro()
        .and_then(|r| r.with_sigmas(0.01, 0.0349))
        .unwrap()
}

/// Per step: the smoother's mean NEES over the runs in which every sample tracked, and
/// the number of those runs (a run whose first fused solve fails the χ² test — about one
/// in a thousand — has no fix at its first sample and is left out).
fn study(dynamic: &DynRobot, robot: &Robot<f64, 8, 6>, seed: u64) -> (Vec<f64>, usize) {
    let options = FilterOptions::default();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut sums = vec![0.0; STEPS];
    let mut used = 0;
    let start = Pose::new(
        Vector3::from(catalog::COGIRO_HOME),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.02, -0.01, 0.05)),
    );
    let times: Vec<f64> = (0..STEPS).map(|j| j as f64 * DT).collect();
    for _ in 0..RUNS {
        let mut truth = vec![start];
        let mut twist = SVector::<f64, N>::zeros();
        for _ in 1..STEPS {
            let last = truth.last().expect("one pose");
            let next = propagate(robot, &options, last, &mut twist, DT, &mut rng);
            truth.push(next);
        }
        let (mut l, mut th, mut ph) = (vec![], vec![], vec![]);
        for t in &truth {
            let z = noisy(robot, t, &mut rng);
            l.extend_from_slice(&z.length);
            th.extend_from_slice(&z.theta);
            ph.extend_from_slice(&z.phi);
        }
        let x0 = robot.coordinates(&start);
        let input = FilterInput {
            readings: Readings {
                samples: STEPS,
                lengths: Some(&l),
                theta: Some(&th),
                phi: Some(&ph),
                attitude: None,
                tilt: None,
            },
            times: &times,
            x0: x0.as_slice(),
            options,
        };
        let out = dynamic.smooth(&input).unwrap();
        let tracked = out
            .status
            .iter()
            .all(|s| matches!(s, Some(FilterStatus::Tracking | FilterStatus::Initialised)));
        if !tracked {
            continue;
        }
        used += 1;
        for (j, sum) in sums.iter_mut().enumerate() {
            let x = SVector::<f64, N>::from_column_slice(&out.poses[j * N..(j + 1) * N]);
            let pose = Pose::from_coordinates(robot.model(), &x).unwrap();
            // The pose block of the row-major 2N × 2N covariance.
            let c = &out.covariance[j * 4 * N * N..(j + 1) * 4 * N * N];
            let p = SMatrix::<f64, N, N>::from_fn(|r, k| c[r * 2 * N + k]);
            *sum += nees(&error(robot, &truth[j], &pose), &p).unwrap();
        }
    }
    (sums.iter().map(|s| s / used as f64).collect(), used)
}

/// The robot file and the core robot measure the same.
#[test]
fn core_robot_matches_the_file() {
    let dynamic =
        DynRobot::new(RobotDescription::from_toml_str(COGIRO, "cogiro").unwrap()).unwrap();
    let robot = core_robot();
    let pose = Pose::from_position(Vector3::from(catalog::COGIRO_HOME));
    let x = robot.coordinates(&pose);
    let h = dynamic.measure(x.as_slice()).unwrap();
    let z = robot.measure(&pose).unwrap();
    for i in 0..8 {
        assert!((h[3 * i] - z.length[i]).abs() < 1e-12);
        assert!((h[3 * i + 1] - z.theta[i]).abs() < 1e-12);
        assert!((h[3 * i + 2] - z.phi[i]).abs() < 1e-12);
    }
}

/// In the middle of 1000 independent runs of 40 samples at 100 Hz, the smoothed pose's
/// mean NEES lies within the 95 % bounds of χ²(runs · 6)/runs. Ignored: about 100 s in a
/// debug build. With this seed the first 300 runs give 6.44 against the upper bound 6.40
/// for 300 runs (2.2 standard deviations of the mean); all 1000 give 6.07 in
/// [5.79, 6.22].
#[test]
#[ignore = "1000 smoother runs: about 100 s in a debug build"]
fn smoother_is_consistent() {
    let dynamic =
        DynRobot::new(RobotDescription::from_toml_str(COGIRO, "cogiro").unwrap()).unwrap();
    let (per_step, used) = study(&dynamic, &core_robot(), 20_261_223);
    // The first fused solve fails its χ² test in about one run in a thousand: more than
    // 5 in 1000 has probability below 1e-3.
    assert!(used >= RUNS - 5, "{used} of {RUNS} runs tracked throughout");
    let (lo, hi) = mean_bounds(used, N);
    for (j, s) in per_step.iter().enumerate() {
        println!("step {j:2}: smoother {s:.3}");
    }
    let inner = &per_step[5..STEPS - 5];
    println!(
        "{used} runs; bounds [{lo:.3}, {hi:.3}]; mean of steps 5–{}: {:.3}",
        STEPS - 6,
        inner.iter().sum::<f64>() / inner.len() as f64
    );
    let mid = per_step[STEPS / 2];
    assert!(
        mid >= lo && mid <= hi,
        "smoother at step {}: {mid}",
        STEPS / 2
    );
}
