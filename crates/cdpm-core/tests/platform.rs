//! Platform sensors (conventions: Attitude and tilt): their rows against finite
//! differences, the inclinometer against nalgebra's Euler angles, and the sensor
//! combinations of a 4-cable, 6-DOF suspended robot with swivel pulleys.

mod common;

use cdpm_core::nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use cdpm_core::{
    AttitudeSensor, CoreError, Measurements, Method, PlatformSensor, Pose, PoseModel, Robot,
    SolverOptions, TiltSensor, wrap_angle,
};
use proptest::prelude::*;

/// Anchors at the corners of a 2.1 × 2.3 m rectangle 1.8 m high, attachments ±7.5 cm,
/// 3 cm swivel pulleys.
fn four_cable() -> Robot<f64, 4, 6> {
    let (x, y, h, a) = (1.05, 1.15, 1.8, 0.075);
    Robot::spatial_rigid(
        [[-x, -y, h], [x, -y, h], [x, y, h], [-x, y, h]],
        [[-a, -a, 0.0], [a, -a, 0.0], [a, a, 0.0], [-a, a, 0.0]],
    )
    .unwrap()
    .with_pulleys([0.03; 4])
    .unwrap()
}

fn attitude(mount: UnitQuaternion<f64>) -> Option<AttitudeSensor<f64>> {
    Some(AttitudeSensor {
        sigma: [0.01, 0.01, 0.02],
        mount,
    })
}

fn tilt(mount: UnitQuaternion<f64>) -> Option<TiltSensor<f64>> {
    Some(TiltSensor {
        sigma: [0.005, 0.005],
        mount,
    })
}

fn quat() -> impl Strategy<Value = UnitQuaternion<f64>> {
    common::vec3().prop_map(|v| UnitQuaternion::from_scaled_axis(v * 0.5))
}

/// The attitude residual by the plain formulas: nalgebra's `scaled_axis` and the inverse
/// right Jacobian `1 + ½[e]× + (1/θ² − (1 + cos θ)/(2θ sin θ)) [e]×²` with `sin_cos` (its
/// series 1/12 + θ²/720 below θ² = 1e-8), times `Qᵀ`.
fn plain_attitude_residual(
    measured: &UnitQuaternion<f64>,
    q: &UnitQuaternion<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    let e = (measured.inverse() * q).scaled_axis();
    let t2 = e.norm_squared();
    let c = if t2 < 1e-8 {
        1.0 / 12.0 + t2 / 720.0
    } else {
        let t = t2.sqrt();
        let (s, co) = t.sin_cos();
        1.0 / t2 - (1.0 + co) / (2.0 * t * s)
    };
    let k = e.cross_matrix();
    let jr_inv = Matrix3::identity() + k * 0.5 + k * k * c;
    (e, jr_inv * q.inverse().to_rotation_matrix().into_inner())
}

