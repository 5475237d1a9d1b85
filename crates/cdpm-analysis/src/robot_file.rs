//! The robot description format shared by the CLI (`--robot robot.toml`) and Python
//! (`Robot.from_toml`, `Robot.from_dict`). One TOML (or JSON) document per robot:
//!
//! ```toml
//! name = "paper planar robot"
//! model = "planar_point"        # planar_point | planar_rigid | spatial_point | spatial_rigid
//! sigma_length = 0.02           # default σ of every length sensor [m]
//! sigma_angle = 0.0314159       # default σ of every angle sensor [rad]
//! alpha_length = 1.0            # α_ρ of eq. (20)
//! alpha_angle = 1.0             # α_ψ of eq. (20)
//! # length_scale = 1.0          # common scale of the length sensors (see length_offset)
//! # attitude = { sigma = 0.0087, mount = [0.0, 0.0, 0.0] }  # platform AHRS (spatial_rigid): σ [rad], one or per axis x, y, z (default 0.5°); mount: sensor-to-platform rotation vector [rad] (default identity)
//! # tilt = { sigma = [0.0017, 0.0017] }  # platform inclinometer (spatial_rigid): σ of roll, pitch [rad] (default 0.1°), mount as above
//!
//! [[cable]]
//! anchor = [0.0, 0.0]           # a_i: 2 coordinates for planar models, 3 for spatial ones
//! # attachment = [0.0, 0.0]     # r_i, rigid-body models only (default: origin)
//! # frame = [[1,0,0],[0,0,-1],[0,1,0]]  # Q_Ai, rows of the matrix (columns = axes in F); default: docs/conventions.md
//! # sensors = ["length", "phi"] # default: length + phi (planar), length + theta + phi (spatial)
//! # sigma_length = 0.01         # per-cable σ overrides
//! # joint_length = "cable1_length"  # joint names in logs (defaults cable<i>_length/_theta/_phi)
//! # length_offset = 0.0         # sensor model (e.g. from `calibration`): raw ρ = length_scale·ρ + length_offset
//! # theta_offset = 0.0          # raw θ = θ + theta_offset [rad]
//! # phi_offset = 0.0            # raw φ = φ + phi_offset [rad]
//! # pulley_radius = 0.03        # swivel pulley at the anchor [m] (docs/conventions.md §Swivel pulleys); default 0: a point anchor
//! # t_min = 1.0                 # this cable's tension limits in the statics [N] (default: the statics' common pair)
//! # t_max = 80.0
//!
//! [[cable]]
//! anchor = [1.0, 0.0]
//!
//! [log]                         # where the CLI finds the measurements (all optional)
//! joint_states = ["/joint_states"]  # JointState (or JSON) topics; lengths and angles may be apart
//! ground_truth = "/ground_truth"    # geometry_msgs/msg/PoseStamped reference poses
//! # imu = "/imu/data"           # sensor_msgs/msg/Imu orientations (default /imu/data with an attitude sensor)
//! # tilt = "/tilt"              # sensor_msgs/msg/Imu whose roll and pitch are the inclinometer's (default /tilt with a tilt sensor)
//! # frame_id = "world"          # frame_id of the estimated poses
//! # pairing_tolerance_ns = 500000  # messages this close in time form one sample
//!
//! [log.csv]                     # CSV logs: the header names the columns (all optional)
//! # time = "time"               # sample-time column; time_unit = "s" | "ms" | "us" | "ns"
//! # length_unit = "m"           # or "mm"; angle_unit = "rad" or "deg"
//! # ground_truth = ["truth_x", "truth_y", "truth_z"]  # reference position columns
//! # attitude = ["imu_qx", "imu_qy", "imu_qz", "imu_qw"]  # attitude sensor quaternion columns
//! # tilt = ["tilt_roll", "tilt_pitch"]  # inclinometer roll and pitch columns (angle_unit)
//! # delimiter = ","             # one ASCII character ("\t" for tabs)
//! # measurement columns: the joint names (cable1_length, cable1_theta, … or joint_length …)
//! ```

mod csv_columns;
mod locate;
mod validate;

pub use csv_columns::{AngleUnit, CsvColumns, LengthUnit, TimeUnit};

use serde::{Deserialize, Serialize};

use cdpm_core::{DEFAULT_SIGMA_ANGLE, DEFAULT_SIGMA_LENGTH, Measurement, PoseModel};

pub(crate) use locate::Section;

