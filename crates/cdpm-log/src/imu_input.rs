//! The platform's attitude out of `sensor_msgs/msg/Imu` messages, and its pairing with the
//! cable samples: each sample gets the Imu orientation nearest to it in time within the
//! pairing tolerance, or NaN (docs/conventions.md §Attitude and tilt).
//!
//! The Imu's `orientation` is taken as the attitude sensor's frame `R_s` in F (the Imu's
//! world frame is the robot's fixed frame); the core removes the mounting rotation of the
//! robot file's `attitude = { mount = … }`. An inclinometer's topic is read the same way,
//! its reading being the roll and pitch of that orientation (its yaw is ignored; the mount
//! is the file's `tilt = { mount = … }`).

use std::collections::VecDeque;

use cdpm_core::nalgebra::UnitQuaternion;
use serde::Serialize;

use crate::input::Partial;
use crate::metrics::Truth;
pub use crate::orientation::{quaternion_reading, tilt_of, tilt_orientation};
use crate::ros2::{self, Imu, Quaternion};

/// What one Imu message gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ImuOrientation {
    /// The rotation vector of the sensor's frame in F \[rad\].
    Reading([f64; 3]),
    /// `orientation_covariance[0] == -1`: the message carries no orientation.
    Absent,
    /// Not a unit quaternion (or not finite).
    Invalid,
}

/// The orientation of a decoded Imu message.
pub fn orientation(msg: &Imu) -> ImuOrientation {
    if msg.orientation_covariance[0] == -1.0 {
        return ImuOrientation::Absent;
    }
    let Quaternion { x, y, z, w } = msg.orientation;
    match quaternion_reading([x, y, z, w]) {
        Some(v) => ImuOrientation::Reading(v),
        None => ImuOrientation::Invalid,
    }
}

/// The Imu message of an attitude reading (a rotation vector) and its σ per axis, stamped
/// `t_ns`: the orientation with a diagonal covariance; angular velocity and linear
/// acceleration marked as not given.
pub fn message(t_ns: u64, frame_id: &str, reading: [f64; 3], sigma: [f64; 3]) -> Imu {
    let q = UnitQuaternion::from_scaled_axis(cdpm_core::nalgebra::Vector3::from(reading));
    let mut msg = quaternion_message(t_ns, frame_id, [q.i, q.j, q.k, q.w]);
    for (k, s) in sigma.iter().enumerate() {
        msg.orientation_covariance[4 * k] = s * s;
    }
    msg
}

/// The Imu message of an orientation quaternion (x, y, z, w) as given, stamped `t_ns`, its
/// covariance unknown (zeros, as ROS has it; the robot file's σ weights it); angular velocity
/// and linear acceleration marked as not given.
pub fn quaternion_message(t_ns: u64, frame_id: &str, q: [f64; 4]) -> Imu {
    let mut none = [0.0; 9];
    none[0] = -1.0;
    Imu {
        header: ros2::Header {
            stamp: ros2::Time::from_nanos(t_ns),
            frame_id: frame_id.to_string(),
        },
        orientation: Quaternion {
            x: q[0],
            y: q[1],
            z: q[2],
            w: q[3],
        },
        orientation_covariance: [0.0; 9],
        angular_velocity: ros2::Vector3::default(),
        angular_velocity_covariance: none,
        linear_acceleration: ros2::Vector3::default(),
        linear_acceleration_covariance: none,
    }
}

/// What an Imu topic is read for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Reads {
    /// The orientation: the attitude sensor's reading.
    #[default]
    Attitude,
    /// The orientation's roll and pitch: the inclinometer's reading.
    Tilt,
}

/// What was read on an Imu topic.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ImuCounts {
    /// The topic read (none: the robot has no such sensor and its file names no topic).
    pub topic: Option<String>,
    pub reads: Reads,
    pub messages: u64,
    /// Messages without an orientation (`orientation_covariance[0] == -1`), ignored.
    pub without_orientation: u64,
    /// Messages that could not be decoded or whose orientation is not a unit quaternion.
    pub invalid: u64,
    /// Samples given an attitude reading from this topic.
    pub samples_with_attitude: u64,
    /// Samples given a tilt reading (roll, pitch) from this topic.
    pub samples_with_tilt: u64,
}

