//! Latency of one fusion step and of one warm-started solve, for the paper's
//! planar robot (2 cables, 2 DOF), an 8-cable 6-DOF robot and a 4-cable 6-DOF robot with
//! swivel pulleys and an attitude sensor; lengths, angles, fusion; f64 and f32. Each warm-started solve starts from the previous sample's estimate along a
//! periodic 1 kHz trajectory with sensor noise of the paper's amplitudes (the four-cable
//! robot: of its sensors' σ). `filter_update` is one
//! update of the tracking filter (CoGiRo, fused); `cogiro_8cable_6dof_f64_tracker` one
//! `Tracker::update` in the typical case and in bad ones (mis-set σ, an outlier, garbage).
//!
//! `four_cable_pulley_attitude_*/warm_solve_real_time/fusion` is the four-cable fused warm
//! solve with `SolverOptions::real_time()` (the `Tracker`'s options) instead of the default
//! options.
//!
//! `planar_2cable_f64/warm_solve_hand_specialised/fusion` is not cdpm's solver: it is the
//! planar fused warm solve written out by hand for this one robot (scalar 2-D algebra, no
//! validation, no damping safeguard, no covariance), with the same termination, checked
//! to give the same poses. It measures how fast a warm-started Gauss–Newton solve of this
//! problem can be on the machine. Results: `docs/performance.md`.

use std::hint::black_box;

use cdpm::nalgebra::{RealField, UnitQuaternion, Vector3, convert};
use cdpm::{
    Filter, FilterOptions, FilterStatus, Loss, Measurement, Measurements, Method, Pose, Robot,
    SolverOptions, Tracker, atan2, catalog,
};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

const SAMPLES: usize = 1000;

/// Deterministic noise, so that runs are comparable.
#[path = "../crates/cdpm-core/tests/support/rng.rs"]
mod rng;
use rng::Xorshift as Noise;

/// Uniform noise amplitudes: lengths [m], cable angles and attitude [rad].
#[derive(Clone, Copy)]
struct Amplitudes {
    length: f64,
    angle: f64,
    attitude: f64,
}

/// The amplitudes of the paper's and CoGiRo's benchmarks.
const PAPER_NOISE: Amplitudes = Amplitudes {
    length: 0.005,
    angle: 0.01,
    attitude: 0.01,
};

fn trajectory<T: RealField + Copy, const M: usize, const N: usize>(
    robot: &Robot<T, M, N>,
    pose_at: impl Fn(f64) -> Pose<T>,
    noise_at: Amplitudes,
) -> Vec<Measurements<T, M>> {
    let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
    (0..SAMPLES)
        .map(|k| {
            let t = k as f64 / SAMPLES as f64 * std::f64::consts::TAU;
            let mut z = robot
                .measure(&pose_at(t))
                .expect("trajectory inside the workspace");
            for i in 0..M {
                z.length[i] += convert::<f64, T>(noise_at.length * noise.signed());
                z.theta[i] += convert::<f64, T>(noise_at.angle * noise.signed());
                z.phi[i] += convert::<f64, T>(noise_at.angle * noise.signed());
            }
            if z.mask.attitude {
                for a in z.attitude.iter_mut() {
                    *a += convert::<f64, T>(noise_at.attitude * noise.signed());
                }
            }
            z
        })
        .collect()
}

