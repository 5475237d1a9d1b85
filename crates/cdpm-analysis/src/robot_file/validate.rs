//! What serde cannot check in a robot file: counts, ranges, shapes, joint names; and the
//! file, field and line of every error, including those the core finds when it builds the
//! robot.

use std::collections::HashMap;

use cdpm_core::{CoreError, Degeneracy, Measurement, PoseModel, SIGMA_RANGE};

use super::locate::{Section, line_of};
use super::{DEFAULT_SIGMA_ATTITUDE, DEFAULT_SIGMA_TILT};
use super::{MAX_CABLES, MAX_COORDINATE, MIN_CABLES, RobotDescription, RobotFileError, SensorName};

/// Whether a σ is one the core accepts (docs/conventions.md §Weights).
pub(super) fn sigma_in_range(v: f64) -> bool {
    v.is_finite() && (SIGMA_RANGE.0..=SIGMA_RANGE.1).contains(&v)
}

pub(super) fn sigma_message(v: f64) -> String {
    format!(
        "must be between {:e} and {:e} (in m or rad), got {v}",
        SIGMA_RANGE.0, SIGMA_RANGE.1
    )
}

impl RobotDescription {
    /// An error about `key` of `section`, with the file and line from [`Self::origin`].
    pub(crate) fn invalid(
        &self,
        section: Section<'_>,
        key: Option<&str>,
        message: String,
    ) -> RobotFileError {
        let field = match (section, key) {
            (Section::Top, Some(k)) => k.to_string(),
            (Section::Top, None) => "cable".to_string(),
            (Section::Cable(i), Some(k)) => format!("cable[{i}].{k}"),
            (Section::Cable(i), None) => format!("cable[{i}]"),
            (Section::Table(t), Some(k)) => format!("{t}.{k}"),
            (Section::Table(t), None) => t.to_string(),
        };
        RobotFileError::Invalid {
            source_name: self.source_name().into(),
            line: self
                .origin
                .text
                .as_deref()
                .and_then(|t| line_of(t, section, key)),
            field,
            message,
        }
    }

    /// The name that prefixes this description's errors.
    pub fn source_name(&self) -> &str {
        self.origin.source_name.as_deref().unwrap_or("robot")
    }

    /// A core error raised while building the robot, as an error of the file's field.
    pub(crate) fn locate_core_error(&self, e: CoreError) -> RobotFileError {
        let (cable, key) = match e {
            CoreError::DegenerateGeometry { cable, kind } => {
                let frame_given = self.cables.get(cable).is_some_and(|c| c.frame.is_some());
                let key = match kind {
                    Degeneracy::NotARotation => "frame",
                    Degeneracy::NonFiniteGeometry if frame_given => "frame",
                    Degeneracy::OutOfModel | Degeneracy::PulleyUndefined => "attachment",
                    Degeneracy::InvalidPulleyRadius => "pulley_radius",
                    _ => "anchor",
                };
                (Some(cable), Some(key))
            }
            CoreError::InvalidSigma { cable, measurement } => (
                Some(cable),
                Some(match measurement {
                    Measurement::Length => "sigma_length",
                    Measurement::Theta => "sigma_theta",
                    Measurement::Phi => "sigma_phi",
                }),
            ),
            CoreError::InvalidAlpha { measurement } => (
                None,
                Some(match measurement {
                    Measurement::Length => "alpha_length",
                    _ => "alpha_angle",
                }),
            ),
            _ => (None, None),
        };
        let section = cable.map_or(Section::Top, Section::Cable);
        self.invalid(section, key, e.to_string())
    }

    /// Check what serde cannot: counts, coordinates, σ, joint names. Errors name the file,
    /// the field and (for TOML text) its line.
    pub fn validate(&self) -> Result<(), RobotFileError> {
        let m = self.cables.len();
        if !(MIN_CABLES..=MAX_CABLES).contains(&m) {
            // Point at the first cable (too few) or the first one too many.
            let at = if m < MIN_CABLES { 0 } else { MAX_CABLES };
            return Err(self.invalid(
                Section::Cable(at),
                None,
                format!("{m} cables given; cdpm supports {MIN_CABLES} to {MAX_CABLES}"),
            ));
        }
        self.validate_top()?;
        for i in 0..m {
            self.validate_cable(i)?;
        }
        self.validate_joint_names()?;
        self.validate_imu()?;
        self.validate_csv()
    }

    /// An Imu topic gives attitude readings: only a spatial rigid body has an orientation
    /// in space for them.
    fn validate_imu(&self) -> Result<(), RobotFileError> {
        let Some(topic) = &self.log.imu else {
            return Ok(());
        };
        let model = PoseModel::from(self.model);
        let message = if topic.trim().is_empty() {
            "the topic name must not be empty".to_string()
        } else if model != PoseModel::SpatialRigid {
            format!(
                "Imu orientations need the spatial_rigid model, not {}",
                model.name()
            )
        } else {
            return Ok(());
        };
        Err(self.invalid(Section::Table("log"), Some("imu"), message))
    }

    fn validate_csv(&self) -> Result<(), RobotFileError> {
        let Some(csv) = &self.log.csv else {
            return Ok(());
        };
        let at = Section::Table("log.csv");
        if csv.delimiter_byte().is_none() {
            return Err(self.invalid(
                at,
                Some("delimiter"),
                format!(
                    "{:?} cannot separate fields: give one ASCII character other than a quote, digit, '.', '-' or a line end",
                    csv.delimiter
                ),
            ));
        }
        let names = std::iter::once(&csv.time)
            .chain(&csv.ground_truth)
            .chain(&csv.attitude);
        if let Some(empty) = names.clone().position(|n| n.trim().is_empty()) {
            let key = match empty {
                0 => "time",
                1..=3 => "ground_truth",
                _ => "attitude",
            };
            return Err(self.invalid(at, Some(key), "column names must not be empty".into()));
        }
        Ok(())
    }

