//! Results that look like success and are not: overflowing or impossible measurements,
//! measurements no pose explains, and wrong local minima are never reported as a fit.

use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{
    CoreError, Measurement, Method, Pose, PoseModel, Robot, SolverOptions, Termination, catalog,
};

fn at(x: f64, y: f64) -> Pose<f64> {
    Pose::from_position(Vector3::new(x, y, 0.0))
}

#[test]
fn overflowing_and_negative_lengths_are_errors() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let opts = SolverOptions::default();
    let mut z = robot.measure(&at(0.5, -0.5)).unwrap();
    for bad in [1e300, 1e200, 1e7] {
        z.length = [bad, bad];
        assert_eq!(
            robot.solve(&z, Method::Lengths, &at(0.5, -0.5), &opts),
            Err(CoreError::MeasurementOutOfRange {
                cable: 0,
                measurement: Measurement::Length
            }),
            "length {bad}"
        );
    }
    z.length = [0.7, -0.1];
    assert_eq!(
        robot.solve(&z, Method::Fusion, &at(0.5, -0.5), &opts),
        Err(CoreError::MeasurementOutOfRange {
            cable: 1,
            measurement: Measurement::Length
        })
    );
}

#[test]
fn parallel_angle_rays_diverge() {
    // Both cables hang straight down: their lines meet at infinity.
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let mut z = robot.measure(&at(0.5, -0.5)).unwrap();
    z.phi = [0.0, 0.0];
    let (pose, report) = robot
        .solve(
            &z,
            Method::Angles,
            &at(0.5, -0.5),
            &SolverOptions::default(),
        )
        .unwrap();
    assert!(
        !report.converged() && !report.consistent(),
        "{report:?} at {pose:?}"
    );
}

#[test]
fn a_minimum_far_above_the_sigma_is_not_consistent() {
    // CoGiRo's true pose and exact measurements from a start turned by 150°: with restarts
    // off, the solver may stop at a local minimum; whichever minimum it reaches is
    // consistent only if it is the truth.
    let robot = catalog::cogiro::<f64>().unwrap();
    let truth = Pose::from_position(Vector3::new(0.5, -0.3, 1.5));
    let z = robot.measure(&truth).unwrap();
    let opts = SolverOptions {
        restart_cost: None,
        ..SolverOptions::default()
    };
    let mut wrong = 0;
    for axis in [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()] {
        let start = Pose::new(
            Vector3::new(-3.0, 4.0, 0.5),
            UnitQuaternion::from_axis_angle(&axis, 2.6),
        );
        let (pose, report) = robot.solve(&z, Method::Fusion, &start, &opts).unwrap();
        let err =
            (pose.position - truth.position).norm() + pose.orientation.angle_to(&truth.orientation);
        if err > 1e-3 {
            wrong += 1;
            assert!(!report.consistent(), "{report:?}: wrong by {err}");
        } else {
            assert!(report.consistent(), "{report:?}");
        }
    }
    // The test needs a wrong minimum to mean anything.
    assert!(wrong > 0, "every start reached the truth");
}

#[test]
fn sigma_alpha_and_model_out_of_range() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    for bad in [1e-200, 1e160, 1e-10, 2e6, 0.0, -1.0, f64::INFINITY] {
        assert!(
            matches!(
                robot.with_sigmas(bad, 0.01),
                Err(CoreError::InvalidSigma { .. })
            ),
            "{bad}"
        );
        assert!(
            matches!(
                robot.with_alpha(1.0, bad),
                Err(CoreError::InvalidAlpha { .. })
            ),
            "{bad}"
        );
    }
    let anchors = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)];
    assert_eq!(
        Robot::<f64, 2, 5>::new(PoseModel::PlanarPoint, anchors, [Vector3::zeros(); 2], None),
        Err(CoreError::ModelMismatch { dof: 2, n: 5 })
    );
    assert_eq!(
        at(0.5, 0.5).coordinates::<6>(PoseModel::PlanarPoint),
        Err(CoreError::ModelMismatch { dof: 2, n: 6 })
    );
    assert_eq!(
        robot.measure(&at(1e200, -0.5)),
        Err(CoreError::PoseOutOfRange)
    );
}

#[test]
fn a_start_beyond_reach_is_diverged() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let z = robot.measure(&at(0.5, -0.5)).unwrap();
    let (_, report) = robot
        .solve(
            &z,
            Method::Fusion,
            &at(1e250, -1e250),
            &SolverOptions::default(),
        )
        .unwrap();
    assert_eq!(report.termination, Termination::Diverged);
    assert!(!report.converged() && !report.fits(0.999));
}
