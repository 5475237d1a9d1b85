//! Platform attitude and tilt readings through `DynRobot`'s batch API: the same estimates
//! and residuals as the core's `Robot` on the same samples, the default sensor for a robot
//! file without one, NaN as a missing reading, and typed errors for bad shapes and for
//! models without an orientation in space.

use cdpm_analysis::Readings;
use cdpm_analysis::{BatchInput, DynRobot, FilterInput, RobotDescription};
use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{
    FilterOptions, Measurements, Method, Pose, Robot, SolverOptions, TiltSensor, catalog,
};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// The catalog's 4-cable pulley robot as a robot file; `platform` adds sections.
fn robot_file(platform: &str) -> DynRobot {
    let mut text = format!(
        "model = \"spatial_rigid\"\nsigma_length = 0.001\nsigma_angle = {}\n{platform}\n",
        0.1 * DEG
    );
    for (a, r) in catalog::FOUR_CABLE_ANCHORS
        .iter()
        .zip(catalog::FOUR_CABLE_ATTACHMENTS)
    {
        text += &format!(
            "[[cable]]\nanchor = {a:?}\nattachment = {r:?}\nsensors = [\"length\", \"theta\"]\npulley_radius = 0.03\n"
        );
    }
    DynRobot::new(RobotDescription::from_toml_str(&text, "four").unwrap()).unwrap()
}

#[path = "../../cdpm-core/tests/support/rng.rs"]
mod rng;
use rng::Xorshift as Rng;

/// Noisy samples of `core` at random poses: core measurements and the batch arrays.
struct Batch {
    truth: Vec<Pose<f64>>,
    z: Vec<Measurements<f64, 4>>,
    lengths: Vec<f64>,
    theta: Vec<f64>,
    attitude: Vec<f64>,
    tilt: Vec<f64>,
}

fn simulate(core: &Robot<f64, 4, 6>, samples: usize, seed: u64) -> Batch {
    let mut rng = Rng(seed);
    let mut b = Batch {
        truth: vec![],
        z: vec![],
        lengths: vec![],
        theta: vec![],
        attitude: vec![],
        tilt: vec![],
    };
    let tilt_sensor = TiltSensor {
        sigma: [0.1 * DEG; 2],
        mount: UnitQuaternion::identity(),
    };
    for _ in 0..samples {
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
        let truth = Pose {
            position: Vector3::new(u(-0.5, 0.5), u(-0.5, 0.5), u(0.4, 1.1)),
            orientation: UnitQuaternion::from_scaled_axis(
                Vector3::new(u(-5.0, 5.0), u(-5.0, 5.0), u(-10.0, 10.0)) * DEG,
            ),
        };
        let mut z = core.measure(&truth).unwrap();
        for i in 0..4 {
            z.length[i] += 0.001 * rng.normal();
            z.theta[i] += 0.1 * DEG * rng.normal();
        }
        let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * (0.5 * DEG);
        let sensed = truth.orientation * UnitQuaternion::from_scaled_axis(noise);
        z.set_attitude(sensed.scaled_axis().into());
        let (t, _) = tilt_sensor.reading(&truth.orientation, 1e-30).unwrap();
        z.set_tilt([
            t[0] + 0.1 * DEG * rng.normal(),
            t[1] + 0.1 * DEG * rng.normal(),
        ]);
        b.lengths.extend(z.length);
        b.theta.extend(z.theta);
        b.attitude.extend(z.attitude);
        b.tilt.extend(z.tilt);
        b.truth.push(truth);
        b.z.push(z);
    }
    b
}

fn input<'a>(b: &'a Batch, x0: &'a [f64]) -> BatchInput<'a> {
    BatchInput {
        readings: Readings {
            samples: b.truth.len(),
            lengths: Some(&b.lengths),
            theta: Some(&b.theta),
            phi: None,
            attitude: None,
            tilt: None,
        },
        x0,
        warm_start: false,
        method: Method::Fusion,
        options: SolverOptions::default(),
    }
}

const X0: [f64; 6] = [0.0, 0.0, 0.8, 0.0, 0.0, 0.0];

