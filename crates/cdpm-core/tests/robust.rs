//! Robust fusion (docs/conventions.md §Robust loss) on CoGiRo, against the truth of a
//! simulation: a cable that slips by 5 cm or an angle encoder that jumps by 10° is the
//! measurement of lowest weight and flagged, pulls least squares by several times the
//! σ-level error (the rms position error of clean least-squares estimates over the same
//! seeds), and moves the Cauchy estimate by less than the σ-level; Huber's likewise for
//! the angle, and by about a fifth of least squares' pull for the slip.
//!
//! The sensors are at 1 mm and 0.1° (encoders as built): at the paper's bounds (2 cm,
//! 1.8°) a 5 cm slip is 2.5σ, inside the noise of 24 measurements, which no loss can tell.

use cdpm_core::nalgebra::{SVector, UnitQuaternion, Vector3};
use cdpm_core::{
    CoreError, Loss, Measurement, Measurements, Method, Pose, Robot, SolverOptions, Weights,
};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

const SEEDS: u64 = 200;
const SIGMA_LENGTH: f64 = 0.001;
const SIGMA_ANGLE_DEG: f64 = 0.1;

fn robot() -> Robot<f64, 8, 6> {
    cdpm_core::catalog::cogiro::<f64>()
        .unwrap()
        .with_sigmas(SIGMA_LENGTH, SIGMA_ANGLE_DEG.to_radians())
        .unwrap()
}

fn truth() -> Pose<f64> {
    Pose::new(
        Vector3::new(0.8, -0.5, 1.6),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.05, -0.03, 0.2)),
    )
}

/// The measurements at the truth with Gaussian noise at exactly the robot's σ.
fn noisy(robot: &Robot<f64, 8, 6>, rng: &mut StdRng) -> Measurements<f64, 8> {
    let mut z = robot.measure(&truth()).unwrap();
    let mut n = || -> f64 { StandardNormal.sample(rng) };
    for i in 0..8 {
        z.length[i] += SIGMA_LENGTH * n();
        z.theta[i] += SIGMA_ANGLE_DEG.to_radians() * n();
        z.phi[i] += SIGMA_ANGLE_DEG.to_radians() * n();
    }
    z
}

/// A warm start: 1 cm and 1° from the truth.
fn start() -> Pose<f64> {
    robot().retract(
        &truth(),
        &SVector::from([0.01, -0.006, 0.004, 0.01, 0.0, -0.012]),
    )
}

fn options(loss: Loss<f64>) -> SolverOptions<f64> {
    SolverOptions {
        loss,
        ..SolverOptions::default()
    }
}

fn solve(z: &Measurements<f64, 8>, loss: Loss<f64>) -> (Pose<f64>, Weights<f64, 8>) {
    let (pose, report, weights) = robot()
        .solve_robust(z, Method::Fusion, &start(), &options(loss))
        .unwrap();
    assert!(report.converged(), "{loss:?}: {report:?}");
    (pose, weights)
}

fn position_error(pose: &Pose<f64>) -> f64 {
    (pose.position - truth().position).norm()
}

/// The rms position error of least squares on clean samples (noise only).
fn sigma_level() -> f64 {
    let mut sum = 0.0;
    for seed in 0..SEEDS {
        let z = noisy(&robot(), &mut StdRng::seed_from_u64(seed));
        sum += position_error(&solve(&z, Loss::Squared).0).powi(2);
    }
    (sum / SEEDS as f64).sqrt()
}

/// What one fault per seed (on cable `seed % 8`) does, per loss.
#[derive(Debug, Default, Clone, Copy)]
struct Study {
    /// The largest shift of the robust position estimate from its value without the fault.
    robust_shift: f64,
    /// The rms shift of the robust estimate.
    robust_rms: f64,
    /// The rms shift of the least-squares estimate.
    ls_shift: f64,
    /// Seeds where the faulty measurement has the lowest weight and is flagged.
    found: u64,
    /// Seeds where another measurement is flagged too.
    extra: u64,
}

