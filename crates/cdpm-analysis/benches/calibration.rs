//! Calibration speed: a 100,000-sample planar log and a 10,000-sample 8-cable 6-DOF log.
//! `cargo bench -p cdpm-analysis --bench calibration`; results in `docs/performance.md`.

#[path = "../tests/calibration_sim/mod.rs"]
mod sim;

use std::time::Duration;

use cdpm_analysis::calibration::{CalibrationOptions, calibrate};
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("calibrate");
    g.sample_size(10).warm_up_time(Duration::from_millis(1));
    let opts = CalibrationOptions::default();

    let planar = sim::planar_robot();
    let log = sim::simulate(
        &sim::with_offsets(&planar, 7),
        sim::trajectory(false, 100_000, 1.0),
        0.01,
        11,
    );
    g.measurement_time(Duration::from_secs(20));
    g.bench_function("planar_point_100k_offsets", |b| {
        b.iter(|| calibrate(&planar, &log.data(), &opts).unwrap())
    });

    let cogiro = sim::cogiro_robot();
    let log = sim::simulate(
        &sim::with_offsets(&cogiro, 7),
        sim::trajectory(true, 10_000, 1.0),
        0.01,
        11,
    );
    g.measurement_time(Duration::from_secs(60));
    g.bench_function("spatial_rigid_8_cables_10k_offsets", |b| {
        b.iter(|| calibrate(&cogiro, &log.data(), &opts).unwrap())
    });
    let all = CalibrationOptions {
        anchors: true,
        anchor_frames: true,
        ..CalibrationOptions::default()
    };
    g.bench_function("spatial_rigid_8_cables_10k_offsets_anchors_frames", |b| {
        b.iter(|| calibrate(&cogiro, &log.data(), &all).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
