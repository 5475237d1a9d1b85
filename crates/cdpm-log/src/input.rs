//! Cable measurements out of log messages: a fast `sensor_msgs/msg/JointState` CDR reader,
//! the JSON input channel, the joint-name → cable mapping, and the pairing of partial
//! messages (lengths and angles apart) into samples by timestamp.
//!
//! # The JSON input channel
//!
//! For logs without ROS: a channel with `message_encoding = "json"` (schema encoding
//! `jsonschema`, schema name [`JSON_SAMPLE_SCHEMA_NAME`], the schema text is
//! `json_sample_schema`) whose messages are
//!
//! ```json
//! {"timestamp_ns": 1700000000000000000,
//!  "lengths": [1.02, 0.98], "theta": null, "phi": [0.31, null]}
//! ```
//!
//! One entry per cable in the robot file's cable order; `null` (or a missing key, or a
//! shorter array) for a missing measurement. `timestamp_ns` is optional (default: the log
//! time). Lengths in metres, angles in radians.

use std::collections::HashMap;

use cdpm_analysis::RobotDescription;
use cdpm_core::Measurement;
use serde::Deserialize;

use crate::joint_names::JointPatterns;

/// Schema name of the JSON input channel.
pub const JSON_SAMPLE_SCHEMA_NAME: &str = "cdpm.CableSample";

/// The JSON Schema of the JSON input channel.
pub(crate) fn json_sample_schema() -> String {
    let arr = |d: &str| {
        serde_json::json!({"type": ["array", "null"], "items": {"type": ["number", "null"]},
        "description": d})
    };
    let v = serde_json::json!({
        "title": JSON_SAMPLE_SCHEMA_NAME,
        "description": "Cable measurements of one sample, one entry per cable (null = missing)",
        "type": "object",
        "properties": {
            "timestamp_ns": {"type": "integer", "minimum": 0,
                "description": "Sample time, ns since the epoch (default: the log time)"},
            "lengths": arr("Cable lengths [m]"),
            "theta": arr("First cable angle θ [rad] (spatial robots)"),
            "phi": arr("Second cable angle φ [rad] (the one angle of planar robots)"),
            "attitude": {"type": ["array", "null"], "items": {"type": "number"},
                "minItems": 4, "maxItems": 4,
                "description": "The attitude sensor's orientation in F, a unit quaternion [x, y, z, w] (as sensor_msgs/msg/Imu has it); read by robots with an attitude sensor"},
            "tilt": {"type": ["array", "null"], "items": {"type": "number"},
                "minItems": 2, "maxItems": 2,
                "description": "The inclinometer's roll and pitch [rad]; read by robots with a tilt sensor"}
        }
    });
    serde_json::to_string_pretty(&v).unwrap_or_default()
}

/// A JSON input message.
#[derive(Debug, Clone, Default, Deserialize, serde::Serialize, PartialEq)]
pub(crate) struct JsonSample {
    #[serde(default)]
    pub timestamp_ns: Option<u64>,
    #[serde(default)]
    pub lengths: Option<Vec<Option<f64>>>,
    #[serde(default)]
    pub theta: Option<Vec<Option<f64>>>,
    #[serde(default)]
    pub phi: Option<Vec<Option<f64>>>,
    /// The attitude sensor's orientation in F, a unit quaternion `[x, y, z, w]`
    /// (docs/conventions.md §Attitude and tilt).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attitude: Option<Vec<f64>>,
    /// The inclinometer's roll and pitch \[rad\] (docs/conventions.md §Attitude and tilt).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<Vec<f64>>,
}

/// What [`JsonSample::to_partial`] found wrong in a message, short of failing it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct JsonSampleIssues {
    /// Arrays (`lengths`, `theta`, `phi`) whose length is not the robot's cable count:
    /// extra entries are ignored, missing ones are missing measurements.
    pub wrong_lengths: u8,
    /// Values that are not finite (kept as missing).
    pub nan_values: u64,
    /// An `attitude` that is not a unit quaternion of 4 values (read as no attitude).
    pub invalid_attitude: bool,
    /// A `tilt` that is not 2 finite values (read as no tilt).
    pub invalid_tilt: bool,
}

