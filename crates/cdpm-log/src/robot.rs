//! Robots for the commands: loading `--robot`, the built-in robot files, pose conversions.

use std::path::Path;

use cdpm_analysis::{DynRobot, RobotDescription};

use crate::error::{LogError, UsageError};

/// The paper's planar robot (anchors `[0, 0]`, `[1, 0]`, lengths and one angle per cable).
pub const PAPER_PLANAR_TOML: &str = include_str!("../../../robots/paper_planar.toml");
/// CoGiRo (8 cables, 6 DOF), lengths and both angles on every cable.
pub const COGIRO_TOML: &str = include_str!("../../../robots/cogiro.toml");

/// A 4-cable, 6-DOF suspended robot with swivel pulleys and a platform AHRS
/// (`cdpm_core::catalog::four_cable_pulleys`, docs/real-robots.md).
pub const FOUR_CABLE_PULLEYS_TOML: &str = include_str!("../../../robots/four_cable_pulleys.toml");

/// Help for `--robot`.
pub const ROBOT_HELP: &str = "Robot description (TOML, the format of `Robot.from_toml`), or a \
built-in one: `builtin:paper_planar`, `builtin:cogiro`, `builtin:four_cable_pulleys`";

/// Whether `--robot` names a built-in robot rather than a file.
pub fn is_builtin(spec: &Path) -> bool {
    spec.to_string_lossy().starts_with("builtin:")
}

/// The names of the built-in robots (`builtin:<name>` for `--robot`, Python's
/// `Robot.builtin(name)`).
pub const BUILTIN_NAMES: [&str; 3] = ["paper_planar", "cogiro", "four_cable_pulleys"];

/// The robot file of a built-in robot.
pub(crate) fn builtin_toml(name: &str) -> Option<&'static str> {
    match name {
        "paper_planar" => Some(PAPER_PLANAR_TOML),
        "cogiro" => Some(COGIRO_TOML),
        "four_cable_pulleys" => Some(FOUR_CABLE_PULLEYS_TOML),
        _ => None,
    }
}

/// The description of `--robot` (a TOML file or `builtin:<name>`), with the attitude sensor
/// that an Imu topic implies.
pub fn description(spec: &Path) -> Result<RobotDescription, LogError> {
    let s = spec.to_string_lossy();
    let desc = match s.strip_prefix("builtin:") {
        Some(name) => {
            let Some(text) = builtin_toml(name) else {
                return Err(LogError::Usage(UsageError::UnknownBuiltin {
                    name: name.to_string(),
                    known: &BUILTIN_NAMES,
                }));
            };
            RobotDescription::from_toml_str(text, &s)
        }
        None => RobotDescription::from_toml_file(spec),
    }
    .map_err(LogError::Robot)?;
    Ok(with_imu(desc))
}

/// Reads `--robot`: a TOML file or `builtin:<name>`; warnings go to stderr.
pub fn load(spec: &Path) -> Result<DynRobot, LogError> {
    let robot = DynRobot::new(description(spec)?).map_err(LogError::Robot)?;
    for w in robot.warnings() {
        eprintln!("cdpm: warning: {w}");
    }
    Ok(robot)
}

/// The description with the attitude sensor that an Imu topic (`[log] imu`) implies: a
/// file naming the topic without an `attitude` section gets the default σ (0.5° per axis)
/// and the identity mount, as Python's `attitude=` readings do on such a robot
/// (docs/conventions.md §Attitude and tilt); the same for the inclinometer of a `[log]
/// tilt` topic without a `tilt` section (0.1° for roll and pitch).
pub(crate) fn with_imu(mut desc: RobotDescription) -> RobotDescription {
    if desc.log.imu.is_some() && desc.attitude.is_none() {
        desc.attitude = Some(cdpm_analysis::robot_file::PlatformSensorDescription::default());
    }
    if desc.log.tilt.is_some() && desc.tilt.is_none() {
        desc.tilt = Some(cdpm_analysis::robot_file::PlatformSensorDescription::default());
    }
    desc
}

pub use cdpm_analysis::pose_array::position_quaternion as to_position_quaternion;
pub use cdpm_analysis::workspace::{workspace_centre, workspace_scale};

/// `--initial` of `fuse`, `live` and `calibrate`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct StartArgs {
    /// Start pose of the estimators (its coordinates, comma-separated); default: below the
    /// anchors' centroid.
    #[arg(
        long,
        value_name = "X,Y,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub initial: Option<Vec<f64>>,
}

