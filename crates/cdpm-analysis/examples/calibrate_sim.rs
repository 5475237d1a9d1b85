//! Self-calibration on simulated logs with the paper's error sources.
//!
//! `cargo run --release -p cdpm-analysis --example calibrate_sim [planar_samples] [spatial_samples]`
//!
//! Simulates the paper's planar robot and a CoGiRo-like 8-cable 6-DOF robot with ~1 cm
//! length offsets and ~2° angle offsets, 1 mm / 0.1° noise and 1 % outlier samples
//! (10σ spikes); calibrates from the raw log alone (no ground truth); and reports the fused
//! position error against the truth before (nominal robot) and after (calibrated robot).

#[path = "../tests/calibration_sim/mod.rs"]
mod sim;

use std::time::Instant;

use cdpm_analysis::RobotDescription;
use cdpm_analysis::calibration::{CalibrationOptions, calibrate};

fn run(
    name: &str,
    nominal: &RobotDescription,
    spatial: bool,
    samples: usize,
    opts: &CalibrationOptions,
) {
    let faulty = sim::with_offsets(nominal, 7);
    let log = sim::simulate(&faulty, sim::trajectory(spatial, samples, 1.0), 0.01, 11);
    let (rms0, max0, f0) = sim::fused_error(nominal, &log);
    let t = Instant::now();
    let cal = match calibrate(nominal, &log.data(), opts) {
        Ok(c) => c,
        Err(e) => {
            println!("{name}: calibration failed: {e}");
            return;
        }
    };
    let dt = t.elapsed().as_secs_f64();
    let (rms1, max1, f1) = sim::fused_error(&cal.robot, &log);
    let r = &cal.report;
    println!("== {name}: {samples} samples, calibrated in {dt:.2} s ==");
    println!(
        "  converged {} after {} iterations; cost {:.4e} -> {:.4e}; residual σ̂ {:.3}; rank {}/{}; cond {:.3e}; {} residuals down-weighted",
        r.converged,
        r.iterations,
        r.initial_cost,
        r.final_cost,
        r.residual_sigma,
        r.rank,
        r.parameters.len(),
        r.condition_number,
        r.downweighted
    );
    for f in &r.fixed {
        println!("  fixed {}: {}", f.name, f.reason);
    }
    for u in &r.unobservable {
        println!("  unobservable: {}", u.description);
    }
    let truth_of = |p: &str| -> Option<f64> {
        let (cable, field) = p.strip_prefix("cable[")?.split_once("].")?;
        let c = &faulty.cables[cable.parse::<usize>().ok()?];
        match field {
            "length_offset" => c.length_offset,
            "theta_offset" => c.theta_offset,
            "phi_offset" => c.phi_offset,
            _ => None,
        }
    };
    let mut worst_sigma: f64 = 0.0;
    for p in &r.parameters {
        let t = truth_of(&p.name);
        let (unit, k) = if p.name.contains("theta") || p.name.contains("phi") {
            ("°", 180.0 / std::f64::consts::PI)
        } else {
            ("mm", 1000.0)
        };
        if let Some(t) = t {
            worst_sigma = worst_sigma.max((p.estimate - t).abs() / p.std_dev);
            if r.parameters.len() <= 8 {
                println!(
                    "  {:<26} true {:>8.3} {unit}  estimate {:>8.3} ± {:.3} {unit}",
                    p.name,
                    t * k,
                    p.estimate * k,
                    p.std_dev * k
                );
            }
        }
    }
    println!("  worst |estimate − truth| / std_dev over offsets: {worst_sigma:.2}");
    println!(
        "  fused position error, nominal robot:    rms {:.3} cm, max {:.3} cm ({} failed)",
        rms0 * 100.0,
        max0 * 100.0,
        f0
    );
    println!(
        "  fused position error, calibrated robot: rms {:.3} cm, max {:.3} cm ({} failed)",
        rms1 * 100.0,
        max1 * 100.0,
        f1
    );
    println!("  (paper Table II, offsets removed with vision: fusion rms 1.25 cm, max 3.48 cm)");
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let planar_n = args.first().copied().unwrap_or(100_000);
    let spatial_n = args.get(1).copied().unwrap_or(10_000);
    let opts = CalibrationOptions::default();
    run(
        "planar point (paper robot)",
        &sim::planar_robot(),
        false,
        planar_n,
        &opts,
    );
    run(
        "8-cable 6-DOF (CoGiRo-like)",
        &sim::cogiro_robot(),
        true,
        spatial_n,
        &opts,
    );
    let with_anchors = CalibrationOptions {
        anchors: true,
        anchor_frames: true,
        ..CalibrationOptions::default()
    };
    run(
        "8-cable 6-DOF, offsets + anchors + frames",
        &sim::cogiro_robot(),
        true,
        spatial_n,
        &with_anchors,
    );
}
