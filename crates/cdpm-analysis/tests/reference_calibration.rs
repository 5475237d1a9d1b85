//! Calibration against a reference: recovery of simulated sensor offsets, attitude mount,
//! reference frame, marker pose and clock offset (checked against the truth), and the
//! errors of unusable data.

mod calibration_sim;
use calibration_sim::Rng;

use cdpm_analysis::calibration::CalibrationError;
use cdpm_analysis::calibration::reference::{
    ReferenceLog, ReferenceOptions, ReferenceReport, Slot, calibrate_reference,
};
use cdpm_analysis::{DynRobot, RobotDescription};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// 4 cables with 3 cm swivel pulleys, θ and φ encoders (0.1°), lengths (1 mm) and an AHRS
/// (0.3°).
const ROBOT: &str = r#"
model = "spatial_rigid"
sigma_length = 0.001
sigma_angle = 0.001745
attitude = { sigma = 0.005236 }
[[cable]]
anchor = [-1.05, -1.15, 1.8]
attachment = [-0.075, -0.075, 0.0]
pulley_radius = 0.03
[[cable]]
anchor = [1.05, -1.15, 1.8]
attachment = [0.075, -0.075, 0.0]
pulley_radius = 0.03
[[cable]]
anchor = [1.05, 1.15, 1.8]
attachment = [0.075, 0.075, 0.0]
pulley_radius = 0.03
[[cable]]
anchor = [-1.05, 1.15, 1.8]
attachment = [-0.075, 0.075, 0.0]
pulley_radius = 0.03
"#;

fn rot(x: f64, y: f64, z: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(Vector3::new(x, y, z))
}

/// What the simulation used.
struct Truth {
    offsets: Vec<[f64; 3]>,
    mount: UnitQuaternion<f64>,
    frame: Isometry3<f64>,
    marker: Isometry3<f64>,
    tau: f64,
}

struct Sim {
    times: Vec<f64>,
    lengths: Vec<f64>,
    theta: Vec<f64>,
    phi: Vec<f64>,
    attitude: Vec<f64>,
    reference_times: Vec<f64>,
    reference: Vec<f64>,
}

impl Sim {
    fn log(&self) -> ReferenceLog<'_> {
        ReferenceLog {
            times: &self.times,
            lengths: Some(&self.lengths),
            theta: Some(&self.theta),
            phi: Some(&self.phi),
            attitude: Some(&self.attitude),
            reference_times: &self.reference_times,
            reference: &self.reference,
        }
    }
}

fn truth() -> Truth {
    let d = std::f64::consts::PI / 180.0;
    Truth {
        offsets: vec![
            [0.412, 0.8 * d, -1.1 * d],
            [-0.137, -0.5 * d, 0.6 * d],
            [0.905, 1.3 * d, 0.2 * d],
            [0.268, -0.9 * d, -0.7 * d],
        ],
        mount: rot(1.5 * d, -2.0 * d, 3.0 * d),
        frame: Isometry3::from_parts(
            Translation3::new(1.2, -0.5, 0.3),
            rot(2.0 * d, -d, 35.0 * d),
        ),
        marker: Isometry3::from_parts(
            Translation3::new(0.05, -0.03, 0.1),
            rot(5.0 * d, 3.0 * d, -20.0 * d),
        ),
        tau: 0.015,
    }
}

/// The platform pose at robot time `t` (a smooth tour of the workspace, tilting and
/// turning), or at rest at the centre when `moving` is false.
fn platform(t: f64, moving: bool) -> Isometry3<f64> {
    let d = std::f64::consts::PI / 180.0;
    if !moving {
        return Isometry3::from_parts(Translation3::new(0.05, -0.02, 0.8), rot(0.0, 0.0, 0.0));
    }
    Isometry3::from_parts(
        Translation3::new(
            0.5 * (0.5 * t).sin(),
            0.5 * (0.37 * t + 1.0).sin(),
            0.75 + 0.3 * (0.23 * t).sin(),
        ),
        rot(
            6.0 * d * (0.41 * t).sin(),
            6.0 * d * (0.29 * t + 0.5).sin(),
            15.0 * d * (0.19 * t).sin(),
        ),
    )
}

fn pose_coords(p: &Isometry3<f64>) -> Vec<f64> {
    let r = p.rotation.scaled_axis();
    vec![
        p.translation.x,
        p.translation.y,
        p.translation.z,
        r.x,
        r.y,
        r.z,
    ]
}

