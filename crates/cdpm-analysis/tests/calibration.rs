//! Self-calibration: recovery of simulated offsets, accuracy after calibration,
//! robustness to outliers, gauge and observability reporting, errors, robot-file round trip.

mod calibration_sim;
use calibration_sim as sim;

use cdpm_analysis::calibration::{
    CalibrationError, CalibrationOptions, CalibrationReport, LogData, Loss, OnUnobservable,
    calibrate,
};
use cdpm_analysis::{DynRobot, RobotDescription};

fn offsets_of(d: &RobotDescription) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (i, c) in d.cables.iter().enumerate() {
        for (n, v) in [
            ("length_offset", c.length_offset),
            ("theta_offset", c.theta_offset),
            ("phi_offset", c.phi_offset),
        ] {
            if let Some(v) = v {
                out.push((format!("cable[{i}].{n}"), v));
            }
        }
    }
    out
}

/// The planar set-up most tests share: the nominal robot, the truth (offsets of seed 3) and
/// its log along `samples` poses of the trajectory of `amplitude` (noise seed 5, no outliers).
fn planar_case(
    samples: usize,
    amplitude: f64,
) -> (RobotDescription, RobotDescription, sim::SimLog) {
    let nominal = sim::planar_robot();
    let faulty = sim::with_offsets(&nominal, 3);
    let log = sim::simulate(&faulty, sim::trajectory(false, samples, amplitude), 0.0, 5);
    (nominal, faulty, log)
}

/// The true value of `p` in `truth` (the description that simulated the log).
fn true_value(truth: &RobotDescription, p: sim::Param) -> f64 {
    let c = |i: usize| &truth.cables[i];
    match p {
        sim::Param::LengthOffset(i) => c(i).length_offset.unwrap_or(0.0),
        sim::Param::ThetaOffset(i) => c(i).theta_offset.unwrap_or(0.0),
        sim::Param::PhiOffset(i) => c(i).phi_offset.unwrap_or(0.0),
        sim::Param::LengthScale => truth.length_scale.unwrap_or(1.0),
    }
}

/// Every parameter in `params` is estimated within 4.5 σ of its true value, σ being the
/// standard deviation that the simulated noise and the trajectory `poses` leave
/// ([`sim::derived_std_devs`], not the estimator's own). With `std_dev_within` the
/// report's σ must also agree with that σ to this relative tolerance.
fn assert_recovered(
    r: &CalibrationReport,
    truth: &RobotDescription,
    poses: &[f64],
    params: &[sim::Param],
    std_dev_within: Option<f64>,
) {
    let derived = sim::derived_std_devs(truth, poses, params);
    for (&p, sigma) in params.iter().zip(derived) {
        let name = p.name();
        let est = r.parameter(&name).unwrap();
        let truth = true_value(truth, p);
        assert!(
            (est.estimate - truth).abs() < 4.5 * sigma,
            "{name}: {} vs {truth}, σ {sigma}",
            est.estimate
        );
        if let Some(tol) = std_dev_within {
            assert!(
                (est.std_dev / sigma - 1.0).abs() < tol,
                "{name}: reported σ {} vs {sigma} from the simulated noise",
                est.std_dev
            );
        }
    }
}

/// Lengths only, `samples` of them.
fn lengths_only(samples: usize, lengths: &[f64]) -> LogData<'_> {
    LogData {
        samples,
        lengths: Some(lengths),
        theta: None,
        phi: None,
    }
}

#[test]
fn planar_offsets_recovered_and_accuracy_beats_table_ii() {
    let (nominal, faulty, log) = planar_case(2000, 1.0);
    let cal = calibrate(&nominal, &log.data(), &CalibrationOptions::default()).unwrap();
    let r = &cal.report;
    assert!(r.converged, "{r:?}");
    assert_eq!(r.rank, 4);
    assert!(r.unobservable.is_empty());
    assert!(
        (r.residual_sigma - 1.0).abs() < 0.1,
        "σ̂ {}",
        r.residual_sigma
    );
    for (name, _) in offsets_of(&faulty) {
        assert!(r.parameter(&name).unwrap().observable, "{name}");
    }
    assert_recovered(r, &faulty, &log.truth, &sim::offsets(&faulty), Some(0.1));
    let (rms0, _, _) = sim::fused_error(&nominal, &log);
    let (rms1, max1, failed) = sim::fused_error(&cal.robot, &log);
    assert_eq!(failed, 0);
    // Table II (vision-corrected): fusion rms 1.25 cm, max 3.48 cm.
    assert!(
        rms1 < 0.3 * 0.0125 && max1 < 0.3 * 0.0348,
        "rms {rms1} max {max1}"
    );
    assert!(rms1 < 0.3 * rms0);
}