/// The estimators' start pose: `--initial`, checked, else below the anchors' centroid.
pub fn initial_pose(robot: &DynRobot, initial: Option<&[f64]>) -> Result<Vec<f64>, LogError> {
    let n = robot.dof();
    match initial {
        Some(x) if x.len() == n && x.iter().all(|v| v.is_finite()) => Ok(x.to_vec()),
        Some(x) => Err(LogError::Usage(UsageError::InitialPose {
            model: robot.model().name(),
            n,
            got: x.len(),
        })),
        None => Ok(workspace_centre(robot)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpm_core::{Pose, PoseModel};
    use nalgebra::SVector;

    /// A built-in file describes the core's catalogue robot `core`: the same pose model, the
    /// same measurements at the poses `xs` and the same sensors with their σ.
    fn same_as_catalogue<const M: usize, const N: usize>(
        name: &str,
        core: cdpm_core::Robot<f64, M, N>,
        xs: &[[f64; N]],
    ) -> DynRobot {
        let robot = load(Path::new(&format!("builtin:{name}"))).unwrap();
        assert_eq!(robot.model(), core.model(), "{name}");
        assert_eq!(robot.cables(), M, "{name}");
        for x in xs {
            let z = robot.measure(x).unwrap();
            let pose = Pose::from_coordinates(core.model(), &SVector::<f64, N>::from(*x)).unwrap();
            let want = core.measure(&pose).unwrap();
            for i in 0..M {
                let s = core.sensors()[i];
                let rows = [
                    (s.length, want.length[i]),
                    (s.theta, want.theta[i]),
                    (s.phi, want.phi[i]),
                ];
                for (k, (sensor, w)) in rows.into_iter().enumerate() {
                    if sensor.is_some() {
                        assert!((z[3 * i + k] - w).abs() < 1e-12, "{name} cable {i} row {k}");
                    }
                }
            }
        }
        for i in 0..M {
            assert_eq!(
                robot.description().cable_sensors(i),
                core.sensors()[i],
                "{name} {i}"
            );
        }
        robot
    }

    /// The paper's robot and CoGiRo: the catalogue's geometry with the paper's experimental
    /// σ (`catalog::EXPERIMENT_SIGMA_*`), at poses across the workspace.
    #[test]
    fn paper_and_cogiro_files_are_the_catalogue_robots() {
        use cdpm_core::catalog::{self, EXPERIMENT_SIGMA_ANGLE, EXPERIMENT_SIGMA_LENGTH};
        let sigmas = |r: cdpm_core::Robot<f64, 2, 2>| {
            r.with_sigmas(EXPERIMENT_SIGMA_LENGTH, EXPERIMENT_SIGMA_ANGLE)
                .unwrap()
        };
        let paper = sigmas(catalog::paper_planar(1.0).unwrap());
        same_as_catalogue(
            "paper_planar",
            paper,
            &[[0.5, -0.6], [0.1, -1.2], [0.9, -0.3]],
        );
        let cogiro = catalog::cogiro::<f64>()
            .unwrap()
            .with_sigmas(EXPERIMENT_SIGMA_LENGTH, EXPERIMENT_SIGMA_ANGLE)
            .unwrap();
        let xs = [
            [0.0, 0.0, 1.5, 0.0, 0.0, 0.0],
            [3.0, -2.0, 2.5, 0.1, -0.15, 0.4],
            [-4.5, 3.0, 0.8, -0.2, 0.1, -1.0],
        ];
        same_as_catalogue("cogiro", cogiro, &xs);
    }

    /// The four-cable file: also its pulleys (in the lengths and swivel angles), the AHRS
    /// reading and its Imu topic.
    #[test]
    fn four_cable_pulleys_file_is_the_catalogue_robot() {
        let core = cdpm_core::catalog::four_cable_pulleys::<f64>().unwrap();
        let x = [0.2, -0.3, 0.7, 0.04, -0.03, 0.15];
        let robot = same_as_catalogue("four_cable_pulleys", core, &[x]);
        let pose =
            Pose::from_coordinates(PoseModel::SpatialRigid, &SVector::<f64, 6>::from(x)).unwrap();
        let want = core.measure(&pose).unwrap();
        let att = robot.measure_platform(&x).unwrap().attitude.unwrap();
        for (k, (a, w)) in att.iter().zip(&want.attitude).enumerate() {
            assert!((a - w).abs() < 1e-12, "attitude {k}");
        }
        assert_eq!(robot.description().imu_topic(), Some("/imu/data"));
    }

    /// An Imu topic without an `attitude` section implies the default sensor.
    #[test]
    fn an_imu_topic_implies_an_attitude_sensor() {
        let mut d = RobotDescription::from_toml_str(FOUR_CABLE_PULLEYS_TOML, "four").unwrap();
        d.attitude = None;
        assert_eq!(d.imu_topic(), Some("/imu/data"));
        let with = with_imu(d.clone());
        assert_eq!(with.attitude, Some(Default::default()));
        d.log.imu = None;
        assert_eq!(d.imu_topic(), None);
        assert_eq!(with_imu(d).attitude, None);
    }
}
