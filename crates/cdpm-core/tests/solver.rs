//! The fusion solver: round trips through h(x), the three estimators, masks, warm starts,
//! f32, every named error, and the covariance against an independent assembly.

mod common;

use approx::assert_relative_eq;
use cdpm_core::nalgebra::{SMatrix, UnitQuaternion, Vector3};
use cdpm_core::{
    CoreError, Degeneracy, Measurement, Method, Pose, PoseModel, Robot, SolverOptions, Termination,
    Tracker, catalog, wrap_angle,
};
use common::{robot_and_pose, well_conditioned};
use proptest::prelude::*;

fn at(x: f64, y: f64) -> Pose<f64> {
    Pose::from_position(Vector3::new(x, y, 0.0))
}

fn pose_error(a: &Pose<f64>, b: &Pose<f64>) -> (f64, f64) {
    (
        (a.position - b.position).norm(),
        a.orientation.angle_to(&b.orientation),
    )
}

/// A spatial test robot: anchors on a 6 × 4 × 3 m box, attachments on a 0.4 m cube.
fn box_robot() -> Robot<f64, 8, 6> {
    let (ax, ay, az) = (3.0, 2.0, 3.0);
    let anchors = [
        [-ax, -ay, az],
        [-ax, -ay, az - 0.1],
        [ax, -ay, az],
        [ax, -ay, az - 0.1],
        [ax, ay, az],
        [ax, ay, az - 0.1],
        [-ax, ay, az],
        [-ax, ay, az - 0.1],
    ];
    let b = 0.2;
    let attachments = [
        [-b, -b, b],
        [-b, -b, -b],
        [b, -b, b],
        [b, -b, -b],
        [b, b, b],
        [b, b, -b],
        [-b, b, b],
        [-b, b, -b],
    ];
    Robot::spatial_rigid(anchors, attachments).unwrap()
}

#[test]
fn paper_robot_three_estimators_recover_the_pose() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let truth = at(0.5, -0.3);
    let z = robot.measure(&truth).unwrap();
    for method in Method::ALL {
        let (pose, report) = robot
            .solve(&z, method, &at(0.3, -0.6), &SolverOptions::default())
            .unwrap();
        assert!(report.converged(), "{method:?}: {report:?}");
        assert!(pose_error(&pose, &truth).0 < 1e-9, "{method:?}");
        assert!(report.cost < 1e-20, "{method:?}: {report:?}");
        let expected = if method == Method::Fusion { 4 } else { 2 };
        assert_eq!(report.measurements, expected);
    }
}

#[test]
fn noisy_fusion_is_the_weighted_least_squares_optimum() {
    // At the optimum of eq. (19) the gradient AᵀW²r vanishes: check it with an
    // independent assembly from `jacobian` and `weight`.
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let truth = at(0.3, -0.4);
    let mut z = robot.measure(&truth).unwrap();
    z.length[0] += 0.013;
    z.length[1] -= 0.007;
    z.phi[0] += 0.02;
    z.phi[1] -= 0.01;
    let options = SolverOptions::default();
    let (pose, report) = robot.solve(&z, Method::Fusion, &truth, &options).unwrap();
    assert!(report.converged());
    let (g, hess) = gradient_at(&robot, &z, &pose);
    // The gradient is in weighted units (W² ~ 1/σ²); the Newton step it implies is the
    // distance to the optimum, which the step tolerance bounds.
    let newton = hess.try_inverse().unwrap() * g;
    let tolerance = options.step_tolerance * (1.0 + pose.position.norm());
    assert!(
        newton.norm() <= tolerance,
        "gradient {g}, Newton step {newton}"
    );
    // The covariance is (AᵀW²A)⁻¹ at the last linearisation point, one converged step
    // (here ~1e-6 m, the one the contraction test lets through) before the returned pose:
    // equal to the one at the pose to ~1e-6 relative.
    assert_relative_eq!(
        report.covariance.unwrap(),
        hess.try_inverse().unwrap(),
        max_relative = 1e-5
    );
    // A tighter tolerance gets there: below a picometre.
    let tight = SolverOptions {
        step_tolerance: 1e-13,
        ..options
    };
    let (pose, report) = robot.solve(&z, Method::Fusion, &truth, &tight).unwrap();
    assert!(report.converged());
    let (g, hess) = gradient_at(&robot, &z, &pose);
    let newton = hess.try_inverse().unwrap() * g;
    assert!(newton.norm() < 1e-12, "gradient {g}, Newton step {newton}");
}