#[test]
fn spatial_8_cables_offsets_recovered() {
    let nominal = sim::cogiro_robot();
    let faulty = sim::with_offsets(&nominal, 3);
    let log = sim::simulate(&faulty, sim::trajectory(true, 300, 1.0), 0.0, 5);
    let cal = calibrate(&nominal, &log.data(), &CalibrationOptions::default()).unwrap();
    let r = &cal.report;
    assert!(r.converged);
    assert_eq!(r.rank, 24);
    assert_recovered(r, &faulty, &log.truth, &sim::offsets(&faulty), Some(0.1));
    let (rms1, max1, _) = sim::fused_error(&cal.robot, &log);
    assert!(rms1 < 0.004 && max1 < 0.01, "rms {rms1} max {max1}");
}

#[test]
fn spatial_anchors_and_frames_with_gauge() {
    let nominal = sim::cogiro_robot();
    // Truth: offsets and a displaced anchor of cable 3.
    let mut faulty = sim::with_offsets(&nominal, 4);
    faulty.cables[3].anchor[0] += 0.03;
    faulty.cables[3].anchor[2] -= 0.02;
    let log = sim::simulate(&faulty, sim::trajectory(true, 300, 1.0), 0.0, 6);
    let opts = CalibrationOptions {
        anchors: true,
        anchor_frames: true,
        max_iterations: 150,
        ..CalibrationOptions::default()
    };
    let cal = calibrate(&nominal, &log.data(), &opts).unwrap();
    let r = &cal.report;
    assert!(r.converged, "{} iterations", r.iterations);
    // Translation gauge (anchor 0) and rotation gauge (frame 0) fixed with reasons.
    for n in [
        "cable[0].anchor.x",
        "cable[0].anchor.z",
        "cable[0].frame_rotation.y",
    ] {
        assert!(
            r.fixed
                .iter()
                .any(|f| f.name == n && f.reason.contains("gauge")),
            "{n}"
        );
    }
    assert_eq!(r.parameters.len(), 24 + 7 * 3 + 7 * 3);
    let ax = r.parameter("cable[3].anchor.x").unwrap();
    assert!(
        (ax.estimate - faulty.cables[3].anchor[0]).abs() < 5.0 * ax.std_dev + 1e-3,
        "{ax:?}"
    );
    // The calibrated robot writes explicit frames and moved anchors; it round-trips.
    let text = cal.robot.to_toml_string();
    let back = RobotDescription::from_toml_str(&text, "calibrated").unwrap();
    assert_eq!(back, cal.robot);
    assert!(back.cables.iter().all(|c| c.frame.is_some()));
}

#[test]
fn outliers_are_downweighted() {
    let nominal = sim::planar_robot();
    let faulty = sim::with_offsets(&nominal, 8);
    let log = sim::simulate(&faulty, sim::trajectory(false, 3000, 1.0), 0.02, 9);
    let huber = calibrate(&nominal, &log.data(), &CalibrationOptions::default()).unwrap();
    let cauchy = calibrate(
        &nominal,
        &log.data(),
        &CalibrationOptions {
            loss: Loss::Cauchy(3.0),
            ..CalibrationOptions::default()
        },
    )
    .unwrap();
    for cal in [&huber, &cauchy] {
        let r = &cal.report;
        assert!(r.downweighted > 30, "{}", r.downweighted);
        // The outliers cost the robust estimators some efficiency: no σ comparison.
        assert_recovered(r, &faulty, &log.truth, &sim::offsets(&faulty), None);
    }
}

