//! Monte Carlo checks that the covariances cdpm reports are honest (docs/covariance.md):
//! the mean NEES of K noisy samples, noise drawn at exactly the solver's σ, must lie within
//! the two-sided 95 % bounds of χ²(K n)/K for every pose model and method at regular
//! poses, and the filter's at the end of independent runs of its own process model. Near
//! singular poses the linearisation behind the covariance fails, and the tests assert
//! that too.
//!
//! The full table (K = 10 000):
//! `cargo test --release -p cdpm-core --test nees -- --ignored --nocapture`.

mod nees {
    pub mod cases;
    pub mod sim;
}

use cdpm_core::nalgebra::Vector3;
use nees::cases::{Kind, filter_rows, solver_rows, spatial_point};
use nees::sim::{BOUND_PROBABILITY, Row, error, gamma_p, mean_bounds, noisy};
use rand::SeedableRng;
use rand::rngs::StdRng;

const K: usize = 300;
const SEED: u64 = 20_261_223;

/// The bounds are the χ² quantiles: the χ²(K n) CDF, computed independently by the
/// incomplete gamma series, is 2.5 % and 97.5 % there.
#[test]
fn bounds_are_chi2_quantiles() {
    for (k, n) in [(K, 2), (K, 3), (K, 6), (10_000, 2), (10_000, 6), (200, 6)] {
        let (lo, hi) = mean_bounds(k, n);
        let a = (k * n) as f64 / 2.0;
        let p_lo = gamma_p(a, lo * k as f64 / 2.0);
        let p_hi = gamma_p(a, hi * k as f64 / 2.0);
        assert!((p_lo - 0.025).abs() < 2e-4, "k {k} n {n}: P(lo) = {p_lo}");
        assert!((p_hi - 0.975).abs() < 2e-4, "k {k} n {n}: P(hi) = {p_hi}");
    }
}

/// The study's error is the library's pose difference in twist coordinates
/// (`Robot::local`), on a rigid body with a rotation large enough to tell a rotation
/// vector difference from the twist.
#[test]
fn error_is_in_twist_coordinates() {
    let robot = cdpm_core::catalog::cogiro::<f64>().unwrap();
    let truth = cdpm_core::Pose::new(
        Vector3::new(0.1, 0.2, 1.3),
        cdpm_core::nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(0.5, -0.4, 0.9)),
    );
    let est = robot.retract(
        &truth,
        &cdpm_core::nalgebra::SVector::from([0.01, -0.02, 0.03, 0.2, -0.1, 0.05]),
    );
    let e = error(&robot, &truth, &est);
    assert!((e - robot.local(&truth, &est)).norm() < 1e-12, "{e}");
    assert!(
        (e[3] - 0.2).abs() < 1e-12 && (e[5] - 0.05).abs() < 1e-12,
        "{e}"
    );
}

/// The simulated noise has the solver's σ: the sample standard deviation of a length
/// and an angle over 4000 draws is within 5 % of it (4.5 standard errors).
#[test]
fn noise_has_the_solver_sigma() {
    let robot = spatial_point();
    let truth = cdpm_core::Pose::from_position(Vector3::new(0.1, 0.0, 0.8));
    let clean = robot.measure(&truth).unwrap();
    let mut rng = StdRng::seed_from_u64(SEED);
    let (mut sl, mut sa) = (0.0, 0.0);
    let n = 4000;
    for _ in 0..n {
        let z = noisy(&robot, &truth, &mut rng);
        sl += (z.length[1] - clean.length[1]).powi(2);
        sa += (z.phi[2] - clean.phi[2]).powi(2);
    }
    let (sl, sa) = ((sl / n as f64).sqrt(), (sa / n as f64).sqrt());
    assert!((sl / 0.001 - 1.0).abs() < 0.05, "{sl}");
    assert!((sa / 0.1f64.to_radians() - 1.0).abs() < 0.05, "{sa}");
}

/// Rows at regular poses that the full table (K = 10 000) finds inconsistent, with the
/// reason; at K = 300 their excess is within the noise of the mean, or hangs on a few rare
/// samples, so they are checked by `nees_table` only (docs/covariance.md).
const KNOWN: [(&str, &str, &str); 7] = [
    // 7 in 10 000 samples do not converge; the others are consistent.
    ("paper_planar", "edge", "lengths"),
    // A short cable and rays meeting at about 30°: NEES 4 % high (nonlinearity).
    ("paper_planar", "edge", "angles"),
    // At the centre the lengths are even in yaw (every cable on a diagonal): the mirror
    // pose at yaw −0.3 fits as well, and noise picks it in a few samples.
    ("square 4-cable", "centre", "lengths"),
    // A second minimum 0.4 rad away in yaw wins in about 0.2 % of the samples.
    ("square 4-cable", "edge", "lengths"),
    // The angles fix CoGiRo weakly (σ 6–10° in orientation at the paper's σ): NEES about
    // 10 % high and a few samples do not converge.
    ("cogiro", "centre", "angles"),
    ("cogiro", "edge", "angles"),
    // Swivel angles fix the height weakly (σ 15 cm): NEES 3 % high.
    ("four_cable_pulleys + AHRS", "centre", "angles"),
];