/// Fewest cables a robot file may have.
pub const MIN_CABLES: usize = 2;
/// Most cables a robot file may have (each count is one monomorphisation of the core).
pub const MAX_CABLES: usize = 16;
/// Largest coordinate magnitude \[m\] a robot file may hold: beyond it the unit is wrong
/// (the files are in metres) and the squares of distances lose all precision.
pub const MAX_COORDINATE: f64 = 1e6;

/// Where a description was read from: the name that prefixes its errors and, for TOML,
/// the text whose lines they cite. Not part of the description's value: two descriptions
/// that differ only in their origin are equal.
#[derive(Debug, Clone, Default)]
pub struct Origin {
    /// The file's path, `builtin:<name>` or `robot`.
    pub source_name: Option<String>,
    /// The TOML text.
    pub text: Option<std::sync::Arc<str>>,
}

impl AsRef<RobotDescription> for RobotDescription {
    fn as_ref(&self) -> &RobotDescription {
        self
    }
}

impl PartialEq for Origin {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Pose model names as written in files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelName {
    PlanarPoint,
    PlanarRigid,
    SpatialPoint,
    SpatialRigid,
}

impl From<ModelName> for PoseModel {
    fn from(m: ModelName) -> Self {
        match m {
            ModelName::PlanarPoint => PoseModel::PlanarPoint,
            ModelName::PlanarRigid => PoseModel::PlanarRigid,
            ModelName::SpatialPoint => PoseModel::SpatialPoint,
            ModelName::SpatialRigid => PoseModel::SpatialRigid,
        }
    }
}

impl From<PoseModel> for ModelName {
    fn from(m: PoseModel) -> Self {
        match m {
            PoseModel::PlanarPoint => ModelName::PlanarPoint,
            PoseModel::PlanarRigid => ModelName::PlanarRigid,
            PoseModel::SpatialPoint => ModelName::SpatialPoint,
            PoseModel::SpatialRigid => ModelName::SpatialRigid,
        }
    }
}

/// Measurement names as written in files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorName {
    Length,
    Theta,
    Phi,
}

impl From<SensorName> for Measurement {
    fn from(s: SensorName) -> Self {
        match s {
            SensorName::Length => Measurement::Length,
            SensorName::Theta => Measurement::Theta,
            SensorName::Phi => Measurement::Phi,
        }
    }
}

/// One `[[cable]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CableDescription {
    /// Anchor (cable exit point) `a_i` in F.
    pub anchor: Vec<f64>,
    /// Attachment `r_i` in the platform frame (rigid-body models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attachment: Option<Vec<f64>>,
    /// Anchor-frame orientation `Q_Ai`, as the rows of the matrix.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<[[f64; 3]; 3]>,
    /// Which measurements this cable has.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<Vec<SensorName>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_length: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_theta: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_phi: Option<f64>,
    /// Joint names of this cable's measurements in `sensor_msgs/JointState` logs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_length: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_theta: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_phi: Option<String>,
    /// Zero offset of the length sensor \[m\]: `raw = length_scale · ρ + length_offset`.
    /// Estimated by [`crate::calibration`]; [`crate::DynRobot::estimate`] removes it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_offset: Option<f64>,
    /// Zero offset of the θ encoder \[rad\]: `raw θ = θ + theta_offset`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_offset: Option<f64>,
    /// Zero offset of the φ encoder \[rad\]: `raw φ = φ + phi_offset`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_offset: Option<f64>,
    /// Radius \[m\] of the cable's swivel pulley (docs/conventions.md §Swivel pulleys);
    /// absent or 0: a point anchor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pulley_radius: Option<f64>,
    /// Lowest admissible tension of this cable \[N\] in the statics (its winch's limit);
    /// absent: the statics' common `t_min` ([`crate::statics::StaticsParams`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_min: Option<f64>,
    /// Highest admissible tension \[N\]; absent: the common `t_max`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_max: Option<f64>,
}

/// One σ for every axis, or one per axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Sigmas {
    One(f64),
    PerAxis(Vec<f64>),
}

/// The optional `[attitude]` and `[tilt]` sections: a sensor on the platform
/// (docs/conventions.md §Attitude and tilt).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlatformSensorDescription {
    /// σ \[rad\]: one value, or one per axis (attitude: about the platform's x, y, z;
    /// tilt: roll, pitch). Default [`DEFAULT_SIGMA_ATTITUDE`] / [`DEFAULT_SIGMA_TILT`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<Sigmas>,
    /// Mounting rotation (sensor to platform) as a rotation vector \[rad\]; default the
    /// identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount: Option<[f64; 3]>,
}

