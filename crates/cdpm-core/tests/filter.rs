//! The tracking filter on simulated 1 kHz trajectories: accuracy against the per-sample
//! fusion with a bound from the steady-state theory of the constant-velocity Kalman filter,
//! dropouts, outliers, re-initialisation, f32, and typed errors.

use cdpm_core::nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};
use cdpm_core::{
    CoreError, Filter, FilterOptions, FilterStatus, Measurement, Measurements, Method, Pose,
    PoseModel, Robot, SolverOptions, catalog,
};

#[path = "support/rng.rs"]
mod rng;
use rng::XorshiftStar as Rng;
#[path = "support/motion.rs"]
mod motion;
use motion::Parabola as Motion;

/// The robot's measurements at `pose` with Gaussian noise at its σ.
fn noisy<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    rng: &mut Rng,
) -> Measurements<f64, M> {
    let mut z = robot.measure(pose).unwrap();
    for i in 0..M {
        for m in Measurement::ALL {
            if let Some(s) = robot.sensors()[i].sigma(m) {
                let v = z.value(i, m).unwrap() + s * rng.normal();
                z.set(i, m, v).unwrap();
            }
        }
    }
    z
}

/// The steady-state position rms that theory predicts for the constant-velocity filter
/// on per-sample estimates of covariance `sigma_f²` per coordinate (Kalman–Bucy: variance
/// `√2 q^¼ r^¾` with `r = σ_f² T`), plus the lag `a √(r/q)` a constant acceleration `a`
/// leaves (the error obeys `ë + √2 ω ė + ω² e = a`, `ω² = √(q/r)`).
fn predicted_rms(sigma_f: &[f64], accel: &[f64], q: f64, period: f64) -> f64 {
    let mut mse = 0.0;
    for (s, a) in sigma_f.iter().zip(accel) {
        let r = s * s * period;
        mse += 2f64.sqrt() * q.powf(0.25) * r.powf(0.75) + a * a * r / q;
    }
    mse.sqrt()
}

struct Run {
    fused_rms: f64,
    filter_rms: f64,
    reports: Vec<cdpm_core::FilterReport<f64, 8, 6>>,
}

fn position_error(a: &Pose<f64>, b: &Pose<f64>) -> f64 {
    (a.position - b.position).norm_squared()
}

/// CoGiRo at 1 kHz for `samples`, with `edit` changing sample `k` before the filter sees
/// it (the fused solve sees the clean sample). Errors are counted after `settle` samples.
fn run_cogiro(
    samples: usize,
    settle: usize,
    mut edit: impl FnMut(usize, &mut Measurements<f64, 8>),
) -> Run {
    let robot = catalog::cogiro::<f64>().unwrap();
    let motion = Motion::cogiro();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut filter = Filter::new(robot, FilterOptions::default(), motion.pose(0.0)).unwrap();
    let mut fused = motion.pose(0.0);
    let (mut fe, mut ke, mut n) = (0.0, 0.0, 0);
    let mut reports = Vec::new();
    for k in 0..samples {
        let t = k as f64 * 1e-3;
        let truth = motion.pose(t);
        let mut z = noisy(&robot, &truth, &mut rng);
        let (pose, rep) = robot
            .solve(&z, Method::Fusion, &fused, &SolverOptions::default())
            .unwrap();
        assert!(rep.converged());
        fused = pose;
        edit(k, &mut z);
        let r = filter.update(&z, t).unwrap();
        if k >= settle {
            fe += position_error(&fused, &truth);
            ke += position_error(&r.state.pose, &truth);
            n += 1;
        }
        reports.push(r);
    }
    Run {
        fused_rms: (fe / n as f64).sqrt(),
        filter_rms: (ke / n as f64).sqrt(),
        reports,
    }
}

/// σ of the fused position estimate per axis, from its covariance (linearisation at the
/// middle of the motion), and the motion's acceleration.
fn cogiro_theory(t: f64) -> (f64, f64) {
    let robot = catalog::cogiro::<f64>().unwrap();
    let motion = Motion::cogiro();
    let truth = motion.pose(t);
    let z = robot.measure(&truth).unwrap();
    let (_, rep) = robot
        .solve(&z, Method::Fusion, &truth, &SolverOptions::default())
        .unwrap();
    let c = rep.covariance.unwrap();
    let sigma: Vec<f64> = (0..3).map(|k| c[(k, k)].sqrt()).collect();
    let fused = sigma.iter().map(|s| s * s).sum::<f64>().sqrt();
    let q = cdpm_core::DEFAULT_LINEAR_ACCELERATION.powi(2);
    let accel = [motion.a.x, motion.a.y, motion.a.z];
    (fused, predicted_rms(&sigma, &accel, q, 1e-3))
}

