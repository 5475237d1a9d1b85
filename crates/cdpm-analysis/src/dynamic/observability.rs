//! The load-time check that a robot's sensors can determine its pose
//! (docs/conventions.md §Observability): the weighted Jacobian of each estimator's
//! measurements must have full column rank at some pose of the workspace. Geometry such as
//! all anchors at one point or all attachments at one point loses directions at *every*
//! pose, which a few well-spread test poses reveal; a robot that is singular only at some
//! poses passes.

use nalgebra::DMatrix;

use cdpm_core::{Method, PoseModel};

use super::RobotOps;
use crate::robot_file::{RobotDescription, RobotFileError, Section};
use crate::workspace;

/// A singular value below this fraction of the largest counts as zero: exact degeneracy
/// leaves ~1e-16 relative, while a poorly conditioned but usable robot stays far above.
const RANK_TOLERANCE: f64 = 1e-9;

/// Warnings for the estimators that cannot determine the pose; an error when none can.
pub(super) fn check(
    desc: &RobotDescription,
    ops: &dyn RobotOps,
) -> Result<Vec<String>, RobotFileError> {
    let poses = test_poses(desc);
    let dof = desc.dof();
    let mut warnings = Vec::new();
    for method in [Method::Fusion, Method::Lengths, Method::Angles] {
        let Some((rows, rank)) = best_rank(desc, ops, &poses, method) else {
            continue;
        };
        // Too few measurements for one estimator is not a property of the geometry: its
        // solve says so ("4 measurements in use but the pose has 6 degrees of freedom").
        if rank == dof || (rows < dof && method != Method::Fusion) {
            continue;
        }
        let why = if rows < dof {
            format!("{rows} measurements for {dof} degrees of freedom")
        } else {
            format!(
                "its Jacobian has rank {rank} < {dof} at every test pose (anchors or attachments at one point, or \
                 anchor frames that hide the angles?)"
            )
        };
        if method == Method::Fusion {
            return Err(desc.invalid(
                Section::Cable(0),
                None,
                format!("no estimator can determine the pose from these sensors: {why}"),
            ));
        }
        warnings.push(format!(
            "{}: {} cannot determine the pose: {why}",
            desc.source_name(),
            method_name(method)
        ));
    }
    Ok(warnings)
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Lengths => "lengths only",
        Method::Angles => "angles only",
        Method::Fusion => "fusion",
    }
}

/// The workspace centre and a step of the workspace scale along each translation axis.
fn test_poses(desc: &RobotDescription) -> Vec<Vec<f64>> {
    let centre = workspace::workspace_centre(desc);
    let step = workspace::workspace_scale(desc);
    let axes = if PoseModel::from(desc.model).is_planar() {
        2
    } else {
        3
    };
    let mut poses = vec![centre.clone()];
    for k in 0..axes {
        for sign in [-1.0, 1.0] {
            let mut p = centre.clone();
            p[k] += sign * step;
            poses.push(p);
        }
    }
    poses
}

/// The largest rank of the weighted rows of `method` over `poses`, with the row count;
/// `None` when the method has no rows or no pose could be evaluated.
fn best_rank(
    desc: &RobotDescription,
    ops: &dyn RobotOps,
    poses: &[Vec<f64>],
    method: Method,
) -> Option<(usize, usize)> {
    let mut best: Option<(usize, usize)> = None;
    for pose in poses {
        let Ok(rows) = ops.jacobian_rows(pose, method) else {
            continue;
        };
        if rows.a.nrows() == 0 {
            return None;
        }
        let mut a = rows.a;
        for (mut row, w) in a.row_iter_mut().zip(&rows.weights) {
            row *= *w;
        }
        let a = with_platform_rows(desc, a);
        let count = a.nrows();
        let sv = a.svd(false, false).singular_values;
        let top = sv.max();
        let rank = sv.iter().filter(|&&s| s > RANK_TOLERANCE * top).count();
        if best.is_none_or(|(_, r)| rank > r) {
            best = Some((count, rank));
        }
    }
    best
}

/// Append the attitude and tilt rows: at the test poses' identity orientation they
/// observe rotation about all three axes (attitude) or about x and y (tilt), weighted 1/σ.
fn with_platform_rows(desc: &RobotDescription, a: DMatrix<f64>) -> DMatrix<f64> {
    let n = a.ncols();
    let mut extra: Vec<(usize, f64)> = Vec::new();
    if let Some(s) = desc
        .attitude
        .as_ref()
        .and_then(|s| s.sigmas::<3>(crate::robot_file::DEFAULT_SIGMA_ATTITUDE))
    {
        extra.extend((0..3).map(|k| (3 + k, 1.0 / s[k])));
    }
    if let Some(s) = desc
        .tilt
        .as_ref()
        .and_then(|s| s.sigmas::<2>(crate::robot_file::DEFAULT_SIGMA_TILT))
    {
        extra.extend((0..2).map(|k| (3 + k, 1.0 / s[k])));
    }
    if extra.is_empty() || n < 6 {
        return a;
    }
    let m = a.nrows();
    let mut out = a.resize_vertically(m + extra.len(), 0.0);
    for (r, (col, w)) in extra.into_iter().enumerate() {
        out[(m + r, col)] = w;
    }
    out
}