impl JsonSample {
    /// The sample's values for a robot of `m` cables (time: `timestamp_ns`, else
    /// `log_time`), and what was wrong in it.
    pub(crate) fn to_partial(&self, log_time: u64, m: usize) -> (Partial, JsonSampleIssues) {
        let mut p = Partial::new(self.timestamp_ns.unwrap_or(log_time), log_time, m);
        let mut issues = JsonSampleIssues::default();
        for (arr, meas) in [
            (&self.lengths, Measurement::Length),
            (&self.theta, Measurement::Theta),
            (&self.phi, Measurement::Phi),
        ] {
            let Some(a) = arr else { continue };
            if a.len() != m {
                issues.wrong_lengths += 1;
            }
            for (i, v) in a.iter().enumerate().take(m) {
                let Some(v) = v else { continue };
                let s = slot(i, meas);
                p.given[s] = true;
                if v.is_finite() {
                    p.values[s] = *v;
                } else {
                    issues.nan_values += 1;
                }
            }
        }
        if let Some(q) = &self.attitude {
            let reading = <[f64; 4]>::try_from(q.as_slice())
                .ok()
                .and_then(crate::orientation::quaternion_reading);
            match reading {
                Some(v) => p.attitude = v,
                None => issues.invalid_attitude = true,
            }
        }
        if let Some(t) = &self.tilt {
            match <[f64; 2]>::try_from(t.as_slice()) {
                Ok(v) if v.iter().all(|x| x.is_finite()) => p.tilt = v,
                _ => issues.invalid_tilt = true,
            }
        }
        (p, issues)
    }
}

/// Why a JointState message could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum JointStateError {
    #[error("message ends early ({0} bytes)")]
    Short(usize),
    #[error("unknown CDR encapsulation {0:#04x}{1:02x}")]
    Encapsulation(u8, u8),
    #[error("joint name is not UTF-8")]
    Utf8,
}

/// A `JointState` read without copying: header stamp, the raw bytes of the name list
/// (compare them to reuse a mapping) and the positions.
#[derive(Debug, Clone, PartialEq)]
pub struct JointStateView<'a> {
    pub stamp_ns: Option<u64>,
    /// The name section (count + strings), as stored.
    pub names_raw: &'a [u8],
    pub name_count: usize,
    pub positions: Vec<f64>,
    little_endian: bool,
}

struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
    le: bool,
}

impl<'a> Cursor<'a> {
    fn align(&mut self, n: usize) {
        let r = self.pos % n;
        if r != 0 {
            self.pos += n - r;
        }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], JointStateError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.b.len());
        match end {
            Some(e) => {
                let s = &self.b[self.pos..e];
                self.pos = e;
                Ok(s)
            }
            None => Err(JointStateError::Short(self.b.len() + 4)),
        }
    }
    fn u32(&mut self) -> Result<u32, JointStateError> {
        self.align(4);
        let s: [u8; 4] = self.take(4)?.try_into().unwrap_or([0; 4]);
        Ok(if self.le {
            u32::from_le_bytes(s)
        } else {
            u32::from_be_bytes(s)
        })
    }
    fn f64(&mut self) -> Result<f64, JointStateError> {
        self.align(8);
        let s: [u8; 8] = self.take(8)?.try_into().unwrap_or([0; 8]);
        Ok(if self.le {
            f64::from_le_bytes(s)
        } else {
            f64::from_be_bytes(s)
        })
    }
    fn string(&mut self) -> Result<&'a [u8], JointStateError> {
        let n = self.u32()? as usize;
        let s = self.take(n)?;
        Ok(s.strip_suffix(&[0]).unwrap_or(s))
    }
}