    fn validate_top(&self) -> Result<(), RobotFileError> {
        let model = PoseModel::from(self.model);
        for (name, v) in [
            ("sigma_length", self.sigma_length),
            ("sigma_angle", self.sigma_angle),
        ] {
            if !sigma_in_range(v) {
                return Err(self.invalid(Section::Top, Some(name), sigma_message(v)));
            }
        }
        for (name, v) in [
            ("alpha_length", Some(self.alpha_length)),
            ("alpha_angle", Some(self.alpha_angle)),
            ("length_scale", self.length_scale),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0 && v.recip().is_finite())
            {
                return Err(self.invalid(
                    Section::Top,
                    Some(name),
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
                return Err(self.invalid(
                    Section::Table(name),
                    None,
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
            checked.map_err(|(key, m)| self.invalid(Section::Table(name), Some(key), m))?;
        }
        Ok(())
    }

    fn validate_cable(&self, i: usize) -> Result<(), RobotFileError> {
        let model = PoseModel::from(self.model);
        let c = &self.cables[i];
        let at = Section::Cable(i);
        let dim = if model.is_planar() { 2 } else { 3 };
        let shape = |n: usize| {
            format!(
                "{n} coordinates given, the {} model takes {dim}",
                model.name()
            )
        };
        if c.anchor.len() != dim {
            return Err(self.invalid(at, Some("anchor"), shape(c.anchor.len())));
        }
        if let Some(a) = &c.attachment {
            if a.len() != dim {
                return Err(self.invalid(at, Some("attachment"), shape(a.len())));
            }
            if model.is_point() && a.iter().any(|&x| x != 0.0) {
                return Err(self.invalid(
                    at,
                    Some("attachment"),
                    format!(
                        "the {} model has all cables meet at one point: attachments must be zero",
                        model.name()
                    ),
                ));
            }
        }
        let points = [
            ("anchor", Some(&c.anchor)),
            ("attachment", c.attachment.as_ref()),
        ];
        for (key, v) in points {
            let Some(v) = v else { continue };
            if v.iter().any(|x| !x.is_finite()) {
                return Err(self.invalid(at, Some(key), "coordinates must be finite".into()));
            }
            if let Some(x) = v.iter().find(|x| x.abs() > MAX_COORDINATE) {
                return Err(self.invalid(
                    at,
                    Some(key),
                    format!(
                        "coordinate {x} is beyond {MAX_COORDINATE:e} m: robot files are in metres"
                    ),
                ));
            }
        }
        if c.frame.iter().flatten().flatten().any(|x| !x.is_finite()) {
            return Err(self.invalid(at, Some("frame"), "entries must be finite".into()));
        }
        if let Some(list) = &c.sensors
            && model.is_planar()
            && list.contains(&SensorName::Theta)
        {
            return Err(self.invalid(
                at,
                Some("sensors"),
                "planar robots measure one angle per cable: use \"phi\", not \"theta\"".into(),
            ));
        }
        if let Some(r) = c.pulley_radius
            && !(r.is_finite() && (0.0..=MAX_COORDINATE).contains(&r))
        {
            return Err(self.invalid(
                at,
                Some("pulley_radius"),
                format!("must be finite and >= 0, got {r}"),
            ));
        }
        if let Some(v) = c.t_min
            && !v.is_finite()
        {
            return Err(self.invalid(at, Some("t_min"), format!("must be finite, got {v}")));
        }
        if let Some(v) = c.t_max
            && (v.is_nan() || c.t_min.is_some_and(|lo| v < lo))
        {
            return Err(self.invalid(
                at,
                Some("t_max"),
                format!("must be >= t_min (and not NaN), got {v}"),
            ));
        }
        for (key, v) in [
            ("length_offset", c.length_offset),
            ("theta_offset", c.theta_offset),
            ("phi_offset", c.phi_offset),
        ] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(self.invalid(at, Some(key), format!("must be finite, got {v}")));
            }
        }
        if c.theta_offset.is_some_and(|v| v != 0.0) && model.is_planar() {
            return Err(self.invalid(
                at,
                Some("theta_offset"),
                "planar robots have no theta sensor".into(),
            ));
        }
        for (key, v) in [
            ("sigma_length", c.sigma_length),
            ("sigma_theta", c.sigma_theta),
            ("sigma_phi", c.sigma_phi),
        ] {
            if let Some(v) = v
                && !sigma_in_range(v)
            {
                return Err(self.invalid(at, Some(key), sigma_message(v)));
            }
        }
        Ok(())
    }

    /// Two measurements that read the same joint of a log would each get the other's values.
    fn validate_joint_names(&self) -> Result<(), RobotFileError> {
        let mut seen: HashMap<String, (usize, Measurement)> = HashMap::new();
        for i in 0..self.cables.len() {
            let sensors = self.cable_sensors(i);
            let used = [
                (
                    Measurement::Length,
                    sensors.length.is_some(),
                    "joint_length",
                ),
                (Measurement::Theta, sensors.theta.is_some(), "joint_theta"),
                (Measurement::Phi, sensors.phi.is_some(), "joint_phi"),
            ];
            for (m, present, key) in used {
                if !present {
                    continue;
                }
                let name = self.joint_name(i, m);
                if let Some((j, other)) = seen.insert(name.clone(), (i, m)) {
                    return Err(self.invalid(
                        Section::Cable(i),
                        Some(key),
                        format!(
                            "joint name `{name}` is already the {} of cable[{j}]",
                            other.name()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}
