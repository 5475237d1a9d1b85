//! The reference's samples checked, and the start of the iterations: `T_FR` and the
//! marker's pose aligned (least squares, closed form) on per-sample poses the nominal
//! robot estimates, τ = 0, the robot file's offsets and mount.

use crate::Readings;
use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};

use cdpm_core::{Pose, PoseModel};

use super::model::{State, Track};
use super::solve::Context;
use super::{CalibrationError, ReferenceLog};
use crate::dynamic::BatchInput;
use crate::robot_file::CableDescription;

/// The reference as a track: `R × 7` finite poses with non-zero quaternions, `R ≥ 2`
/// strictly increasing finite times.
pub(super) fn track(log: &ReferenceLog) -> Result<Track, CalibrationError> {
    let bad = |m: String| Err(CalibrationError::Reference(m));
    let r = log.reference_times.len();
    if log.reference.len() != 7 * r {
        return bad(format!(
            "{r} reference times need {r} × 7 pose values (x y z qx qy qz qw), got {}",
            log.reference.len()
        ));
    }
    if r < 2 {
        return bad(format!("at least 2 reference poses are needed, got {r}"));
    }
    let mut out = Track {
        times: log.reference_times.to_vec(),
        positions: Vec::with_capacity(r),
        orientations: Vec::with_capacity(r),
    };
    for (k, row) in log.reference.chunks_exact(7).enumerate() {
        let t = log.reference_times[k];
        if !t.is_finite() {
            return bad(format!("reference time {k} is not finite ({t})"));
        }
        if k > 0 && t <= log.reference_times[k - 1] {
            return bad(format!(
                "reference times must increase strictly: time {k} ({t} s) follows {} s",
                log.reference_times[k - 1]
            ));
        }
        if let Some(v) = row.iter().find(|v| !v.is_finite()) {
            return bad(format!("reference pose {k} has a non-finite value ({v})"));
        }
        let q = nalgebra::Quaternion::new(row[6], row[3], row[4], row[5]);
        if q.norm() < 1e-6 {
            return bad(format!("reference pose {k} has a zero quaternion"));
        }
        out.positions.push(Vector3::new(row[0], row[1], row[2]));
        out.orientations.push(UnitQuaternion::from_quaternion(q));
    }
    Ok(out)
}

/// At most this many samples are solved for the initial alignment.
const START_SAMPLES: usize = 100;

/// The rotation nearest to `m` (Frobenius), by SVD.
fn nearest_rotation(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (u * vt).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    UnitQuaternion::from_matrix(&r)
}

/// Per-sample poses of the nominal robot on the fitted samples (fusion, warm-started),
/// then `T_FR`'s rotation from the positions (Kabsch, marker offset neglected), the
/// marker's rotation as the mean of `(R_FR q_ref)ᵀ Q`, and `T_FR`'s translation with the
/// marker's position by linear least squares on `p = R_FR p_ref + t − Q m`.
pub(super) fn initial_state(ctx: &Context) -> Result<State, CalibrationError> {
    let robot = ctx.robot;
    let log = ctx.log;
    // A spread of at most START_SAMPLES fitted samples is enough for the alignment.
    let step = ctx.fit.len().div_ceil(START_SAMPLES).max(1);
    let picked: Vec<usize> = ctx.fit.iter().step_by(step).copied().collect();
    let m = robot.cables();
    let gather = |a: Option<&[f64]>, w: usize| {
        a.map(|a| {
            picked
                .iter()
                .flat_map(|&k| a[k * w..(k + 1) * w].iter().copied())
                .collect::<Vec<f64>>()
        })
    };
    let (lengths, theta, phi) = (
        gather(log.lengths, m),
        gather(log.theta, m),
        gather(log.phi, m),
    );
    let attitude = gather(ctx.attitude, 3);
    let x0 = robot.default_initial_pose();
    let readings = Readings {
        samples: picked.len(),
        lengths: lengths.as_deref(),
        theta: theta.as_deref(),
        phi: phi.as_deref(),
        attitude: attitude.as_deref(),
        tilt: None,
    };
    let batch = robot.estimate(&BatchInput::fusion(readings, &x0))?;
    // Converged estimates, or every finite one when few converge (large offsets).
    let converged = (0..picked.len()).filter(|&j| batch.converged(j)).count();
    let strict = converged >= 3.max(picked.len() / 10);
    let mut pairs: Vec<(Pose<f64>, Pose<f64>)> = Vec::new();
    for (j, &k) in picked.iter().enumerate() {
        let x = &batch.poses[6 * j..6 * j + 6];
        if (strict && !batch.converged(j)) || x.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let Ok(pose) = Pose::from_coordinates(
            PoseModel::SpatialRigid,
            &nalgebra::SVector::<f64, 6>::from_column_slice(x),
        ) else {
            continue;
        };
        let r = ctx.reference_at(k, 0.0);
        pairs.push((pose, Pose::new(r.position, r.orientation)));
    }
    if pairs.len() < 3 {
        return Err(CalibrationError::Reference(format!(
            "only {} of {} fitted samples have a pose estimate with the nominal robot: too few to align the reference",
            pairs.len(),
            picked.len()
        )));
    }
    let n = pairs.len() as f64;
    let cp = pairs.iter().map(|(p, _)| p.position).sum::<Vector3<f64>>() / n;
    let cr = pairs.iter().map(|(_, r)| r.position).sum::<Vector3<f64>>() / n;
    let h: Matrix3<f64> = pairs
        .iter()
        .map(|(p, r)| (p.position - cp) * (r.position - cr).transpose())
        .sum();
    let rf = nearest_rotation(&h);
    let mean: Matrix3<f64> = pairs
        .iter()
        .map(|(p, r)| {
            ((rf * r.orientation).inverse() * p.orientation)
                .to_rotation_matrix()
                .into_inner()
        })
        .sum();
    // Q = R q R_Mᵀ ⇒ R_Mᵀ = (R q)ᵀ Q.
    let marker_rotation = nearest_rotation(&mean).inverse();
    let mut a = Matrix6::<f64>::zeros();
    let mut b = Vector6::<f64>::zeros();
    for (p, r) in &pairs {
        let q = p.orientation.to_rotation_matrix().into_inner();
        let mut row = nalgebra::SMatrix::<f64, 3, 6>::zeros();
        row.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        row.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-q));
        a += row.transpose() * row;
        b += row.transpose() * (p.position - rf * r.position);
    }
    // Minimum-norm: a platform that does not turn leaves t and m inseparable.
    let x = a
        .svd(true, true)
        .solve(&b, 1e-9 * a.norm())
        .map_err(|e| CalibrationError::Numerical(format!("initial alignment: {e}")))?;
    let (marker_rotation, mut t, mut m) = (
        if ctx.opts.marker_orientation {
            marker_rotation
        } else {
            UnitQuaternion::identity()
        },
        x.fixed_rows::<3>(0).into_owned(),
        x.fixed_rows::<3>(3).into_owned(),
    );
    if !ctx.opts.marker_position {
        m = Vector3::zeros();
        t = cp - rf * cr;
    }
    let desc = robot.description();
    Ok(State {
        offsets: desc.cables.iter().map(CableDescription::offsets).collect(),
        mount: desc
            .attitude
            .as_ref()
            .map(|a| a.mount_rotation())
            .unwrap_or_else(UnitQuaternion::identity),
        frame_rotation: rf,
        frame_translation: t,
        marker_rotation,
        marker_position: m,
        tau: 0.0,
    })
}