/// Weighted residuals `w (z − h)` of the platform rows at `pose`.
fn residuals(robot: &Robot<f64, 4, 6>, z: &Measurements<f64, 4>, pose: &Pose<f64>) -> Vec<f64> {
    let rows = robot.platform_rows(z, pose).unwrap();
    (0..rows.rows).map(|k| rows.r[k]).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// `w ∂h/∂δω` of every platform row is minus the derivative of its weighted residual,
    /// by central differences on the manifold.
    #[test]
    fn platform_rows_match_finite_differences(
        q in quat(), reading in quat(), m1 in quat(), m2 in quat(), roll in -1.0..1.0f64,
    ) {
        let robot = four_cable().with_attitude(attitude(m1)).unwrap().with_tilt(tilt(m2)).unwrap();
        let pose = Pose { position: Vector3::new(0.1, -0.2, 0.8), orientation: q };
        let mut z = robot.measure(&Pose { orientation: reading, ..pose }).unwrap();
        z.tilt[0] = wrap_angle(z.tilt[0] + roll);
        let rows = robot.platform_rows(&z, &pose).unwrap();
        prop_assert_eq!(rows.rows, 5);
        // Away from the log's cut at π, where the residual jumps.
        let e: f64 = (0..3).map(|k| (rows.r[k] * [0.01, 0.01, 0.02][k]).powi(2)).sum::<f64>().sqrt();
        prop_assume!(e < 3.0);
        let h = 1e-6;
        for axis in 0..3 {
            let mut dw = Vector3::zeros();
            dw[axis] = h;
            let plus = residuals(&robot, &z, &pose.retract(&Vector3::zeros(), &dw));
            let minus = residuals(&robot, &z, &pose.retract(&Vector3::zeros(), &-dw));
            for k in 0..5 {
                let fd = -(wrap_angle((plus[k] - minus[k]) * [0.01, 0.01, 0.02, 0.005, 0.005][k])
                    / [0.01, 0.01, 0.02, 0.005, 0.005][k]) / (2.0 * h);
                let a = rows.a[(k, axis)];
                prop_assert!((a - fd).abs() < 1e-5 * (1.0 + a.abs()), "row {k} axis {axis}: {a} vs {fd}");
            }
        }
    }

    /// The inclinometer reads the roll and pitch of nalgebra's z–y–x Euler angles of its
    /// own frame; the attitude sensor reads the rotation vector of its own frame.
    #[test]
    fn readings_are_those_of_the_sensor_frame(q in quat(), m in quat()) {
        let robot = four_cable().with_attitude(attitude(m)).unwrap().with_tilt(tilt(m)).unwrap();
        let pose = Pose { position: Vector3::new(0.0, 0.0, 0.8), orientation: q };
        let z = robot.measure(&pose).unwrap();
        let sensor: Rotation3<f64> = (q * m).to_rotation_matrix();
        let (roll, pitch, _) = sensor.euler_angles();
        prop_assert!((z.tilt[0] - roll).abs() < 1e-12 && (z.tilt[1] - pitch).abs() < 1e-12);
        let back = UnitQuaternion::from_scaled_axis(Vector3::from(z.attitude));
        prop_assert!(back.angle_to(&(q * m)) < 1e-12);
        prop_assert!(z.mask.attitude && z.mask.tilt);
        let res = robot.residuals(&z, Method::Fusion, &pose).unwrap();
        prop_assert!(res.cost() < 1e-20);
    }

    /// The attitude residual's half-angle closed form agrees with the plain formulas, at
    /// turns of up to 3 rad and at small ones on both sides of the series' threshold.
    #[test]
    fn attitude_residual_matches_the_plain_formulas(
        q in quat(), m in quat(), d in common::vec3(), scale in -9.0..0.0f64,
    ) {
        let sensor = AttitudeSensor { sigma: [0.01; 3], mount: m };
        let near = q * UnitQuaternion::from_scaled_axis(d * 10f64.powf(scale));
        for measured in [m, near] {
            let (e, j) = sensor.residual(&measured, &q);
            let (pe, pj) = plain_attitude_residual(&measured, &q);
            prop_assert!((e - pe).norm() <= 1e-14 * (1.0 + pe.norm()), "{e} {pe}");
            prop_assert!((j - pj).norm() <= 1e-12 * pj.norm(), "{j} {pj}");
        }
    }

    /// From noise-free readings, every observable sensor combination of the 4-cable robot
    /// returns the pose that made them.
    #[test]
    fn four_cable_combinations_recover_the_pose(
        p in (-0.5..0.5f64, -0.5..0.5f64, 0.4..1.2f64), w in common::vec3(), m in quat(),
    ) {
        let pose = Pose {
            position: Vector3::new(p.0, p.1, p.2),
            orientation: UnitQuaternion::from_scaled_axis(w * 0.05),
        };
        let start = pose.retract(&Vector3::new(0.01, -0.01, 0.02), &Vector3::new(0.02, -0.01, 0.01));
        let with_att = four_cable().with_attitude(attitude(m)).unwrap();
        let with_tilt = four_cable().with_tilt(tilt(m)).unwrap();
        let cases: [(&Robot<f64, 4, 6>, Method); 5] = [
            (&four_cable(), Method::Fusion),
            (&with_att, Method::Fusion),
            (&with_att, Method::Lengths),
            (&with_att, Method::Angles),
            (&with_tilt, Method::Fusion),
        ];
        for (robot, method) in cases {
            let z = robot.measure(&pose).unwrap();
            let (got, report) = robot.solve(&z, method, &start, &SolverOptions::default()).unwrap();
            prop_assert!(report.converged(), "{method:?}: {report:?}");
            prop_assert!((got.position - pose.position).norm() < 1e-7, "{method:?}: {report:?}");
            prop_assert!(got.orientation.angle_to(&pose.orientation) < 1e-7);
        }
    }
}