fn bench_robot<T: RealField + Copy, const M: usize, const N: usize>(
    c: &mut Criterion,
    name: &str,
    robot: Robot<T, M, N>,
    methods: &[Method],
    pose_at: impl Fn(f64) -> Pose<T>,
    noise_at: Amplitudes,
) {
    let zs = trajectory(&robot, &pose_at, noise_at);
    let start = pose_at(0.0);
    let mut group = c.benchmark_group(name);
    for &method in methods {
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
        // The robust fusion (Huber, default threshold), on CoGiRo f64 only.
        let huber = SolverOptions {
            loss: Loss::huber(),
            ..opts
        };
        let robust = (method == Method::Fusion && name == "cogiro_8cable_6dof_f64")
            .then_some(("warm_solve_huber", huber));
        // The real-time preset (the Tracker's options: σ stopping rule, no restarts), on the
        // four-cable fused solve.
        let real_time = (method == Method::Fusion && name.starts_with("four_cable"))
            .then_some(("warm_solve_real_time", SolverOptions::real_time()));
        for (id, opts) in [
            ("warm_solve", opts),
            ("warm_solve_gauss_newton", gauss_newton),
        ]
        .into_iter()
        .chain(robust)
        .chain(real_time)
        {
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

/// One tracking-filter update (prediction, gating, correction) per sample, 1 ms apart,
/// along the trajectory slowed twentyfold (0.5 m/s, 0.2 m/s² on CoGiRo) and run back and
/// forth; the filter was started on the first sample and never restarts (checked first).
fn bench_filter<T: RealField + Copy, const M: usize, const N: usize>(
    c: &mut Criterion,
    name: &str,
    robot: Robot<T, M, N>,
    pose_at: impl Fn(f64) -> Pose<T>,
) {
    let zs = trajectory(&robot, |t| pose_at(t / 20.0), PAPER_NOISE);
    let sample = |k: usize| {
        let j = k % (2 * SAMPLES);
        &zs[if j < SAMPLES { j } else { 2 * SAMPLES - 1 - j }]
    };
    let mut filter =
        Filter::new(robot, FilterOptions::default(), pose_at(0.0)).expect("valid options");
    filter.update(&zs[0], T::zero()).expect("valid sample");
    let mut check = filter;
    for k in 1..2 * SAMPLES {
        let r = check
            .update(sample(k), convert::<f64, T>(k as f64 * 1e-3))
            .expect("valid sample");
        assert_eq!(r.status, FilterStatus::Tracking, "sample {k}");
    }
    let mut k = 0usize;
    let mut group = c.benchmark_group(name);
    group.bench_function(
        BenchmarkId::new("filter_update", Method::Fusion.name()),
        |b| {
            b.iter(|| {
                k += 1;
                let t = convert::<f64, T>(k as f64 * 1e-3);
                black_box(
                    filter
                        .update(black_box(sample(k)), t)
                        .expect("valid sample"),
                )
            })
        },
    );
    group.finish();
}

fn planar_pose<T: RealField + Copy>(t: f64) -> Pose<T> {
    Pose::from_position(Vector3::new(
        convert(0.5 + 0.3 * t.sin()),
        convert(-0.5 + 0.2 * (2.0 * t).cos()),
        T::zero(),
    ))
}

fn planar<T: RealField + Copy>(c: &mut Criterion, name: &str) {
    let robot = catalog::paper_planar::<T>(convert(1.0)).expect("valid robot");
    bench_robot(c, name, robot, &Method::ALL, planar_pose::<T>, PAPER_NOISE);
}

/// The paper's planar robot as the hand-specialised solve needs it: per cable the anchor,
/// the rows of `Q_Aᵀ` that give `v_x` and `v_z` from `(u_x, u_y)`, and the two weights.
struct HandPlanar {
    a: [[f64; 2]; 2],
    q: [[f64; 4]; 2],
    w_length: [f64; 2],
    w_phi: [f64; 2],
}

/// Fused warm solve for 2 cables × (length, φ), eqs. (1), (6), (19)–(20) in scalar 2-D
/// algebra; terminates like `solve_from` (step ≤ √ε(1 + ‖p‖), or the contraction test).
#[inline(never)]
fn hand_planar_solve(r: &HandPlanar, z: &Measurements<f64, 2>, start: [f64; 2]) -> [f64; 2] {
    use std::f64::consts::{PI, TAU};
    let [mut x, mut y] = start;
    let mut last = f64::NAN;
    for _ in 0..50 {
        let (mut h00, mut h01, mut h11, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..2 {
            let (ux, uy) = (x - r.a[i][0], y - r.a[i][1]);
            let rho = (ux * ux + uy * uy).sqrt();
            let al = r.w_length[i] * (z.length[i] - rho);
            let (bx, by) = (ux * r.w_length[i] / rho, uy * r.w_length[i] / rho);
            let q = r.q[i];
            let (vx, vz) = (q[0] * ux + q[1] * uy, q[2] * ux + q[3] * uy);
            let d = z.phi[i] - atan2(vx, vz);
            let d = if d > PI {
                d - TAU
            } else if d <= -PI {
                d + TAU
            } else {
                d
            };
            let ap = r.w_phi[i] * d;
            let f = r.w_phi[i] / (vx * vx + vz * vz);
            let (px, py) = ((q[0] * vz - q[2] * vx) * f, (q[1] * vz - q[3] * vx) * f);
            h00 += bx * bx + px * px;
            h01 += bx * by + px * py;
            h11 += by * by + py * py;
            g0 += bx * al + px * ap;
            g1 += by * al + py * ap;
        }
        let inv = 1.0 / (h00 * h11 - h01 * h01);
        let (dx, dy) = ((h11 * g0 - h01 * g1) * inv, (h00 * g1 - h01 * g0) * inv);
        let step = (dx * dx + dy * dy).sqrt();
        let tol = f64::EPSILON.sqrt() * (1.0 + (x * x + y * y).sqrt());
        let theta = step / last;
        x += dx;
        y += dy;
        if step <= tol || (theta < 0.5 && theta * step <= (1.0 - theta) * tol) {
            break;
        }
        last = step;
    }
    [x, y]
}

fn planar_hand_specialised(c: &mut Criterion) {
    let robot = catalog::paper_planar::<f64>(1.0).expect("valid robot");
    let zs = trajectory(&robot, planar_pose::<f64>, PAPER_NOISE);
    let weight = |i, m| {
        robot
            .weight(i, m)
            .expect("the paper's robot has every sensor")
    };
    let frame = |i: usize| robot.anchor_frames()[i];
    let r = HandPlanar {
        a: [0, 1].map(|i| [robot.anchors()[i].x, robot.anchors()[i].y]),
        // v = Q_Aᵀ u with u_z = 0: v_x from Q_A's first column, v_z from its third.
        q: [0, 1].map(|i| {
            let f = frame(i);
            [f[(0, 0)], f[(1, 0)], f[(0, 2)], f[(1, 2)]]
        }),
        w_length: [0, 1].map(|i| weight(i, Measurement::Length)),
        w_phi: [0, 1].map(|i| weight(i, Measurement::Phi)),
    };
    // Same poses as cdpm's solver along the whole trajectory, or the row means nothing.
    let opts = SolverOptions::default();
    let (mut lib, _) = robot
        .solve(&zs[0], Method::Fusion, &planar_pose(0.0), &opts)
        .expect("solvable");
    let mut hand = [lib.position.x, lib.position.y];
    for z in &zs[1..] {
        lib = robot
            .solve(z, Method::Fusion, &lib, &opts)
            .expect("solvable")
            .0;
        hand = hand_planar_solve(&r, z, hand);
        let gap = (lib.position.x - hand[0]).hypot(lib.position.y - hand[1]);
        assert!(
            gap < 1e-12,
            "hand-specialised solve differs from cdpm's by {gap} m"
        );
    }
    let mut k = 0;
    c.bench_function(
        "planar_2cable_f64/warm_solve_hand_specialised/fusion",
        |b| {
            b.iter(|| {
                k = (k + 1) % SAMPLES;
                hand = hand_planar_solve(&r, black_box(&zs[k]), hand);
                black_box(hand)
            })
        },
    );
}

fn cogiro_pose<T: RealField + Copy>(t: f64) -> Pose<T> {
    Pose {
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
    }
}

fn spatial<T: RealField + Copy>(c: &mut Criterion, name: &str) {
    let robot = catalog::cogiro::<T>().expect("valid robot");
    bench_robot(c, name, robot, &Method::ALL, cogiro_pose, PAPER_NOISE);
    bench_filter(c, name, robot, cogiro_pose);
}

/// The 4-cable suspended robot with 3 cm swivel pulleys, swivel encoders and an AHRS
/// (`catalog::four_cable_pulleys`): lengths only uses the lengths and the attitude.
fn four_cable<T: RealField + Copy>(c: &mut Criterion, name: &str) {
    let robot = catalog::four_cable_pulleys::<T>().expect("valid robot");
    // Angles only (8 angles and the attitude) meets a singular normal matrix along this
    // trajectory; the lengths-and-attitude and fused solves are the ones a user runs.
    // Uniform noise with the standard deviation of the robot's sensors (amplitude √3 σ):
    // 1 mm, 0.1° swivel, 0.5° attitude. The paper's amplitudes are about 3 σ here, and
    // costs that far above the σ make the solver restart most samples.
    let deg = std::f64::consts::PI / 180.0;
    let at_sigma = Amplitudes {
        length: 3f64.sqrt() * 0.001,
        angle: 3f64.sqrt() * 0.1 * deg,
        attitude: 3f64.sqrt() * 0.5 * deg,
    };
    let methods = [Method::Lengths, Method::Fusion];
    bench_robot(c, name, robot, &methods, four_cable_pose, at_sigma);
}

fn four_cable_pose<T: RealField + Copy>(t: f64) -> Pose<T> {
    Pose {
        position: Vector3::new(
            convert(0.5 * t.sin()),
            convert(0.4 * t.cos()),
            convert(0.8 + 0.2 * t.sin()),
        ),
        orientation: UnitQuaternion::from_euler_angles(
            convert(0.03 * t.sin()),
            convert(0.03 * t.cos()),
            convert(0.1 * t.sin()),
        ),
    }
}

/// `Tracker::update` of CoGiRo (f64, fused, the tracker's defaults: the real-time preset
/// and recovery) along the trajectory, in the typical case and in three bad ones: the
/// robot's σ set to half the real noise, one cable 5 cm off on every sample, and garbage
/// (every reading scrambled). Each iteration is one update.
fn tracker_worst_cases(c: &mut Criterion) {
    let robot = catalog::cogiro::<f64>().expect("valid robot");
    let zs = trajectory(&robot, cogiro_pose, PAPER_NOISE);
    // Uniform noise of amplitude a has σ = a/√3; half of that as the robot's σ.
    let half = robot
        .with_sigmas(
            PAPER_NOISE.length / 3f64.sqrt() / 2.0,
            PAPER_NOISE.angle / 3f64.sqrt() / 2.0,
        )
        .expect("valid σ");
    let outlier: Vec<_> = zs
        .iter()
        .map(|z| {
            let mut z = *z;
            z.length[3] += 0.05;
            z
        })
        .collect();
    let mut noise = Noise(7);
    let garbage: Vec<_> = zs
        .iter()
        .map(|z| {
            let mut z = *z;
            for i in 0..8 {
                z.length[i] = 6.0 + 4.0 * noise.signed();
                z.theta[i] = 1.5 * noise.signed();
                z.phi[i] = 1.5 * noise.signed();
            }
            z
        })
        .collect();
    let mut group = c.benchmark_group("cogiro_8cable_6dof_f64_tracker");
    // `sigma_rule`: false for the typical case with the step tolerance alone (the real-time
    // preset without its `sigma_tolerance`), to show what the stopping rule saves.
    for (id, robot, samples, sigma_rule) in [
        ("typical", robot, &zs, true),
        ("typical_step_tolerance_only", robot, &zs, false),
        ("sigma_half_the_noise", half, &zs, true),
        ("one_cable_5cm_off", robot, &outlier, true),
        ("garbage", robot, &garbage, true),
    ] {
        let mut tracker = Tracker::new(robot, Method::Fusion, cogiro_pose(0.0));
        if !sigma_rule {
            tracker.options.sigma_tolerance = None;
        }
        let mut k = 0;
        group.bench_function(BenchmarkId::new("update", id), |b| {
            b.iter(|| {
                k = (k + 1) % SAMPLES;
                black_box(
                    tracker
                        .update(black_box(&samples[k]))
                        .map(|(_, r)| r.iterations),
                )
            })
        });
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    planar::<f64>(c, "planar_2cable_f64");
    planar_hand_specialised(c);
    planar::<f32>(c, "planar_2cable_f32");
    spatial::<f64>(c, "cogiro_8cable_6dof_f64");
    spatial::<f32>(c, "cogiro_8cable_6dof_f32");
    four_cable::<f64>(c, "four_cable_pulley_attitude_f64");
    four_cable::<f32>(c, "four_cable_pulley_attitude_f32");
    tracker_worst_cases(c);
}

criterion_group!(solve, benches);
criterion_main!(solve);