type Planar = cdpm_core::Robot<f64, 2, 2>;

/// The gradient `AᵀW²r` and `AᵀW²A` of eq. (19), assembled independently of the solver
/// from `jacobian`, `measure` and `weight`.
fn gradient_at(
    robot: &Planar,
    z: &cdpm_core::Measurements<f64, 2>,
    pose: &cdpm_core::Pose<f64>,
) -> (SMatrix<f64, 2, 1>, SMatrix<f64, 2, 2>) {
    let a = robot.jacobian(pose).unwrap();
    let h = robot.measure(pose).unwrap();
    let mut g = Vector3::<f64>::zeros().xy();
    let mut hess = SMatrix::<f64, 2, 2>::zeros();
    for i in 0..2 {
        let wl = robot.weight(i, Measurement::Length).unwrap();
        let wp = robot.weight(i, Measurement::Phi).unwrap();
        let rl = z.length[i] - h.length[i];
        let rp = z.phi[i] - h.phi[i];
        let al = a.length.row(i).transpose();
        let ap = a.angle[i].row(1).transpose();
        g += al * (wl * wl * rl) + ap * (wp * wp * rp);
        hess += al * al.transpose() * (wl * wl) + ap * ap.transpose() * (wp * wp);
    }
    (g, hess)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    /// Noise-free round trip from a nearby start, every model.
    #[test]
    fn round_trip_spatial_rigid((robot, truth) in robot_and_pose::<8, 6>(PoseModel::SpatialRigid),
                                dp in common::vec3(), dw in common::vec3()) {
        prop_assume!(well_conditioned(&robot, &truth));
        let z = robot.measure(&truth).unwrap();
        let start = truth.retract(&(dp * 0.01), &(dw * 0.01));
        let (pose, report) = robot.solve(&z, Method::Fusion, &start, &SolverOptions::default()).unwrap();
        prop_assert!(report.converged(), "{:?}", report);
        let (ep, ew) = pose_error(&pose, &truth);
        prop_assert!(ep < 1e-7 && ew < 1e-7, "{} {}", ep, ew);
    }

    #[test]
    fn round_trip_planar_rigid((robot, truth) in robot_and_pose::<3, 3>(PoseModel::PlanarRigid),
                               dp in common::vec3()) {
        prop_assume!(well_conditioned(&robot, &truth));
        let z = robot.measure(&truth).unwrap();
        let start = truth.retract(&Vector3::new(dp.x, dp.y, 0.0).scale(0.01), &Vector3::new(0.0, 0.0, dp.z * 0.01));
        let (pose, report) = robot.solve(&z, Method::Fusion, &start, &SolverOptions::default()).unwrap();
        prop_assert!(report.converged(), "{:?} {:?}", report, robot.jacobian(&truth));
        let (ep, ew) = pose_error(&pose, &truth);
        prop_assert!(ep < 1e-7 && ew < 1e-7);
    }

    #[test]
    fn round_trip_spatial_point((robot, truth) in robot_and_pose::<4, 3>(PoseModel::SpatialPoint),
                                dp in common::vec3()) {
        prop_assume!(well_conditioned(&robot, &truth));
        let z = robot.measure(&truth).unwrap();
        let start = truth.retract(&(dp * 0.01), &Vector3::zeros());
        let (pose, report) = robot.solve(&z, Method::Fusion, &start, &SolverOptions::default()).unwrap();
        prop_assert!(report.converged());
        prop_assert!(pose_error(&pose, &truth).0 < 1e-7);
    }

    /// The coordinates of a pose round-trip through `from_coordinates`.
    #[test]
    fn coordinates_round_trip(p in common::vec3(), w in common::vec3()) {
        let w = w * 0.5;
        let pose = Pose { position: p, orientation: UnitQuaternion::from_scaled_axis(w) };
        let x = pose.coordinates::<6>(PoseModel::SpatialRigid).unwrap();
        let back = Pose::from_coordinates(PoseModel::SpatialRigid, &x).unwrap();
        let (ep, ew) = pose_error(&pose, &back);
        prop_assert!(ep < 1e-12 && ew < 1e-9);
    }

    #[test]
    fn wrap_angle_is_in_range_and_congruent(a in -1e3..1e3f64) {
        let w = wrap_angle(a);
        prop_assert!(w > -core::f64::consts::PI && w <= core::f64::consts::PI);
        let k = (a - w) / core::f64::consts::TAU;
        prop_assert!((k - k.round()).abs() < 1e-9);
    }
}