impl ImuCounts {
    /// What went wrong with the Imu input, one warning a line (none when all is well).
    pub fn warnings(&self, samples: u64) -> Vec<String> {
        let Some(topic) = &self.topic else {
            return Vec::new();
        };
        let (what, paired) = match self.reads {
            Reads::Attitude => ("attitude", self.samples_with_attitude),
            Reads::Tilt => ("tilt", self.samples_with_tilt),
        };
        let mut w = Vec::new();
        if self.messages == 0 {
            w.push(format!(
                "no sensor_msgs/msg/Imu message on {topic}: the samples have no {what} reading"
            ));
            return w;
        }
        if self.without_orientation > 0 {
            w.push(format!(
                "{} Imu messages on {topic} carry no orientation (orientation_covariance[0] = -1): ignored",
                self.without_orientation
            ));
        }
        if self.invalid > 0 {
            w.push(format!(
                "{} Imu messages on {topic} are undecodable or hold no unit quaternion: ignored",
                self.invalid
            ));
        }
        let missing = samples.saturating_sub(paired);
        if missing > 0 {
            w.push(format!(
                "{missing} of {samples} samples have no Imu orientation on {topic} within the pairing tolerance"
            ));
        }
        w
    }
}

/// Holds the cable samples until the Imu readings around them have been read, then gives
/// each the nearest one within the tolerance.
#[derive(Debug)]
pub struct ImuPairing {
    readings: Truth,
    held: VecDeque<Partial>,
    tolerance_ns: u64,
    /// A sample is released without waiting further once samples this much newer exist
    /// (an Imu that stopped or lags far behind), as the cable pairing's window.
    window_ns: u64,
    newest_sample: u64,
    pub counts: ImuCounts,
}

impl ImuPairing {
    pub fn new(topic: String, reads: Reads, tolerance_ns: u64, window_ns: u64) -> Self {
        ImuPairing {
            readings: Truth::default(),
            held: VecDeque::new(),
            tolerance_ns,
            window_ns,
            newest_sample: 0,
            counts: ImuCounts {
                topic: Some(topic),
                reads,
                ..ImuCounts::default()
            },
        }
    }

    /// One message of the Imu topic.
    pub fn message(&mut self, data: &[u8], log_time: u64) {
        self.counts.messages += 1;
        let Ok(msg) = ros2::decode::<Imu>(data) else {
            self.counts.invalid += 1;
            return;
        };
        let reading = match (orientation(&msg), self.counts.reads) {
            (ImuOrientation::Reading(v), Reads::Tilt) => match tilt_of(v) {
                Some([roll, pitch]) => ImuOrientation::Reading([roll, pitch, 0.0]),
                None => ImuOrientation::Invalid,
            },
            (o, _) => o,
        };
        match reading {
            ImuOrientation::Reading(v) => {
                let t = msg.header.time_or(log_time);
                self.readings.push(t, v);
            }
            ImuOrientation::Absent => self.counts.without_orientation += 1,
            ImuOrientation::Invalid => self.counts.invalid += 1,
        }
    }

    /// A complete cable sample, held until [`ImuPairing::release`] gives it its attitude.
    pub fn hold(&mut self, p: Partial) {
        self.newest_sample = self.newest_sample.max(p.t);
        self.held.push_back(p);
    }