/// Reads a CDR `sensor_msgs/msg/JointState` (either endianness). Velocity and effort are not
/// read.
pub fn read_joint_state(data: &[u8]) -> Result<JointStateView<'_>, JointStateError> {
    if data.len() < 4 {
        return Err(JointStateError::Short(data.len()));
    }
    let le = match (data[0], data[1]) {
        (0, 0) | (0, 2) => false,
        (0, 1) | (0, 3) => true,
        (a, b) => return Err(JointStateError::Encapsulation(a, b)),
    };
    let mut c = Cursor {
        b: &data[4..],
        pos: 0,
        le,
    };
    let sec = c.u32()? as i32;
    let nsec = c.u32()?;
    let _frame = c.string()?;
    c.align(4);
    let names_start = c.pos;
    let count = c.u32()? as usize;
    for _ in 0..count {
        c.string()?;
    }
    let names_raw = &c.b[names_start..c.pos];
    let n = c.u32()? as usize;
    // A corrupt count fails at the end of the data, without a huge allocation.
    if n > c.b.len() / 8 + 1 {
        return Err(JointStateError::Short(data.len()));
    }
    let mut positions = Vec::with_capacity(n);
    for _ in 0..n {
        positions.push(c.f64()?);
    }
    let stamp_ns = u64::try_from(sec)
        .ok()
        .map(|s| s * 1_000_000_000 + u64::from(nsec))
        .filter(|&t| t > 0);
    Ok(JointStateView {
        stamp_ns,
        names_raw,
        name_count: count,
        positions,
        little_endian: le,
    })
}

impl JointStateView<'_> {
    /// The joint names.
    pub fn names(&self) -> Result<Vec<String>, JointStateError> {
        let mut c = Cursor {
            b: self.names_raw,
            pos: 0,
            le: self.little_endian,
        };
        // The section starts 4-aligned in the CDR body (at the count), so alignment within it
        // (4 at most: counts and string lengths) is the same as in the body.
        let mut out = Vec::with_capacity(self.name_count);
        let count = c.u32()? as usize;
        for _ in 0..count {
            let s = c.string()?;
            out.push(
                std::str::from_utf8(s)
                    .map_err(|_| JointStateError::Utf8)?
                    .to_owned(),
            );
        }
        Ok(out)
    }
}

/// Slot of a measurement in a sample's value array: the analysis crate's layout.
pub use cdpm_analysis::dynamic::slot;

/// Joint name → value slot, for one robot.
#[derive(Debug, Clone)]
pub struct JointMap {
    by_name: HashMap<String, usize>,
    /// The slots the robot has sensors for (a complete sample fills all of them).
    pub expected: Vec<bool>,
    pub cables: usize,
}

impl JointMap {
    /// Names from the robot file's `joint_*` overrides, else from `patterns`.
    pub fn new(desc: &RobotDescription, patterns: &JointPatterns) -> Self {
        let m = desc.cables.len();
        let mut by_name = HashMap::new();
        let mut expected = vec![false; 3 * m];
        for (i, c) in desc.cables.iter().enumerate() {
            let s = desc.cable_sensors(i);
            for (meas, has, over, pat) in [
                (
                    Measurement::Length,
                    s.length.is_some(),
                    &c.joint_length,
                    &patterns.length,
                ),
                (
                    Measurement::Theta,
                    s.theta.is_some(),
                    &c.joint_theta,
                    &patterns.theta,
                ),
                (
                    Measurement::Phi,
                    s.phi.is_some(),
                    &c.joint_phi,
                    &patterns.phi,
                ),
            ] {
                let name = over
                    .clone()
                    .unwrap_or_else(|| pat.replace("<i>", &(i + 1).to_string()));
                by_name.insert(name, slot(i, meas));
                expected[slot(i, meas)] = has;
            }
        }
        JointMap {
            by_name,
            expected,
            cables: m,
        }
    }

    /// For each joint of a name list, its slot (or none).
    pub(crate) fn resolve(&self, names: &[String]) -> (Vec<Option<usize>>, usize) {
        let mut unknown = 0;
        let v = names
            .iter()
            .map(|n| {
                let s = self.by_name.get(n).copied();
                unknown += usize::from(s.is_none());
                s
            })
            .collect();
        (v, unknown)
    }

    /// The joint name of a slot (for messages).
    pub(crate) fn name_of(&self, slot: usize) -> Option<&str> {
        self.by_name
            .iter()
            .find(|(_, s)| **s == slot)
            .map(|(n, _)| n.as_str())
    }
}

/// Part of a sample: the values one message gave (NaN where it gave none).
#[derive(Debug, Clone, PartialEq)]
pub struct Partial {
    /// Sample time (header stamp, else log time), ns.
    pub t: u64,
    /// Log time of the latest message that contributed.
    pub log_time: u64,
    pub values: Vec<f64>,
    /// Slots some message has given (even as NaN).
    pub given: Vec<bool>,
    /// The attitude sensor's reading paired with the sample (a rotation vector, rad;
    /// `imu_input`), NaN when none is.
    pub attitude: [f64; 3],
    /// The inclinometer's roll and pitch paired with the sample (rad), NaN when none is.
    pub tilt: [f64; 2],
}