/// Default σ of an attitude sensor's axes: 0.5°, in radians.
pub const DEFAULT_SIGMA_ATTITUDE: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Default σ of an inclinometer's roll and pitch: 0.1°, in radians.
pub const DEFAULT_SIGMA_TILT: f64 = 0.1 * std::f64::consts::PI / 180.0;

impl PlatformSensorDescription {
    /// The `K` σ of the sensor (`default` where none is given); `None` when the list has
    /// the wrong length.
    pub fn sigmas<const K: usize>(&self, default: f64) -> Option<[f64; K]> {
        match &self.sigma {
            None => Some([default; K]),
            Some(Sigmas::One(v)) => Some([*v; K]),
            Some(Sigmas::PerAxis(v)) => v.as_slice().try_into().ok(),
        }
    }

    /// The mounting rotation.
    pub fn mount_rotation(&self) -> cdpm_core::nalgebra::UnitQuaternion<f64> {
        let v = self.mount.unwrap_or([0.0; 3]);
        cdpm_core::nalgebra::UnitQuaternion::from_scaled_axis(cdpm_core::nalgebra::Vector3::from(v))
    }

    /// The first invalid value, as (key, message).
    fn check<const K: usize>(&self, default: f64) -> Result<(), (&'static str, String)> {
        let Some(s) = self.sigmas::<K>(default) else {
            return Err(("sigma", format!("give one value or {K}")));
        };
        if let Some(v) = s.iter().find(|v| !validate::sigma_in_range(**v)) {
            return Err(("sigma", validate::sigma_message(*v)));
        }
        if self.mount.is_some_and(|m| m.iter().any(|v| !v.is_finite())) {
            return Err(("mount", "must be finite".into()));
        }
        Ok(())
    }
}

/// Where the CLI finds a robot's data in a log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogMapping {
    /// Topic(s) of `sensor_msgs/msg/JointState` (or JSON) measurements. Lengths and angles
    /// may come on different topics: list them all.
    #[serde(default = "default_joint_topics")]
    pub joint_states: Vec<String>,
    /// `geometry_msgs/msg/PoseStamped` reference poses, e.g. from motion capture.
    #[serde(default = "default_ground_truth")]
    pub ground_truth: String,
    /// `sensor_msgs/msg/Imu` messages whose orientation is the attitude sensor's reading
    /// (see [`RobotDescription::imu_topic`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu: Option<String>,
    /// `sensor_msgs/msg/Imu` messages whose orientation's roll and pitch are the
    /// inclinometer's reading (see [`RobotDescription::tilt_topic`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<String>,
    /// `frame_id` written into the estimated poses.
    #[serde(default = "default_frame")]
    pub frame_id: String,
    /// Two messages within this many nanoseconds form one sample.
    #[serde(default = "default_pairing")]
    pub pairing_tolerance_ns: u64,
    /// How a CSV log's columns map to the measurements (the defaults when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv: Option<CsvColumns>,
}

fn default_joint_topics() -> Vec<String> {
    vec!["/joint_states".into()]
}
fn default_ground_truth() -> String {
    "/ground_truth".into()
}
/// The Imu topic of a robot with an attitude sensor whose `[log]` names none.
pub const DEFAULT_IMU_TOPIC: &str = "/imu/data";
/// The inclinometer's topic of a robot with a tilt sensor whose `[log]` names none.
pub const DEFAULT_TILT_TOPIC: &str = "/tilt";

fn default_frame() -> String {
    "world".into()
}
fn default_pairing() -> u64 {
    500_000
}

impl Default for LogMapping {
    fn default() -> Self {
        LogMapping {
            joint_states: default_joint_topics(),
            ground_truth: default_ground_truth(),
            imu: None,
            tilt: None,
            frame_id: default_frame(),
            pairing_tolerance_ns: default_pairing(),
            csv: None,
        }
    }
}

fn one() -> f64 {
    1.0
}
fn default_sigma_length() -> f64 {
    DEFAULT_SIGMA_LENGTH
}
fn default_sigma_angle() -> f64 {
    DEFAULT_SIGMA_ANGLE
}