#[test]
fn spatial_rigid_from_far_start_lengths_only() {
    let robot = box_robot();
    let truth = Pose {
        position: Vector3::new(0.5, -0.3, 1.0),
        orientation: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
    };
    let z = robot.measure(&truth).unwrap();
    let start = Pose::from_position(Vector3::new(-0.3, 0.4, 1.6));
    let (pose, report) = robot
        .solve(&z, Method::Lengths, &start, &SolverOptions::default())
        .unwrap();
    assert!(report.converged(), "{report:?}");
    let (ep, ew) = pose_error(&pose, &truth);
    assert!(ep < 1e-8 && ew < 1e-8);
}

#[test]
fn f32_solver_matches_f64() {
    let r64 = catalog::paper_planar::<f64>(1.0).unwrap();
    let r32 = catalog::paper_planar::<f32>(1.0).unwrap();
    let truth = at(0.7, -0.2);
    let z64 = r64.measure(&truth).unwrap();
    let mut z32 = r32
        .measure(&Pose::from_position(Vector3::new(0.7f32, -0.2, 0.0)))
        .unwrap();
    z32.length[0] += 0.01;
    let (p32, rep32) = r32
        .solve(
            &z32,
            Method::Fusion,
            &Pose::from_position(Vector3::new(0.5, -0.5, 0.0)),
            &SolverOptions::default(),
        )
        .unwrap();
    let mut z = z64;
    z.length[0] += 0.01;
    let (p64, _) = r64
        .solve(
            &z,
            Method::Fusion,
            &at(0.5, -0.5),
            &SolverOptions::default(),
        )
        .unwrap();
    assert!(rep32.converged(), "{rep32:?}");
    assert!((p32.position.x as f64 - p64.position.x).abs() < 1e-5);
    assert!((p32.position.y as f64 - p64.position.y).abs() < 1e-5);
}

#[test]
fn missing_measurements_are_dropped_by_the_mask() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let truth = at(0.5, -0.3);
    let mut z = robot.measure(&truth).unwrap();
    // One length and one angle missing: still 2 equations for 2 unknowns.
    z.length[1] = f64::NAN;
    z.phi[0] = f64::NAN;
    z.mask_non_finite();
    let (pose, report) = robot
        .solve(
            &z,
            Method::Fusion,
            &at(0.4, -0.4),
            &SolverOptions::default(),
        )
        .unwrap();
    assert!(report.converged());
    assert_eq!(report.measurements, 2);
    assert!(pose_error(&pose, &truth).0 < 1e-9);
    // Lengths only now has one measurement: a named error, not a guess.
    let e = robot
        .solve(
            &z,
            Method::Lengths,
            &at(0.4, -0.4),
            &SolverOptions::default(),
        )
        .unwrap_err();
    assert_eq!(
        e,
        CoreError::TooFewMeasurements {
            available: 1,
            required: 2
        }
    );
}

