//! `DynRobot::estimate` reports each estimate's normalised residuals and measurement count,
//! and `DynRobot::fits` runs the core's χ² test on them: exact measurements fit, one length
//! off by 20 σ does not, and it is that length that fits worst.

use cdpm_analysis::Readings;
use cdpm_analysis::{BatchInput, DynRobot, RobotDescription};
use cdpm_core::{Measurement, Method, SolverOptions};

const ROBOT: &str = r#"
name = "four cables"
model = "planar_point"
sigma_length = 0.01
sigma_angle = 0.0349

[[cable]]
anchor = [0.0, 0.0]

[[cable]]
anchor = [1.0, 0.0]

[[cable]]
anchor = [1.0, -1.0]

[[cable]]
anchor = [0.0, -1.0]
"#;

#[test]
fn residuals_name_the_measurement_that_does_not_fit() {
    let robot = DynRobot::new(RobotDescription::from_toml_str(ROBOT, "four").unwrap()).unwrap();
    let m = robot.cables();
    let pose = [0.4, -0.55];
    let h = robot.measure(&pose).unwrap();
    let lengths: Vec<f64> = (0..m).map(|i| h[3 * i]).collect();
    let phi: Vec<f64> = (0..m).map(|i| h[3 * i + 2]).collect();
    let mut bad = lengths.clone();
    bad[2] += 0.2; // cable 3, 20 σ
    let both = [lengths, bad].concat();
    let phis = [phi.clone(), phi].concat();
    let input = BatchInput {
        readings: Readings {
            samples: 2,
            lengths: Some(&both),
            theta: None,
            phi: Some(&phis),
            attitude: None,
            tilt: None,
        },
        x0: &[0.5, -0.5],
        warm_start: false,
        method: Method::Fusion,
        options: SolverOptions::default(),
    };
    let out = robot.estimate(&input).unwrap();
    assert_eq!(out.residuals.len(), 2 * 3 * m);
    assert_eq!(out.measurements, vec![8, 8]);
    // Exact: residuals zero, θ (a planar robot has none) NaN, the χ² test passed.
    assert!(out.converged(0) && robot.fits(&out, 0, 0.999));
    for i in 0..m {
        assert!(out.residuals[3 * i].abs() < 1e-6);
        assert!(out.residuals[3 * i + 1].is_nan());
    }
    // One length 20 σ off: still a converged estimate, which does not fit, and the worst
    // residual is that length's.
    assert!(out.converged(1));
    assert!(!robot.fits(&out, 1, 0.999));
    let (cable, sensor, r) = out.worst_residual(1, m).unwrap();
    assert_eq!((cable, sensor), (2, Measurement::Length));
    assert!(r > 5.0, "{r}");
    // Out of range: not an estimate.
    assert!(!robot.fits(&out, 2, 0.999) && out.worst_residual(2, m).is_none());
}
