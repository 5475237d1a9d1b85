//! The Newton matrix of `Robot::normal_equations` (the second-order terms of
//! `src/normal.rs`) against central second differences of the cost along the solver's own
//! step `Pose::retract_model`, with the cost assembled independently from `for_each_row`;
//! the information matrix and gradient against the same assembly. Every pose model,
//! random geometries, anchor frames, masks and methods, residuals well away from zero.

mod common;

use cdpm_core::nalgebra::{SMatrix, SVector};
use cdpm_core::{Measurements, Method, Pose, PoseModel, Robot, SolverOptions, catalog};
use common::{reference, robot_and_pose, well_conditioned, without};
use proptest::prelude::*;

/// Half the Hessian of `δ ↦ cost(pose ⊕ δ)` at 0, by central second differences.
fn fd_half_hessian<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    z: &Measurements<f64, M>,
    method: Method,
    pose: &Pose<f64>,
) -> SMatrix<f64, N, N> {
    let model = robot.model();
    let h = 1e-4;
    let f =
        |d: SVector<f64, N>| reference(robot, z, method, &pose.retract_model(model, &d).unwrap()).2;
    SMatrix::from_fn(|j, k| {
        let e = |i: usize| SVector::<f64, N>::from_fn(|r, _| if r == i { h } else { 0.0 });
        let (ej, ek) = (e(j), e(k));
        (f(ej + ek) - f(ej - ek) - f(ek - ej) + f(-ej - ek)) / (4.0 * h * h) / 2.0
    })
}

/// Measurements at `pose` with errors of a few σ-multiples (so that the second-order terms
/// matter), some dropped.
fn noisy<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    noise: &[f64; 3],
    missing: &[bool; 9],
) -> Measurements<f64, M> {
    let mut z = robot.measure(pose).unwrap();
    for i in 0..M {
        let s = if i % 2 == 0 { 1.0 } else { -1.0 };
        z.length[i] += s * noise[0];
        z.theta[i] -= s * noise[1];
        z.phi[i] += s * noise[2];
    }
    without(z, missing)
}

fn check<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    noise: [f64; 3],
    missing: [bool; 9],
    method: Method,
) -> Result<(), TestCaseError> {
    prop_assume!(well_conditioned(robot, pose));
    let z = noisy(robot, pose, &noise, &missing);
    let Ok(eq) = robot.normal_equations(&z, method, pose) else {
        // Too few measurements for this method and mask: checked elsewhere.
        return Ok(());
    };
    let (h, g, cost) = reference(robot, &z, method, pose);
    let scale = 1.0 + h.norm();
    prop_assert!((eq.information - h).norm() <= 1e-9 * scale);
    prop_assert!((eq.gradient - g).norm() <= 1e-9 * (1.0 + g.norm()));
    prop_assert!((eq.cost - cost).abs() <= 1e-9 * (1.0 + cost));
    let fd = fd_half_hessian(robot, &z, method, pose);
    prop_assert!(
        (eq.hessian - fd).norm() <= 1e-5 * scale,
        "hessian {} vs finite differences {}",
        eq.hessian,
        fd
    );
    Ok(())
}

fn noise() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform::<_, 3>(-0.05..0.05f64)
}