/// `samples` robot samples at 50 Hz from t = 1 s, a 100 Hz reference covering them, noisy
/// sensors (the robot's σ) and a noisy reference (0.2 mm, 0.05°).
fn simulate(tr: &Truth, samples: usize, moving: bool, seed: u64) -> Sim {
    let mut desc = RobotDescription::from_toml_str(ROBOT, "truth").unwrap();
    for (c, o) in desc.cables.iter_mut().zip(&tr.offsets) {
        c.length_offset = Some(o[0]);
        c.theta_offset = Some(o[1]);
        c.phi_offset = Some(o[2]);
    }
    desc.attitude.as_mut().unwrap().mount = Some(tr.mount.scaled_axis().into());
    let robot = DynRobot::new(desc).unwrap();
    let mut rng = Rng::new(seed);
    let (sl, sa, satt) = (0.001, 0.001745, 0.005236);
    let mut sim = Sim {
        times: Vec::new(),
        lengths: Vec::new(),
        theta: Vec::new(),
        phi: Vec::new(),
        attitude: Vec::new(),
        reference_times: Vec::new(),
        reference: Vec::new(),
    };
    for k in 0..samples {
        let t = 1.0 + k as f64 / 50.0;
        let x = pose_coords(&platform(t, moving));
        let h = robot.measure(&x).unwrap();
        let raw = |j: usize| h.iter().skip(j).step_by(3).copied().collect::<Vec<f64>>();
        let c = robot.apply_sensor_model(Some(&raw(0)), Some(&raw(1)), Some(&raw(2)));
        sim.times.push(t);
        sim.lengths
            .extend(c.lengths.unwrap().iter().map(|v| v + sl * rng.normal()));
        sim.theta
            .extend(c.theta.unwrap().iter().map(|v| v + sa * rng.normal()));
        sim.phi
            .extend(c.phi.unwrap().iter().map(|v| v + sa * rng.normal()));
        let a = robot.measure_platform(&x).unwrap().attitude.unwrap();
        let noise = rot(
            satt * rng.normal(),
            satt * rng.normal(),
            satt * rng.normal(),
        );
        let a = (rot(a[0], a[1], a[2]) * noise).scaled_axis();
        sim.attitude.extend([a.x, a.y, a.z]);
    }
    // Reference time s sees the platform of robot time s − τ.
    let t_end = 1.0 + samples as f64 / 50.0 + 0.5;
    let mut s = 0.5;
    while s < t_end {
        let marker = tr.frame.inverse() * platform(s - tr.tau, moving) * tr.marker;
        let noise = rot(
            0.05f64.to_radians() * rng.normal(),
            0.05f64.to_radians() * rng.normal(),
            0.05f64.to_radians() * rng.normal(),
        );
        let q = marker.rotation * noise;
        let p = marker.translation.vector + Vector3::from_fn(|_, _| 2e-4 * rng.normal());
        sim.reference_times.push(s);
        sim.reference.extend([p.x, p.y, p.z, q.i, q.j, q.k, q.w]);
        s += 0.01;
    }
    sim
}

fn nominal() -> RobotDescription {
    RobotDescription::from_toml_str(ROBOT, "nominal").unwrap()
}

/// `|error| ≤ 4 σ` for every parameter, errors of rotations as `log(R_true R_estᵀ)`.
fn assert_recovered(r: &ReferenceReport, tr: &Truth) {
    let est = |q: [f64; 4]| {
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]))
    };
    let frame_err = (tr.frame.rotation * est(r.frame_rotation).inverse()).scaled_axis();
    let marker_err = (tr.marker.rotation * est(r.marker_rotation).inverse()).scaled_axis();
    let mount_est = {
        let v = Vector3::from_fn(|a, _| {
            r.parameter(&format!("attitude.mount.{}", ["x", "y", "z"][a]))
                .unwrap()
                .estimate
        });
        UnitQuaternion::from_scaled_axis(v)
    };
    let mount_err = (tr.mount * mount_est.inverse()).scaled_axis();
    for p in &r.parameters {
        let err = match p.slot {
            Slot::Offset(i, m) => p.estimate - tr.offsets[i][m as usize],
            Slot::Mount(a) => mount_err[a as usize],
            Slot::FrameRotation(a) => frame_err[a as usize],
            Slot::FrameTranslation(a) => p.estimate - tr.frame.translation.vector[a as usize],
            Slot::MarkerRotation(a) => marker_err[a as usize],
            Slot::MarkerPosition(a) => p.estimate - tr.marker.translation.vector[a as usize],
            Slot::ClockOffset => p.estimate - tr.tau,
        };
        assert!(
            p.std_dev.is_finite() && p.std_dev > 0.0,
            "{}: σ {}",
            p.name,
            p.std_dev
        );
        assert!(
            err.abs() <= 4.0 * p.std_dev,
            "{}: error {err:.3e} vs σ {:.3e} (estimate {})",
            p.name,
            p.std_dev,
            p.estimate
        );
    }
}