impl Partial {
    /// An empty partial of `m` cables.
    pub fn new(t: u64, log_time: u64, m: usize) -> Self {
        Partial {
            t,
            log_time,
            values: vec![f64::NAN; 3 * m],
            given: vec![false; 3 * m],
            attitude: [f64::NAN; 3],
            tilt: [f64::NAN; 2],
        }
    }
    fn overlaps(&self, other: &Partial) -> bool {
        self.given.iter().zip(&other.given).any(|(a, b)| *a && *b)
    }
    fn complete(&self, expected: &[bool]) -> bool {
        self.given.iter().zip(expected).all(|(g, e)| *g || !*e)
    }
}

/// Pairs partial messages into samples: a partial joins a pending sample within
/// `tolerance_ns` that it does not overlap; a sample is emitted once every expected slot is
/// given, or once it is older than the newest partial by more than `window_ns`.
#[derive(Debug)]
pub(crate) struct Pairer {
    tolerance_ns: u64,
    window_ns: u64,
    expected: Vec<bool>,
    pending: Vec<Partial>,
    newest: u64,
    /// Samples emitted with some expected slot never given.
    pub incomplete: u64,
    /// Messages merged into another one's sample.
    pub merged: u64,
}

impl Pairer {
    pub fn new(tolerance_ns: u64, expected: Vec<bool>) -> Self {
        Pairer {
            tolerance_ns,
            window_ns: (tolerance_ns.saturating_mul(4)).max(50_000_000),
            expected,
            pending: Vec::new(),
            newest: 0,
            incomplete: 0,
            merged: 0,
        }
    }

    /// Messages within this many nanoseconds form one sample.
    pub fn tolerance_ns(&self) -> u64 {
        self.tolerance_ns
    }

    /// A pending sample is emitted, complete or not, once a partial this much newer came.
    pub(crate) fn window_ns(&self) -> u64 {
        self.window_ns
    }

    /// Adds a partial; pushes the samples that are ready onto `out`.
    pub fn push(&mut self, p: Partial, out: &mut Vec<Partial>) {
        self.newest = self.newest.max(p.t);
        let tol = self.tolerance_ns;
        let hit = self
            .pending
            .iter()
            .position(|q| q.t.abs_diff(p.t) <= tol && !q.overlaps(&p));
        let idx = match hit {
            Some(i) => {
                let q = &mut self.pending[i];
                for (k, g) in p.given.iter().enumerate() {
                    if *g {
                        q.given[k] = true;
                        q.values[k] = p.values[k];
                    }
                }
                if p.attitude.iter().all(|v| v.is_finite()) {
                    q.attitude = p.attitude;
                }
                if p.tilt.iter().all(|v| v.is_finite()) {
                    q.tilt = p.tilt;
                }
                q.log_time = q.log_time.max(p.log_time);
                self.merged += 1;
                i
            }
            None => {
                self.pending.push(p);
                self.pending.len() - 1
            }
        };
        if self.pending[idx].complete(&self.expected) {
            // Older pending samples go first, to keep time order.
            let t = self.pending[idx].t;
            self.flush_where(out, |q| q.t < t);
            if let Some(i) = self.pending.iter().position(|q| q.t == t) {
                let q = self.pending.remove(i);
                out.push(q);
            }
        }
        let limit = self.newest.saturating_sub(self.window_ns);
        self.flush_where(out, |q| q.t < limit);
    }

    fn flush_where(&mut self, out: &mut Vec<Partial>, pred: impl Fn(&Partial) -> bool) {
        if !self.pending.iter().any(&pred) {
            return;
        }
        let mut keep = Vec::with_capacity(self.pending.len());
        let mut ready: Vec<Partial> = Vec::new();
        for q in self.pending.drain(..) {
            if pred(&q) {
                ready.push(q)
            } else {
                keep.push(q)
            }
        }
        self.pending = keep;
        ready.sort_by_key(|q| q.t);
        for q in ready {
            if !q.complete(&self.expected) {
                self.incomplete += 1;
            }
            out.push(q);
        }
    }

