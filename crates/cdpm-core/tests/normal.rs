//! The solver's hand-optimised normal equations (`src/normal.rs`) against an independent
//! assembly from the public row visitor `for_each_row` and `measure`: one Gauss–Newton
//! step from `x0` must be `δ = (AᵀW²A)⁻¹ AᵀW²r` at `x0`, for every pose model, random
//! geometries, anchor frames and masks.

mod common;

use cdpm_core::nalgebra::{SVector, Vector3};
use cdpm_core::{Method, Pose, PoseModel, Robot, SolverOptions};
use common::{reference, robot_and_pose, well_conditioned, without};
use proptest::prelude::*;

/// The twist coordinates of the step from `a` to `b` (what `retract` applied).
fn step<const N: usize>(model: PoseModel, a: &Pose<f64>, b: &Pose<f64>) -> SVector<f64, N> {
    let dp = b.position - a.position;
    let dw = (b.orientation * a.orientation.inverse()).scaled_axis();
    let t = [dp.x, dp.y, dp.z, dw.x, dw.y, dw.z];
    let idx = model.twist_indices();
    SVector::<f64, N>::from_fn(|k, _| t[idx[k]])
}

fn check<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    truth: &Pose<f64>,
    offset: [f64; 6],
    missing: [bool; 9],
    method: Method,
) -> Result<(), TestCaseError> {
    let model = robot.model();
    let mut z = robot.measure(truth).unwrap();
    // Noise, so that the residuals (and the angle residual wrapping) are not zero.
    for i in 0..M {
        z.length[i] += 0.003 * (i as f64 - 1.0);
        z.theta[i] -= 0.004 * (i as f64 - 0.5);
        z.phi[i] += 0.005 * (i as f64 - 1.5);
    }
    // Drop a few measurements (the mask path), keeping the problem solvable.
    let z = without(z, &missing);
    let x0 = truth.retract(
        &(Vector3::new(offset[0], offset[1], offset[2]) * 0.01),
        &(Vector3::new(offset[3], offset[4], offset[5]) * 0.01),
    );
    let x0 = Pose::from_coordinates::<N>(model, &x0.coordinates::<N>(model).unwrap()).unwrap();
    prop_assume!(well_conditioned(robot, &x0));
    let (h, g, _) = reference(robot, &z, method, &x0);
    let Some(hinv) = h.try_inverse() else {
        return Ok(());
    };
    // Far from singular, so that δ is well defined to the tolerance below.
    let cond = h.norm() * hinv.norm();
    prop_assume!(cond < 1e8);
    let one = SolverOptions {
        max_iterations: 1,
        restart_cost: None,
        newton: false,
        ..SolverOptions::default()
    };
    let Ok((x1, report)) = robot.solve(&z, method, &x0, &one) else {
        // Too few measurements for this method and mask: checked elsewhere.
        return Ok(());
    };
    let expected = hinv * g;
    if x1 == x0 {
        // The Gauss–Newton step raised the cost and was refused: nothing to compare.
        return Ok(());
    }
    let got = step::<N>(model, &x0, &x1);
    // Both solve the same system in different orders: they agree to its condition number
    // times the rounding (cond ≤ 1e8 here), and to 1e-9 when it is well conditioned.
    let tolerance = (1e-9 + 10.0 * f64::EPSILON * cond) * (1.0 + expected.norm());
    prop_assert!(
        (got - expected).norm() <= tolerance,
        "step {got} vs reference {expected} (condition {cond:e})"
    );
    // The reported cost and covariance are those at the new pose (or its linearisation
    // point when the step was the converged last one).
    let (h1, _, cost1) = reference(robot, &z, method, &x1);
    let evaluated = report.iterations == 1 && !report.converged();
    if let Some(cov) = report.covariance.filter(|_| evaluated) {
        prop_assert!((report.cost - cost1).abs() <= 1e-9 * (1.0 + cost1));
        let hinv1 = h1.try_inverse().unwrap();
        // As for the step: the inverses agree to the condition number times the rounding
        // (the new pose may be far less well conditioned than the start).
        let cond1 = h1.norm() * hinv1.norm();
        let tolerance = 1e-6 + 10.0 * f64::EPSILON * cond1;
        prop_assert!(
            (cov - hinv1).norm() <= tolerance * hinv1.norm(),
            "covariance off by {:e} (condition {cond1:e})",
            (cov - hinv1).norm() / hinv1.norm()
        );
    }
    Ok(())
}

fn offset() -> impl Strategy<Value = [f64; 6]> {
    prop::array::uniform::<_, 6>(-1.0..1.0f64)
}

fn method() -> impl Strategy<Value = Method> {
    prop::sample::select(Method::ALL.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    #[test]
    fn planar_point_step((robot, pose) in robot_and_pose::<3, 2>(PoseModel::PlanarPoint),
                         o in offset(), miss in any::<[bool; 9]>(), m in method()) {
        check(&robot, &pose, o, miss, m)?;
    }

    #[test]
    fn planar_rigid_step((robot, pose) in robot_and_pose::<4, 3>(PoseModel::PlanarRigid),
                         o in offset(), miss in any::<[bool; 9]>(), m in method()) {
        check(&robot, &pose, o, miss, m)?;
    }

    #[test]
    fn spatial_point_step((robot, pose) in robot_and_pose::<4, 3>(PoseModel::SpatialPoint),
                          o in offset(), miss in any::<[bool; 9]>(), m in method()) {
        check(&robot, &pose, o, miss, m)?;
    }

    #[test]
    fn spatial_rigid_step((robot, pose) in robot_and_pose::<8, 6>(PoseModel::SpatialRigid),
                          o in offset(), miss in any::<[bool; 9]>(), m in method()) {
        check(&robot, &pose, o, miss, m)?;
    }
}
