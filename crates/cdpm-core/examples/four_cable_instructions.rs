//! Instructions per fused warm solve of the four-cable robot (`catalog::four_cable_pulleys`)
//! along the trajectory of `benches/solve.rs`, for docs/performance.md (Four cables):
//!
//! ```sh
//! cargo build --release -p cdpm-core --example four_cable_instructions
//! valgrind --tool=callgrind target/release/examples/four_cable_instructions default 0
//! valgrind --tool=callgrind target/release/examples/four_cable_instructions default 1000
//! ```
//!
//! The difference of the two runs' instruction counts over 1000 is the cost of one warm
//! solve: both build the same samples, only the second solves them. `default` uses
//! `SolverOptions::default()`, `real_time` `SolverOptions::real_time()`. Prints the
//! iterations per solve; with a third argument `errors`, also the RMS error of the
//! estimates against the true poses (not for counting: that costs instructions too).

use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{Method, Pose, SolverOptions, catalog};

const SAMPLES: usize = 1000;

/// The benchmark's deterministic noise.
#[path = "../tests/support/rng.rs"]
mod rng;
use rng::Xorshift as Noise;

fn pose_at(t: f64) -> Pose<f64> {
    Pose {
        position: Vector3::new(0.5 * t.sin(), 0.4 * t.cos(), 0.8 + 0.2 * t.sin()),
        orientation: UnitQuaternion::from_euler_angles(
            0.03 * t.sin(),
            0.03 * t.cos(),
            0.1 * t.sin(),
        ),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: four_cable_instructions <default|real_time> <solves ≤ 1000> [errors]";
    let options = match args.get(1).map(String::as_str) {
        Some("default") => SolverOptions::default(),
        Some("real_time") => SolverOptions::real_time(),
        _ => panic!("{usage}"),
    };
    let solves: usize = args
        .get(2)
        .and_then(|n| n.parse().ok())
        .filter(|&n| n <= SAMPLES)
        .expect(usage);
    let robot = catalog::four_cable_pulleys::<f64>().expect("valid robot");
    // Uniform noise of the sensors' σ (amplitude √3 σ): 1 mm, 0.1° swivel, 0.5° attitude.
    let deg = std::f64::consts::PI / 180.0;
    let (length, angle, attitude) = (
        3f64.sqrt() * 0.001,
        3f64.sqrt() * 0.1 * deg,
        3f64.sqrt() * 0.5 * deg,
    );
    let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
    let time = |k: usize| k as f64 / SAMPLES as f64 * std::f64::consts::TAU;
    let samples: Vec<_> = (0..SAMPLES)
        .map(|k| {
            let mut z = robot
                .measure(&pose_at(time(k)))
                .expect("inside the workspace");
            for i in 0..4 {
                z.length[i] += length * noise.signed();
                z.theta[i] += angle * noise.signed();
                z.phi[i] += angle * noise.signed();
            }
            for a in z.attitude.iter_mut() {
                *a += attitude * noise.signed();
            }
            z
        })
        .collect();
    let (mut previous, _) = robot
        .solve(&samples[0], Method::Fusion, &pose_at(0.0), &options)
        .expect("solvable");
    let mut estimates = Vec::with_capacity(SAMPLES);
    let mut iterations = 0;
    for (k, z) in samples.iter().enumerate().take(solves) {
        let (pose, report) = robot
            .solve(std::hint::black_box(z), Method::Fusion, &previous, &options)
            .expect("solvable");
        assert!(report.converged(), "sample {k}: {report:?}");
        iterations += report.iterations;
        estimates.push(pose);
        previous = pose;
    }
    let n = solves.max(1) as f64;
    println!(
        "{solves} solves: {:.2} iterations per solve",
        iterations as f64 / n
    );
    if args.get(3).is_some_and(|a| a == "errors") {
        let (mut position, mut turn) = (0.0, 0.0);
        for (k, pose) in estimates.iter().enumerate() {
            let truth = pose_at(time(k));
            position += (pose.position - truth.position).norm_squared();
            turn += pose.orientation.angle_to(&truth.orientation).powi(2);
        }
        println!(
            "RMS error against the true poses: {:.4} mm, {:.4} mrad",
            1e3 * (position / n).sqrt(),
            1e3 * (turn / n).sqrt()
        );
    }
}
