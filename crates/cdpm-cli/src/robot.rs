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
    DynRobot::new(desc).map_err(CliError::Robot)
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

/// A central pose of the workspace: below the anchors' centroid by half their horizontal
/// span (planar: along −Y; spatial: along −Z), no rotation. The default start of the
/// estimators and the centre of simulated trajectories.
pub fn workspace_centre(robot: &DynRobot) -> Vec<f64> {
    let d = robot.description();
    let model = robot.model();
    let n = d.cables.len() as f64;
    let mut c = [0.0; 3];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for cable in &d.cables {
        for (k, v) in cable.anchor.iter().enumerate().take(3) {
            c[k] += v / n;
            lo[k] = lo[k].min(*v);
            hi[k] = hi[k].max(*v);
        }
    }
    let span = |k: usize| (hi[k] - lo[k]).max(0.0);
    let mut x = vec![0.0; robot.dof()];
    if model.is_planar() {
        let s = span(0).max(0.5);
        x[0] = c[0];
        x[1] = c[1] - 0.5 * s;
    } else {
        let s = span(0).min(span(1)).max(0.5);
        x[0] = c[0];
        x[1] = c[1];
        x[2] = c[2] - 0.4 * s;
    }
    x
}

/// The horizontal half-span used to size trajectories: a quarter of the anchors' span.
pub fn workspace_scale(robot: &DynRobot) -> f64 {
    let d = robot.description();
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for cable in &d.cables {
        for k in 0..2 {
            lo[k] = lo[k].min(cable.anchor[k]);
            hi[k] = hi[k].max(cable.anchor[k]);
        }
    }
    if robot.model().is_planar() {
        ((hi[0] - lo[0]) * 0.25).max(0.05)
    } else {
        ((hi[0] - lo[0]).min(hi[1] - lo[1]) * 0.2).max(0.05)
    }
}
