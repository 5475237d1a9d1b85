//! The normal equations of swivel-pulley robots (`src/normal_pulley.rs`, which folds each
//! cable into the model's coordinates on its own) against an independent assembly from the
//! public row visitor `for_each_row`: `H = AᵀW²A`, `g = AᵀW²r` and the cost at random
//! poses, for pulleys on every cable and for point anchors among them, with random masks.

mod common;

use cdpm_core::{Method, Pose, PoseModel, Robot};
use common::{reference, robot_and_pose, without};
use proptest::prelude::*;

/// Radii of 1–10 cm, or 0 (a point anchor) where `point` says so.
fn radii<const M: usize>() -> impl Strategy<Value = [(f64, bool); M]> {
    prop::array::uniform::<_, M>((0.01..0.1f64, prop::bool::weighted(0.25)))
}

fn check<const M: usize, const N: usize>(
    robot: Robot<f64, M, N>,
    pose: &Pose<f64>,
    radii: [(f64, bool); M],
    missing: [bool; 9],
    method: Method,
) -> Result<(), TestCaseError> {
    let robot = robot
        .with_pulleys(radii.map(|(r, point)| if point { 0.0 } else { r }))
        .unwrap();
    let Ok(mut z) = robot.measure(pose) else {
        // A pulley undefined at this pose: nothing to assemble.
        return Ok(());
    };
    prop_assume!((0..M).all(|i| {
        let g = robot.cable(i, pose).unwrap();
        let v = g.v;
        g.rho > 0.05 && v.y * v.y + v.z * v.z > 0.01 && v.x * v.x + v.z * v.z > 0.01
    }));
    // Residuals that are not zero, so that the gradient and the cost mean something.
    for i in 0..M {
        z.length[i] += 0.003 * (i as f64 - 1.0);
        z.theta[i] -= 0.004 * (i as f64 - 0.5);
        z.phi[i] += 0.005 * (i as f64 - 1.5);
    }
    let z = without(z, &missing);
    let Ok(ne) = robot.normal_equations(&z, method, pose) else {
        // Too few measurements for this method and mask: checked elsewhere.
        return Ok(());
    };
    let (h, g, cost) = reference(&robot, &z, method, pose);
    let scale = 1.0 + h.norm();
    prop_assert!(
        (ne.information - h).norm() <= 1e-12 * scale,
        "H {} vs reference {}",
        ne.information,
        h
    );
    prop_assert!(
        (ne.information - ne.information.transpose()).norm() == 0.0,
        "H not symmetric"
    );
    prop_assert!(
        (ne.gradient - g).norm() <= 1e-12 * (1.0 + g.norm()),
        "g {} vs reference {}",
        ne.gradient,
        g
    );
    prop_assert!((ne.cost - cost).abs() <= 1e-12 * (1.0 + cost));
    Ok(())
}

fn method() -> impl Strategy<Value = Method> {
    prop::sample::select(Method::ALL.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn spatial_rigid_pulley_normal_equations(
        (robot, pose) in robot_and_pose::<8, 6>(PoseModel::SpatialRigid),
        r in radii::<8>(), miss in any::<[bool; 9]>(), m in method(),
    ) {
        check(robot, &pose, r, miss, m)?;
    }

    #[test]
    fn spatial_rigid_four_cable_pulley_normal_equations(
        (robot, pose) in robot_and_pose::<4, 6>(PoseModel::SpatialRigid),
        r in radii::<4>(), miss in any::<[bool; 9]>(), m in method(),
    ) {
        check(robot, &pose, r, miss, m)?;
    }

    #[test]
    fn planar_rigid_pulley_normal_equations(
        (robot, pose) in robot_and_pose::<4, 3>(PoseModel::PlanarRigid),
        r in radii::<4>(), miss in any::<[bool; 9]>(), m in method(),
    ) {
        check(robot, &pose, r, miss, m)?;
    }

    #[test]
    fn spatial_point_pulley_normal_equations(
        (robot, pose) in robot_and_pose::<4, 3>(PoseModel::SpatialPoint),
        r in radii::<4>(), miss in any::<[bool; 9]>(), m in method(),
    ) {
        check(robot, &pose, r, miss, m)?;
    }
}