/// A whole robot file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDescription {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub model: ModelName,
    #[serde(default = "default_sigma_length")]
    pub sigma_length: f64,
    #[serde(default = "default_sigma_angle")]
    pub sigma_angle: f64,
    #[serde(default = "one")]
    pub alpha_length: f64,
    #[serde(default = "one")]
    pub alpha_angle: f64,
    /// Common scale of every length sensor: `raw = length_scale · ρ + length_offset`
    /// (default 1). Estimated by [`crate::calibration`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_scale: Option<f64>,
    #[serde(rename = "cable")]
    pub cables: Vec<CableDescription>,
    /// The platform's attitude sensor (spatial rigid bodies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attitude: Option<PlatformSensorDescription>,
    /// The platform's inclinometer (spatial rigid bodies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<PlatformSensorDescription>,
    #[serde(default)]
    pub log: LogMapping,
    /// Where the description was read from (for error messages; not serialised).
    #[serde(skip)]
    pub origin: Origin,
}

/// A robot file that could not be read, with where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotFileError {
    /// Not valid TOML/JSON, or a field of the wrong type (the parser's message names the
    /// line and column).
    #[error("{source_name}: {message}")]
    Parse {
        source_name: String,
        message: String,
    },
    /// Valid syntax but an invalid robot.
    #[error("{source_name}{}: {field}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        source_name: String,
        line: Option<usize>,
        field: String,
        message: String,
    },
    #[error("{path}: {message}")]
    Io { path: String, message: String },
}

impl CableDescription {
    /// The sensor offsets `[length, θ, φ]`, zero where the file gives none.
    pub fn offsets(&self) -> [f64; 3] {
        [
            self.length_offset.unwrap_or(0.0),
            self.theta_offset.unwrap_or(0.0),
            self.phi_offset.unwrap_or(0.0),
        ]
    }
}

