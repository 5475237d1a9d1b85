//! The `[log.csv]` section: how a CSV log's columns map to a robot's measurements
//! (docs/conventions.md §CSV logs).

use serde::{Deserialize, Serialize};

/// How the CLI reads a CSV log. The header row names the columns: the time column, one
/// column per measurement named as the measurement's joint name (`cable1_length`,
/// `cable1_theta`, `cable1_phi` … or the cable's `joint_length` / `joint_theta` /
/// `joint_phi`), and optionally three ground-truth position columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CsvColumns {
    /// The sample-time column.
    #[serde(default = "default_time")]
    pub time: String,
    /// Unit of the time column.
    #[serde(default)]
    pub time_unit: TimeUnit,
    /// Unit of the length columns.
    #[serde(default)]
    pub length_unit: LengthUnit,
    /// Unit of the angle columns.
    #[serde(default)]
    pub angle_unit: AngleUnit,
    /// The ground-truth position columns x, y, z \[m\] (in `length_unit`), e.g. from motion
    /// capture; read when all three are in the header.
    #[serde(default = "default_truth")]
    pub ground_truth: [String; 3],
    /// The attitude sensor's orientation columns x, y, z, w (the unit quaternion of the
    /// sensor frame in F, as `sensor_msgs/msg/Imu` carries it); read when all four are in
    /// the header and the robot reads an attitude sensor (docs/real-robots.md).
    #[serde(default = "default_attitude")]
    pub attitude: [String; 4],
    /// The inclinometer's roll and pitch columns (in `angle_unit`); read when both are in
    /// the header and the robot reads a tilt sensor.
    #[serde(default = "default_tilt")]
    pub tilt: [String; 2],
    /// The field delimiter (one ASCII character; `"\t"` for tab-separated files).
    #[serde(default = "default_delimiter")]
    pub delimiter: char,
}

/// Unit of a CSV log's time column.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeUnit {
    /// Seconds, decimal (as in MATLAB, LabVIEW and TwinCAT exports).
    #[default]
    S,
    Ms,
    Us,
    /// Integer nanoseconds (as in ROS).
    Ns,
}

impl TimeUnit {
    /// Nanoseconds per unit.
    pub fn nanos(self) -> u64 {
        match self {
            TimeUnit::S => 1_000_000_000,
            TimeUnit::Ms => 1_000_000,
            TimeUnit::Us => 1_000,
            TimeUnit::Ns => 1,
        }
    }
}

/// Unit of a CSV log's length columns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    #[default]
    M,
    Mm,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Mm => 1e-3,
        }
    }
}

/// Unit of a CSV log's angle columns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    #[default]
    Rad,
    Deg,
}

impl AngleUnit {
    /// Radians per unit.
    pub fn radians(self) -> f64 {
        match self {
            AngleUnit::Rad => 1.0,
            AngleUnit::Deg => core::f64::consts::PI / 180.0,
        }
    }
}

fn default_time() -> String {
    "time".into()
}
fn default_truth() -> [String; 3] {
    ["truth_x".into(), "truth_y".into(), "truth_z".into()]
}
fn default_attitude() -> [String; 4] {
    [
        "imu_qx".into(),
        "imu_qy".into(),
        "imu_qz".into(),
        "imu_qw".into(),
    ]
}
fn default_tilt() -> [String; 2] {
    ["tilt_roll".into(), "tilt_pitch".into()]
}
fn default_delimiter() -> char {
    ','
}

impl Default for CsvColumns {
    fn default() -> Self {
        CsvColumns {
            time: default_time(),
            time_unit: TimeUnit::default(),
            length_unit: LengthUnit::default(),
            angle_unit: AngleUnit::default(),
            ground_truth: default_truth(),
            attitude: default_attitude(),
            tilt: default_tilt(),
            delimiter: default_delimiter(),
        }
    }
}

impl CsvColumns {
    /// The delimiter as the byte a CSV reader takes; `None` unless it is one ASCII character
    /// other than a quote, a line end or a digit.
    pub fn delimiter_byte(&self) -> Option<u8> {
        let c = self.delimiter;
        (c.is_ascii() && !matches!(c, '"' | '\n' | '\r' | '0'..='9' | '.' | '-')).then_some(c as u8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_units() {
        let c: CsvColumns = toml::from_str("").unwrap();
        assert_eq!(c, CsvColumns::default());
        assert_eq!(c.delimiter_byte(), Some(b','));
        let c: CsvColumns = toml::from_str(
            "time = \"t\"\ntime_unit = \"ns\"\nangle_unit = \"deg\"\ndelimiter = \";\"",
        )
        .unwrap();
        assert_eq!((c.time.as_str(), c.time_unit.nanos()), ("t", 1));
        assert!((c.angle_unit.radians() * 180.0 - core::f64::consts::PI).abs() < 1e-15);
        assert_eq!(c.delimiter_byte(), Some(b';'));
        let bad: CsvColumns = toml::from_str("delimiter = \".\"").unwrap();
        assert_eq!(bad.delimiter_byte(), None);
        assert!(toml::from_str::<CsvColumns>("time_unit = \"minutes\"").is_err());
    }
}
