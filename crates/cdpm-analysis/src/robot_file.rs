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
//!
//! [[cable]]
//! anchor = [1.0, 0.0]
//!
//! [log]                         # where the CLI finds the measurements (all optional)
//! joint_states = ["/joint_states"]  # JointState (or JSON) topics; lengths and angles may be apart
//! ground_truth = "/ground_truth"    # geometry_msgs/msg/PoseStamped reference poses
//! # frame_id = "world"          # frame_id of the estimated poses
//! # pairing_tolerance_ns = 500000  # messages this close in time form one sample
//! ```

use serde::{Deserialize, Serialize};

use cdpm_core::{DEFAULT_SIGMA_ANGLE, DEFAULT_SIGMA_LENGTH, Measurement, PoseModel};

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

    fn check<const K: usize>(&self, default: f64) -> Result<(), String> {
        let Some(s) = self.sigmas::<K>(default) else {
            return Err(format!("sigma: give one value or {K}"));
        };
        if let Some(v) = s.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(format!("sigma: must be finite and > 0, got {v}"));
        }
        if self.mount.is_some_and(|m| m.iter().any(|v| !v.is_finite())) {
            return Err("mount: must be finite".into());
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
    /// `frame_id` written into the estimated poses.
    #[serde(default = "default_frame")]
    pub frame_id: String,
    /// Two messages within this many nanoseconds form one sample.
    #[serde(default = "default_pairing")]
    pub pairing_tolerance_ns: u64,
}

fn default_joint_topics() -> Vec<String> {
    vec!["/joint_states".into()]
}
fn default_ground_truth() -> String {
    "/ground_truth".into()
}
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
            frame_id: default_frame(),
            pairing_tolerance_ns: default_pairing(),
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

