//! Robots for the commands: loading `--robot`, the built-in robot files, pose conversions.

use std::path::Path;

use cdpm_analysis::{DynRobot, RobotDescription};
use cdpm_core::{Pose, PoseModel};
use nalgebra::SVector;

use crate::error::CliError;

/// The paper's planar robot (anchors `[0, 0]`, `[1, 0]`, lengths and one angle per cable).
pub const PAPER_PLANAR_TOML: &str = include_str!("../robots/paper_planar.toml");
/// CoGiRo (8 cables, 6 DOF), lengths and both angles on every cable.
pub const COGIRO_TOML: &str = include_str!("../robots/cogiro.toml");

/// A 4-cable, 6-DOF suspended robot with swivel pulleys and a platform AHRS
/// (`cdpm_core::catalog::four_cable_pulleys`, docs/real-robots.md).
pub const FOUR_CABLE_PULLEYS_TOML: &str = include_str!("../robots/four_cable_pulleys.toml");

/// Help for `--robot`.
pub const ROBOT_HELP: &str = "Robot description (TOML, the format of `Robot.from_toml`), or a \
built-in one: `builtin:paper_planar`, `builtin:cogiro`, `builtin:four_cable_pulleys`";

/// Whether `--robot` names a built-in robot rather than a file.
pub fn is_builtin(spec: &Path) -> bool {
    spec.to_string_lossy().starts_with("builtin:")
}

/// Reads `--robot`: a TOML file or `builtin:<name>`.
pub fn load(spec: &Path) -> Result<DynRobot, CliError> {
    let s = spec.to_string_lossy();
    let desc = match s.strip_prefix("builtin:") {
        Some("paper_planar") => RobotDescription::from_toml_str(PAPER_PLANAR_TOML, &s),
        Some("cogiro") => RobotDescription::from_toml_str(COGIRO_TOML, &s),
        Some("four_cable_pulleys") => RobotDescription::from_toml_str(FOUR_CABLE_PULLEYS_TOML, &s),
        Some(other) => {
            return Err(CliError::Usage(format!(
                "unknown built-in robot `{other}` (there are `paper_planar`, `cogiro` and \
                 `four_cable_pulleys`)"
            )));
        }
        None => RobotDescription::from_toml_file(spec),
    }
    .map_err(CliError::Robot)?;
    let robot = DynRobot::new(with_imu(desc)).map_err(CliError::Robot)?;
    for w in robot.warnings() {
        eprintln!("cdpm: warning: {w}");
    }
    Ok(robot)
}

/// The description with the attitude sensor that an Imu topic (`[log] imu`) implies: a
/// file naming the topic without an `attitude` section gets the default σ (0.5° per axis)
/// and the identity mount, as Python's `attitude=` readings do on such a robot
/// (docs/conventions.md §Attitude and tilt).
pub fn with_imu(mut desc: RobotDescription) -> RobotDescription {
    if desc.log.imu.is_some() && desc.attitude.is_none() {
        desc.attitude = Some(cdpm_analysis::robot_file::PlatformSensorDescription::default());
    }
    desc
}

/// A pose's position and orientation (x, y, z, w) from its coordinates, by the core's
/// [`Pose::from_coordinates`]; NaN throughout when they are not a pose (wrong count or not
/// finite).
pub fn to_position_quaternion(model: PoseModel, x: &[f64]) -> ([f64; 3], [f64; 4]) {
    fn pose<const N: usize>(model: PoseModel, x: &[f64]) -> Option<Pose<f64>> {
        (x.len() == N)
            .then(|| Pose::from_coordinates(model, &SVector::<f64, N>::from_column_slice(x)))?
            .ok()
    }
    let pose = match model.dof() {
        2 => pose::<2>(model, x),
        3 => pose::<3>(model, x),
        6 => pose::<6>(model, x),
        _ => None,
    };
    match pose {
        Some(p) => {
            let (v, q) = (p.position, p.orientation.coords);
            ([v.x, v.y, v.z], [q.x, q.y, q.z, q.w])
        }
        None => ([f64::NAN; 3], [f64::NAN; 4]),
    }
}

pub use cdpm_analysis::workspace::{workspace_centre, workspace_scale};

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in file is the core's catalogue robot: same measurements (lengths with
    /// pulleys, swivel angles, the AHRS reading) and σ at a tilted, turned pose.
    #[test]
    fn four_cable_pulleys_file_is_the_catalogue_robot() {
        let robot = load(Path::new("builtin:four_cable_pulleys")).unwrap();
        let core = cdpm_core::catalog::four_cable_pulleys::<f64>().unwrap();
        let x = [0.2, -0.3, 0.7, 0.04, -0.03, 0.15];
        let z = robot.measure(&x).unwrap();
        let pose =
            Pose::from_coordinates(PoseModel::SpatialRigid, &SVector::<f64, 6>::from(x)).unwrap();
        let want = core.measure(&pose).unwrap();
        for i in 0..4 {
            assert!((z[3 * i] - want.length[i]).abs() < 1e-12, "length {i}");
            assert!((z[3 * i + 1] - want.theta[i]).abs() < 1e-12, "theta {i}");
            assert_eq!(robot.description().cable_sensors(i), core.sensors()[i]);
        }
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
