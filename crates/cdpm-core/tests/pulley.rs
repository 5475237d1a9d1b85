//! Swivel-pulley cables (conventions: Swivel pulleys): the analytic Jacobians against
//! finite differences for every pose model, the lengths and angles against an independent
//! 3-D construction (the closed form `ρ = r(π − ψ) + |B − E|` of the swivel-pulley
//! literature, Pott 2018), `r = 0` against the point-anchor model, and fused solves.

#![allow(clippy::needless_range_loop)]

#[macro_use]
mod common;

use cdpm_core::nalgebra::Vector3;
use cdpm_core::{CoreError, Degeneracy, Method, Pose, PoseModel, PulleyWrap, Robot, SolverOptions};
use common::{check_fd, robot_and_pose, well_conditioned};
use proptest::prelude::*;

/// A random robot of `model` with a random pulley of radius 1–10 cm on every cable, and a
/// random pose.
fn pulley_robot_and_pose<const M: usize, const N: usize>(
    model: PoseModel,
) -> impl Strategy<Value = (Robot<f64, M, N>, Pose<f64>)> {
    (
        robot_and_pose::<M, N>(model),
        prop::array::uniform::<_, M>(0.01..0.1f64),
    )
        .prop_map(|((robot, pose), radii)| (robot.with_pulleys(radii).unwrap(), pose))
}

/// Every cable far from where its pulley or its angles are undefined, so that finite
/// differences are meaningful.
fn pulley_well_conditioned<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
) -> bool {
    (0..M).all(|i| {
        let g = robot.cable(i, pose).unwrap();
        let Some(w) = g.pulley else { return false };
        let (_, den) = w.phi();
        w.w > 0.1 && w.free > 0.1 && den > 0.05
    })
}

/// Length, θ and φ of cable `i` built in 3-D in F, without the anchor-frame plane
/// coordinates of the implementation: the centre `C = A + r û` (û the unit part of
/// `B − A` perpendicular to `x_A`), the wrap angle `β = π − ψ` with
/// `ψ = acos(û·(B − C)/|B − C|) + acos(r/|B − C|)`, the tangent point
/// `E = C − r cos β û + r sin β x_A`. Valid while the attachment is ahead of the anchor
/// (`(B − A)·x_A > 0`, a wrap below π).
fn independent<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    i: usize,
) -> (f64, f64, f64, f64) {
    let q = robot.anchor_frames()[i];
    let (xa, ya, za) = (
        q.column(0).into_owned(),
        q.column(1).into_owned(),
        q.column(2).into_owned(),
    );
    let a = robot.anchors()[i];
    let b = pose.position + pose.orientation * robot.attachments()[i];
    let r = robot.pulley_radii()[i];
    let ab = b - a;
    let perp = ab - xa * xa.dot(&ab);
    let u = perp.normalize();
    let c = a + u * r;
    let d = b - c;
    let psi = (u.dot(&d) / d.norm()).acos() + (r / d.norm()).acos();
    let beta = std::f64::consts::PI - psi;
    let e = c - u * (r * beta.cos()) + xa * (r * beta.sin());
    let straight = b - e;
    let rho = r * beta + straight.norm();
    let t = straight.normalize();
    let theta = u.dot(&ya).atan2(u.dot(&za));
    let phi = t.dot(&xa).atan2(t.dot(&za));
    // The tangent point is on the circle and the straight part is tangent there.
    let tangent = straight.dot(&(e - c)) / (straight.norm() * r);
    (rho, theta, phi, tangent)
}

fn check_independent<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
) -> Result<(), TestCaseError> {
    let z = robot.measure(pose).unwrap();
    let angles = robot.angles(pose).unwrap();
    for i in 0..M {
        let (rho, theta, phi, tangent) = independent(robot, pose, i);
        prop_assert!(tangent.abs() < 1e-9, "not tangent: {tangent}");
        prop_assert!(
            (z.length[i] - rho).abs() < 1e-12 * (1.0 + rho),
            "ρ {} vs {rho}",
            z.length[i]
        );
        if !robot.model().is_planar() {
            prop_assert!(
                (angles[i][0] - theta).abs() < 1e-10,
                "θ {} vs {theta}",
                angles[i][0]
            );
        }
        prop_assert!(
            (angles[i][1] - phi).abs() < 1e-10,
            "φ {} vs {phi}",
            angles[i][1]
        );
    }
    Ok(())
}

