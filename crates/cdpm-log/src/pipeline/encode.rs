//! One estimate into its output messages (pose, Foxglove pose, twist) and CSV entry.

use cdpm_core::{FilterStatus, PoseModel};

use super::sink::{MessageSink, encode_error};
use super::state::{ESTIMATORS, EstimatorState};
use crate::batch::{Solved, TrackedBatch};
use crate::csv_out::CsvEstimate;
use crate::error::LogError;
use crate::fast_encode;
use crate::foxglove;
use crate::robot;
use crate::ros2::{Time, TwistWithCovarianceStamped};

/// What the encoders of one estimate need from the [`OutputStage`].
pub(super) struct Encoding<'s> {
    pub(super) model: PoseModel,
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) frame: &'s str,
    /// The reused `foxglove.PoseInFrame` (its frame id set once).
    pub(super) pose_msg: &'s mut foxglove::PoseInFrame,
}

/// An estimate as written: position, quaternion (x, y, z, w), ROS covariance.
#[derive(Debug, Clone, Copy)]
pub(super) struct EncodedPose {
    pub(super) position: [f64; 3],
    quaternion: [f64; 4],
    covariance: [f64; 36],
}

/// The CSV entries of sample `k`, in `states` order: the pose written, else why there is none.
pub(super) fn csv_entries<'p>(
    poses: &'p [Option<EncodedPose>; ESTIMATORS],
    diag: &[Option<(usize, fast_encode::DiagFields)>; ESTIMATORS],
    outs: &[Solved],
    k: usize,
    estimators: usize,
) -> Vec<Result<CsvEstimate<'p>, String>> {
    (0..estimators)
        .map(|j| {
            let fields = diag.iter().flatten().find(|(i, _)| *i == j).map(|d| &d.1);
            match (&poses[j], fields) {
                (Some(p), Some(f)) => Ok(CsvEstimate {
                    position: p.position,
                    quaternion: p.quaternion,
                    covariance: &p.covariance,
                    converged: f.converged,
                    fits: f.fits == Some(true),
                }),
                _ => Err(match outs[j].out.errors.get(k).copied().flatten() {
                    Some(e) => e.to_string(),
                    None if fields.is_none() => "the solver rejected the batch".into(),
                    None => "the estimate is not finite".into(),
                }),
            }
        })
        .collect()
}

