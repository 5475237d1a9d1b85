//! Pose arrays (docs/conventions.md §Pose models) to position and quaternion, the form that
//! ROS 2 and Foxglove messages carry.

use cdpm_core::{Pose, PoseModel};
use nalgebra::SVector;

/// A pose's position and orientation (x, y, z, w) from its coordinates, by the core's
/// [`Pose::from_coordinates`]; NaN throughout when they are not a pose (wrong count or not
/// finite).
pub fn position_quaternion(model: PoseModel, x: &[f64]) -> ([f64; 3], [f64; 4]) {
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
