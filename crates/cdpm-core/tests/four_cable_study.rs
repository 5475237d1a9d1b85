//! The 4-cable, 6-DOF suspended robot with 3 cm swivel pulleys and an AHRS
//! (`catalog::four_cable_pulleys`), simulated with the errors of a real one: Gaussian
//! noise of 1 mm on lengths, 0.1° on swivel angles, 0.5° per axis on the attitude, and a
//! constant zero offset on every length encoder, known from calibration.
//!
//! Four estimators fuse lengths and swivel angles: with the point-anchor model or the
//! pulley-aware one, each with and without the attitude sensor. The point-anchor model's
//! length offsets absorb, on top of the encoder offsets, the mean of its own length error
//! over the test poses — the best that an offset calibration of that model could do. The
//! pulley-aware estimate with attitude must be the most accurate in position and in
//! orientation, and its rms error within a factor 1.5 of what its covariance predicts.
//! `docs/real-robots.md` quotes the table this test prints
//! (`cargo test -p cdpm-core --test four_cable_study -- --nocapture`).

#![allow(clippy::needless_range_loop)]

use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{Measurements, Method, Pose, Robot, SolverOptions, catalog};

const POSES: usize = 400;
const DEG: f64 = std::f64::consts::PI / 180.0;

#[path = "support/rng.rs"]
mod rng;
use rng::Xorshift as Normal;

struct Errors {
    position: Vec<f64>,
    orientation: Vec<f64>,
    /// Predicted squared errors: traces of the covariance's position and rotation blocks.
    predicted_position: Vec<f64>,
    predicted_orientation: Vec<f64>,
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn mean_sqrt(v: &[f64]) -> f64 {
    (v.iter().sum::<f64>() / v.len() as f64).sqrt()
}

fn solve_all(
    robot: &Robot<f64, 4, 6>,
    samples: &[(Pose<f64>, Measurements<f64, 4>)],
    offsets: &[f64; 4],
) -> Errors {
    let mut out = Errors {
        position: vec![],
        orientation: vec![],
        predicted_position: vec![],
        predicted_orientation: vec![],
    };
    for (truth, raw) in samples {
        let mut z = *raw;
        for i in 0..4 {
            z.length[i] -= offsets[i];
        }
        // A warm start one control period away: 5 mm and 0.5° off the truth.
        let start = truth.retract(
            &Vector3::new(0.005, -0.003, 0.004),
            &Vector3::new(0.5 * DEG, -0.3 * DEG, 0.4 * DEG),
        );
        let (pose, report) = robot
            .solve(&z, Method::Fusion, &start, &SolverOptions::default())
            .expect("solvable sample");
        assert!(report.converged(), "{report:?}");
        let cov = report
            .covariance
            .expect("covariance at a converged estimate");
        out.position.push((pose.position - truth.position).norm());
        out.orientation
            .push(pose.orientation.angle_to(&truth.orientation));
        out.predicted_position
            .push(cov[(0, 0)] + cov[(1, 1)] + cov[(2, 2)]);
        out.predicted_orientation
            .push(cov[(3, 3)] + cov[(4, 4)] + cov[(5, 5)]);
    }
    out
}

#[test]
fn pulley_aware_fusion_with_attitude_is_best_and_as_predicted() {
    let truth_robot = catalog::four_cable_pulleys::<f64>().unwrap();
    let point = truth_robot.with_pulleys([0.0; 4]).unwrap();
    let mut rng = Normal(0x2545_F491_4F6C_DD1D);
    // Encoder zero offsets, known from calibration.
    let encoder = [0.412, -0.137, 0.905, 0.268];
    let mut poses = Vec::with_capacity(POSES);
    for _ in 0..POSES {
        let u = |rng: &mut Normal, lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
        let p = Vector3::new(
            u(&mut rng, -0.6, 0.6),
            u(&mut rng, -0.6, 0.6),
            u(&mut rng, 0.3, 1.2),
        );
        let w = Vector3::new(
            u(&mut rng, -5.0, 5.0),
            u(&mut rng, -5.0, 5.0),
            u(&mut rng, -10.0, 10.0),
        ) * DEG;
        poses.push(Pose {
            position: p,
            orientation: UnitQuaternion::from_scaled_axis(w),
        });
    }
    let mut samples = Vec::with_capacity(POSES);
    let mut model_error = [0.0; 4];
    for truth in &poses {
        let mut z = truth_robot.measure(truth).unwrap();
        let zp = point.measure(truth).unwrap();
        for i in 0..4 {
            model_error[i] += (z.length[i] - zp.length[i]) / POSES as f64;
            z.length[i] += encoder[i] + 0.001 * rng.normal();
            z.theta[i] += 0.1 * DEG * rng.normal();
        }
        let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * (0.5 * DEG);
        let sensed = truth.orientation * UnitQuaternion::from_scaled_axis(noise);
        z.set_attitude(sensed.scaled_axis().into());
        samples.push((*truth, z));
    }
    let mut point_offsets = encoder;
    for i in 0..4 {
        point_offsets[i] += model_error[i];
    }
    let cases = [
        (
            "point anchors, no attitude",
            point.with_attitude(None).unwrap(),
            point_offsets,
        ),
        ("point anchors + attitude", point, point_offsets),
        (
            "pulley-aware, no attitude",
            truth_robot.with_attitude(None).unwrap(),
            encoder,
        ),
        ("pulley-aware + attitude", truth_robot, encoder),
    ];
    println!("| estimator | position rms [mm] | orientation rms [°] | predicted [mm] / [°] |");
    println!("|---|---|---|---|");
    let mut results = vec![];
    for (name, robot, offsets) in &cases {
        let e = solve_all(robot, &samples, offsets);
        let (p, o) = (rms(&e.position), rms(&e.orientation));
        let (pp, po) = (
            mean_sqrt(&e.predicted_position),
            mean_sqrt(&e.predicted_orientation),
        );
        println!(
            "| {name} | {:.2} | {:.3} | {:.2} / {:.3} |",
            p * 1e3,
            o / DEG,
            pp * 1e3,
            po / DEG
        );
        results.push((p, o, pp, po));
    }
    println!(
        "point-anchor length error absorbed by the offsets [mm]: {:.1} {:.1} {:.1} {:.1}",
        model_error[0] * 1e3,
        model_error[1] * 1e3,
        model_error[2] * 1e3,
        model_error[3] * 1e3
    );
    let (p, o, pp, po) = results[3];
    for (k, r) in results.iter().take(3).enumerate() {
        assert!(
            p < r.0,
            "position: pulley + attitude {p} vs {} {}",
            cases[k].0,
            r.0
        );
        assert!(
            o < r.1,
            "orientation: pulley + attitude {o} vs {} {}",
            cases[k].0,
            r.1
        );
    }
    // Within 1.5× of the covariance's prediction, either way.
    assert!(
        p <= 1.5 * pp && pp <= 1.5 * p,
        "position rms {p} vs predicted {pp}"
    );
    assert!(
        o <= 1.5 * po && po <= 1.5 * o,
        "orientation rms {o} vs predicted {po}"
    );
}