    /// Emits everything pending.
    pub fn finish(&mut self, out: &mut Vec<Partial>) {
        self.flush_where(out, |_| true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::{self, Header, JointState, Time};

    fn js(names: &[&str], pos: &[f64], t: u64) -> Vec<u8> {
        ros2::encode(&JointState {
            header: Header {
                stamp: Time::from_nanos(t),
                frame_id: "base".into(),
            },
            name: names.iter().map(|s| s.to_string()).collect(),
            position: pos.to_vec(),
            velocity: vec![],
            effort: vec![0.5],
        })
        .unwrap()
    }

    #[test]
    fn fast_reader_matches_serde() {
        for names in [
            &["a"][..],
            &["cable1_length", "cable1_phi", "xy"][..],
            &[][..],
        ] {
            let pos: Vec<f64> = (0..names.len()).map(|k| k as f64 * 0.25 - 1.0).collect();
            let b = js(names, &pos, 1_700_000_000_123_456_789);
            let v = read_joint_state(&b).unwrap();
            assert_eq!(v.positions, pos);
            assert_eq!(v.stamp_ns, Some(1_700_000_000_123_456_789));
            assert_eq!(v.names().unwrap(), names);
            // Every truncation fails cleanly.
            for cut in 0..b.len() {
                let _ = read_joint_state(&b[..cut]);
            }
        }
    }

    #[test]
    fn pairing_by_time() {
        let expected = vec![true, false, true, true, false, true];
        let mut p = Pairer::new(1_000_000, expected);
        let mut out = Vec::new();
        let part = |t: u64, slots: &[usize]| {
            let mut q = Partial::new(t, t, 2);
            for &s in slots {
                q.given[s] = true;
                q.values[s] = s as f64;
            }
            q
        };
        p.push(part(10_000_000, &[0, 3]), &mut out);
        assert!(out.is_empty());
        p.push(part(10_500_000, &[2, 5]), &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].values[5], 5.0);
        // A lone half, then a full sample much later: the half comes out first, incomplete.
        p.push(part(20_000_000, &[0, 3]), &mut out);
        p.push(part(200_000_000, &[0, 2, 3, 5]), &mut out);
        assert_eq!(out.len(), 3);
        assert_eq!(out[1].t, 20_000_000);
        assert_eq!(p.incomplete, 1);
    }

    #[test]
    fn json_attitude_is_the_quaternion_as_a_rotation_vector_and_survives_pairing() {
        let (h, c) = (0.3_f64.cos(), 0.3_f64.sin());
        let text = format!(
            r#"{{"timestamp_ns": 5, "lengths": [1.0, null], "attitude": [{c}, 0, 0, {h}]}}"#
        );
        let j: JsonSample = serde_json::from_str(&text).unwrap();
        let (p, issues) = j.to_partial(9, 2);
        assert!(!issues.invalid_attitude);
        // [sin(a/2), 0, 0, cos(a/2)] is a turn of a = 0.6 rad about x.
        assert!((p.attitude[0] - 0.6).abs() < 1e-12 && p.attitude[1..] == [0.0, 0.0]);
        // The lengths' half and the angles' half of a sample: the attitude of either stays.
        let mut pairer = Pairer::new(1000, vec![true, true, false, true, true, false]);
        let mut other = Partial::new(5, 5, 2);
        other.given[1] = true;
        other.given[4] = true;
        let mut out = Vec::new();
        pairer.push(p.clone(), &mut out);
        pairer.push(other, &mut out);
        let lengths_given = Partial {
            given: vec![false, false, false, true, false, false],
            ..Partial::new(5, 5, 2)
        };
        pairer.push(lengths_given, &mut out);
        pairer.finish(&mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].attitude, p.attitude);
        for bad in ["[0, 0, 0, 2]", "[0, 0, 1]", "[0, 0, 0, 1, 0]"] {
            let j: JsonSample =
                serde_json::from_str(&format!(r#"{{"lengths": [1, 1], "attitude": {bad}}}"#))
                    .unwrap();
            let (p, issues) = j.to_partial(9, 2);
            assert!(issues.invalid_attitude, "{bad}");
            assert!(p.attitude.iter().all(|v| v.is_nan()), "{bad}");
        }
    }
}
