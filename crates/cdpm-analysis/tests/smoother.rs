//! The fixed-interval smoother on simulated 1 kHz logs: accuracy against the filter with a
//! bound from the steady-state theory of the constant-velocity model, covariances that
//! only shrink, segments at re-initialisations, and refused samples stepped over.

mod support {
    pub mod tracking_sim;
}

use cdpm_analysis::Readings;
use cdpm_analysis::{BatchInput, DynRobot, FilterOutput};
use cdpm_core::nalgebra::Vector3;
use cdpm_core::{FilterOptions, FilterStatus, Method, SolverOptions};
use support::tracking_sim::{COGIRO, Dropouts, Parabola, coordinates, robot, simulate};

const PERIOD: f64 = 1e-3;

/// σ of the per-sample fused position per axis: the fusion's covariance at a pose of the
/// motion, noise-free.
fn fused_sigma(robot: &DynRobot, x: &[f64]) -> Vec<f64> {
    let h = robot.measure(x).unwrap();
    let m = robot.cables();
    let pick = |c: usize| (0..m).map(|i| h[3 * i + c]).collect::<Vec<_>>();
    let (l, th, ph) = (pick(0), pick(1), pick(2));
    let input = BatchInput {
        readings: Readings {
            samples: 1,
            lengths: Some(&l),
            theta: Some(&th),
            phi: Some(&ph),
            attitude: None,
            tilt: None,
        },
        x0: x,
        warm_start: false,
        method: Method::Fusion,
        options: SolverOptions::default(),
    };
    let out = robot.estimate(&input).unwrap();
    let n = robot.dof();
    (0..3).map(|k| out.covariance[k * n + k].sqrt()).collect()
}

/// Steady state of the constant-velocity model on a double integrator per coordinate,
/// white acceleration of density `q`, per-sample estimates of variance `σ²` every `T`
/// (`r = σ² T`): the filter's position variance is `√2 q^¼ r^¾`, the smoother's (forward
/// and backward filters combined, their cross-covariances of opposite sign)
/// `q^¼ r^¾ / (2√2)`, a quarter of it. A constant acceleration leaves the filter a lag and
/// the smoother none (a cubic smoothing spline reproduces a parabola).
fn smoother_theory(sigma: &[f64], q: f64) -> f64 {
    sigma
        .iter()
        .map(|s| q.powf(0.25) * (s * s * PERIOD).powf(0.75) / (2.0 * 2f64.sqrt()))
        .sum::<f64>()
        .sqrt()
}

fn trace(out: &FilterOutput, k: usize, n: usize) -> f64 {
    let n2 = 2 * n;
    (0..n)
        .map(|i| out.covariance[k * n2 * n2 + i * n2 + i])
        .sum()
}

#[test]
fn cogiro_smoother_beats_the_filter_as_theory_predicts() {
    let robot = robot(COGIRO);
    let motion = Parabola::cogiro();
    let samples = 1500;
    let none = Dropouts {
        p_drop: 0.0,
        gap: 0..0,
    };
    let log = simulate(
        &robot,
        &motion,
        samples,
        PERIOD,
        &none,
        0x9e37_79b9_7f4a_7c15,
    );
    let input = log.filter_input(FilterOptions::default());
    let filtered = robot.filter(&input).unwrap();
    let smoothed = robot.smooth(&input).unwrap();
    // The smoother's first and last samples see one side only: count the interior.
    let interior = 200..samples - 200;
    let (f_rms, _) = log.position_rms(&filtered.poses, 6, 3, interior.clone());
    let (s_rms, missing) = log.position_rms(&smoothed.poses, 6, 3, interior.clone());
    assert_eq!(missing, 0);
    let x_mid = coordinates(robot.model(), &motion.pose(0.75));
    let sigma = fused_sigma(&robot, &x_mid);
    let theory = smoother_theory(&sigma, cdpm_core::DEFAULT_LINEAR_ACCELERATION.powi(2));
    eprintln!("cogiro: filter rms {f_rms:.6}, smoother rms {s_rms:.6}, theory {theory:.6}");
    // The errors decorrelate over 1/ω (ω = (q/r)^¼ ≈ 60 rad/s here): about 70 times in
    // the interior's 1.1 s, so the rms is within about ±10 % of its expectation; 1.5×
    // leaves room for the theory's linearisation at one pose.
    assert!(
        s_rms < 1.5 * theory,
        "smoother rms {s_rms} vs theory {theory}"
    );
    // Theory: half the filter's noise alone; the filter's lag only widens the gap.
    assert!(
        s_rms < 0.7 * f_rms,
        "smoother rms {s_rms} vs filter {f_rms}"
    );
    // Same segment, same flags: status, used and rejected are the filter's.
    assert_eq!(smoothed.status, filtered.status);
    assert_eq!(smoothed.rejected, filtered.rejected);
    // Covariances only shrink: each sample adds the later samples' information.
    for k in 0..samples {
        let (s, f) = (trace(&smoothed, k, 6), trace(&filtered, k, 6));
        assert!(s <= f * (1.0 + 1e-9), "sample {k}: {s} > {f}");
    }
    // The last sample is the filter's; the smoother's σ says what its error is.
    let last = samples - 1;
    assert_eq!(
        smoothed.poses[last * 6..],
        filtered.poses[last * 6..],
        "last sample"
    );
    let mean_var: f64 = interior
        .clone()
        .map(|k| pos_trace(&smoothed, k, 6))
        .sum::<f64>()
        / interior.len() as f64;
    let ratio = mean_var.sqrt() / s_rms;
    assert!(
        ratio > 0.7 && ratio < 1.4,
        "smoother σ {} vs rms {s_rms}",
        mean_var.sqrt()
    );
}