#[test]
fn attitude_batch_matches_the_core_robot() {
    let core = catalog::four_cable_pulleys::<f64>().unwrap();
    let b = simulate(&core, 12, 0x9E37_79B9_7F4A_7C15);
    let robot = robot_file("attitude = { sigma = 0.008726646259971648 }");
    assert!(robot.has_attitude() && !robot.has_tilt());
    let out = robot
        .estimate(&BatchInput {
            readings: Readings {
                attitude: Some(&b.attitude),
                ..input(&b, &X0).readings
            },
            ..input(&b, &X0)
        })
        .unwrap();
    assert_eq!(out.attitude_residuals.len(), 3 * 12);
    assert_eq!(out.tilt_residuals.len(), 2 * 12);
    let start = Pose::from_coordinates(core.model(), &X0.into()).unwrap();
    for (k, z) in b.z.iter().enumerate() {
        let mut z = *z;
        z.mask.tilt = false;
        let (pose, report) = core
            .solve(&z, Method::Fusion, &start, &SolverOptions::default())
            .unwrap();
        let x = core.coordinates(&pose);
        for j in 0..6 {
            assert!(
                (out.poses[6 * k + j] - x[j]).abs() < 1e-10,
                "sample {k}: {:?} vs {x}",
                &out.poses[6 * k..6 * k + 6]
            );
        }
        assert_eq!(out.measurements[k] as usize, report.measurements);
        assert_eq!(report.measurements, 4 + 4 + 3);
        let r = core.residuals(&z, Method::Fusion, &pose).unwrap();
        for j in 0..3 {
            assert!((out.attitude_residuals[3 * k + j] - r.attitude[j]).abs() < 1e-8);
        }
        assert!(
            out.tilt_residuals[2 * k..2 * k + 2]
                .iter()
                .all(|v| v.is_nan())
        );
        // The attitude constrains the orientation to about its σ (0.5°) from the truth.
        let err = pose.orientation.angle_to(&b.truth[k].orientation);
        assert!(err < 2.5 * DEG, "sample {k}: {} deg", err / DEG);
    }
}

#[test]
fn a_robot_without_the_sensor_gets_the_default_one() {
    let core = catalog::four_cable_pulleys::<f64>().unwrap();
    let b = simulate(&core, 6, 0x1234_5678_9ABC_DEF1);
    let with = robot_file("attitude = {}\ntilt = {}");
    let without = robot_file("");
    assert!(!without.has_attitude() && !without.has_tilt());
    let given = BatchInput {
        readings: Readings {
            attitude: Some(&b.attitude),
            tilt: Some(&b.tilt),
            ..input(&b, &X0).readings
        },
        ..input(&b, &X0)
    };
    let a = with.estimate(&given).unwrap();
    let d = without.estimate(&given).unwrap();
    assert!(same(&a.poses, &d.poses) && same(&a.attitude_residuals, &d.attitude_residuals));
    assert!(same(&a.tilt_residuals, &d.tilt_residuals) && same(&a.covariance, &d.covariance));
    assert!(a.measurements.iter().all(|&m| m == 4 + 4 + 3 + 2));
    // A keyword σ is the robot file's σ.
    let sigma = 2.0 * cdpm_analysis::robot_file::DEFAULT_SIGMA_ATTITUDE;
    let wide = without.with_platform_sigmas(Some(&[sigma]), None).unwrap();
    assert!(wide.has_attitude() && !wide.has_tilt());
    let file = robot_file(&format!(
        "attitude = {{ sigma = [{sigma}, {sigma}, {sigma}] }}"
    ));
    let (w, f) = (
        wide.estimate(&given).unwrap(),
        file.estimate(&given).unwrap(),
    );
    assert!(same(&w.poses, &f.poses) && same(&w.attitude_residuals, &f.attitude_residuals));
    // … and it is in use: wider σ, smaller normalised residuals, another estimate.
    assert!(!same(&w.poses, &a.poses));
}

/// Equal bit for bit (NaN equal to NaN).
fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn nan_attitude_and_tilt_are_missing_readings() {
    let core = catalog::four_cable_pulleys::<f64>().unwrap();
    let mut b = simulate(&core, 3, 42);
    b.attitude[3 + 1] = f64::NAN; // sample 1: no attitude
    b.tilt[2 * 2] = f64::NAN; // sample 2: no tilt
    let robot = robot_file("");
    let out = robot
        .estimate(&BatchInput {
            readings: Readings {
                attitude: Some(&b.attitude),
                tilt: Some(&b.tilt),
                ..input(&b, &X0).readings
            },
            ..input(&b, &X0)
        })
        .unwrap();
    assert_eq!(out.measurements, vec![13, 10, 11]);
    assert!(out.attitude_residuals[3..6].iter().all(|v| v.is_nan()));
    assert!(out.attitude_residuals[6..9].iter().all(|v| v.is_finite()));
    assert!(out.tilt_residuals[4..6].iter().all(|v| v.is_nan()));
    assert!(out.tilt_residuals[2..4].iter().all(|v| v.is_finite()));
}

#[test]
fn bad_shapes_and_models_without_orientation_are_shape_errors() {
    let core = catalog::four_cable_pulleys::<f64>().unwrap();
    let b = simulate(&core, 2, 7);
    let robot = robot_file("");
    let short = &b.attitude[..5];
    let e = robot
        .estimate(&BatchInput {
            readings: Readings {
                attitude: Some(short),
                ..input(&b, &X0).readings
            },
            ..input(&b, &X0)
        })
        .unwrap_err();
    assert_eq!(e.argument, "attitude");
    let e = robot
        .estimate(&BatchInput {
            readings: Readings {
                tilt: Some(&b.attitude),
                ..input(&b, &X0).readings
            },
            ..input(&b, &X0)
        })
        .unwrap_err();
    assert_eq!(e.argument, "tilt");
    assert!(e.message.contains("2 samples × 2 values"), "{e}");
    let e = robot
        .with_platform_sigmas(Some(&[0.01, 0.01]), None)
        .unwrap_err();
    assert!(e.to_string().contains("attitude"), "{e}");

    let planar = DynRobot::new(
        RobotDescription::from_toml_str(
            "model = \"planar_point\"\n[[cable]]\nanchor = [0.0, 0.0]\n[[cable]]\nanchor = [1.0, 0.0]\n",
            "paper",
        )
        .unwrap(),
    )
    .unwrap();
    let l = [1.0, 1.0];
    let e = planar
        .estimate(&BatchInput {
            readings: Readings {
                samples: 1,
                lengths: Some(&l),
                theta: None,
                phi: None,
                attitude: Some(&[0.0; 3]),
                tilt: None,
            },
            x0: &[0.5, -0.5],
            warm_start: false,
            method: Method::Lengths,
            options: SolverOptions::default(),
        })
        .unwrap_err();
    assert_eq!(e.argument, "attitude");
    assert!(e.message.contains("planar_point"), "{e}");
    assert!(planar.with_platform_sigmas(None, Some(&[0.01])).is_err());
}

