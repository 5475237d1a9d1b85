//! Error-region speed: one box, and a Fig. 5 map of 10,000 poses.
//! `cargo bench -p cdpm-analysis --bench regions`; results in `docs/performance.md`.
//!
//! - `box_2d/<method>/{auto,lp}`: the paper's planar robot at (0.5, −0.3), ±0.02 m, ±1.8°;
//!   `auto` is the default path of `error_box` (exact polygon), `lp` `error_box_lp`.
//! - `box_3d`, `box_6d`: a 4-cable spatial point robot and CoGiRo (8 cables, 6 DOF), by LP,
//!   the only path for n > 2; `fusion_asymmetric` with bounds [−0.01, 0.03] m,
//!   [−0.02, 0.005] rad, where the mirrored-vertex shortcut cannot apply (2n LPs, not n).
//! - `fig5_map`: `workspace_map` over a 100 × 100 `planar_grid` (lengths, angles and fused
//!   region at each pose, on all cores), default (`auto`) and `BoxMethod::Lp` boxes.
//! - `tensions`: the minimum-norm tension QP of the same spatial point robot (statics).

use std::hint::black_box;

use cdpm_analysis::regions::{
    BoxMethod, ErrorBounds, MapOptions, RowSet, error_box, error_box_lp, planar_grid, robot_rows,
    workspace_map,
};
use cdpm_analysis::statics::{StaticsParams, tensions};
use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{Method, Pose, Robot, catalog};
use criterion::{Criterion, criterion_group, criterion_main};

const METHODS: [(&str, Method); 3] = [
    ("lengths", Method::Lengths),
    ("angles", Method::Angles),
    ("fusion", Method::Fusion),
];

fn rows<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    method: Method,
) -> RowSet {
    robot_rows(robot, pose, method, &ErrorBounds::paper()).expect("a bounded region")
}

fn spatial_point() -> Robot<f64, 4, 3> {
    Robot::spatial_point([
        [0.0, 0.0, 2.0],
        [2.0, 0.0, 2.0],
        [2.0, 2.0, 2.0],
        [0.0, 2.0, 2.0],
    ])
    .unwrap()
}

fn boxes(c: &mut Criterion) {
    let mut g = c.benchmark_group("box_2d");
    let paper = catalog::paper_planar(1.0).unwrap();
    let pose = Pose::from_position(Vector3::new(0.5, -0.3, 0.0));
    for (name, m) in METHODS {
        let rs = rows(&paper, &pose, m);
        g.bench_function(format!("{name}/auto"), |b| {
            b.iter(|| error_box(black_box(&rs.a), &rs.lo, &rs.hi).unwrap())
        });
        g.bench_function(format!("{name}/lp"), |b| {
            b.iter(|| error_box_lp(black_box(&rs.a), &rs.lo, &rs.hi).unwrap())
        });
    }
    g.finish();

    let mut g = c.benchmark_group("box_3d");
    let spatial = spatial_point();
    let pose = Pose::from_position(Vector3::new(0.7, 1.1, 0.5));
    for (name, m) in METHODS {
        let rs = rows(&spatial, &pose, m);
        g.bench_function(format!("{name}/lp"), |b| {
            b.iter(|| error_box_lp(black_box(&rs.a), &rs.lo, &rs.hi).unwrap())
        });
    }
    g.finish();

    let mut g = c.benchmark_group("box_6d");
    let cogiro = catalog::cogiro().unwrap();
    let [x, y, z] = catalog::COGIRO_HOME;
    let pose = Pose {
        position: Vector3::new(x + 0.3, y - 0.2, z + 0.4),
        orientation: UnitQuaternion::from_euler_angles(0.05, -0.03, 0.1),
    };
    for (name, m) in METHODS {
        let rs = rows(&cogiro, &pose, m);
        g.bench_function(format!("{name}/lp"), |b| {
            b.iter(|| error_box_lp(black_box(&rs.a), &rs.lo, &rs.hi).unwrap())
        });
    }
    let asymmetric = ErrorBounds {
        length: [-0.01, 0.03],
        angle: [-0.02, 0.005],
    };
    let rs = robot_rows(&cogiro, &pose, Method::Fusion, &asymmetric).unwrap();
    g.bench_function("fusion_asymmetric/lp", |b| {
        b.iter(|| error_box_lp(black_box(&rs.a), &rs.lo, &rs.hi).unwrap())
    });
    g.finish();
}

fn fig5(c: &mut Criterion) {
    let mut g = c.benchmark_group("fig5_map");
    g.sample_size(10);
    let paper = catalog::paper_planar(1.0).unwrap();
    // The paper's workspace below the anchors, 100 × 100 poses.
    let poses = planar_grid([0.01, 0.99], [-1.0, -0.01], 100, 100);
    let bounds = ErrorBounds::paper();
    for (name, box_method) in [("auto", BoxMethod::Auto), ("lp", BoxMethod::Lp)] {
        let opts = MapOptions { box_method };
        g.bench_function(format!("10000_poses/{name}"), |b| {
            b.iter(|| workspace_map(&paper, black_box(&poses), &bounds, &opts).unwrap())
        });
    }
    g.finish();
}

fn statics(c: &mut Criterion) {
    let mut g = c.benchmark_group("tensions");
    let robot = spatial_point();
    let pose = Pose::from_position(Vector3::new(0.7, 1.1, 0.5));
    let params = StaticsParams::new(1.0, 0.0, 100.0);
    g.bench_function("spatial_point_4_cables", |b| {
        b.iter(|| tensions(&robot, black_box(&pose), &params).unwrap())
    });
    g.finish();
}

criterion_group!(benches, boxes, fig5, statics);
criterion_main!(benches);
