//! Cost of the tracking filter and smoother over a log: 1000 CoGiRo samples at 1 kHz
//! (docs/tracking.md's study motion and noise, no dropouts), `DynRobot::filter` and
//! `DynRobot::smooth`; the difference is the smoother's backward pass.
//! `cargo bench -p cdpm-analysis --bench tracking`; results in `docs/performance.md`.

#[path = "../tests/support/tracking_sim.rs"]
mod tracking_sim;

use std::time::Duration;

use cdpm_core::FilterOptions;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use tracking_sim::{COGIRO, Dropouts, robot, simulate, study_motion};

const SAMPLES: usize = 1000;

fn bench(c: &mut Criterion) {
    let robot = robot(COGIRO);
    let motion = study_motion(&robot);
    let none = Dropouts {
        p_drop: 0.0,
        gap: 0..0,
    };
    let log = simulate(&robot, &motion, SAMPLES, 1e-3, &none, 0x5eed);
    let input = log.filter_input(FilterOptions::default());
    let mut g = c.benchmark_group("tracking_cogiro_1000");
    g.sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10))
        .throughput(Throughput::Elements(SAMPLES as u64));
    g.bench_function("filter", |b| b.iter(|| robot.filter(&input).unwrap()));
    g.bench_function("smooth", |b| b.iter(|| robot.smooth(&input).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
