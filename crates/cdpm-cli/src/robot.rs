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

/// Help for `--robot`.
pub const ROBOT_HELP: &str = "Robot description (TOML, the format of `Robot.from_toml`), or a \
built-in one: `builtin:paper_planar`, `builtin:cogiro`";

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
        Some(other) => {
            return Err(CliError::Usage(format!(
                "unknown built-in robot `{other}` (there are `paper_planar` and `cogiro`)"
            )));
        }
        None => RobotDescription::from_toml_file(spec),
    }
    .map_err(CliError::Robot)?;
    let robot = DynRobot::new(desc).map_err(CliError::Robot)?;
    for w in robot.warnings() {
        eprintln!("cdpm: warning: {w}");
    }
    Ok(robot)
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