fn fault_study(m: Measurement, fault: f64) -> [Study; 2] {
    let mut out = [Study::default(); 2];
    for seed in 0..SEEDS {
        let clean = noisy(&robot(), &mut StdRng::seed_from_u64(seed));
        let cable = (seed % 8) as usize;
        let mut z = clean;
        match m {
            Measurement::Length => z.length[cable] += fault,
            Measurement::Theta => z.theta[cable] += fault,
            Measurement::Phi => z.phi[cable] += fault,
        }
        let ls = solve(&z, Loss::Squared).0;
        let ls_clean = solve(&clean, Loss::Squared).0;
        let ls_shift = (ls.position - ls_clean.position).norm();
        for (k, loss) in [Loss::huber(), Loss::cauchy()].into_iter().enumerate() {
            let (pose, weights) = solve(&z, loss);
            let (pose_clean, _) = solve(&clean, loss);
            let shift = (pose.position - pose_clean.position).norm();
            let (worst_cable, worst_m, _) = weights.lowest().unwrap();
            let s = &mut out[k];
            s.found +=
                u64::from((worst_cable, worst_m) == (cable, m) && weights.flagged.get(cable, m));
            s.extra += u64::from(weights.flagged_count() > 1);
            s.robust_shift = s.robust_shift.max(shift);
            s.ls_shift += ls_shift * ls_shift / SEEDS as f64;
            s.robust_rms += shift * shift / SEEDS as f64;
        }
    }
    for s in &mut out {
        s.ls_shift = s.ls_shift.sqrt();
        s.robust_rms = s.robust_rms.sqrt();
    }
    out
}

/// The fault is the lowest weight and flagged at every seed, and least squares is pulled
/// by more than 3 σ-levels (rms). Cauchy's pull is below the σ-level (rms over the seeds:
/// at one seed, losing the faulty measurement's information moves an estimate by more),
/// with nothing else flagged; so is Huber's for a jumped angle.
fn check(m: Measurement, fault: f64) -> (f64, Study) {
    let level = sigma_level();
    let [huber, cauchy] = fault_study(m, fault);
    for (s, name) in [(huber, "huber"), (cauchy, "cauchy")] {
        eprintln!("{m:?} + {fault}: σ-level {level:.2e}, {name}: {s:?}");
        assert_eq!(s.found, SEEDS, "{name}: {s:?}");
        assert!(s.ls_shift > 3.0 * level, "{name}: {s:?}, σ-level {level}");
    }
    assert!(cauchy.robust_rms < level, "{cauchy:?}, σ-level {level}");
    assert_eq!(cauchy.extra, 0, "{cauchy:?}");
    (level, huber)
}

#[test]
fn a_jumped_angle_is_flagged_and_barely_moves_the_robust_estimate() {
    let (level, huber) = check(Measurement::Theta, 10f64.to_radians());
    assert!(huber.robust_rms < level, "{huber:?}, σ-level {level}");
    assert_eq!(huber.extra, 0, "{huber:?}");
}

/// Huber's linear tail keeps pulling with the force of a `k`σ residual. A length that the
/// other measurements check only weakly (on CoGiRo the other lengths and the angles
/// predict it to about 2.5 mm, 2.5σ) then still moves the estimate by several σ-levels:
/// about a fifth of least squares' pull (rms), where Cauchy's is below the σ-level (docs/conventions.md
/// §Robust loss).
#[test]
fn a_slipped_cable_is_flagged_and_barely_moves_the_robust_estimate() {
    let (level, huber) = check(Measurement::Length, 0.05);
    assert!(
        huber.robust_rms < 0.3 * huber.ls_shift,
        "{huber:?}, σ-level {level}"
    );
}

/// Without an outlier the robust estimates are least squares' to within the σ-level, and
/// nothing is flagged.
#[test]
fn without_outliers_robust_is_least_squares_within_the_noise() {
    let level = sigma_level();
    for seed in 0..SEEDS {
        let z = noisy(&robot(), &mut StdRng::seed_from_u64(seed));
        let ls = solve(&z, Loss::Squared).0;
        for loss in [Loss::huber(), Loss::cauchy()] {
            let (pose, weights) = solve(&z, loss);
            let d = (pose.position - ls.position).norm();
            assert!(d < level, "{loss:?} seed {seed}: {d} vs {level}");
            assert_eq!(weights.flagged_count(), 0, "{loss:?} seed {seed}");
        }
    }
}

/// The robust cost of `pose` (`Σ 2ρ(e)`), from the public residuals.
fn robust_cost(z: &Measurements<f64, 8>, loss: Loss<f64>, pose: &Pose<f64>) -> f64 {
    let r = robot().residuals(z, Method::Fusion, pose).unwrap();
    let mut c = 0.0;
    for i in 0..8 {
        for m in Measurement::ALL {
            c += r.get(i, m).map_or(0.0, |e| loss.cost(e));
        }
    }
    c
}