fn method() -> impl Strategy<Value = Method> {
    prop::sample::select(Method::ALL.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    #[test]
    fn planar_point_hessian((robot, pose) in robot_and_pose::<3, 2>(PoseModel::PlanarPoint),
                            n in noise(), miss in any::<[bool; 9]>(), m in method()) {
        check(&robot, &pose, n, miss, m)?;
    }

    #[test]
    fn planar_rigid_hessian((robot, pose) in robot_and_pose::<4, 3>(PoseModel::PlanarRigid),
                            n in noise(), miss in any::<[bool; 9]>(), m in method()) {
        check(&robot, &pose, n, miss, m)?;
    }

    #[test]
    fn spatial_point_hessian((robot, pose) in robot_and_pose::<4, 3>(PoseModel::SpatialPoint),
                             n in noise(), miss in any::<[bool; 9]>(), m in method()) {
        check(&robot, &pose, n, miss, m)?;
    }

    #[test]
    fn spatial_rigid_hessian((robot, pose) in robot_and_pose::<8, 6>(PoseModel::SpatialRigid),
                             n in noise(), miss in any::<[bool; 9]>(), m in method()) {
        check(&robot, &pose, n, miss, m)?;
    }
}

/// The second-order terms are not negligible where the test looks (else the test above
/// would pass for Gauss–Newton's matrix too): on CoGiRo with 0.02 rad angle errors the
/// finite differences separate the two matrices.
#[test]
fn second_order_terms_are_visible() {
    let robot = catalog::cogiro::<f64>().unwrap();
    let pose = Pose::from_position(cdpm_core::nalgebra::Vector3::new(0.5, 0.3, 1.6));
    let z = noisy(&robot, &pose, &[0.0, 0.02, 0.02], &[false; 9]);
    let eq = robot.normal_equations(&z, Method::Angles, &pose).unwrap();
    let fd = fd_half_hessian(&robot, &z, Method::Angles, &pose);
    let gap = (eq.information - fd).norm();
    assert!(gap > 1e-3 * fd.norm(), "gap {gap}");
    assert!((eq.hessian - fd).norm() < 1e-4 * gap);
}

/// Newton steps reach the optimum Gauss–Newton reaches, in fewer iterations where
/// Gauss–Newton is slow: angles only, noisy, on CoGiRo (about a tenfold contraction per
/// Gauss–Newton iteration at 0.01 rad). Measured: 86 iterations against 106 over the 20
/// cases; the larger errors of `cdpm simulate`'s logs widen the gap (4.3 against 11.4
/// per sample).
#[test]
fn newton_steps_reach_the_same_optimum_sooner() {
    let robot = catalog::cogiro::<f64>().unwrap();
    let truth = Pose::from_position(cdpm_core::nalgebra::Vector3::new(0.5, 0.3, 1.6));
    let mut newton_iterations = 0;
    let mut gn_iterations = 0;
    for case in 0..20 {
        let c = case as f64;
        let mut z = robot.measure(&truth).unwrap();
        for i in 0..8 {
            let u = ((i as f64 + 1.0) * (c + 1.3)).sin();
            z.theta[i] += 0.01 * u;
            z.phi[i] -= 0.01 * (2.0 * u + c).cos();
        }
        let start = truth.retract(
            &cdpm_core::nalgebra::Vector3::new(0.05, -0.03, 0.04),
            &cdpm_core::nalgebra::Vector3::new(0.01, 0.02, -0.01),
        );
        let newton = SolverOptions::default();
        let gn = SolverOptions {
            newton: false,
            ..newton
        };
        let (a, ra) = robot.solve(&z, Method::Angles, &start, &newton).unwrap();
        let (b, rb) = robot.solve(&z, Method::Angles, &start, &gn).unwrap();
        assert!(ra.converged() && rb.converged(), "{ra:?} {rb:?}");
        assert!((a.position - b.position).norm() < 1e-7, "case {case}");
        assert!((a.orientation.inverse() * b.orientation).angle() < 1e-7);
        assert!((ra.cost - rb.cost).abs() <= 1e-9 * rb.cost);
        newton_iterations += ra.iterations;
        gn_iterations += rb.iterations;
    }
    assert!(
        newton_iterations * 10 <= gn_iterations * 9,
        "Newton {newton_iterations} vs Gauss–Newton {gn_iterations} iterations"
    );
}

/// The f32 Newton matrix is the f64 one to f32 precision (CoGiRo, noisy fused sample).
#[test]
fn f32_hessian_matches_f64() {
    use cdpm_core::nalgebra::{UnitQuaternion, Vector3, convert};
    let r64 = catalog::cogiro::<f64>().unwrap();
    let r32 = catalog::cogiro::<f32>().unwrap();
    let p64 = Pose {
        position: Vector3::new(0.5, 0.3, 1.6),
        orientation: UnitQuaternion::from_euler_angles(0.05, -0.03, 0.1),
    };
    let z64 = noisy(&r64, &p64, &[0.01, 0.02, -0.02], &[false; 9]);
    let p32: Pose<f32> = Pose {
        position: p64.position.map(|v| v as f32),
        orientation: UnitQuaternion::from_euler_angles(0.05f32, -0.03, 0.1),
    };
    let mut z32 = r32.measure(&p32).unwrap();
    for i in 0..8 {
        z32.length[i] = z64.length[i] as f32;
        z32.theta[i] = z64.theta[i] as f32;
        z32.phi[i] = z64.phi[i] as f32;
    }
    for method in Method::ALL {
        let a = r64.normal_equations(&z64, method, &p64).unwrap();
        let b = r32.normal_equations(&z32, method, &p32).unwrap();
        let b_h = b.hessian.map(convert::<f32, f64>);
        let scale = a.hessian.norm();
        // Measured: 2–3e-7 relative, a few f32 ulps.
        assert!((a.hessian - b_h).norm() <= 5e-6 * scale, "{method:?}");
        assert!(
            (a.hessian - a.information).norm() > 1e-4 * scale,
            "{method:?}"
        );
    }
}