/// Trace of the position block of the pose covariance.
fn pos_trace(out: &FilterOutput, k: usize, n: usize) -> f64 {
    let n2 = 2 * n;
    (0..3)
        .map(|i| out.covariance[k * n2 * n2 + i * n2 + i])
        .sum()
}

#[test]
fn segments_restart_at_reinitialisation_and_refused_samples_are_stepped_over() {
    let robot = robot(COGIRO);
    let motion = Parabola::cogiro();
    let samples = 400;
    let drop = Dropouts {
        p_drop: 0.01,
        gap: 150..180,
    };
    let mut log = simulate(&robot, &motion, samples, PERIOD, &drop, 5);
    // A jump of 1.5 m from sample 250 (a spliced log): the filter rejects, then restarts.
    let m = robot.cables();
    let mut shifted = motion;
    shifted.p0 += Vector3::new(1.5, 0.0, 0.0);
    let late = simulate(&robot, &shifted, samples, PERIOD, &drop, 6);
    for k in 250..samples {
        for i in 0..m {
            let j = k * m + i;
            log.lengths[j] = late.lengths[j];
            log.phi[j] = late.phi[j];
            log.theta.as_mut().unwrap()[j] = late.theta.as_ref().unwrap()[j];
        }
        log.truth[k] = late.truth[k].clone();
    }
    // Sample 300 goes back in time: refused, NaN, and the chain goes on around it.
    log.times[300] = 0.0;
    let input = log.filter_input(FilterOptions::default());
    let filtered = robot.filter(&input).unwrap();
    let smoothed = robot.smooth(&input).unwrap();
    assert!(filtered.errors[300].is_some() && smoothed.errors[300].is_some());
    assert!(smoothed.poses[300 * 6..301 * 6].iter().all(|v| v.is_nan()));
    let restart = filtered
        .status
        .iter()
        .position(|s| *s == Some(FilterStatus::Reinitialised))
        .expect("the filter restarts after the jump");
    assert!((250..260).contains(&restart), "restart at {restart}");
    // The sample before a restart ends its segment: the filter's estimate, unchanged.
    let k = restart - 1;
    assert_eq!(
        smoothed.poses[k * 6..k * 6 + 6],
        filtered.poses[k * 6..k * 6 + 6]
    );
    // Both segments are smoothed: through the gap and the refused sample, better than the
    // filter, everywhere finite.
    let (f1, _) = log.position_rms(&filtered.poses, 6, 3, 50..240);
    let (s1, _) = log.position_rms(&smoothed.poses, 6, 3, 50..240);
    let (f2, _) = log.position_rms(&filtered.poses, 6, 3, restart + 40..samples - 30);
    let (s2, miss) = log.position_rms(&smoothed.poses, 6, 3, restart + 40..samples - 30);
    eprintln!("segments: filter {f1:.6} {f2:.6}, smoother {s1:.6} {s2:.6}");
    assert_eq!(miss, 1);
    assert!(s1 < f1 && s2 < f2, "{s1} vs {f1}, {s2} vs {f2}");
    // In the gap the smoother interpolates between both sides: far better than the
    // filter's prediction, whose error grows through it.
    let (fg, _) = log.position_rms(&filtered.poses, 6, 3, 150..180);
    let (sg, _) = log.position_rms(&smoothed.poses, 6, 3, 150..180);
    assert!(sg < 0.7 * fg, "gap: smoother {sg} vs filter {fg}");
}
