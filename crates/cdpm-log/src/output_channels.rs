//! The channels of the estimates, on any writer: what `cdpm fuse` writes into its output and
//! `cdpm live` serves and records, with the same topics and schemas.

use cdpm_analysis::DynRobot;
use cdpm_core::Method;

use crate::channels::MessageChannels;
use crate::estimator::Estimator;
use crate::foxglove::{FrameTransform, PoseInFrame, SceneUpdate};
use crate::pipeline::{EstimatorState, OutputStage, SceneChannels};
use crate::ros2::{PoseWithCovarianceStamped, TwistWithCovarianceStamped};

/// What the estimates' channels are for.
#[derive(Debug, Clone, Copy)]
pub struct OutputPlan<'a> {
    /// The estimators, in the order their channels are added.
    pub estimators: &'a [Estimator],
    /// Matched samples averaged for the initial offset of the aligned errors.
    pub align_samples: usize,
    /// The ground-truth matching tolerance \[ns\].
    pub tolerance_ns: u64,
    /// The time between two scenes \[ns\]; `None`: no scene and no transforms.
    pub scene_period_ns: Option<u64>,
}

/// Adds, per estimator, `/cdpm/<estimator>` (geometry_msgs/msg/PoseWithCovarianceStamped;
/// `on_pose` is called with its ID) and `/cdpm/<estimator>/foxglove` (foxglove.PoseInFrame),
/// for the filter and smoother `/cdpm/<estimator>/twist`
/// (geometry_msgs/msg/TwistWithCovarianceStamped, also passed to `on_pose`), then `/cdpm/diagnostics` (json), and with a scene period `/cdpm/scene`
/// (foxglove.SceneUpdate) and `/cdpm/<estimator>/transform` (foxglove.FrameTransform);
/// returns the output stage that writes them. The frame is the robot file's `[log]
/// frame_id`.
pub fn output_stage<W: MessageChannels>(
    w: &mut W,
    robot: &DynRobot,
    plan: &OutputPlan<'_>,
    mut on_pose: impl FnMut(&mut W, u16),
) -> Result<OutputStage, W::Error> {
    let mut states = Vec::new();
    for &est in plan.estimators {
        let base = format!("/cdpm/{}", est.name());
        let pose_id = w.add_ros2_channel::<PoseWithCovarianceStamped>(&base)?;
        on_pose(w, pose_id);
        let fox_id = w.add_foxglove_channel::<PoseInFrame>(&format!("{base}/foxglove"))?;
        let mut state = EstimatorState::new(est, pose_id, fox_id, plan.align_samples);
        if est.is_tracking() {
            let id = w.add_ros2_channel::<TwistWithCovarianceStamped>(&format!("{base}/twist"))?;
            on_pose(w, id);
            state.twist_id = Some(id);
        }
        states.push(state);
    }
    let diag_id = w.add_json_channel("/cdpm/diagnostics", "cdpm.Diagnostics", DIAG_SCHEMA)?;
    let frame = &robot.description().log.frame_id;
    let scene = match plan.scene_period_ns {
        Some(period) => Some(scene_channels(w, robot, frame, plan.estimators, period)?),
        None => None,
    };
    let mut output = OutputStage::new(robot, frame, states, diag_id, plan.tolerance_ns);
    output.scene = scene;
    Ok(output)
}

/// The scene's channel and each estimator's transform channel; the scene shows the fused
/// estimate (the first estimator's without fusion).
fn scene_channels<W: MessageChannels>(
    w: &mut W,
    robot: &DynRobot,
    frame: &str,
    estimators: &[Estimator],
    period_ns: u64,
) -> Result<SceneChannels, W::Error> {
    let scene_id = w.add_foxglove_channel::<SceneUpdate>("/cdpm/scene")?;
    let mut transforms = Vec::new();
    for est in estimators {
        let id =
            w.add_foxglove_channel::<FrameTransform>(&format!("/cdpm/{}/transform", est.name()))?;
        transforms.push((id, format!("cdpm_{}", est.name())));
    }
    let shown = estimators
        .iter()
        .position(|&m| m == Estimator::Solve(Method::Fusion))
        .unwrap_or(0);
    Ok(SceneChannels::new(
        robot, frame, scene_id, transforms, shown, period_ns,
    ))
}

/// The JSON Schema of `/cdpm/diagnostics`.
pub(crate) const DIAG_SCHEMA: &str = r##"{
  "title": "cdpm.Diagnostics",
  "description": "Solver outcome of each estimator for one sample",
  "type": "object",
  "properties": {
    "timestamp_ns": {"type": "integer"},
    "lengths": {"$ref": "#/$defs/entry"},
    "angles": {"$ref": "#/$defs/entry"},
    "fusion": {"$ref": "#/$defs/entry"},
    "filter": {"$ref": "#/$defs/entry", "description": "converged: the filter has an estimate; fits: its gate rejected no measurement of the sample; no cost, no outlier"},
    "smoother": {"$ref": "#/$defs/entry", "description": "as filter"}
  },
  "$defs": {
    "entry": {
      "type": "object",
      "properties": {
        "converged": {"type": "boolean"},
        "iterations": {"type": "integer"},
        "cost": {"type": ["number", "null"], "description": "weighted least-squares cost at the estimate"},
        "error": {"type": "string", "description": "why no estimate (absent when there is one)"},
        "fits": {"type": "boolean", "description": "the cost is what the robot's sigma explain (chi-squared test at p = 0.999; absent without an estimate)"},
        "outlier": {
          "type": "object",
          "description": "the measurement whose normalised residual w (z - h(x)) is largest, when it exceeds 5 in magnitude (absent otherwise)",
          "properties": {
            "cable": {"type": "integer", "description": "cable number, from 1"},
            "sensor": {"enum": ["length", "theta", "phi"]},
            "residual": {"type": "number"},
            "residuals": {
              "type": "object",
              "description": "every normalised residual of the sample, per cable (null: not in use)",
              "properties": {
                "length": {"type": "array", "items": {"type": ["number", "null"]}},
                "theta": {"type": "array", "items": {"type": ["number", "null"]}},
                "phi": {"type": "array", "items": {"type": ["number", "null"]}}
              }
            }
          }
        }
      }
    }
  }
}"##;