fn ahead<const M: usize, const N: usize>(robot: &Robot<f64, M, N>, pose: &Pose<f64>) -> bool {
    (0..M).all(|i| robot.cable(i, pose).unwrap().v.x > 0.05)
}

each_pose_model!(pulley_robot_and_pose, pulley_well_conditioned, check_fd => [
    planar_point_pulley_jacobian,
    planar_rigid_pulley_jacobian,
    spatial_point_pulley_jacobian,
    spatial_rigid_pulley_jacobian
]);

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn spatial_rigid_pulley_matches_independent_formulation(
        (robot, pose) in pulley_robot_and_pose::<4, 6>(PoseModel::SpatialRigid)
    ) {
        prop_assume!(pulley_well_conditioned(&robot, &pose) && ahead(&robot, &pose));
        check_independent(&robot, &pose)?;
    }

    #[test]
    fn planar_rigid_pulley_matches_independent_formulation(
        (robot, pose) in pulley_robot_and_pose::<4, 3>(PoseModel::PlanarRigid)
    ) {
        prop_assume!(pulley_well_conditioned(&robot, &pose) && ahead(&robot, &pose));
        check_independent(&robot, &pose)?;
    }

    /// Radius 0 on every cable is the point-anchor robot, bit for bit, solves included.
    #[test]
    fn zero_radius_is_the_point_anchor_model(
        (robot, pose) in robot_and_pose::<8, 6>(PoseModel::SpatialRigid)
    ) {
        prop_assume!(well_conditioned(&robot, &pose));
        let zero = robot.with_pulleys([0.0; 8]).unwrap();
        prop_assert!(!zero.has_pulleys());
        let z = robot.measure(&pose).unwrap();
        prop_assert_eq!(zero.measure(&pose).unwrap(), z);
        prop_assert_eq!(zero.jacobian(&pose).unwrap(), robot.jacobian(&pose).unwrap());
        let start = pose.retract(&Vector3::new(0.01, -0.02, 0.01), &Vector3::new(0.02, 0.0, -0.01));
        let opts = SolverOptions::default();
        let a = robot.solve(&z, Method::Fusion, &start, &opts);
        let b = zero.solve(&z, Method::Fusion, &start, &opts);
        prop_assert_eq!(a, b);
    }

    /// A tiny pulley converges to the point anchor: the wrap's formulas have the right
    /// limit (the small-radius form differs from eq. 1 and 6 by O(r)).
    #[test]
    fn small_radius_tends_to_the_point_anchor(
        (robot, pose) in robot_and_pose::<8, 6>(PoseModel::SpatialRigid)
    ) {
        prop_assume!(well_conditioned(&robot, &pose));
        let tiny = robot.with_pulleys([1e-9; 8]).unwrap();
        prop_assume!(pulley_well_conditioned(&tiny, &pose));
        let (z0, z1) = (robot.measure(&pose).unwrap(), tiny.measure(&pose).unwrap());
        let (j0, j1) = (robot.jacobian(&pose).unwrap(), tiny.jacobian(&pose).unwrap());
        for i in 0..8 {
            prop_assert!((z0.length[i] - z1.length[i]).abs() < 1e-8);
            prop_assert!((z0.theta[i] - z1.theta[i]).abs() < 1e-12);
            prop_assert!((z0.phi[i] - z1.phi[i]).abs() < 1e-7);
            prop_assert!((j0.length.row(i) - j1.length.row(i)).norm() < 1e-6);
            prop_assert!((j0.angle[i] - j1.angle[i]).norm() < 1e-6 * (1.0 + j0.angle[i].norm()));
        }
    }

    /// From noise-free measurements of a random pulley robot, the fused solve returns the
    /// pose that made them.
    #[test]
    fn fused_solve_recovers_the_pose(
        (robot, pose) in pulley_robot_and_pose::<8, 6>(PoseModel::SpatialRigid),
        dp in common::vec3(),
        dw in common::vec3(),
    ) {
        prop_assume!(pulley_well_conditioned(&robot, &pose));
        let z = robot.measure(&pose).unwrap();
        let start = pose.retract(&(dp * 0.01), &(dw * 0.01));
        let (got, report) = robot
            .solve(&z, Method::Fusion, &start, &SolverOptions::default())
            .unwrap();
        prop_assert!(report.converged(), "{report:?}");
        prop_assert!((got.position - pose.position).norm() < 1e-8, "{report:?}");
        prop_assert!(got.orientation.angle_to(&pose.orientation) < 1e-8);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The wrap from one `atan2` of the product `(x + i h)(L + i r)` agrees with the plain
    /// formula, `atan2(h, x) + atan2(r, L)` (plus 2π past the pulley's bottom) and its
    /// `sin_cos`, ahead of and behind the anchor, on both sides of the pulley's bottom.
    #[test]
    fn wrap_matches_the_sum_of_the_two_angles(
        x in -2.0..2.0f64, y in -2.0..2.0f64, z in -2.0..2.0f64, r in 0.005..0.2f64,
    ) {
        let v = Vector3::new(x, y, z);
        let w = (y * y + z * z).sqrt();
        let h = w - r;
        prop_assume!(x * x + h * h - r * r > 1e-6 && w > 1e-6);
        let got = PulleyWrap::new(&v, r, 1e-30).unwrap();
        let toward = h.atan2(x);
        let toward = if toward < -std::f64::consts::FRAC_PI_2 {
            toward + std::f64::consts::TAU
        } else {
            toward
        };
        let wrap = toward + r.atan2((x * x + h * h - r * r).sqrt());
        let (sin, cos) = wrap.sin_cos();
        prop_assert!((got.wrap - wrap).abs() < 1e-12, "{} {wrap}", got.wrap);
        prop_assert!((got.sin - sin).abs() < 1e-12 && (got.cos - cos).abs() < 1e-12);
    }
}