#[test]
fn lengths_only_on_four_cables_is_refused() {
    let robot = four_cable();
    let pose = Pose::from_position(Vector3::new(0.0, 0.0, 0.8));
    let z = robot.measure(&pose).unwrap();
    let err = robot
        .solve(&z, Method::Lengths, &pose, &SolverOptions::default())
        .unwrap_err();
    assert_eq!(
        err,
        CoreError::TooFewMeasurements {
            available: 4,
            required: 6
        }
    );
    assert!(err.to_string().contains("4 measurements in use"));
}

#[test]
fn missing_and_bad_platform_readings() {
    let robot = four_cable()
        .with_attitude(attitude(UnitQuaternion::identity()))
        .unwrap();
    let pose = Pose::from_position(Vector3::new(0.1, 0.0, 0.8));
    let mut z = robot.measure(&pose).unwrap();
    z.attitude[1] = f64::NAN;
    assert_eq!(
        robot
            .solve(&z, Method::Fusion, &pose, &SolverOptions::default())
            .unwrap_err(),
        CoreError::PlatformMeasurement {
            sensor: PlatformSensor::Attitude
        }
    );
    // NaN = missing: the fused solve runs on the cables' 12 rows alone.
    z.mask_non_finite();
    assert!(!z.mask.attitude);
    let (_, report) = robot
        .solve(&z, Method::Fusion, &pose, &SolverOptions::default())
        .unwrap();
    assert_eq!(report.measurements, 12);
    // Invalid sensors.
    let bad = AttitudeSensor {
        sigma: [0.01, 0.0, 0.01],
        mount: UnitQuaternion::identity(),
    };
    assert_eq!(
        four_cable().with_attitude(Some(bad)).unwrap_err(),
        CoreError::InvalidPlatformSensor {
            sensor: PlatformSensor::Attitude
        }
    );
    let planar = Robot::<f64, 3, 3>::new(
        PoseModel::PlanarRigid,
        [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.5, 1.0, 0.0),
        ],
        [Vector3::new(0.1, 0.0, 0.0); 3],
        None,
    )
    .unwrap();
    assert_eq!(
        planar
            .with_tilt(tilt(UnitQuaternion::identity()))
            .unwrap_err(),
        CoreError::InvalidPlatformSensor {
            sensor: PlatformSensor::Tilt
        }
    );
}

#[test]
fn cast_keeps_pulleys_and_platform_sensors() {
    let mount = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
    let robot = four_cable()
        .with_attitude(attitude(mount))
        .unwrap()
        .with_tilt(tilt(mount))
        .unwrap();
    let narrow: Robot<f32, 4, 6> = robot.cast().unwrap();
    assert_eq!(narrow.pulley_radii(), &[0.03f32; 4]);
    let a = narrow.attitude_sensor().expect("attitude kept");
    assert_eq!(a.sigma, [0.01f32, 0.01, 0.02]);
    assert!(a.mount.angle_to(&mount.cast::<f32>()) < 1e-6);
    assert!(narrow.tilt_sensor().is_some());
    // The same readings, to f32's precision, as the f64 robot's.
    let pose = Pose {
        position: Vector3::new(0.2, -0.1, 0.9),
        orientation: UnitQuaternion::from_euler_angles(0.05, 0.02, -0.1),
    };
    let (wide, thin) = (
        robot.measure(&pose).unwrap(),
        narrow.measure(&pose.cast()).unwrap(),
    );
    for i in 0..4 {
        assert!(
            (wide.length[i] - f64::from(thin.length[i])).abs() < 1e-5,
            "cable {i}"
        );
        assert!(
            (wide.theta[i] - f64::from(thin.theta[i])).abs() < 1e-5,
            "cable {i}"
        );
    }
    for k in 0..3 {
        assert!((wide.attitude[k] - f64::from(thin.attitude[k])).abs() < 1e-5);
    }
    assert_eq!(
        (wide.mask.attitude, wide.mask.tilt),
        (thin.mask.attitude, thin.mask.tilt)
    );
}
