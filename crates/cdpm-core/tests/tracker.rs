//! `Tracker` in a control loop: bounded iterations with the real-time preset, recovery from
//! a held pose on which the measurements cannot be evaluated, and tracking as accurate as the
//! default options.

use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{
    CoreError, Degeneracy, Method, Pose, REAL_TIME_ITERATIONS, SolverOptions, Tracker, catalog,
};

fn cogiro_pose(t: f64) -> Pose<f64> {
    Pose {
        position: Vector3::new(1.5 * t.sin(), 1.0 * t.cos(), 1.5 + 0.3 * t.sin()),
        orientation: UnitQuaternion::from_euler_angles(0.1 * t.sin(), 0.1 * t.cos(), 0.2 * t),
    }
}

/// Started on an anchor (a zero-length cable), the warm solve cannot even evaluate the
/// lengths: the tracker solves the sample from nothing and tracks on.
#[test]
fn a_tracker_started_on_an_anchor_recovers() {
    let robot = catalog::cogiro::<f64>().unwrap();
    // The attachment of cable 0 on its anchor.
    let on_anchor = Pose::from_position(robot.anchors()[0] - robot.attachments()[0]);
    for method in [Method::Lengths, Method::Fusion] {
        let mut tracker = Tracker::new(robot, method, on_anchor);
        for k in 0..20 {
            let truth = cogiro_pose(k as f64 * 1e-3);
            let z = robot.measure(&truth).unwrap();
            let (pose, report) = tracker.update(&z).unwrap();
            assert!(report.converged(), "{method:?} {k}: {report:?}");
            assert!(
                (pose.position - truth.position).norm() < 1e-6,
                "{method:?} {k}"
            );
            // The first update is the cold solve (its starts in `restarts`), the others warm.
            assert_eq!(report.restarts > 0, k == 0, "{method:?} {k}: {report:?}");
        }
        let mut strict = Tracker::new(robot, method, on_anchor);
        strict.recover = false;
        let z = robot.measure(&cogiro_pose(0.0)).unwrap();
        assert_eq!(
            strict.update(&z).unwrap_err(),
            CoreError::DegenerateGeometry {
                cable: 0,
                kind: Degeneracy::ZeroLengthCable
            }
        );
        assert_eq!(strict.pose(), &on_anchor);
    }
}

/// Garbage measurements: the warm solve stops at the iteration limit, the solve from
/// nothing is bounded too, and a result that did not converge leaves the estimate where
/// it was.
#[test]
fn garbage_costs_at_most_the_iteration_limit() {
    let robot = catalog::cogiro::<f64>().unwrap();
    let start = cogiro_pose(0.0);
    let mut tracker = Tracker::new(robot, Method::Fusion, start);
    let mut z = robot.measure(&start).unwrap();
    for (i, l) in z.length.iter_mut().enumerate() {
        *l = 2.0 + 3.0 * ((i * 7919) % 11) as f64;
    }
    for i in 0..8 {
        z.theta[i] = 3.0 * ((i * 104_729) % 7) as f64 / 7.0 - 1.5;
        z.phi[i] = -z.theta[i] * 0.7;
    }
    let (_, report) = tracker.update(&z).unwrap();
    let bound = (1 + cdpm_core::cold_start::MAX_STARTS) * REAL_TIME_ITERATIONS;
    assert!(report.iterations <= bound, "{report:?}");
    assert!(report.restarts <= cdpm_core::cold_start::MAX_STARTS);
    if !report.converged() {
        assert_eq!(tracker.pose(), &start);
    }
    // Without recovery: one solve.
    tracker.recover = false;
    let (_, report) = tracker.update(&z).unwrap();
    assert!(report.iterations <= REAL_TIME_ITERATIONS, "{report:?}");
    assert_eq!(report.restarts, 0);
}

/// Along a 1 kHz trajectory the real-time preset gives the default options' poses.
#[test]
fn real_time_tracking_matches_the_default_options() {
    let robot = catalog::cogiro::<f64>().unwrap();
    let mut tracker = Tracker::new(robot, Method::Fusion, cogiro_pose(0.0));
    let mut reference = Tracker::new(robot, Method::Fusion, cogiro_pose(0.0));
    reference.options = SolverOptions::default();
    let mut iterations = 0;
    for k in 0..500 {
        let z = robot.measure(&cogiro_pose(k as f64 * 1e-3)).unwrap();
        let (a, ra) = tracker.update(&z).unwrap();
        let (b, _) = reference.update(&z).unwrap();
        assert!(ra.converged());
        assert!((a.position - b.position).norm() < 1e-12, "{k}");
        iterations += ra.iterations;
    }
    assert!(iterations <= 4 * 500, "{iterations}");
}
