//! `Robot::residuals`: zero at the pose that produced the measurements, and the one
//! measurement that was disturbed is the worst.

use cdpm_core::nalgebra::Vector3;
use cdpm_core::{Measurement, Method, Pose, catalog};

#[test]
fn residuals_find_the_disturbed_measurement() {
    let robot = catalog::cogiro::<f64>().unwrap();
    let truth = Pose::from_position(Vector3::new(0.3, -0.2, 1.1));
    let mut z = robot.measure(&truth).unwrap();
    let r = robot.residuals(&z, Method::Fusion, &truth).unwrap();
    assert!(r.cost() < 1e-20, "cost at the truth: {}", r.cost());
    let sigma = robot.sensors()[5].length.unwrap();
    z.length[5] += 6.0 * sigma;
    let r = robot.residuals(&z, Method::Fusion, &truth).unwrap();
    let (cable, m, value) = r.worst().unwrap();
    assert_eq!((cable, m), (5, Measurement::Length));
    assert!((value - 6.0).abs() < 1e-9, "normalised residual {value}");
    // The angles-only estimator does not use the length: it is not in its residuals.
    let r = robot.residuals(&z, Method::Angles, &truth).unwrap();
    assert_eq!(r.get(5, Measurement::Length), None);
    assert!(r.cost() < 1e-20);
    // Angles are wrapped: a reading 2π away is the same reading.
    let mut z2 = robot.measure(&truth).unwrap();
    z2.phi[2] += 2.0 * core::f64::consts::PI;
    let r = robot.residuals(&z2, Method::Fusion, &truth).unwrap();
    assert!(r.get(2, Measurement::Phi).unwrap().abs() < 1e-9);
    // A missing reading is not a residual; a non-finite reading in use is an error.
    z2.mask.set(0, Measurement::Theta, false).unwrap();
    assert_eq!(
        robot
            .residuals(&z2, Method::Fusion, &truth)
            .unwrap()
            .get(0, Measurement::Theta),
        None
    );
    z2.set(1, Measurement::Theta, f64::NAN).unwrap();
    assert!(robot.residuals(&z2, Method::Fusion, &truth).is_err());
}
