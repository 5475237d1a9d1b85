//! docs/tracking.md's study, sized for CI: on 1.5 s of simulated 1 kHz logs (swaying motion
//! with accelerations of a few m/s², noise at the robot file's σ, 1 % of readings lost, a
//! 50 ms gap), the filter's rms position error is at most half the per-sample fusion's
//! and the smoother's at most 0.35 of it, with the default process noise.

mod support {
    pub mod tracking_sim;
}

use cdpm_core::FilterOptions;
use support::tracking_sim::{COGIRO, PAPER, study_cases};

fn check(name: &str, text: &str) {
    let r = study_cases(text, 1.5, FilterOptions::default(), 0xc1);
    eprintln!(
        "{name}: fused {:.5} m, filter {:.5} ({:.2}×), smoother {:.5} ({:.2}×)",
        r.fused,
        r.filter,
        r.filter / r.fused,
        r.smoother,
        r.smoother / r.fused
    );
    assert!(
        r.filter <= 0.5 * r.fused,
        "{name}: filter {} vs fused {}",
        r.filter,
        r.fused
    );
    assert!(
        r.smoother <= 0.35 * r.fused,
        "{name}: smoother {} vs fused {}",
        r.smoother,
        r.fused
    );
    assert!(r.smoother < r.filter, "{name}");
}

#[test]
fn cogiro_filter_and_smoother_beat_per_sample_fusion() {
    check("CoGiRo", COGIRO);
}

#[test]
fn paper_robot_filter_and_smoother_beat_per_sample_fusion() {
    check("paper planar", PAPER);
}