impl RobotDescription {
    /// Parse TOML text; `source_name` (a path) prefixes every message.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, RobotFileError> {
        let mut desc: RobotDescription =
            toml::from_str(text).map_err(|e| RobotFileError::Parse {
                source_name: source_name.into(),
                message: e.to_string().trim_end().to_string(),
            })?;
        desc.origin = Origin {
            source_name: Some(source_name.into()),
            text: Some(text.into()),
        };
        desc.validate()?;
        Ok(desc)
    }

    /// Parse JSON text (what Python's `Robot.from_dict` sends).
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Self, RobotFileError> {
        let mut desc: RobotDescription =
            serde_json::from_str(text).map_err(|e| RobotFileError::Parse {
                source_name: source_name.into(),
                message: e.to_string(),
            })?;
        desc.origin.source_name = Some(source_name.into());
        desc.validate()?;
        Ok(desc)
    }

    /// Read a TOML file.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self, RobotFileError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| RobotFileError::Io {
            path: name.clone(),
            message: e.to_string(),
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let (line, column) = locate::line_column(e.as_bytes(), at);
            RobotFileError::Parse {
                source_name: name.clone(),
                message: format!(
                    "line {line}, column {column}: not UTF-8 text (byte 0x{:02x})",
                    e.as_bytes()[at]
                ),
            }
        })?;
        Self::from_toml_str(&text, &name)
    }

    /// The description as TOML text.
    pub fn to_toml_string(&self) -> String {
        // Serialising plain data with string keys cannot fail.
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// The description as JSON text.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Write TOML, atomically (temporary file + rename), so a robot file is never half-written.
    pub fn to_toml_file(&self, path: &std::path::Path) -> Result<(), RobotFileError> {
        let io = |e: std::io::Error| RobotFileError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        };
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(std::path::Path::new("."));
        let tmp = dir.join(format!(
            ".{}.tmp{}",
            path.file_name()
                .and_then(|s| s.to_str())
                .unwrap_or("robot.toml"),
            std::process::id()
        ));
        std::fs::write(&tmp, self.to_toml_string()).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io(e)
        })
    }

    /// A description from point arrays (what the Python constructors receive): one entry
    /// per cable, with 2 coordinates for planar models and 3 for spatial ones. `frames`
    /// are the matrices `Q_Ai` (columns = the anchor frame's axes in F); `None` keeps the
    /// the default anchor frames of `docs/conventions.md`. Sensors default as in a file. The result is validated.
    pub fn from_arrays(
        model: ModelName,
        anchors: Vec<Vec<f64>>,
        attachments: Option<Vec<Vec<f64>>>,
        frames: Option<Vec<[[f64; 3]; 3]>>,
        sigma_length: f64,
        sigma_angle: f64,
    ) -> Result<Self, RobotFileError> {
        let m = anchors.len();
        let count = |field: &str, n: usize| RobotFileError::Invalid {
            source_name: "robot".into(),
            line: None,
            field: field.into(),
            message: format!("{n} entries given for {m} anchors"),
        };
        if let Some(a) = attachments.as_ref().filter(|a| a.len() != m) {
            return Err(count("attachments", a.len()));
        }
        if let Some(f) = frames.as_ref().filter(|f| f.len() != m) {
            return Err(count("anchor_frames", f.len()));
        }
        let mut attachments = attachments.map(Vec::into_iter);
        let mut frames = frames.map(Vec::into_iter);
        let cables = anchors
            .into_iter()
            .map(|anchor| CableDescription {
                anchor,
                attachment: attachments.as_mut().and_then(Iterator::next),
                frame: frames.as_mut().and_then(Iterator::next),
                ..Default::default()
            })
            .collect();
        let desc = RobotDescription {
            name: None,
            model,
            sigma_length,
            sigma_angle,
            alpha_length: 1.0,
            alpha_angle: 1.0,
            length_scale: None,
            cables,
            attitude: None,
            tilt: None,
            log: LogMapping::default(),
            origin: Origin::default(),
        };
        desc.validate()?;
        Ok(desc)
    }

    /// Degrees of freedom of the pose.
    pub fn dof(&self) -> usize {
        PoseModel::from(self.model).dof()
    }

    /// The pose model.
    pub fn model(&self) -> PoseModel {
        PoseModel::from(self.model)
    }

    /// The log joint name of measurement `m` of cable `i` (0-based): the file's override or
    /// the default `cable<i+1>_<length|theta|phi>`.
    pub fn joint_name(&self, i: usize, m: Measurement) -> String {
        let c = &self.cables[i];
        let over = match m {
            Measurement::Length => &c.joint_length,
            Measurement::Theta => &c.joint_theta,
            Measurement::Phi => &c.joint_phi,
        };
        over.clone()
            .unwrap_or_else(|| format!("cable{}_{}", i + 1, m.name()))
    }

    /// The topic of the `sensor_msgs/msg/Imu` messages that carry the attitude sensor's
    /// readings: `[log] imu`, else [`DEFAULT_IMU_TOPIC`] for a robot with an attitude sensor,
    /// else none.
    pub fn imu_topic(&self) -> Option<&str> {
        match (&self.log.imu, &self.attitude) {
            (Some(t), _) => Some(t),
            (None, Some(_)) => Some(DEFAULT_IMU_TOPIC),
            (None, None) => None,
        }
    }

    /// The topic of the `sensor_msgs/msg/Imu` messages whose orientation's roll and pitch
    /// (docs/conventions.md §Attitude and tilt) are the inclinometer's readings: `[log]
    /// tilt`, else [`DEFAULT_TILT_TOPIC`] for a robot with a tilt sensor, else none.
    pub fn tilt_topic(&self) -> Option<&str> {
        match (&self.log.tilt, &self.tilt) {
            (Some(t), _) => Some(t),
            (None, Some(_)) => Some(DEFAULT_TILT_TOPIC),
            (None, None) => None,
        }
    }

    /// True when the sensor model (offsets, scale) is not the identity.
    pub fn has_sensor_corrections(&self) -> bool {
        self.length_scale.is_some_and(|s| s != 1.0)
            || self.cables.iter().any(|c| {
                [c.length_offset, c.theta_offset, c.phi_offset]
                    .iter()
                    .any(|o| o.is_some_and(|v| v != 0.0))
            })
    }

    /// Which measurements cable `i` has, with their σ.
    pub fn cable_sensors(&self, i: usize) -> cdpm_core::CableSensors<f64> {
        let c = &self.cables[i];
        let planar = PoseModel::from(self.model).is_planar();
        let has = |s: SensorName| match &c.sensors {
            Some(list) => list.contains(&s),
            None => s != SensorName::Theta || !planar,
        };
        cdpm_core::CableSensors {
            length: has(SensorName::Length).then(|| c.sigma_length.unwrap_or(self.sigma_length)),
            theta: has(SensorName::Theta).then(|| c.sigma_theta.unwrap_or(self.sigma_angle)),
            phi: has(SensorName::Phi).then(|| c.sigma_phi.unwrap_or(self.sigma_angle)),
        }
    }
}