#[test]
fn measure_platform_reads_what_the_core_sensors_read() {
    let robot = robot_file("attitude = { mount = [0.0, 0.0, 0.3] }\ntilt = {}");
    let x = [0.1, -0.2, 0.9, 0.03, -0.05, 0.2];
    let r = robot.measure_platform(&x).unwrap();
    let q = UnitQuaternion::from_scaled_axis(Vector3::new(x[3], x[4], x[5]));
    // Independent: the sensor frame Q M as a rotation vector, and roll/pitch of its
    // z–y–x Euler angles.
    let mount = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.3));
    let expected = (q * mount).scaled_axis();
    let a = r.attitude.unwrap();
    for j in 0..3 {
        assert!((a[j] - expected[j]).abs() < 1e-12);
    }
    let (roll, pitch, _) = q.euler_angles();
    let t = r.tilt.unwrap();
    assert!(
        (t[0] - roll).abs() < 1e-12 && (t[1] - pitch).abs() < 1e-12,
        "{t:?}"
    );

    let poses = [x, [0.0, 0.0, 0.7, 0.0, 0.0, 0.0]].concat();
    let (att, tilt) = robot.measure_platform_batch(&poses).unwrap();
    let (att, tilt) = (att.unwrap(), tilt.unwrap());
    assert_eq!((att.len(), tilt.len()), (6, 4));
    assert_eq!(&att[..3], &a[..]);
    assert!(tilt[2..].iter().all(|v| v.abs() < 1e-15));
    let plain = robot_file("");
    assert_eq!(plain.measure_platform_batch(&poses).unwrap(), (None, None));
    assert!(plain.measure_platform_batch(&poses[..5]).is_err());
}

#[test]
fn the_filter_folds_in_attitude_readings() {
    let core = catalog::four_cable_pulleys::<f64>().unwrap();
    // A slow straight move, 20 samples at 50 Hz.
    let mut rng = Rng(5);
    let (mut lengths, mut theta, mut attitude, mut times) = (vec![], vec![], vec![], vec![]);
    for k in 0..20 {
        let t = k as f64 * 0.02;
        let truth = Pose {
            position: Vector3::new(0.1 * t, 0.0, 0.8),
            orientation: UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.05)),
        };
        let z = core.measure(&truth).unwrap();
        lengths.extend(z.length.map(|v| v + 0.001 * rng.normal()));
        theta.extend(z.theta.map(|v| v + 0.1 * DEG * rng.normal()));
        attitude.extend([0.0, 0.0, 0.05 + 0.5 * DEG * rng.normal()]);
        times.push(t);
    }
    let robot = robot_file("");
    let x0 = [0.0, 0.0, 0.8, 0.0, 0.0, 0.05];
    let base = FilterInput {
        readings: Readings {
            samples: 20,
            lengths: Some(&lengths),
            theta: Some(&theta),
            phi: None,
            attitude: None,
            tilt: None,
        },
        times: &times,
        x0: &x0,
        options: FilterOptions::default(),
    };
    let without = robot.filter(&base).unwrap();
    let with = robot
        .filter(&FilterInput {
            readings: Readings {
                attitude: Some(&attitude),
                ..base.readings
            },
            ..base
        })
        .unwrap();
    assert_eq!(with.rejected_attitude.len(), 20);
    assert_eq!(with.rejected_tilt, vec![false; 20]);
    let gained: u32 = with.used.iter().sum::<u32>() - without.used.iter().sum::<u32>();
    let rejected = with.rejected_attitude.iter().filter(|&&r| r).count() as u32;
    assert_eq!(gained, 3 * (20 - rejected));
    let smoothed = robot
        .smooth(&FilterInput {
            readings: Readings {
                attitude: Some(&attitude),
                ..base.readings
            },
            ..base
        })
        .unwrap();
    assert_eq!(smoothed.poses.len(), 20 * 6);
    let e = robot
        .filter(&FilterInput {
            readings: Readings {
                attitude: Some(&attitude[..30]),
                ..base.readings
            },
            ..base
        })
        .unwrap_err();
    assert!(e.to_string().starts_with("attitude:"), "{e}");
}