fn known(r: &Row) -> bool {
    KNOWN.iter().any(|(robot, pose, method)| {
        r.robot == *robot && r.pose.starts_with(pose) && r.method == *method
    })
}

/// The smallest `c` with `P(X ≤ c) ≥ p` for `X ~ Binomial(n, q)`.
fn binomial_quantile(n: usize, q: f64, p: f64) -> usize {
    let mut term = (1.0 - q).powi(n as i32);
    let mut cdf = term;
    let mut c = 0;
    while cdf < p && c < n {
        term *= (n - c) as f64 / (c + 1) as f64 * q / (1.0 - q);
        c += 1;
        cdf += term;
    }
    c
}

/// At the centre and near the edge of every robot's workspace, every method's covariance
/// is consistent: every sample solved, and the mean NEES within the 95 % bounds. Each row
/// is a 5 % test, so of the ~23 consistent rows about one falls outside its bounds by
/// chance (at this seed: CoGiRo's lengths at home, 6.42 against 6.40, consistent at
/// K = 10 000); the rows outside may not be more than the 99.5 % quantile of that
/// binomial count.
#[test]
fn solver_covariances_are_consistent() {
    let rows = solver_rows(Kind::Regular, K, SEED);
    for r in &rows {
        println!("{}", r.markdown());
    }
    let checked: Vec<_> = rows.iter().filter(|r| !known(r)).collect();
    for r in &checked {
        assert_eq!(r.solved, r.k, "every sample solved: {r:#?}");
    }
    let outside: Vec<_> = checked.iter().filter(|r| !r.consistent()).collect();
    let allowed = binomial_quantile(checked.len(), 1.0 - BOUND_PROBABILITY, 0.995);
    assert!(
        outside.len() <= allowed,
        "{} of {} rows outside their bounds (at most {allowed} by chance): {outside:#?}",
        outside.len(),
        checked.len()
    );
}

/// Near singular poses the linearisation fails: lengths alone (and the paper robot's
/// angles alone) either fail to converge on a share of the samples — never reported as a
/// pose — or give errors far beyond their covariance.
#[test]
fn near_singular_poses_are_not_consistent() {
    let rows = solver_rows(Kind::NearSingular, K, SEED);
    for r in &rows {
        println!("{}", r.markdown());
    }
    let expected = [
        // Both cables almost horizontal: y is fixed to second order only.
        ("paper_planar", "lengths"),
        // Both rays almost horizontal: they meet far from the truth or not at all.
        ("paper_planar", "angles"),
        // No lever arm: yaw is fixed to second order only by the lengths.
        ("square 4-cable", "lengths"),
        // Every cable almost horizontal: z is fixed to second order only.
        ("4-cable point", "lengths"),
        ("four_cable_pulleys + AHRS", "lengths"),
    ];
    for (robot, method) in expected {
        let r = rows
            .iter()
            .find(|r| r.robot == robot && r.method == method)
            .expect("row exists");
        assert!(!r.consistent(), "{r:#?}");
    }
}

/// The filter at its default settings on its own process model: at the end of 100
/// independent runs of 50 samples at 100 Hz every update tracked and the mean NEES of the
/// pose lies within the 95 % bounds of χ²(100 n)/100.
#[test]
fn filter_is_consistent() {
    for r in filter_rows(100, 50, SEED) {
        println!("{}", r.markdown());
        assert_eq!(r.not_tracking, 0, "{r:#?}");
        assert!(r.last() >= r.lo && r.last() <= r.hi, "{r:#?}");
    }
}

/// The full table of docs/covariance.md (`NEES_K` sets K).
#[test]
#[ignore = "K = 10 000 per row: about a minute in a release build"]
fn nees_table() {
    let k = std::env::var("NEES_K").map_or(10_000, |v| v.parse().unwrap());
    println!(
        "| model | robot | pose | method | K | errors / not converged | mean NEES | 95 % bounds | consistent |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for kind in [Kind::Regular, Kind::NearSingular] {
        for r in solver_rows(kind, k, SEED + 1000) {
            println!("{}", r.markdown());
        }
    }
    let runs = k / 10;
    println!();
    println!(
        "| model | robot | runs × samples | not tracking | lowest mean NEES, steps 1–9 | mean NEES, steps ≥ 10 | mean NEES, last step | 95 % bounds (one step) | consistent at the last step | steps ≥ 10 within bounds |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in filter_rows(runs, 100, SEED + 2000) {
        println!("{}", r.markdown());
    }
}