#[test]
fn cogiro_filter_beats_fusion_at_1khz_as_theory_predicts() {
    let run = run_cogiro(1000, 100, |_, _| {});
    let (fused_sigma, theory) = cogiro_theory(0.5);
    eprintln!(
        "cogiro: fused rms {:.5} (σ {fused_sigma:.5}), filter rms {:.5}, theory {theory:.5}",
        run.fused_rms, run.filter_rms
    );
    // The simulation's noise is the robot's σ: the fused rms is its covariance's.
    assert!(
        (run.fused_rms / fused_sigma - 1.0).abs() < 0.2,
        "fused rms {} vs σ {}",
        run.fused_rms,
        fused_sigma
    );
    assert!(
        run.filter_rms < 1.5 * theory,
        "filter rms {} vs theory {}",
        run.filter_rms,
        theory
    );
    assert!(
        run.filter_rms < 0.5 * run.fused_rms,
        "filter rms {} vs fused {}",
        run.filter_rms,
        run.fused_rms
    );
    // Its covariance says as much: the position σ is within a factor of two of the error.
    let last = run.reports.last().unwrap();
    let sigma = (0..3)
        .map(|k| last.state.pose_covariance[(k, k)])
        .sum::<f64>()
        .sqrt();
    assert!(
        sigma / run.filter_rms > 0.5 && sigma / run.filter_rms < 2.0,
        "{sigma} vs {}",
        run.filter_rms
    );
    assert!(
        run.reports
            .iter()
            .skip(1)
            .all(|r| r.status == FilterStatus::Tracking)
    );
    // The twist: ṗ at the end of the motion, to the filter's own σ times four.
    let v = Motion::cogiro().v0 + Motion::cogiro().a * 0.999;
    for k in 0..3 {
        let s = last.state.twist_covariance[(k, k)].sqrt();
        assert!(
            (last.state.twist[k] - v[k]).abs() < 4.0 * s,
            "ṗ{k}: {} vs {}",
            last.state.twist[k],
            v[k]
        );
    }
}

#[test]
fn dropouts_are_predictions() {
    // Samples 300–349 carry nothing; one cable in ten samples is missing.
    let run = run_cogiro(600, 100, |k, z| {
        if (300..350).contains(&k) {
            z.length = [f64::NAN; 8];
            z.theta = [f64::NAN; 8];
            z.phi = [f64::NAN; 8];
        } else if k % 10 == 0 {
            z.mask.set_cable(k % 8, false).unwrap();
        }
    });
    let gap = &run.reports[300..350];
    assert!(
        gap.iter()
            .all(|r| r.status == FilterStatus::Tracking && r.used == 0)
    );
    // The uncertainty grows through the gap and shrinks again after it.
    let var = |r: &cdpm_core::FilterReport<f64, 8, 6>| r.state.pose_covariance[(0, 0)];
    assert!(var(&gap[49]) > var(&gap[0]));
    assert!(var(&run.reports[400]) < var(&gap[49]));
    assert!(
        run.filter_rms < 0.5 * run.fused_rms,
        "{} vs {}",
        run.filter_rms,
        run.fused_rms
    );
    assert_eq!(run.reports[310].used, 0);
    assert_eq!(run.reports[20].used, 21);
}

#[test]
fn an_outlier_is_rejected_and_flagged() {
    let run = run_cogiro(400, 100, |k, z| {
        if k == 250 {
            z.length[3] += 0.5;
        }
        if k == 260 {
            z.phi[5] += 0.3;
        }
    });
    let r = &run.reports[250];
    assert!(
        r.rejected.length[3] && r.rejected_count == 1,
        "{:?}",
        r.rejected
    );
    assert_eq!(r.used, 23);
    let r = &run.reports[260];
    assert!(
        r.rejected.phi[5] && r.rejected_count == 1,
        "{:?}",
        r.rejected
    );
    assert!(run.filter_rms < 0.5 * run.fused_rms);
    // Noise-level measurements are rejected with probability 1e-4 each: 0.96 expected in
    // 400 samples of 24, and 7 or more with probability 1e-4 (Poisson).
    let rejected: usize = run.reports.iter().map(|r| r.rejected_count).sum::<usize>() - 2;
    let which: Vec<(usize, usize)> = run
        .reports
        .iter()
        .enumerate()
        .filter(|(_, r)| r.rejected_count > 0)
        .map(|(k, r)| (k, r.rejected_count))
        .collect();
    assert!(rejected < 7, "{rejected} {which:?}");
}

