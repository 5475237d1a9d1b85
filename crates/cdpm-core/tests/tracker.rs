//! `Tracker` in a control loop: bounded iterations with the real-time preset, recovery from
//! a held pose on which the measurements cannot be evaluated, and tracking as accurate as the
//! default options.

use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{
    CoreError, Degeneracy, Measurement, Method, Pose, REAL_TIME_ITERATIONS,
    REAL_TIME_SIGMA_TOLERANCE, SolverOptions, Tracker, catalog,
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

/// Along a 1 kHz trajectory the real-time preset gives the default options' poses, to a
/// small fraction of the estimate's σ (its stopping rule ends at a tenth of σ per step).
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
        let cov = ra.covariance.unwrap();
        let sigma = (0..3)
            .map(|j| cov[(j, j)].sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!((a.position - b.position).norm() < 1e-3 * sigma, "{k}");
        iterations += ra.iterations;
    }
    assert!(iterations <= 4 * 500, "{iterations}");
}

/// The real-time stopping rule (`sigma_tolerance`) against the step tolerance alone, on
/// noisy 1 kHz tracking: as accurate against the truth, in fewer iterations.
#[test]
fn stopping_at_a_tenth_of_sigma_keeps_the_accuracy() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let robot = catalog::cogiro::<f64>().unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let unit = Normal::new(0.0, 1.0).unwrap();
    let mut sigma_rule = Tracker::new(robot, Method::Fusion, cogiro_pose(0.0));
    assert_eq!(
        sigma_rule.options.sigma_tolerance,
        Some(REAL_TIME_SIGMA_TOLERANCE)
    );
    let mut step_rule = sigma_rule.clone();
    step_rule.options.sigma_tolerance = None;
    let (mut err_sigma, mut err_step, mut it_sigma, mut it_step) = (0.0, 0.0, 0, 0);
    let samples = 2000;
    for k in 0..samples {
        let truth = cogiro_pose(k as f64 * 1e-3);
        let mut z = robot.measure(&truth).unwrap();
        for i in 0..8 {
            for m in Measurement::ALL {
                let s = robot.sensors()[i].sigma(m).unwrap();
                z.set(i, m, z.value(i, m).unwrap() + s * unit.sample(&mut rng))
                    .unwrap();
            }
        }
        let (a, ra) = sigma_rule.update(&z).unwrap();
        let (b, rb) = step_rule.update(&z).unwrap();
        assert!(ra.converged() && rb.converged(), "{k}: {ra:?} {rb:?}");
        err_sigma += (a.position - truth.position).norm_squared();
        err_step += (b.position - truth.position).norm_squared();
        it_sigma += ra.iterations;
        it_step += rb.iterations;
    }
    let (rms_sigma, rms_step) = (
        (err_sigma / samples as f64).sqrt(),
        (err_step / samples as f64).sqrt(),
    );
    // A step below σ/10 adds at most 1 % to the error variance; taking it leaves less.
    assert!(rms_sigma <= 1.005 * rms_step, "{rms_sigma} vs {rms_step}");
    assert!(it_sigma < it_step, "{it_sigma} vs {it_step}");
    println!(
        "rms {:.4} mm vs {:.4} mm; iterations {:.3} vs {:.3} per update",
        rms_sigma * 1e3,
        rms_step * 1e3,
        it_sigma as f64 / samples as f64,
        it_step as f64 / samples as f64
    );
}
