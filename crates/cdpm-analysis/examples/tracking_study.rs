//! Tracking study (docs/tracking.md): rms position error of the per-sample fusion, the
//! tracking filter and the smoother on simulated 1 kHz logs of CoGiRo and the paper's
//! planar robot: swaying motion with accelerations of a few m/s², Gaussian noise at the
//! robot file's σ, 1 % of the readings lost and a 50 ms gap.
//!
//! `cargo run --release -p cdpm-analysis --example tracking_study [seconds]`

#[path = "../tests/support/tracking_sim.rs"]
mod tracking_sim;

use cdpm_core::FilterOptions;
use tracking_sim::{COGIRO, PAPER, study_cases};

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("seconds"))
        .unwrap_or(10.0);
    println!(
        "| robot | peak accel. (m/s²) | process noise σ (m/s²) | fused rms (mm) | filter rms (mm) | smoother rms (mm) | filter / fused | smoother / fused |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, text) in [("CoGiRo", COGIRO), ("paper planar", PAPER)] {
        for sigma in [1.0, 3.0, 10.0] {
            let mut options = FilterOptions::default();
            options.process_noise.linear = sigma;
            options.process_noise.angular = sigma;
            let r = study_cases(text, seconds, options, 0x5eed);
            println!(
                "| {name} | {:.1} | {sigma} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                r.peak_acceleration,
                r.fused * 1e3,
                r.filter * 1e3,
                r.smoother * 1e3,
                r.filter / r.fused,
                r.smoother / r.fused
            );
        }
    }
}