#[test]
fn a_jump_reinitialises_from_a_fused_solve() {
    // From sample 200 the platform is 1.5 m away from where it moved smoothly (a log cut
    // and spliced): lengths and angles are rejected until the filter restarts.
    let robot = catalog::cogiro::<f64>().unwrap();
    let motion = Motion::cogiro();
    let mut rng = Rng(7);
    let opts = FilterOptions::default();
    let mut filter = Filter::new(robot, opts, motion.pose(0.0)).unwrap();
    let jump = Vector3::new(1.5, 0.0, 0.0);
    let mut statuses = Vec::new();
    let mut last = None;
    for k in 0..300 {
        let t = k as f64 * 1e-3;
        let mut truth = motion.pose(t);
        if k >= 200 {
            truth.position += jump;
        }
        let z = noisy(&robot, &truth, &mut rng);
        let r = filter.update(&z, t).unwrap();
        statuses.push(r.status);
        last = Some((r, truth));
    }
    assert_eq!(statuses[0], FilterStatus::Initialised);
    let restart = statuses
        .iter()
        .position(|s| *s == FilterStatus::Reinitialised);
    assert_eq!(restart, Some(200 + opts.reinit_after - 1), "{statuses:?}");
    let (r, truth) = last.unwrap();
    assert!((r.state.pose.position - truth.position).norm() < 0.01);
}

#[test]
fn paper_robot_filter_beats_fusion() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let (p0, v0, a) = (
        Vector3::new(0.3, -0.6, 0.0),
        Vector3::new(0.1, 0.0, 0.0),
        Vector3::new(0.1, 0.05, 0.0),
    );
    let truth = |t: f64| Pose::from_position(p0 + v0 * t + a * (0.5 * t * t));
    let mut rng = Rng(11);
    let mut filter = Filter::new(robot, FilterOptions::default(), truth(0.0)).unwrap();
    let mut fused = truth(0.0);
    let (mut fe, mut ke, mut n) = (0.0, 0.0, 0);
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        let z = noisy(&robot, &truth(t), &mut rng);
        fused = robot
            .solve(&z, Method::Fusion, &fused, &SolverOptions::default())
            .unwrap()
            .0;
        let r = filter.update(&z, t).unwrap();
        if k >= 100 {
            fe += position_error(&fused, &truth(t));
            ke += position_error(&r.state.pose, &truth(t));
            n += 1;
        }
    }
    let (fused_rms, filter_rms) = ((fe / n as f64).sqrt(), (ke / n as f64).sqrt());
    let z = robot.measure(&truth(1.0)).unwrap();
    let c = robot
        .solve(&z, Method::Fusion, &truth(1.0), &SolverOptions::default())
        .unwrap()
        .1
        .covariance
        .unwrap();
    let sigma = [c[(0, 0)].sqrt(), c[(1, 1)].sqrt()];
    let theory = predicted_rms(&sigma, &[a.x, a.y], 1.0, 1e-3);
    eprintln!("paper: fused rms {fused_rms:.5}, filter rms {filter_rms:.5}, theory {theory:.5}");
    assert!(filter_rms < 1.5 * theory, "{filter_rms} vs theory {theory}");
    assert!(filter_rms < 0.5 * fused_rms, "{filter_rms} vs {fused_rms}");
}

#[test]
fn f32_filter_tracks() {
    let robot64 = catalog::cogiro::<f64>().unwrap();
    let robot = catalog::cogiro::<f32>().unwrap();
    let motion = Motion::cogiro();
    let mut rng = Rng(3);
    let mut filter = Filter::new(robot, FilterOptions::default(), motion.pose(0.0).cast()).unwrap();
    let (mut ke, mut n) = (0.0, 0);
    for k in 0..500 {
        let t = k as f64 * 1e-3;
        let truth = motion.pose(t);
        let z = noisy(&robot64, &truth, &mut rng).cast::<f32>();
        let r = filter.update(&z, t as f32).unwrap();
        assert_ne!(r.status, FilterStatus::NoFix);
        if k >= 100 {
            let p: Pose<f64> = r.state.pose.cast();
            ke += position_error(&p, &truth);
            n += 1;
        }
    }
    let rms = (ke / n as f64).sqrt();
    let (fused_sigma, theory) = cogiro_theory(0.25);
    assert!(
        rms < 1.5 * theory && rms < 0.5 * fused_sigma,
        "{rms} vs {theory}"
    );
}