#[test]
fn wrap_of_a_cable_straight_along_the_axis_is_zero() {
    // Attachment far ahead, just off the swivel axis: the cable barely touches the pulley.
    let w = PulleyWrap::<f64>::new(&Vector3::new(2.0, 0.0, 1e-9), 0.03, 1e-30).unwrap();
    assert!(w.wrap.abs() < 1e-8, "{}", w.wrap);
    assert!((w.length(0.03) - 2.0).abs() < 1e-9);
    // Straight below the pulley's far side: a quarter turn plus the drop below the centre.
    let w = PulleyWrap::new(&Vector3::new(0.03, 0.0, 1.0), 0.03, 1e-30).unwrap();
    assert!((w.wrap - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!((w.length(0.03) - (0.03 * std::f64::consts::FRAC_PI_2 + 0.97)).abs() < 1e-12);
    // Behind the anchor: more than half a turn, continuous across the pulley's bottom.
    let a = PulleyWrap::new(&Vector3::new(-0.5, 0.0, 0.03 + 1e-9), 0.03, 1e-30).unwrap();
    let b = PulleyWrap::new(&Vector3::new(-0.5, 0.0, 0.03 - 1e-9), 0.03, 1e-30).unwrap();
    assert!(a.wrap > std::f64::consts::PI && (a.wrap - b.wrap).abs() < 1e-6);
}

#[test]
fn undefined_pulleys_and_bad_radii_are_errors() {
    let robot =
        Robot::<f64, 3, 3>::spatial_point([[0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0]])
            .unwrap();
    for r in [-0.01, f64::NAN, f64::INFINITY] {
        assert_eq!(
            robot.with_pulleys([0.03, r, 0.03]).unwrap_err(),
            CoreError::DegenerateGeometry {
                cable: 1,
                kind: Degeneracy::InvalidPulleyRadius
            }
        );
    }
    let robot = robot.with_pulleys([0.03; 3]).unwrap();
    // The point 1 cm below anchor 0 lies inside its pulley.
    let inside = Pose::from_position(Vector3::new(0.0, 0.0, 1.99));
    let err = CoreError::DegenerateGeometry {
        cable: 0,
        kind: Degeneracy::PulleyUndefined,
    };
    assert_eq!(robot.measure(&inside).unwrap_err(), err);
    assert_eq!(robot.jacobian(&inside).unwrap_err(), err);
    assert!(robot.lengths(&inside)[0].is_nan());
    let good = Pose::from_position(Vector3::new(0.3, 0.3, 1.0));
    let z = robot.measure(&good).unwrap();
    let (pose, report) = robot
        .solve(&z, Method::Fusion, &inside, &SolverOptions::default())
        .map_or((inside, None), |(p, r)| (p, Some(r)));
    // Starting inside a pulley is either refused or leaves it; it never reports a
    // converged pose that is not the truth.
    if let Some(r) = report.filter(|r| r.converged()) {
        assert!((pose.position - good.position).norm() < 1e-8, "{r:?}");
    }
}
