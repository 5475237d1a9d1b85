//! The Newton safeguard of `Robot::solve_from` (`SolverOptions::newton`): on SEGESTA-like
//! geometries — a small platform (attachments a few centimetres from its centre) in a
//! frame of about one metre, where the angles fix the orientation weakly — Newton steps
//! must never make a solve slower than plain Gauss–Newton. Noise-free and noisy poses,
//! fused and angles-only, warm starts near and far, starts from the previous pose, and
//! solves from nothing; every solve that Gauss–Newton converges must converge, and take
//! at most `SLACK` iterations more than the same solve with `newton: false`.

use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{Measurements, Method, Pose, Robot, SolverOptions};

/// Extra iterations allowed per solve. A Newton step that fails the safeguard (it
/// contracts no better than the Gauss–Newton steps before it, or raises the cost) has
/// been paid for before it can be judged: one iteration, after which the run is plain
/// Gauss–Newton — but from a pose the Gauss–Newton run did not visit, so the counts can
/// differ by one more either way.
const SLACK: usize = 2;

#[path = "support/rng.rs"]
mod rng;
use rng::SplitMix as Uniform;

/// Ten anchors on a regular decagon of radius 0.5 m, alternately 0.5 m above and below
/// the centre (`suspended`: all 1 m above it); attachments on a decagon of radius `r`,
/// turned by 18°, alternately 1 cm above and below the platform's centre.
fn decagon(r: f64, suspended: bool) -> Robot<f64, 10, 6> {
    let mut a = [[0.0; 3]; 10];
    let mut b = [[0.0; 3]; 10];
    for k in 0..10 {
        let t = k as f64 * std::f64::consts::PI / 5.0;
        let up = if k % 2 == 0 { 1.0 } else { -1.0 };
        let z = if suspended { 1.0 } else { 0.5 * up };
        a[k] = [0.5 * t.cos(), 0.5 * t.sin(), z];
        let s = t + std::f64::consts::PI / 10.0;
        b[k] = [r * s.cos(), r * s.sin(), 0.01 * up];
    }
    Robot::spatial_rigid(a, b).unwrap()
}

/// The SEGESTA frame and platform of the `segesta()` sample robot of the cdpyr Python
/// package (8 cables, anchors on a 0.83 × 0.63 × 1 m box, attachments within 12.4 cm of
/// the centre, cables paired on four attachment points), without its pulleys (pulley
/// cables take no Newton steps).
fn segesta() -> Robot<f64, 8, 6> {
    let (x, y, z) = (0.415, 0.315, 0.5);
    let a = [
        [-x, -y, -z],
        [-x, -y, z],
        [x, -y, z],
        [x, -y, -z],
        [x, y, -z],
        [-x, y, z],
        [-x, y, -z],
        [x, y, z],
    ];
    let (p, q) = ([-0.0525, -0.076, 0.01], [0.0525, -0.076, 0.01]);
    let c = [0.0, 0.124, -0.01];
    Robot::spatial_rigid(a, [p, p, q, q, c, c, c, c]).unwrap()
}

#[derive(Default, Debug)]
struct Count {
    solves: usize,
    newton: usize,
    gauss_newton: usize,
    gauss_newton_unconverged: usize,
    both_unconverged: usize,
}

/// Noise uniform with the robot's default σ (1 mm, 0.1°-level angles) times `noise`.
fn noisy<const M: usize>(
    robot: &Robot<f64, M, 6>,
    truth: &Pose<f64>,
    noise: f64,
    rng: &mut Uniform,
) -> Measurements<f64, M> {
    let mut z = robot.measure(truth).unwrap();
    let s = 3f64.sqrt() * noise;
    let sl = s / robot.weight(0, cdpm_core::Measurement::Length).unwrap();
    let sa = s / robot.weight(0, cdpm_core::Measurement::Theta).unwrap();
    for i in 0..M {
        z.length[i] += sl * rng.range(-1.0, 1.0);
        z.theta[i] += sa * rng.range(-1.0, 1.0);
        z.phi[i] += sa * rng.range(-1.0, 1.0);
    }
    z
}

fn check<const M: usize>(name: &str, robot: &Robot<f64, M, 6>, seed: u64) -> Count {
    // Single solves: a far turn makes `Robot::solve` refine more starts (its restart rule),
    // whose iterations it adds up; what is compared here is the Newton switch of each run.
    let newton = SolverOptions {
        restart_cost: None,
        ..SolverOptions::default()
    };
    let gauss_newton = SolverOptions {
        newton: false,
        ..newton
    };
    let mut rng = Uniform(seed);
    let mut count = Count::default();
    let mut previous = Pose::from_position(Vector3::zeros());
    for k in 0..240 {
        let truth = Pose {
            position: Vector3::new(0.15, 0.15, 0.2).component_mul(&Vector3::from(rng.triple(1.0))),
            orientation: UnitQuaternion::from_scaled_axis(Vector3::from(rng.triple(0.3))),
        };
        let noise = [0.0, 1.0][k % 2];
        let z = noisy(robot, &truth, noise, &mut rng);
        let scale = [0.1, 1.0][k / 2 % 2];
        let offset = Pose {
            position: truth.position + Vector3::from(rng.triple(0.1 * scale)),
            orientation: UnitQuaternion::from_scaled_axis(Vector3::from(rng.triple(0.7 * scale)))
                * truth.orientation,
        };
        for method in [Method::Angles, Method::Fusion] {
            for start in [Some(offset), Some(previous), None] {
                let run = |o: &SolverOptions<f64>| match start {
                    Some(s) => robot.solve(&z, method, &s, o).unwrap().1,
                    None => robot.solve_cold(&z, method, o).unwrap().report,
                };
                let (n, g) = (run(&newton), run(&gauss_newton));
                let case = format!("{name} pose {k} noise {noise} {method:?} start {start:?}");
                // Plain Gauss–Newton is the yardstick; where the angles fix the
                // orientation weakly it may itself run out of iterations, and a few such
                // solves need more than 50 iterations either way (counted).
                assert!(
                    n.converged() || !g.converged(),
                    "{case}: {n:?}, Gauss–Newton {g:?}"
                );
                count.gauss_newton_unconverged += usize::from(!g.converged());
                count.both_unconverged += usize::from(!n.converged());
                assert!(
                    n.iterations <= g.iterations + SLACK,
                    "{case}: Newton {} iterations, Gauss–Newton {}",
                    n.iterations,
                    g.iterations
                );
                count.solves += 1;
                count.newton += n.iterations;
                count.gauss_newton += g.iterations;
            }
        }
        previous = truth;
    }
    eprintln!("{name}: {count:?}");
    // Over the whole set Newton steps save iterations, and the solves that need more than
    // 50 iterations either way are rare (at most 2 %: 20 of 1440 on the suspended frame).
    assert!(count.newton <= count.gauss_newton, "{name}: {count:?}");
    assert!(
        count.both_unconverged * 50 <= count.solves,
        "{name}: {count:?}"
    );
    count
}

#[test]
fn newton_never_slower_than_gauss_newton_on_a_decagon_frame() {
    check("decagon", &decagon(0.06, false), 1);
    check("decagon, 3 cm platform", &decagon(0.03, false), 2);
    check("suspended decagon", &decagon(0.05, true), 3);
}

#[test]
fn newton_never_slower_than_gauss_newton_on_segesta() {
    check("SEGESTA", &segesta(), 4);
}