/// Encodes one estimator's estimate of sample `k` (at `times`: stamp, log time) and counts
/// it; returns its diagnostics entry (without the error text) and the pose written (none
/// when the sample has no finite estimate).
pub(super) fn encode_estimate<'o>(
    enc: &mut Encoding<'_>,
    st: &mut EstimatorState,
    solved: &'o Solved,
    k: usize,
    times: (u64, u64),
    buf: &mut Vec<u8>,
    w: &mut dyn MessageSink,
) -> Result<(fast_encode::DiagFields<'o>, Option<EncodedPose>), LogError> {
    let (t, log_time) = times;
    let (n, out) = (enc.n, &solved.out);
    let x = &out.poses[k * n..(k + 1) * n];
    let conv = out.converged(k);
    let mut fields = fast_encode::DiagFields {
        converged: conv,
        iterations: out.iterations[k],
        cost: out.cost[k].is_finite().then_some(out.cost[k]),
        error: None,
        fits: None,
        outlier: None,
    };
    if let Some(e) = out.errors[k] {
        st.fail(1, e.to_string());
        return Ok((fields, None));
    }
    if !x.iter().all(|v| v.is_finite()) {
        let no_fix = solved
            .track
            .as_ref()
            .is_some_and(|t| t.status[k] == Some(FilterStatus::NoFix));
        st.fail(
            1,
            match no_fix {
                true => "no fix yet (no consistent fused solve to start the filter)".into(),
                false => "the estimate is not finite".into(),
            },
        );
        return Ok((fields, None));
    }
    if conv {
        st.converged += 1;
    } else {
        st.not_converged += 1;
    }
    st.iterations += u64::from(out.iterations[k]);
    let fits = solved.fits.get(k).copied().unwrap_or(false);
    fields.fits = Some(fits);
    if fits {
        st.fitting += 1;
    } else {
        st.not_fitting += 1;
    }
    let loss_flagged = out.flagged_count(k, enc.m) as u64;
    st.loss_flagged += loss_flagged;
    st.samples_loss_flagged += u64::from(loss_flagged > 0);
    if let Some((cable, m, r)) = out.worst_residual(k, enc.m)
        && crate::outliers::is_outlier(r)
    {
        st.flag(cable, m, enc.m);
        fields.outlier = Some(fast_encode::Outlier {
            cable: cable + 1,
            sensor: m.name(),
            residual: r,
            residuals: &out.residuals[k * 3 * enc.m..(k + 1) * 3 * enc.m],
        });
    }
    let (p, quat) = robot::to_position_quaternion(enc.model, x);
    let cov = ros_covariance(enc, &out.covariance[k * n * n..(k + 1) * n * n]);
    fast_encode::pose_with_covariance_stamped(buf, Time::from_nanos(t), enc.frame, p, quat, &cov);
    w.message(st.pose_id, log_time, buf)?;
    enc.pose_msg.timestamp = Some(foxglove::timestamp(t));
    enc.pose_msg.pose = Some(foxglove::pose(p, quat));
    foxglove::encode(&*enc.pose_msg, buf).map_err(encode_error)?;
    w.message(st.fox_id, log_time, buf)?;
    if let (Some(id), Some(track)) = (st.twist_id, &solved.track) {
        let twist = twist_message(enc, track, k, t);
        let bytes = crate::ros2::encode(&twist).map_err(encode_error)?;
        w.message(id, log_time, &bytes)?;
    }
    let pose = EncodedPose {
        position: p,
        quaternion: quat,
        covariance: cov,
    };
    Ok((fields, Some(pose)))
}

/// The tracking estimators' twist of sample `k` at stamp `t`: `[ṗ; ω]` in the world frame
/// (docs/conventions.md §Tracking filter), the components the model lacks 0, as the
/// covariance's rows and columns.
fn twist_message(
    enc: &Encoding<'_>,
    track: &TrackedBatch,
    k: usize,
    t: u64,
) -> TwistWithCovarianceStamped {
    let n = enc.n;
    let mut v = [0.0; 6];
    for (a, &i) in enc.model.twist_indices()[..n].iter().enumerate() {
        v[i] = track.twists[k * n + a];
    }
    let cov = ros_covariance(enc, &track.twist_covariance[k * n * n..(k + 1) * n * n]);
    let vec3 = |a: &[f64]| crate::ros2::Vector3 {
        x: a[0],
        y: a[1],
        z: a[2],
    };
    TwistWithCovarianceStamped {
        header: crate::ros2::Header {
            stamp: Time::from_nanos(t),
            frame_id: enc.frame.to_string(),
        },
        twist: crate::ros2::TwistWithCovariance {
            twist: crate::ros2::Twist {
                linear: vec3(&v[..3]),
                angular: vec3(&v[3..]),
            },
            covariance: cov,
        },
    }
}

/// The ROS 6×6 covariance of a pose's (or twist's) `N × N` one (unknown: `-1` in `[0]`).
fn ros_covariance(enc: &Encoding<'_>, c: &[f64]) -> [f64; 36] {
    let n = enc.n;
    // The twist components the model owns, in the ROS covariance's order (x, y, z, rot X,
    // rot Y, rot Z).
    let twist = enc.model.twist_indices();
    let axes = &twist[..enc.model.dof()];
    let mut cov = [0.0; 36];
    for (a, &ia) in axes.iter().enumerate() {
        for (bb, &ib) in axes.iter().enumerate() {
            let v = c[a * n + bb];
            cov[ia * 6 + ib] = if v.is_finite() { v } else { 0.0 };
        }
    }
    if !c.iter().all(|v| v.is_finite()) {
        cov[0] = -1.0; // ROS: "covariance unknown"
    }
    cov
}