#[test]
fn static_log_is_unobservable_error_or_report() {
    // One pose held still: 4 readings, 2 pose coordinates, 4 offsets: 2 directions lost.
    let (nominal, _, log) = planar_case(200, 0.0);
    let strict = CalibrationOptions {
        on_unobservable: OnUnobservable::Error,
        ..CalibrationOptions::default()
    };
    match calibrate(&nominal, &log.data(), &strict) {
        Err(CalibrationError::Unobservable(d)) => {
            assert_eq!(d.len(), 2, "{d:?}");
            let msg = CalibrationError::Unobservable(d).to_string();
            assert!(msg.contains("offset"), "{msg}");
        }
        other => panic!("expected Unobservable, got {other:?}"),
    }
    let cal = calibrate(&nominal, &log.data(), &CalibrationOptions::default()).unwrap();
    let r = &cal.report;
    assert_eq!(r.rank, 2);
    assert_eq!(r.unobservable.len(), 2);
    assert!(r.unobservable[0].description.contains("not separable"));
    assert!(
        r.parameters
            .iter()
            .any(|p| !p.observable && p.std_dev.is_nan())
    );
}

#[test]
fn short_trajectory_with_anchors_reports_weak_directions() {
    // A small motion near one point with anchors and offsets requested: the report must say
    // what the log could not determine (or at least a huge condition number).
    let (nominal, _, log) = planar_case(300, 0.02);
    let opts = CalibrationOptions {
        anchors: true,
        ..CalibrationOptions::default()
    };
    let cal = calibrate(&nominal, &log.data(), &opts).unwrap();
    let r = &cal.report;
    assert!(
        !r.unobservable.is_empty() || r.condition_number > 1e6,
        "{r:?}"
    );
    assert!(r.fixed.iter().any(|f| f.name == "cable[0].anchor.x"));
}

#[test]
fn exact_gauges_are_fixed_with_reasons() {
    let (nominal, _, log) = planar_case(300, 1.0);
    let opts = CalibrationOptions {
        anchors: true,
        anchor_frames: true,
        length_scale: true,
        ..CalibrationOptions::default()
    };
    let r = calibrate(&nominal, &log.data(), &opts).unwrap().report;
    let reason = |n: &str| {
        r.fixed
            .iter()
            .find(|f| f.name == n)
            .map(|f| f.reason.clone())
    };
    assert!(reason("length_scale").unwrap().contains("scaling"));
    assert!(
        reason("cable[1].frame_rotation.z")
            .unwrap()
            .contains("phi offset")
    );
    assert!(reason("cable[0].anchor.y").unwrap().contains("translation"));
}

#[test]
fn length_scale_is_estimated() {
    let nominal = sim::planar_robot();
    let mut faulty = sim::with_offsets(&nominal, 3);
    faulty.length_scale = Some(1.01);
    let log = sim::simulate(&faulty, sim::trajectory(false, 2000, 1.0), 0.0, 5);
    let opts = CalibrationOptions {
        length_scale: true,
        ..CalibrationOptions::default()
    };
    let cal = calibrate(&nominal, &log.data(), &opts).unwrap();
    let mut params = sim::offsets(&faulty);
    params.push(sim::Param::LengthScale);
    assert_recovered(&cal.report, &faulty, &log.truth, &params, Some(0.1));
    let p = cal.report.parameter("length_scale").unwrap();
    assert_eq!(cal.robot.length_scale, Some(p.estimate));
}

#[test]
fn missing_readings_and_sensor_without_data() {
    let (nominal, _, mut log) = planar_case(1500, 1.0);
    // Every 7th length of cable 0 missing; cable 1's angle never read.
    for k in (0..log.samples).step_by(7) {
        log.lengths[2 * k] = f64::NAN;
    }
    for k in 0..log.samples {
        log.phi[2 * k + 1] = f64::NAN;
    }
    let cal = calibrate(&nominal, &log.data(), &CalibrationOptions::default()).unwrap();
    let r = &cal.report;
    assert!(r.fixed.iter().any(|f| f.name == "cable[1].phi_offset"));
    assert!(r.parameter("cable[1].phi_offset").is_none());
    assert_eq!(r.parameters.len(), 3);
    assert_eq!(r.samples_used, log.samples);
}

