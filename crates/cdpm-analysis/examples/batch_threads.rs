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

const ROBOT: &str = r#"
model = "spatial_rigid"
sigma_length = 0.001
sigma_angle = 0.001
[[cable]]
anchor = [-7.11966, 5.47261, 5.41063]
attachment = [0.49605, 0.35613, 0.99961]
[[cable]]
anchor = [7.50556, 5.07892, 5.4182]
attachment = [0.49983, -0.34038, 0.99913]
[[cable]]
anchor = [7.14351, -5.54158, 5.39749]
attachment = [-0.50453, -0.34632, 0.99765]
[[cable]]
anchor = [-7.47855, -5.1544, 5.40093]
attachment = [-0.50968, 0.3508, 0.99759]
[[cable]]
anchor = [-7.4083, 5.19141, 5.39874]
attachment = [-0.50316, -0.26997, 0.0]
[[cable]]
anchor = [7.22425, 5.36889, 5.40799]
attachment = [-0.50316, 0.49282, 0.0]
[[cable]]
anchor = [7.42883, -5.26133, 5.38777]
attachment = [0.50214, 0.27502, -0.00067]
[[cable]]
anchor = [-7.19673, -5.43978, 5.39277]
attachment = [0.50316, -0.49282, 0.0]
"#;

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
    let robot = DynRobot::new(RobotDescription::from_toml_str(ROBOT, "cogiro").unwrap()).unwrap();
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