#[test]
fn bad_inputs_are_typed_errors() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let start = Pose::from_position(Vector3::new(0.5, -0.5, 0.0));
    let mut bad = FilterOptions::default();
    bad.process_noise.linear = 0.0;
    assert_eq!(
        Filter::new(robot, bad, start).err(),
        Some(CoreError::InvalidOptions)
    );
    let bad = FilterOptions {
        gate_probability: Some(1.0),
        ..Default::default()
    };
    assert_eq!(
        Filter::new(robot, bad, start).err(),
        Some(CoreError::InvalidOptions)
    );
    let bad = FilterOptions {
        reinit_after: 0,
        ..Default::default()
    };
    assert_eq!(
        Filter::new(robot, bad, start).err(),
        Some(CoreError::InvalidOptions)
    );
    let nan = Pose::from_position(Vector3::new(f64::NAN, 0.0, 0.0));
    assert_eq!(
        Filter::new(robot, FilterOptions::default(), nan).err(),
        Some(CoreError::NonFinitePose)
    );

    let mut f = Filter::new(robot, FilterOptions::default(), start).unwrap();
    let z = robot.measure(&start).unwrap();
    // Nothing measured: no fix, NaN estimate, and the next sample starts the filter.
    let r = f.update(&Measurements::empty(), 0.0).unwrap();
    assert_eq!(r.status, FilterStatus::NoFix);
    assert!(r.state.pose.position.x.is_nan() && r.state.twist[0].is_nan());
    assert_eq!(
        f.update(&z, 0.001).unwrap().status,
        FilterStatus::Initialised
    );
    assert_eq!(f.update(&z, 0.0005), Err(CoreError::InvalidTime));
    assert_eq!(f.update(&z, f64::NAN), Err(CoreError::InvalidTime));
    let mut neg = z;
    neg.length[1] = -0.1;
    assert_eq!(
        f.update(&neg, 0.002),
        Err(CoreError::MeasurementOutOfRange {
            cable: 1,
            measurement: Measurement::Length
        })
    );
    // The state survived the refused samples; equal times are allowed.
    let r = f.update(&z, 0.001).unwrap();
    assert_eq!(r.status, FilterStatus::Tracking);
    assert!((r.state.pose.position - start.position).norm() < 1e-9);
    let _: SVector<f64, 2> = r.state.twist;
}

#[test]
fn local_inverts_retract_in_every_model() {
    let base = Pose::new(
        Vector3::new(0.1, -0.2, 1.3),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 2.9),
    );
    let d6 = SVector::<f64, 6>::new(0.3, -0.2, 0.1, 0.8, -0.5, 1.2);
    let back: SVector<f64, 6> = base
        .local_model(
            PoseModel::SpatialRigid,
            &base.retract_model(PoseModel::SpatialRigid, &d6).unwrap(),
        )
        .unwrap();
    assert!((back - d6).norm() < 1e-12, "{back}");
    let planar = Pose::new(
        Vector3::new(0.1, -0.2, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 3.0),
    );
    // A turn across ±π: the increment is the short way round.
    let d3 = SVector::<f64, 3>::new(0.2, 0.1, 0.4);
    let moved = planar.retract_model(PoseModel::PlanarRigid, &d3).unwrap();
    let back: SVector<f64, 3> = planar.local_model(PoseModel::PlanarRigid, &moved).unwrap();
    assert!((back - d3).norm() < 1e-12, "{back}");
    assert_eq!(
        planar
            .local_model::<2>(PoseModel::PlanarRigid, &moved)
            .err(),
        Some(CoreError::ModelMismatch { dof: 3, n: 2 })
    );
}

#[test]
fn the_prediction_is_kept_for_tracking_updates_only() {
    let robot = catalog::paper_planar::<f64>(1.0).unwrap();
    let start = Pose::from_position(Vector3::new(0.5, -0.5, 0.0));
    let mut f = Filter::new(robot, FilterOptions::default(), start).unwrap();
    let z = robot.measure(&start).unwrap();
    f.update(&z, 0.0).unwrap();
    assert!(f.prediction().is_none(), "initialised");
    let post = f.update(&z, 0.01).unwrap();
    let p = *f.prediction().unwrap();
    // The prior covariance exceeds the posterior's: the sample added information.
    assert!(p.prior.pose_covariance[(0, 0)] > post.state.pose_covariance[(0, 0)]);
    assert_eq!(p.prior.time, 0.01);
    assert_eq!(p.twist_transition, SMatrix::<f64, 2, 2>::identity() * 0.01);
    assert!(f.update(&z, 0.005).is_err());
    assert!(f.prediction().is_none(), "refused");
    f.update(&z, 0.01).unwrap();
    // Equal times: no motion, no process noise.
    let p = *f.prediction().unwrap();
    assert_eq!(p.twist_transition, SMatrix::<f64, 2, 2>::zeros());
}