#[test]
fn recovers_offsets_frame_marker_and_clock_offset() {
    let tr = truth();
    let sim = simulate(&tr, 1500, true, 7);
    let cal = calibrate_reference(&nominal(), &sim.log(), &ReferenceOptions::default()).unwrap();
    let r = &cal.report;
    for p in &r.parameters {
        eprintln!("{:32} {:+.6e} ± {:.2e}", p.name, p.estimate, p.std_dev);
    }
    eprintln!(
        "iterations {}, residual σ {:.3}, fit {:?}, held out {:?}",
        r.iterations, r.residual_sigma, r.fit, r.held_out
    );
    assert!(r.converged, "{r:#?}");
    assert_eq!(r.parameters.len(), 12 + 3 + 6 + 6 + 1);
    assert_recovered(r, &tr);
    let sd = |n: &str| r.parameter(n).unwrap().std_dev;
    // Not absurdly large: the data pin every parameter well below its simulated size.
    assert!(sd("clock_offset") < 0.005, "τ σ {}", sd("clock_offset"));
    assert!(sd("cable[0].length_offset") < 0.002);
    assert!(sd("marker.position.z") < 0.005);
    assert!(sd("reference_frame.rotation.z") < 0.2f64.to_radians());
    // Held out: the last 30 % in time, residuals at the sensors' noise.
    assert_eq!(r.held_out.samples, 450);
    assert!(r.held_out.length < 1.5e-3, "{:?}", r.held_out);
    assert!(r.held_out.phi < 1.5 * 0.001745, "{:?}", r.held_out);
    assert!(r.held_out.attitude < 1.5 * 0.005236, "{:?}", r.held_out);
    assert!(
        (0.8..1.3).contains(&r.residual_sigma),
        "{}",
        r.residual_sigma
    );
    // The calibrated file carries the offsets and mount, and reloads.
    let c0 = &cal.robot.cables[0];
    assert_eq!(
        c0.length_offset,
        Some(r.parameter("cable[0].length_offset").unwrap().estimate)
    );
    assert!(cal.robot.attitude.as_ref().unwrap().mount.is_some());
    let back = RobotDescription::from_toml_str(&cal.robot.to_toml_string(), "back").unwrap();
    DynRobot::new(back).unwrap();
}

#[test]
fn unusable_data_are_clear_errors() {
    let tr = truth();
    let opts = ReferenceOptions::default();
    // No overlap in time.
    let mut sim = simulate(&tr, 200, true, 3);
    sim.reference_times.iter_mut().for_each(|t| *t += 1000.0);
    let e = calibrate_reference(&nominal(), &sim.log(), &opts).unwrap_err();
    assert!(
        matches!(e, CalibrationError::Reference(_)) && e.to_string().contains("overlap"),
        "{e}"
    );
    // NaN in the reference.
    let mut sim = simulate(&tr, 200, true, 3);
    sim.reference[7 * 5 + 2] = f64::NAN;
    let e = calibrate_reference(&nominal(), &sim.log(), &opts).unwrap_err();
    assert!(e.to_string().contains("reference pose 5"), "{e}");
    // Reference times not increasing.
    let mut sim = simulate(&tr, 200, true, 3);
    sim.reference_times.swap(3, 4);
    let e = calibrate_reference(&nominal(), &sim.log(), &opts).unwrap_err();
    assert!(e.to_string().contains("increase strictly"), "{e}");
    // Too few samples for 28 unknowns.
    let sim = simulate(&tr, 2, true, 3);
    let e = calibrate_reference(&nominal(), &sim.log(), &opts).unwrap_err();
    assert!(
        matches!(
            e,
            CalibrationError::Reference(_) | CalibrationError::TooFewReadings { .. }
        ),
        "{e}"
    );
    // A platform at rest: the clock offset (among others) is not determined.
    let still = truth();
    let mut sim = simulate(&still, 300, false, 3);
    // Noise-free reference, so that nothing moves at all.
    let clean = simulate_clean_static(&still, &sim);
    sim.reference = clean;
    let e = calibrate_reference(&nominal(), &sim.log(), &opts).unwrap_err();
    assert!(
        matches!(e, CalibrationError::Unobservable(_)) && e.to_string().contains("clock_offset"),
        "{e}"
    );
}

/// The static reference without noise.
fn simulate_clean_static(tr: &Truth, sim: &Sim) -> Vec<f64> {
    let marker = tr.frame.inverse() * platform(0.0, false) * tr.marker;
    let (p, q) = (marker.translation.vector, marker.rotation);
    sim.reference_times
        .iter()
        .flat_map(|_| [p.x, p.y, p.z, q.i, q.j, q.k, q.w])
        .collect()
}
