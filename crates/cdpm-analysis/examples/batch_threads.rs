//! Speed-up of a batch of independent samples (`warm_start: false`) on every core over one
//! thread, for docs/performance.md:
//!
//! `cargo run --release -p cdpm-analysis --example batch_threads [samples]`
//!
//! A CoGiRo-like 8-cable 6-DOF robot, fused lengths and angles with 1 mm / 1 mrad of
//! deterministic noise along a trajectory, each sample started from a pose 5 cm and 0.05 rad
//! away. Prints the wall time of one thread and of rayon's default pool (one thread per
//! core), best of five runs each, and checks that both give the same bits.

use cdpm_analysis::Readings;
use std::time::Instant;

use cdpm_analysis::{BatchInput, BatchOutput, DynRobot, RobotDescription};
use cdpm_core::{Method, SolverOptions};

/// CoGiRo's geometry (the built-in robot file), with 1 mm / 1 mrad σ.
const ROBOT: &str = include_str!("../../../robots/cogiro.toml");

fn best_of_five(f: impl Fn() -> BatchOutput) -> (f64, BatchOutput) {
    let mut best = f64::INFINITY;
    let mut out = BatchOutput::default();
    for _ in 0..5 {
        let t = Instant::now();
        out = f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, out)
}

fn main() {
    let samples: usize = std::env::args()
        .nth(1)
        .map_or(20_000, |s| s.parse().expect("samples: a number"));
    let mut desc = RobotDescription::from_toml_str(ROBOT, "cogiro").unwrap();
    (desc.sigma_length, desc.sigma_angle) = (0.001, 0.001);
    let robot = DynRobot::new(desc).unwrap();
    let m = robot.cables();
    let (mut lengths, mut theta, mut phi, mut x0) = (vec![], vec![], vec![], vec![]);
    for k in 0..samples {
        let t = k as f64 * 1e-3;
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
            lengths.push(h[3 * i] + noise(0));
            theta.push(h[3 * i + 1] + noise(1));
            phi.push(h[3 * i + 2] + noise(2));
        }
        x0.extend(pose.iter().map(|v| v + 0.05));
    }
    let input = BatchInput {
        readings: Readings {
            samples,
            lengths: Some(&lengths),
            theta: Some(&theta),
            phi: Some(&phi),
            attitude: None,
            tilt: None,
        },
        x0: &x0,
        warm_start: false,
        method: Method::Fusion,
        options: SolverOptions::default(),
    };
    let one_pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (t1, one) = best_of_five(|| one_pool.install(|| robot.estimate(&input).unwrap()));
    let (tn, all) = best_of_five(|| robot.estimate(&input).unwrap());
    let bits = |o: &BatchOutput| o.poses.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(
        bits(&one),
        bits(&all),
        "results differ between thread counts"
    );
    let converged = (0..samples).filter(|&k| all.converged(k)).count();
    println!(
        "{samples} samples ({converged} converged), {} threads: 1 thread {:.1} ms ({:.0} k/s), all {:.1} ms ({:.0} k/s), speed-up {:.2}x",
        rayon::current_num_threads(),
        t1 * 1e3,
        samples as f64 / t1 / 1e3,
        tn * 1e3,
        samples as f64 / tn / 1e3,
        t1 / tn
    );
}