    /// Moves to `out`, in order, the held samples whose Imu neighbourhood has been read (all
    /// of them when `all`: the end of the input), each with the nearest Imu orientation.
    pub fn release(&mut self, out: &mut Vec<Partial>, all: bool) {
        let tol = self.tolerance_ns;
        while let Some(p) = self.held.front() {
            let read_past = self
                .readings
                .latest()
                .is_some_and(|l| l >= p.t.saturating_add(tol));
            let stale = self.newest_sample > p.t.saturating_add(self.window_ns);
            if !(all || read_past || stale) {
                break;
            }
            let Some(mut p) = self.held.pop_front() else {
                break;
            };
            if let Some(v) = self.readings.nearest(p.t, tol) {
                match self.counts.reads {
                    Reads::Attitude => {
                        p.attitude = v;
                        self.counts.samples_with_attitude += 1;
                    }
                    Reads::Tilt => {
                        p.tilt = [v[0], v[1]];
                        self.counts.samples_with_tilt += 1;
                    }
                }
            }
            // Readings that no later sample can be paired with (samples come out nearly in
            // time order; a window's worth of slack for those that do not).
            self.readings
                .forget_before(p.t.saturating_sub(tol.saturating_add(self.window_ns)));
            out.push(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu(t: u64, v: [f64; 3]) -> Vec<u8> {
        ros2::encode(&message(t, "imu", v, [0.01; 3])).unwrap()
    }

    #[test]
    fn orientation_round_trips_and_absent_or_bad_ones_are_not_readings() {
        let v = [0.1, -0.2, 0.3];
        let m = message(5, "imu", v, [0.01, 0.02, 0.03]);
        let ImuOrientation::Reading(back) = orientation(&m) else {
            panic!("a reading")
        };
        for k in 0..3 {
            assert!((back[k] - v[k]).abs() < 1e-12);
        }
        assert!((m.orientation_covariance[8] - 9e-4).abs() < 1e-15);
        let mut absent = m.clone();
        absent.orientation_covariance[0] = -1.0;
        assert_eq!(orientation(&absent), ImuOrientation::Absent);
        let mut zero = m.clone();
        zero.orientation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert_eq!(orientation(&zero), ImuOrientation::Invalid);
        let mut nan = m;
        nan.orientation.x = f64::NAN;
        assert_eq!(orientation(&nan), ImuOrientation::Invalid);
    }

    #[test]
    fn samples_get_the_nearest_reading_within_the_tolerance() {
        let ms = 1_000_000;
        let mut p = ImuPairing::new("/imu".into(), Reads::Attitude, 2 * ms, 50 * ms);
        let mut out = Vec::new();
        p.message(&imu(10 * ms, [0.1, 0.0, 0.0]), 0);
        p.message(&imu(13 * ms, [0.2, 0.0, 0.0]), 0);
        p.hold(Partial::new(12 * ms, 0, 1));
        // A nearer reading may still come up to 12 ms + the tolerance: held.
        p.release(&mut out, false);
        assert!(out.is_empty());
        p.message(&imu(16 * ms, [0.3, 0.0, 0.0]), 0);
        p.release(&mut out, false);
        assert_eq!(out.len(), 1);
        assert!(
            (out[0].attitude[0] - 0.2).abs() < 1e-12,
            "{:?}",
            out[0].attitude
        );
        // Nothing within the tolerance: NaN.
        p.hold(Partial::new(30 * ms, 0, 1));
        p.message(&imu(40 * ms, [0.4, 0.0, 0.0]), 0);
        p.release(&mut out, false);
        assert_eq!(out.len(), 2);
        assert!(out[1].attitude.iter().all(|v| v.is_nan()));
        // An Imu that stopped: a sample goes once newer ones are a window ahead.
        p.hold(Partial::new(100 * ms, 0, 1));
        p.hold(Partial::new(151 * ms, 0, 1));
        p.release(&mut out, false);
        assert_eq!(out.len(), 3);
        p.release(&mut out, true);
        assert_eq!(out.len(), 4);
        assert_eq!(p.counts.samples_with_attitude, 1);
        assert_eq!(p.counts.messages, 4);
    }

    #[test]
    fn undecodable_and_orientationless_messages_are_counted() {
        let mut p = ImuPairing::new("/imu".into(), Reads::Attitude, 0, 0);
        p.message(&[0, 1, 0, 0, 1, 2], 0);
        let mut m = message(5, "imu", [0.0; 3], [0.01; 3]);
        m.orientation_covariance[0] = -1.0;
        p.message(&ros2::encode(&m).unwrap(), 0);
        assert_eq!((p.counts.invalid, p.counts.without_orientation), (1, 1));
        let w = p.counts.warnings(3);
        assert!(
            w.iter().any(|s| s.contains("carry no orientation")),
            "{w:?}"
        );
        assert!(w.iter().any(|s| s.contains("3 of 3 samples")), "{w:?}");
    }

    #[test]
    fn a_tilt_topic_gives_roll_and_pitch_whatever_the_yaw() {
        // The orientation of a tilt reading reads back as that reading.
        for (roll, pitch) in [(0.1, -0.2), (-1.2, 0.7), (0.0, 0.0), (2.5, -1.4)] {
            let q = tilt_orientation([roll, pitch]);
            let v = quaternion_reading(q).unwrap();
            let [r, p] = tilt_of(v).unwrap();
            assert!(
                (r - roll).abs() < 1e-12 && (p - pitch).abs() < 1e-12,
                "{roll} {pitch}"
            );
        }
        // An Imu turned 1 rad about the vertical, then rolled and pitched: the yaw is not in
        // the reading (ZYX: R = Rz(yaw) Ry(pitch) Rx(roll)).
        let q = UnitQuaternion::from_euler_angles(0.1, -0.2, 1.0);
        let v = q.scaled_axis();
        let mut p = ImuPairing::new("/tilt".into(), Reads::Tilt, 0, 0);
        p.message(&imu(7, [v.x, v.y, v.z]), 0);
        p.hold(Partial::new(7, 0, 1));
        let mut out = Vec::new();
        p.release(&mut out, true);
        assert!((out[0].tilt[0] - 0.1).abs() < 1e-12 && (out[0].tilt[1] + 0.2).abs() < 1e-12);
        assert!(out[0].attitude.iter().all(|a| a.is_nan()));
        assert_eq!(
            (p.counts.samples_with_tilt, p.counts.samples_with_attitude),
            (1, 0)
        );
        // The x axis vertical: roll is undefined, not a reading.
        let up =
            UnitQuaternion::from_euler_angles(0.0, -std::f64::consts::FRAC_PI_2, 0.0).scaled_axis();
        p.message(&imu(9, [up.x, up.y, up.z]), 0);
        assert_eq!(p.counts.invalid, 1);
    }
}