#[test]
fn bad_inputs_are_named_errors() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let opts = SolverOptions::default();
    let mut z = robot.measure(&at(0.5, -0.3)).unwrap();
    z.phi[1] = f64::NAN; // present but NaN: the caller forgot to mask it
    assert_eq!(
        robot
            .solve(&z, Method::Fusion, &at(0.5, -0.5), &opts)
            .unwrap_err(),
        CoreError::NonFiniteMeasurement {
            cable: 1,
            measurement: Measurement::Phi
        }
    );
    let z = robot.measure(&at(0.5, -0.3)).unwrap();
    assert_eq!(
        robot
            .solve(&z, Method::Fusion, &at(f64::NAN, -0.5), &opts)
            .unwrap_err(),
        CoreError::NonFinitePose
    );
    // Starting exactly on an anchor: the cable has no direction.
    assert_eq!(
        robot
            .solve(&z, Method::Lengths, &at(0.0, 0.0), &opts)
            .unwrap_err(),
        CoreError::DegenerateGeometry {
            cable: 0,
            kind: Degeneracy::ZeroLengthCable
        }
    );
    // Starting on the anchor line: two collinear length rows, singular normal matrix.
    assert_eq!(
        robot
            .solve(&z, Method::Lengths, &at(0.5, 0.0), &opts)
            .unwrap_err(),
        CoreError::SingularNormalMatrix
    );
    let bad = SolverOptions {
        max_iterations: 0,
        ..opts
    };
    assert_eq!(
        robot
            .solve(&z, Method::Fusion, &at(0.5, -0.5), &bad)
            .unwrap_err(),
        CoreError::InvalidOptions
    );
    assert_eq!(
        robot.with_sigmas(0.0, 0.1).unwrap_err(),
        CoreError::InvalidSigma {
            cable: 0,
            measurement: Measurement::Length
        }
    );
    assert_eq!(
        robot.with_sigmas(0.1, f64::NAN).unwrap_err(),
        CoreError::InvalidSigma {
            cable: 0,
            measurement: Measurement::Phi
        }
    );
    assert!(matches!(
        robot.with_alpha(-1.0, 1.0),
        Err(CoreError::InvalidAlpha { .. })
    ));
    // Geometry.
    assert!(matches!(
        Robot::<f64, 2, 2>::planar_point([[0.0, 0.0], [0.0, 0.0]]),
        Err(CoreError::DegenerateGeometry {
            kind: Degeneracy::CoincidentAnchors,
            ..
        })
    ));
    assert!(matches!(
        Robot::<f64, 2, 2>::planar_point([[0.0, f64::INFINITY], [1.0, 0.0]]),
        Err(CoreError::DegenerateGeometry {
            kind: Degeneracy::NonFiniteGeometry,
            cable: 0
        })
    ));
    let skew = [cdpm_core::nalgebra::Matrix3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0); 3];
    assert!(matches!(
        Robot::<f64, 3, 3>::new(
            PoseModel::SpatialPoint,
            [Vector3::x(), Vector3::y(), Vector3::z()],
            [Vector3::zeros(); 3],
            Some(skew)
        ),
        Err(CoreError::DegenerateGeometry {
            kind: Degeneracy::NotARotation,
            cable: 0
        })
    ));
    // The messages say what and where.
    let msg = format!(
        "{}",
        CoreError::NonFiniteMeasurement {
            cable: 3,
            measurement: Measurement::Theta
        }
    );
    assert!(msg.contains("theta") && msg.contains("cable 3"), "{msg}");
}

#[test]
fn non_convergence_is_reported_not_raised() {
    let robot = box_robot();
    let truth = Pose::from_position(Vector3::new(0.2, 0.1, 1.0));
    let z = robot.measure(&truth).unwrap();
    // No restarts: a far turn would have the solver refine the cable-line start too,
    // which converges here.
    let opts = SolverOptions {
        max_iterations: 1,
        restart_cost: None,
        ..SolverOptions::default()
    };
    let (_, report) = robot
        .solve(
            &z,
            Method::Fusion,
            &Pose::from_position(Vector3::new(1.0, 1.0, 2.0)),
            &opts,
        )
        .unwrap();
    assert_eq!(report.termination, Termination::MaxIterations);
    assert!(!report.converged());
    assert_eq!(report.iterations, 1);
}

