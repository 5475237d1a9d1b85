//! `DynRobot::estimate` solves independent samples (`warm_start: false`) on every core: the
//! output is bit-identical to one thread and to solving each sample alone, failures included;
//! a warm-started batch stays the sequence it is defined as.

use cdpm_analysis::Readings;
use cdpm_analysis::{BatchInput, BatchOutput, DynRobot, RobotDescription};
use cdpm_core::{Method, SolverOptions};

/// CoGiRo (8 cables, 6 DOF), lengths and both angles on every cable.
const ROBOT: &str = include_str!("../../../robots/cogiro.toml");

const S: usize = 300;

struct Data {
    lengths: Vec<f64>,
    theta: Vec<f64>,
    phi: Vec<f64>,
    x0: Vec<f64>,
}

/// Measurements along a trajectory with deterministic noise; every 37th sample has no
/// measurement at all (it fails), every 11th lacks its lengths.
fn data(robot: &DynRobot) -> Data {
    let m = robot.cables();
    let mut d = Data {
        lengths: Vec::new(),
        theta: Vec::new(),
        phi: Vec::new(),
        x0: Vec::new(),
    };
    for k in 0..S {
        let t = k as f64 * 0.05;
        let pose = [
            2.0 * t.sin(),
            1.5 * (0.7 * t).cos(),
            2.0 + 0.5 * (0.3 * t).sin(),
            0.1 * (0.5 * t).sin(),
            0.05 * t.cos(),
            0.2 * (0.2 * t).sin(),
        ];
        let h = robot.measure(&pose).unwrap();
        for i in 0..m {
            let noise = |j: usize| 1e-3 * ((k * 31 + i * 7 + j) as f64 * 12.9898).sin();
            let gone = k % 37 == 0;
            let no_length = gone || k % 11 == 0;
            d.lengths.push(if no_length {
                f64::NAN
            } else {
                h[3 * i] + noise(0)
            });
            d.theta.push(if gone {
                f64::NAN
            } else {
                h[3 * i + 1] + noise(1)
            });
            d.phi.push(if gone {
                f64::NAN
            } else {
                h[3 * i + 2] + noise(2)
            });
        }
        d.x0.extend(pose.iter().map(|v| v + 0.05));
    }
    d
}

fn input<'a>(d: &'a Data, warm_start: bool, per_sample_x0: bool) -> BatchInput<'a> {
    BatchInput {
        readings: Readings {
            samples: S,
            lengths: Some(&d.lengths),
            theta: Some(&d.theta),
            phi: Some(&d.phi),
            attitude: None,
            tilt: None,
        },
        x0: if per_sample_x0 { &d.x0 } else { &d.x0[..6] },
        warm_start,
        method: Method::Fusion,
        options: SolverOptions::default(),
    }
}

/// Everything in the output, floats as bits (NaN compares equal to itself).
fn bits(o: &BatchOutput) -> impl PartialEq + std::fmt::Debug {
    let b = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    (
        b(&o.poses),
        b(&o.cost),
        b(&o.covariance),
        b(&o.residuals),
        o.termination.clone(),
        o.iterations.clone(),
        o.errors.clone(),
        o.measurements.clone(),
    )
}

fn on_threads(n: usize, robot: &DynRobot, input: &BatchInput) -> BatchOutput {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(|| robot.estimate(input).unwrap())
}

/// Sample `k` of `input` as a batch of one.
fn alone(robot: &DynRobot, input: &BatchInput, k: usize, x0: &[f64]) -> BatchOutput {
    let m = robot.cables();
    let r = k * m..(k + 1) * m;
    let l = input.readings.lengths.map(|a| &a[r.clone()]);
    let t = input.readings.theta.map(|a| &a[r.clone()]);
    let p = input.readings.phi.map(|a| &a[r.clone()]);
    robot
        .estimate(&BatchInput {
            readings: Readings {
                samples: 1,
                lengths: l,
                theta: t,
                phi: p,
                ..input.readings
            },
            x0,
            ..*input
        })
        .unwrap()
}

fn concat(parts: Vec<BatchOutput>) -> BatchOutput {
    let mut out = BatchOutput::default();
    for p in parts {
        out.poses.extend(p.poses);
        out.termination.extend(p.termination);
        out.iterations.extend(p.iterations);
        out.cost.extend(p.cost);
        out.covariance.extend(p.covariance);
        out.errors.extend(p.errors);
        out.measurements.extend(p.measurements);
        out.residuals.extend(p.residuals);
        out.attitude_residuals.extend(p.attitude_residuals);
        out.tilt_residuals.extend(p.tilt_residuals);
        out.weights.extend(p.weights);
        out.attitude_weights.extend(p.attitude_weights);
        out.tilt_weights.extend(p.tilt_weights);
        out.flagged.extend(p.flagged);
        out.attitude_flagged.extend(p.attitude_flagged);
        out.tilt_flagged.extend(p.tilt_flagged);
        out.minima.extend(p.minima);
    }
    out
}

#[test]
fn independent_samples_are_bit_identical_on_any_number_of_threads() {
    let robot = DynRobot::new(RobotDescription::from_toml_str(ROBOT, "cogiro").unwrap()).unwrap();
    let d = data(&robot);
    for per_sample_x0 in [false, true] {
        let input = input(&d, false, per_sample_x0);
        let one = on_threads(1, &robot, &input);
        assert!(one.errors.iter().filter(|e| e.is_some()).count() >= S / 37);
        assert!((0..S).filter(|&k| one.converged(k)).count() > S * 9 / 10);
        for n in [2, 3, 8] {
            assert_eq!(
                bits(&on_threads(n, &robot, &input)),
                bits(&one),
                "{n} threads"
            );
        }
        let each = (0..S)
            .map(|k| {
                let x0 = if per_sample_x0 {
                    &d.x0[6 * k..6 * k + 6]
                } else {
                    &d.x0[..6]
                };
                alone(&robot, &input, k, x0)
            })
            .collect();
        assert_eq!(bits(&concat(each)), bits(&one), "sample by sample");
    }
}

#[test]
fn warm_started_batches_stay_sequential() {
    let robot = DynRobot::new(RobotDescription::from_toml_str(ROBOT, "cogiro").unwrap()).unwrap();
    let d = data(&robot);
    let input = input(&d, true, false);
    let batch = on_threads(4, &robot, &input);
    // The definition: each sample starts from the previous converged estimate (passed here
    // through its coordinates, so the start agrees to rounding, not to the bit).
    let mut start = d.x0[..6].to_vec();
    let mut each = Vec::new();
    for k in 0..S {
        let o = alone(&robot, &input, k, &start);
        if o.converged(0) {
            start = o.poses.clone();
        }
        each.push(o);
    }
    let chain = concat(each);
    assert_eq!(chain.errors, batch.errors);
    assert_eq!(chain.termination, batch.termination);
    let worst = chain
        .poses
        .iter()
        .zip(&batch.poses)
        .filter(|(a, _)| a.is_finite())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-9,
        "warm-started batch differs from the chain by {worst}"
    );
    // And it is not the cold-started batch: the starts matter to the iteration counts.
    let cold = on_threads(
        4,
        &robot,
        &BatchInput {
            warm_start: false,
            ..input
        },
    );
    assert_ne!(cold.iterations, batch.iterations);
}