impl RobotDescription {
    /// Parse TOML text; `source_name` (a path) prefixes every message.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, RobotFileError> {
        let desc: RobotDescription = toml::from_str(text).map_err(|e| RobotFileError::Parse {
            source_name: source_name.into(),
            message: e.to_string().trim_end().to_string(),
        })?;
        desc.validate(source_name, Some(text))?;
        Ok(desc)
    }

    /// Parse JSON text (what Python's `Robot.from_dict` sends).
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Self, RobotFileError> {
        let desc: RobotDescription =
            serde_json::from_str(text).map_err(|e| RobotFileError::Parse {
                source_name: source_name.into(),
                message: e.to_string(),
            })?;
        desc.validate(source_name, None)?;
        Ok(desc)
    }

    /// Read a TOML file.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self, RobotFileError> {
        let text = std::fs::read_to_string(path).map_err(|e| RobotFileError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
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
        };
        desc.validate("robot", None)?;
        Ok(desc)
    }

    /// Degrees of freedom of the pose.
    pub fn dof(&self) -> usize {
        PoseModel::from(self.model).dof()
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

    /// Check what serde cannot: counts, coordinates, σ. Errors carry the line of the
    /// offending `[[cable]]` when the TOML text is at hand.
    pub fn validate(&self, source_name: &str, text: Option<&str>) -> Result<(), RobotFileError> {
        let err = |cable: Option<usize>, field: String, message: String| RobotFileError::Invalid {
            source_name: source_name.into(),
            line: cable.and_then(|i| text.and_then(|t| cable_line(t, i))),
            field,
            message,
        };
        let model = PoseModel::from(self.model);
        let m = self.cables.len();
        if !(crate::dynamic::MIN_CABLES..=crate::dynamic::MAX_CABLES).contains(&m) {
            return Err(err(
                None,
                "cable".into(),
                format!(
                    "{m} cables given; cdpm supports {} to {}",
                    crate::dynamic::MIN_CABLES,
                    crate::dynamic::MAX_CABLES
                ),
            ));
        }
        for (name, v) in [
            ("sigma_length", self.sigma_length),
            ("sigma_angle", self.sigma_angle),
            ("alpha_length", self.alpha_length),
            ("alpha_angle", self.alpha_angle),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(err(
                    None,
                    name.into(),
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        if let Some(v) = self.length_scale
            && !(v.is_finite() && v > 0.0)
        {
            {
                return Err(err(
                    None,
                    "length_scale".into(),
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        for (name, sensor, default, k) in [
            ("attitude", &self.attitude, DEFAULT_SIGMA_ATTITUDE, 3),
            ("tilt", &self.tilt, DEFAULT_SIGMA_TILT, 2),
        ] {
            let Some(sensor) = sensor else { continue };
            if model != PoseModel::SpatialRigid {
                return Err(err(
                    None,
                    name.into(),
                    format!(
                        "platform sensors need the spatial_rigid model, not {}",
                        model.name()
                    ),
                ));
            }
            let checked = if k == 3 {
                sensor.check::<3>(default)
            } else {
                sensor.check::<2>(default)
            };
            checked.map_err(|m| err(None, name.into(), m))?;
        }
        let dim = if model.is_planar() { 2 } else { 3 };
        for (i, c) in self.cables.iter().enumerate() {
            let field = |f: &str| format!("cable[{i}].{f}");
            if c.anchor.len() != dim {
                return Err(err(
                    Some(i),
                    field("anchor"),
                    format!(
                        "{} coordinates given, the {} model takes {dim}",
                        c.anchor.len(),
                        model.name()
                    ),
                ));
            }
            if let Some(a) = &c.attachment {
                if a.len() != dim {
                    return Err(err(
                        Some(i),
                        field("attachment"),
                        format!(
                            "{} coordinates given, the {} model takes {dim}",
                            a.len(),
                            model.name()
                        ),
                    ));
                }
                if model.is_point() && a.iter().any(|&x| x != 0.0) {
                    return Err(err(
                        Some(i),
                        field("attachment"),
                        format!(
                            "the {} model has all cables meet at one point: attachments must be zero",
                            model.name()
                        ),
                    ));
                }
            }
            let coords = c.anchor.iter().chain(c.attachment.iter().flatten());
            let frame = c.frame.iter().flatten().flatten();
            if coords.chain(frame).any(|x| !x.is_finite()) {
                return Err(err(
                    Some(i),
                    field("anchor"),
                    "coordinates must be finite".into(),
                ));
            }
            if let Some(list) = &c.sensors
                && planar_theta(model, list)
            {
                return Err(err(
                    Some(i),
                    field("sensors"),
                    "planar robots measure one angle per cable: use \"phi\", not \"theta\"".into(),
                ));
            }
            if let Some(r) = c.pulley_radius
                && !(r.is_finite() && r >= 0.0)
            {
                return Err(err(
                    Some(i),
                    field("pulley_radius"),
                    format!("must be finite and >= 0, got {r}"),
                ));
            }
            for (f, v) in [
                ("length_offset", c.length_offset),
                ("theta_offset", c.theta_offset),
                ("phi_offset", c.phi_offset),
            ] {
                if let Some(v) = v
                    && !v.is_finite()
                {
                    return Err(err(Some(i), field(f), format!("must be finite, got {v}")));
                }
            }
            if c.theta_offset.is_some_and(|v| v != 0.0) && model.is_planar() {
                return Err(err(
                    Some(i),
                    field("theta_offset"),
                    "planar robots have no theta sensor".into(),
                ));
            }
            for (f, v) in [
                ("sigma_length", c.sigma_length),
                ("sigma_theta", c.sigma_theta),
                ("sigma_phi", c.sigma_phi),
            ] {
                if let Some(v) = v
                    && !(v.is_finite() && v > 0.0)
                {
                    return Err(err(
                        Some(i),
                        field(f),
                        format!("must be finite and > 0, got {v}"),
                    ));
                }
            }
        }
        Ok(())
    }
}

fn planar_theta(model: PoseModel, list: &[SensorName]) -> bool {
    model.is_planar() && list.contains(&SensorName::Theta)
}

/// The 1-based line of the `i`-th `[[cable]]` header of a TOML text.
fn cable_line(text: &str, i: usize) -> Option<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim_start().starts_with("[[cable]]"))
        .nth(i)
        .map(|(n, _)| n + 1)
}