#[test]
fn tracker_warm_starts_along_a_trajectory() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let mut tracker = Tracker::new(robot, Method::Fusion, at(0.5, -0.5));
    let mut total_iterations = 0;
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        let truth = at(0.5 + 0.3 * (2.0 * t).sin(), -0.5 + 0.2 * (3.0 * t).cos());
        let z = robot.measure(&truth).unwrap();
        let (pose, report) = tracker.update(&z).unwrap();
        assert!(report.converged());
        // The real-time preset stops at a tenth of the estimate's σ per step (noise-free,
        // the last step then leaves far less than that).
        let cov = report.covariance.unwrap();
        let sigma = cov[(0, 0)].min(cov[(1, 1)]).sqrt();
        assert!(pose_error(&pose, &truth).0 < 1e-4 * sigma, "{k}");
        total_iterations += report.iterations;
    }
    // Warm starts from the previous millisecond converge in at most three Gauss–Newton
    // steps; a cold start from (0.5, -0.5) needs more.
    assert!(total_iterations <= 3000 + 10, "{total_iterations}");
}

#[test]
fn closed_forms_match_truth_and_pick_the_right_branch() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    for &(x, y) in &[(0.5, -0.3), (0.1, -0.9), (1.3, -0.2), (-0.4, -0.6)] {
        let truth = at(x, y);
        let z = robot.measure(&truth).unwrap();
        let p = robot
            .circle_intersection(0, 1, z.length[0], z.length[1], None)
            .unwrap();
        assert!(
            pose_error(&p, &truth).0 < 1e-12,
            "below-anchor branch at ({x}, {y})"
        );
        // A prior above the anchors selects the mirror solution.
        let mirror = robot
            .circle_intersection(0, 1, z.length[0], z.length[1], Some(&at(x, -y)))
            .unwrap();
        assert!(pose_error(&mirror, &at(x, -y)).0 < 1e-12);
        let q = robot.line_intersection(0, 1, z.phi[0], z.phi[1]).unwrap();
        assert!(pose_error(&q, &truth).0 < 1e-12, "lines at ({x}, {y})");
    }
    assert_eq!(
        robot.circle_intersection(0, 1, 0.2, 0.2, None).unwrap_err(),
        CoreError::NoClosedFormSolution
    );
    assert_eq!(
        robot.line_intersection(0, 1, 0.3, -0.3).unwrap_err(),
        CoreError::NoClosedFormSolution
    );
    assert_eq!(
        robot.circle_intersection(0, 2, 1.0, 1.0, None).unwrap_err(),
        CoreError::CableIndex {
            cable: 2,
            cables: 2
        }
    );
}

proptest! {
    /// The solver's exponential map (a series for small turns) against nalgebra's.
    #[test]
    fn retract_matches_the_exponential_map(
        axis in (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64),
        log_angle in -12.0..-0.5f64,
        start in (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64),
    ) {
        let axis = Vector3::new(axis.0, axis.1, axis.2);
        prop_assume!(axis.norm() > 1e-3);
        let dw = axis.normalize() * 10f64.powf(log_angle);
        let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(start.0, start.1, start.2));
        let pose = cdpm_core::Pose { position: Vector3::zeros(), orientation: q0 };
        let got = pose.retract(&Vector3::zeros(), &dw).orientation;
        let want = UnitQuaternion::from_scaled_axis(dw) * q0;
        prop_assert!(got.angle_to(&want) < 1e-15, "{} rad apart", got.angle_to(&want));
        prop_assert!((got.into_inner().norm() - 1.0).abs() < 1e-15);
    }
}