#[test]
fn calibrated_robot_file_corrects_estimates() {
    let nominal = sim::planar_robot();
    let faulty = sim::with_offsets(&nominal, 3);
    let robot = DynRobot::new(faulty.clone()).unwrap();
    let raw = robot.apply_sensor_model(Some(&[0.5, 0.7]), None, Some(&[0.1, -0.2]));
    let back = robot.correct_measurements(raw.lengths.as_deref(), None, raw.phi.as_deref());
    assert!((back.lengths.unwrap()[1] - 0.7).abs() < 1e-15);
    assert!((back.phi.unwrap()[0] - 0.1).abs() < 1e-15);
    // The offsets survive TOML.
    let text = faulty.to_toml_string();
    assert!(text.contains("length_offset") && text.contains("phi_offset"));
    assert_eq!(RobotDescription::from_toml_str(&text, "t").unwrap(), faulty);
    // Estimating with the faulty description on its own raw readings recovers the truth.
    let log = sim::simulate(&faulty, sim::trajectory(false, 50, 1.0), 0.0, 1);
    let (rms, _, _) = sim::fused_error(&faulty, &log);
    assert!(rms < 0.002, "{rms}");
}

#[test]
fn robot_file_rejects_bad_sensor_model() {
    let base = "model = \"planar_point\"\n[[cable]]\nanchor = [0.0, 0.0]\n[[cable]]\nanchor = [1.0, 0.0]\n";
    let bad_scale = format!("length_scale = 0.0\n{base}");
    let e = RobotDescription::from_toml_str(&bad_scale, "r.toml").unwrap_err();
    assert!(e.to_string().contains("length_scale"), "{e}");
    let bad_theta = format!("{base}theta_offset = 0.1\n");
    let e = RobotDescription::from_toml_str(&bad_theta, "r.toml").unwrap_err();
    assert!(e.to_string().contains("theta_offset"), "{e}");
}

#[test]
fn errors_are_clear() {
    let nominal = sim::planar_robot();
    let l = vec![0.5; 10];
    let data = lengths_only(4, &l);
    let e = calibrate(&nominal, &data, &CalibrationOptions::default()).unwrap_err();
    assert!(matches!(e, CalibrationError::Shape(_)), "{e}");
    assert!(e.to_string().contains("lengths"));

    let data = lengths_only(5, &l);
    let none = CalibrationOptions {
        length_offsets: false,
        angle_offsets: false,
        ..CalibrationOptions::default()
    };
    let e = calibrate(&nominal, &data, &none).unwrap_err();
    assert!(matches!(e, CalibrationError::NothingToEstimate(_)), "{e}");

    let bad = CalibrationOptions {
        loss: Loss::Huber(-1.0),
        ..CalibrationOptions::default()
    };
    let e = calibrate(&nominal, &data, &bad).unwrap_err();
    assert!(e.to_string().contains("loss"), "{e}");
    let bad = CalibrationOptions {
        x0: Some(vec![0.0]),
        ..CalibrationOptions::default()
    };
    assert!(calibrate(&nominal, &data, &bad).is_err());

    // Lengths only, 5 samples of 2 lengths: 10 readings, 10 pose unknowns + 2 offsets.
    let l: Vec<f64> = (0..5).flat_map(|k| [0.6 + 0.01 * k as f64, 0.7]).collect();
    let data = lengths_only(5, &l);
    let e = calibrate(&nominal, &data, &CalibrationOptions::default()).unwrap_err();
    assert!(matches!(e, CalibrationError::TooFewReadings { .. }), "{e}");

    // Garbage (NaN, inf, nonsense lengths) never panics.
    let g = [f64::NAN, f64::INFINITY, -1.0, 1e300, 0.0, 0.0, 5.0, 5.0];
    let data = LogData {
        samples: 4,
        lengths: Some(&g),
        theta: None,
        phi: Some(&g),
    };
    let _ = calibrate(&nominal, &data, &CalibrationOptions::default());
    let empty = LogData {
        samples: 0,
        lengths: None,
        theta: None,
        phi: None,
    };
    assert!(calibrate(&nominal, &empty, &CalibrationOptions::default()).is_err());
}
