//! `Robot::solve_cold`, a solve with no prior pose, on CoGiRo's statically feasible poses
//! (the protocol of `examples/cogiro_convergence.rs`, without its initial guess), on the
//! paper's planar robot and on the four-cable robot with an attitude sensor.

mod support;

use cdpm::nalgebra::{UnitQuaternion, Vector3};
use cdpm::{Method, Pose, SolverOptions, catalog};

#[test]
fn cogiro_from_nothing() {
    let robot = catalog::cogiro::<f64>().unwrap();
    for (method, required) in [
        (Method::Lengths, 0.995),
        (Method::Angles, 0.999),
        (Method::Fusion, 0.999),
    ] {
        let t = support::convergence::run_with(&robot, 300, 11, method, true);
        eprintln!("{method:?}: {t:?}");
        assert_eq!(t.feasible, 300);
        let rate = t.success as f64 / t.feasible as f64;
        assert!(rate >= required, "{method:?}: {t:?}");
    }
}

/// The paper's robot: two lengths fix the platform up to its mirror image across the
/// anchors' line, which the cold solve reports as two minima; one angle tells them apart.
#[test]
fn planar_lengths_are_ambiguous_and_the_angles_choose() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let opts = SolverOptions::default();
    for (x, y) in [(0.3, -0.8), (0.5, -0.2), (-0.4, -1.5), (1.6, -0.5)] {
        let truth = Pose::from_position(Vector3::new(x, y, 0.0));
        let z = robot.measure(&truth).unwrap();
        let lengths = robot.solve_cold(&z, Method::Lengths, &opts).unwrap();
        assert_eq!(lengths.minima, 2, "({x}, {y}): {lengths:?}");
        // Of the two, the platform hanging below the anchors.
        assert!(
            (lengths.pose.position - truth.position).norm() < 1e-9,
            "{lengths:?}"
        );
        for method in [Method::Angles, Method::Fusion] {
            let c = robot.solve_cold(&z, method, &opts).unwrap();
            assert_eq!(c.minima, 1, "{method:?} ({x}, {y}): {c:?}");
            assert!((c.pose.position - truth.position).norm() < 1e-9, "{c:?}");
            assert!(c.report.converged() && c.starts <= cdpm::cold_start::MAX_STARTS);
        }
    }
}

/// Four cables for six degrees of freedom: the lengths with the attitude sensor fix the
/// pose up to its mirror image above the anchors (two minima, the lower one returned); the
/// swivel angles tell them apart.
#[test]
fn four_cables_with_attitude_from_nothing() {
    let robot = catalog::four_cable_pulleys::<f64>().unwrap();
    let opts = SolverOptions::default();
    for k in 0..20 {
        let t = k as f64 * 0.31;
        let truth = Pose {
            position: Vector3::new(0.5 * t.sin(), 0.4 * t.cos(), 0.6 + 0.3 * (2.0 * t).sin()),
            orientation: UnitQuaternion::from_euler_angles(
                0.1 * t.cos(),
                0.1 * t.sin(),
                0.8 * (t - 3.0),
            ),
        };
        let z = robot.measure(&truth).unwrap();
        for method in [Method::Lengths, Method::Fusion] {
            let c = robot.solve_cold(&z, method, &opts).unwrap();
            assert!(c.report.converged(), "{method:?} {k}: {c:?}");
            assert!(
                (c.pose.position - truth.position).norm() < 1e-6,
                "{method:?} {k}: {c:?}"
            );
            assert!(
                c.pose.orientation.angle_to(&truth.orientation) < 1e-6,
                "{c:?}"
            );
            let minima = if method == Method::Lengths { 2 } else { 1 };
            assert_eq!(c.minima, minima, "{method:?} {k}: {c:?}");
        }
    }
}

/// Noise at the robot's σ: the cold solve lands where the warm solve from the truth does.
#[test]
fn cogiro_noisy_cold_equals_warm_from_the_truth() {
    let robot = catalog::cogiro::<f64>().unwrap();
    let opts = SolverOptions::default();
    let mut rng = support::convergence::Uniform::new(5);
    for k in 0..40 {
        let truth = Pose {
            position: Vector3::new(
                rng.range(-4.0, 4.0),
                rng.range(-3.0, 3.0),
                rng.range(0.5, 3.0),
            ),
            orientation: UnitQuaternion::from_euler_angles(
                rng.range(-0.3, 0.3),
                rng.range(-0.3, 0.3),
                rng.range(-0.3, 0.3),
            ),
        };
        let mut z = robot.measure(&truth).unwrap();
        // Uniform noise of the robot's σ (amplitude √3 σ).
        let sl = robot.weight(0, cdpm::Measurement::Length).unwrap().recip() * 3f64.sqrt();
        let sa = robot.weight(0, cdpm::Measurement::Theta).unwrap().recip() * 3f64.sqrt();
        for i in 0..8 {
            z.length[i] += sl * rng.range(-1.0, 1.0);
            z.theta[i] += sa * rng.range(-1.0, 1.0);
            z.phi[i] += sa * rng.range(-1.0, 1.0);
        }
        for method in Method::ALL {
            let warm = robot.solve(&z, method, &truth, &opts).unwrap();
            let cold = robot.solve_cold(&z, method, &opts).unwrap();
            let d = (cold.pose.position - warm.0.position).norm();
            assert!(
                cold.report.converged() && d < 1e-6,
                "{method:?} {k}: {d} {cold:?}"
            );
        }
    }
}
