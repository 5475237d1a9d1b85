//! The reference model's derivatives against central finite differences.

use nalgebra::{UnitQuaternion, Vector3};

use cdpm_core::Measurement;

use super::model::{SampleReadings, Slot, State, Track, sample_rows};
use crate::{DynRobot, RobotDescription};

/// 4 cables with 3 cm swivel pulleys, θ and φ encoders and an attitude sensor.
pub(super) const ROBOT: &str = r#"
model = "spatial_rigid"
sigma_length = 0.001
sigma_angle = 0.0017
attitude = { sigma = 0.005, mount = [0.02, -0.01, 0.03] }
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

fn all_slots(m: usize) -> Vec<Slot> {
    let mut s = Vec::new();
    for i in 0..m {
        for k in Measurement::ALL {
            s.push(Slot::Offset(i, k));
        }
    }
    for a in 0..3 {
        s.extend([
            Slot::Mount(a),
            Slot::FrameRotation(a),
            Slot::FrameTranslation(a),
            Slot::MarkerRotation(a),
            Slot::MarkerPosition(a),
        ]);
    }
    s.push(Slot::ClockOffset);
    s
}

#[test]
fn derivatives_match_finite_differences() {
    let robot = DynRobot::new(RobotDescription::from_toml_str(ROBOT, "t").unwrap()).unwrap();
    let q = |x: f64, y: f64, z: f64| UnitQuaternion::from_scaled_axis(Vector3::new(x, y, z));
    // Two reference samples 10 ms apart: the marker moves and turns between them.
    let track = Track {
        times: vec![1.0, 1.01],
        positions: vec![
            Vector3::new(0.3, -0.2, 0.4),
            Vector3::new(0.302, -0.199, 0.401),
        ],
        orientations: vec![q(0.4, -0.1, 0.2), q(0.402, -0.098, 0.203)],
    };
    let state = State {
        offsets: vec![[0.01, 0.02, -0.03]; 4],
        mount: q(0.02, -0.01, 0.03),
        frame_rotation: q(0.1, 0.05, -0.3),
        frame_translation: Vector3::new(0.1, -0.2, 0.5),
        marker_rotation: q(-0.3, 0.1, 0.05),
        marker_position: Vector3::new(0.02, -0.03, 0.05),
        tau: 0.002,
    };
    let slots = all_slots(4);
    let (lengths, theta, phi) = ([1.3; 4], [0.1; 4], [0.2; 4]);
    let z = SampleReadings {
        cables: [Some(&lengths), Some(&theta), Some(&phi)],
        attitude: Some([0.3, -0.2, 0.1]),
    };
    let sigma = Some([0.005; 3]);
    let t = 1.003;
    let eval = |s: &State| {
        let r = track.at(0, t + s.tau);
        let (mut rows, mut jac) = (Vec::new(), Vec::new());
        sample_rows(&robot, sigma, s, &slots, &r, &z, &mut rows, &mut jac).unwrap();
        (rows, jac)
    };
    let (rows, jac) = eval(&state);
    assert_eq!(rows.len(), 4 * 3 + 3);
    let p = slots.len();
    let h = 1e-6;
    for (j, slot) in slots.iter().enumerate() {
        let mut d = vec![0.0; p];
        d[j] = h;
        let plus = eval(&state.retract(&slots, &d)).0;
        d[j] = -h;
        let minus = eval(&state.retract(&slots, &d)).0;
        for n in 0..rows.len() {
            let fd = (plus[n].1 - minus[n].1) / (2.0 * h);
            let an = jac[n * p + j];
            assert!(
                (fd - an).abs() <= 1e-5 * (1.0 + fd.abs()),
                "row {n} ({:?}) {}: finite difference {fd} vs analytic {an}",
                rows[n].0,
                slot.name()
            );
        }
    }
}

#[test]
fn interpolation_is_linear_and_slerp() {
    let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.1));
    let q1 = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.3));
    let track = Track {
        times: vec![0.0, 2.0],
        positions: vec![Vector3::zeros(), Vector3::new(2.0, 4.0, -2.0)],
        orientations: vec![q0, q1],
    };
    let r = track.at(0, 0.5);
    assert!((r.position - Vector3::new(0.5, 1.0, -0.5)).norm() < 1e-15);
    assert!((r.orientation.angle() - 0.15).abs() < 1e-12);
    assert!((r.velocity - Vector3::new(1.0, 2.0, -1.0)).norm() < 1e-15);
    assert!((r.angular_velocity - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-12);
    assert_eq!(track.segment(-0.1, 10.0), None);
    assert_eq!(track.segment(2.0, 10.0), Some(0));
    assert_eq!(
        track.segment(1.0, 1.0),
        None,
        "a 2 s interval is a gap above 1 s"
    );
}
