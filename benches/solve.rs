//! Latency of one fusion step and of one warm-started solve (issue 2), for the paper's
//! planar robot (2 cables, 2 DOF) and an 8-cable 6-DOF robot; lengths, angles, fusion;
//! f64 and f32. Each warm-started solve starts from the previous sample's estimate along a
//! periodic 1 kHz trajectory with sensor noise at the paper's σ.

use std::hint::black_box;

use cdpm::nalgebra::{RealField, UnitQuaternion, Vector3, convert};
use cdpm::{Measurements, Method, Pose, Robot, SolverOptions, catalog};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

const SAMPLES: usize = 1000;

/// Deterministic noise in [−1, 1] (xorshift), so runs are comparable.
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn trajectory<T: RealField + Copy, const M: usize, const N: usize>(
    robot: &Robot<T, M, N>,
    pose_at: impl Fn(f64) -> Pose<T>,
) -> Vec<Measurements<T, M>> {
    let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
    (0..SAMPLES)
        .map(|k| {
            let t = k as f64 / SAMPLES as f64 * std::f64::consts::TAU;
            let mut z = robot
                .measure(&pose_at(t))
                .expect("trajectory inside the workspace");
            for i in 0..M {
                z.length[i] += convert::<f64, T>(0.005 * noise.next());
                z.theta[i] += convert::<f64, T>(0.01 * noise.next());
                z.phi[i] += convert::<f64, T>(0.01 * noise.next());
            }
            z
        })
        .collect()
}

fn bench_robot<T: RealField + Copy, const M: usize, const N: usize>(
    c: &mut Criterion,
    name: &str,
    robot: Robot<T, M, N>,
    pose_at: impl Fn(f64) -> Pose<T>,
) {
    let zs = trajectory(&robot, &pose_at);
    let start = pose_at(0.0);
    let mut group = c.benchmark_group(name);
    for method in Method::ALL {
        let opts = SolverOptions::default();
        // Warm-up pass: converge once so that the step benchmark starts at the solution.
        let (solution, _) = robot
            .solve(&zs[0], method, &start, &opts)
            .expect("solvable");
        let one = SolverOptions {
            max_iterations: 1,
            ..opts
        };
        group.bench_function(BenchmarkId::new("step", method.name()), |b| {
            b.iter(|| robot.solve(black_box(&zs[1]), method, black_box(&solution), &one))
        });
        // The default solver, and plain Gauss–Newton (`newton: false`) for comparison.
        let gauss_newton = SolverOptions {
            newton: false,
            ..opts
        };
        for (id, opts) in [
            ("warm_solve", opts),
            ("warm_solve_gauss_newton", gauss_newton),
        ] {
            let mut k = 0;
            let mut prev = solution;
            group.bench_function(BenchmarkId::new(id, method.name()), |b| {
                b.iter(|| {
                    k = (k + 1) % SAMPLES;
                    let (pose, report) = robot
                        .solve(black_box(&zs[k]), method, &prev, &opts)
                        .expect("solvable");
                    prev = pose;
                    black_box(report.iterations)
                })
            });
        }
    }
    group.finish();
}

fn planar<T: RealField + Copy>(c: &mut Criterion, name: &str) {
    let robot = catalog::paper_planar::<T>(convert(1.0)).expect("valid robot");
    bench_robot(c, name, robot, |t| {
        Pose::from_position(Vector3::new(
            convert(0.5 + 0.3 * t.sin()),
            convert(-0.5 + 0.2 * (2.0 * t).cos()),
            T::zero(),
        ))
    });
}

fn spatial<T: RealField + Copy>(c: &mut Criterion, name: &str) {
    let robot = catalog::cogiro::<T>().expect("valid robot");
    bench_robot(c, name, robot, |t| Pose {
        position: Vector3::new(
            convert(1.5 * t.sin()),
            convert(1.0 * t.cos()),
            convert(1.5 + 0.3 * t.sin()),
        ),
        orientation: UnitQuaternion::from_euler_angles(
            convert(0.1 * t.sin()),
            convert(0.1 * t.cos()),
            convert(0.2 * t.sin()),
        ),
    });
}

fn benches(c: &mut Criterion) {
    planar::<f64>(c, "planar_2cable_f64");
    planar::<f32>(c, "planar_2cable_f32");
    spatial::<f64>(c, "cogiro_8cable_6dof_f64");
    spatial::<f32>(c, "cogiro_8cable_6dof_f32");
}

criterion_group!(solve, benches);
criterion_main!(solve);
