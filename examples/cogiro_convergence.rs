//! How often does the solver reach the true pose of CoGiRo (8 cables, 6 DOF) from a bad
//! initial guess, or from none at all? Results: `docs/performance.md` (convergence from
//! far, starts from nothing).
//!
//! Poses: position uniform in the box x ∈ [−5, 5], y ∈ [−3.5, 3.5], z ∈ [0.5, 3.5] m,
//! ZYX Euler angles uniform in ±20°, kept when statically feasible for CoGiRo's 91 kg
//! platform with tensions in [10 N, 10 kN] (an LP, `cdpm_analysis::statics`).
//! Initial guess: the true pose with every position coordinate moved by U(±1 m) and every
//! Euler angle by U(±40°). With `cold`: no initial guess (`Robot::solve_cold`). Noise-free
//! measurements; the σ the solver is given are the robot's times `scale` (`with_alpha`),
//! which must not change the rates. Success: within 0.1 m and 1° of the truth.
//!
//! `cargo run --release --example cogiro_convergence -- [poses] [seed] [far|cold] [lengths|angles|fusion|all] [scale]`
//! (defaults: 5000 1 far lengths 1; `cold` alone runs all three estimators).

#[path = "../tests/support/convergence.rs"]
mod convergence;

use cdpm::{Method, catalog};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let poses = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5000);
    let seed = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let cold = args.get(3).is_some_and(|s| s == "cold");
    let all = Method::ALL;
    let methods: &[Method] = match args.get(4).map(String::as_str) {
        Some("lengths") => &[Method::Lengths],
        Some("angles") => &[Method::Angles],
        Some("fusion") => &[Method::Fusion],
        Some("all") => &all,
        None if cold => &all,
        None => &[Method::Lengths],
        Some(other) => panic!("unknown estimator {other:?}: lengths, angles, fusion or all"),
    };
    let scale: f64 = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let robot = catalog::cogiro::<f64>()
        .and_then(|r| r.with_alpha(scale, scale))
        .expect("CoGiRo with a positive σ scale is a valid robot");
    for &method in methods {
        let started = std::time::Instant::now();
        let t = convergence::run_with(&robot, poses, seed, method, cold);
        let rate = 100.0 * t.success as f64 / t.feasible as f64;
        let start = if cold {
            "no initial guess".to_string()
        } else {
            "initial error ±1 m per axis and ±40° per ZYX angle".to_string()
        };
        println!("CoGiRo, {}, {start}, σ × {scale}", method.name());
        println!(
            "poses drawn {}, statically feasible {}",
            t.drawn, t.feasible
        );
        println!(
            "reached the true pose (0.1 m, 1°): {} = {rate:.2} %   converged elsewhere: {}   not converged: {}   errors: {}",
            t.success, t.wrong_pose, t.not_converged, t.errors
        );
        println!("{:.1} s", started.elapsed().as_secs_f64());
    }
}