/// The IRLS fixed point is a stationary point of the robust cost: its gradient by central
/// differences is at rounding level there, and far from it at the least-squares pose.
#[test]
fn the_robust_pose_is_a_stationary_point_of_the_robust_cost() {
    let robot = robot();
    let mut z = noisy(&robot, &mut StdRng::seed_from_u64(7));
    z.length[3] += 0.05;
    let ls = solve(&z, Loss::Squared).0;
    for loss in [Loss::huber(), Loss::cauchy()] {
        let (pose, report, weights) = robot
            .solve_robust(&z, Method::Fusion, &start(), &options(loss))
            .unwrap();
        let gradient = |at: &Pose<f64>| {
            SVector::<f64, 6>::from_fn(|k, _| {
                let h = 1e-7;
                let mut d = SVector::<f64, 6>::zeros();
                d[k] = h;
                let plus = robust_cost(&z, loss, &robot.retract(at, &d));
                let minus = robust_cost(&z, loss, &robot.retract(at, &-d));
                (plus - minus) / (2.0 * h)
            })
        };
        let (g, g_ls) = (gradient(&pose).norm(), gradient(&ls).norm());
        assert!(
            g < 1e-4 * g_ls,
            "{loss:?}: {g} at the robust pose, {g_ls} at least squares"
        );
        // The report's cost is the robust cost; the weights are those of its residuals.
        assert!((report.cost - robust_cost(&z, loss, &pose)).abs() < 1e-9 * report.cost);
        let r = robot.residuals(&z, Method::Fusion, &pose).unwrap();
        assert_eq!(weights.length[3], loss.weight(r.length[3]));
        assert!(weights.length[3] < 0.1, "{loss:?}: {}", weights.length[3]);
    }
}

/// `Robot::solve` with a robust loss is `solve_robust`; the squared loss is plain
/// least squares with every weight 1.
#[test]
fn solve_dispatches_on_the_loss() {
    let robot = robot();
    let mut z = noisy(&robot, &mut StdRng::seed_from_u64(3));
    z.phi[5] += 0.2;
    for loss in [Loss::Squared, Loss::huber(), Loss::cauchy()] {
        let opts = options(loss);
        let (a, ra) = robot.solve(&z, Method::Fusion, &start(), &opts).unwrap();
        let (b, rb, w) = robot
            .solve_robust(&z, Method::Fusion, &start(), &opts)
            .unwrap();
        assert_eq!((a, ra), (b, rb));
        if loss == Loss::Squared {
            assert!(
                w.length
                    .iter()
                    .chain(&w.theta)
                    .chain(&w.phi)
                    .all(|&w| w == 1.0)
            );
            assert_eq!(w.flagged_count(), 0);
        } else {
            assert!(w.flagged.phi[5] && w.flagged_count() == 1, "{loss:?}");
        }
    }
    // From nothing: the cold solve refines its minimum with the loss.
    let cold = robot
        .solve_cold(&z, Method::Fusion, &options(Loss::cauchy()))
        .unwrap();
    let warm = solve(&z, Loss::cauchy()).0;
    assert!(cold.report.converged());
    assert!((cold.pose.position - warm.position).norm() < 1e-7);
}

#[test]
fn bad_loss_thresholds_are_typed_errors() {
    let robot = robot();
    let z = noisy(&robot, &mut StdRng::seed_from_u64(1));
    for loss in [
        Loss::Huber(0.0),
        Loss::Huber(-1.0),
        Loss::Huber(f64::INFINITY),
        Loss::Cauchy(f64::NAN),
        Loss::Cauchy(-0.0),
    ] {
        let opts = options(loss);
        assert_eq!(
            robot.solve(&z, Method::Fusion, &start(), &opts),
            Err(CoreError::InvalidLoss)
        );
        assert_eq!(
            robot
                .solve_robust(&z, Method::Fusion, &start(), &opts)
                .err(),
            Some(CoreError::InvalidLoss)
        );
        assert_eq!(
            robot.solve_cold(&z, Method::Fusion, &opts).err(),
            Some(CoreError::InvalidLoss)
        );
    }
}
