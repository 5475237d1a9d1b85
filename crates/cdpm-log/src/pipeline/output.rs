//! The output stage: encodes and compares the estimates, and queues them with the copied
//! input.

use std::collections::VecDeque;

use cdpm_analysis::DynRobot;
use cdpm_core::PoseModel;

use super::encode::{EncodedPose, Encoding, csv_entries, encode_estimate};
use super::sink::{MessageSink, Segment, encode_error, stopped};
use super::state::{ESTIMATORS, EstimatorState};
use crate::batch::{Batch, Solved};
use crate::copy_through::Copy;
use crate::csv_out::CsvOut;
use crate::error::LogError;
use crate::fast_encode;
use crate::foxglove;
use crate::mcap_io::Chunker;
use crate::metrics::Truth;
use crate::robot;
use crate::scene::{self, Scene};

/// The estimated positions of one sample (NaN when not converged), per estimator, kept until
/// the ground truth around its time has been read.
type Positions = (u64, [[f64; 3]; ESTIMATORS]);

/// Estimates waiting for their ground truth beyond which the oldest is evaluated with the
/// truth read so far (a truth topic that stopped, or lags far behind).
const MAX_PENDING: usize = 1 << 16;

/// Ground truth kept before the newest evaluated estimate, for estimates that come out of
/// order \[ns\].
const TRUTH_KEPT_NS: u64 = 10_000_000_000;

/// Encodes and compares the estimates, and queues them with the copied input; see the
/// module documentation.
pub struct OutputStage {
    model: PoseModel,
    n: usize,
    m: usize,
    frame: String,
    pose_msg: foxglove::PoseInFrame,
    /// Reused message buffer.
    buf: Vec<u8>,
    pub states: Vec<EstimatorState>,
    diag_id: u16,
    tolerance_ns: u64,
    /// The window of ground truth that pending and later estimates can need.
    pub truth: Truth,
    pending: VecDeque<Positions>,
    /// The newest time of an evaluated estimate.
    evaluated: u64,
    /// Samples matched to a ground-truth pose.
    pub matched: u64,
    /// The scene and transforms at a display rate, when written.
    pub scene: Option<SceneChannels>,
    /// The CSV output (`-o out.csv`), when written.
    pub csv: Option<CsvOut>,
}

/// The robot's scene (`scene`) and each estimator's `foxglove.FrameTransform`,
/// written for the samples on a grid of the display rate (in log time).
pub struct SceneChannels {
    robot: DynRobot,
    scene: Scene,
    scene_id: u16,
    /// Per estimator (in `states` order): its transform's channel and child frame.
    transforms: Vec<(u16, String)>,
    /// The estimator the scene shows (index into `states`).
    shown: usize,
    period_ns: u64,
    /// When the next scene is due.
    next: Option<u64>,
}

impl SceneChannels {
    pub fn new(
        robot: &DynRobot,
        frame: &str,
        scene_id: u16,
        transforms: Vec<(u16, String)>,
        shown: usize,
        period_ns: u64,
    ) -> Self {
        SceneChannels {
            robot: robot.clone(),
            scene: Scene::new(robot, frame),
            scene_id,
            transforms,
            shown,
            period_ns,
            next: None,
        }
    }

    /// Writes the scene and transforms of sample `k` (at `times`: stamp, log time) when it is
    /// due; `usable`: which estimators' outputs hold the batch.
    fn write(
        &mut self,
        outs: &[Solved],
        usable: &[bool],
        k: usize,
        times: (u64, u64),
        buf: &mut Vec<u8>,
        w: &mut dyn MessageSink,
    ) -> Result<(), LogError> {
        let (t, log_time) = times;
        let period = self.period_ns;
        // Due on the rate's grid (30 Hz of 100 Hz samples: 30 scenes a second, not 25); a
        // log whose time jumps back starts the grid again.
        self.next = match self.next {
            Some(next) if t < next && next - t <= 2 * period => return Ok(()),
            Some(next) if t >= next && t - next < period => Some(next + period),
            _ => Some(t.saturating_add(period)),
        };
        let n = self.robot.dof();
        let model = self.robot.model();
        let estimate = |j: usize| {
            let out = &outs[j].out;
            let x = &out.poses[k * n..(k + 1) * n];
            (usable[j] && out.errors[k].is_none() && x.iter().all(|v| v.is_finite())).then_some(out)
        };
        for (j, (id, child)) in self.transforms.iter().enumerate() {
            let Some(out) = estimate(j) else { continue };
            let (p, q) = robot::to_position_quaternion(model, &out.poses[k * n..(k + 1) * n]);
            let tf = scene::frame_transform(self.scene.frame(), child, t, p, q);
            foxglove::encode(&tf, buf).map_err(encode_error)?;
            w.message(*id, log_time, buf)?;
        }
        if let Some(out) = estimate(self.shown) {
            let m = self.robot.cables();
            let e = scene::Estimate {
                pose: &out.poses[k * n..(k + 1) * n],
                residuals: &out.residuals[k * 3 * m..(k + 1) * 3 * m],
                covariance: &out.covariance[k * n * n..(k + 1) * n * n],
            };
            let update = self.scene.update(&self.robot, t, &e);
            foxglove::encode(&update, buf).map_err(encode_error)?;
            w.message(self.scene_id, log_time, buf)?;
        }
        Ok(())
    }
}

impl OutputStage {
    /// At most [`Estimator::ALL`]'s estimators (the `Positions` arrays); `frame` is the output's frame id,
    /// `diag_id` the diagnostics channel, `tolerance_ns` the ground-truth matching
    /// tolerance.
    pub fn new(
        robot: &DynRobot,
        frame: &str,
        states: Vec<EstimatorState>,
        diag_id: u16,
        tolerance_ns: u64,
    ) -> Self {
        OutputStage {
            model: robot.model(),
            n: robot.dof(),
            m: robot.cables(),
            frame: frame.to_string(),
            pose_msg: foxglove::PoseInFrame {
                frame_id: frame.to_string(),
                ..Default::default()
            },
            buf: Vec::new(),
            states,
            diag_id,
            tolerance_ns,
            truth: Truth::default(),
            pending: VecDeque::new(),
            evaluated: 0,
            matched: 0,
            scene: None,
            csv: None,
        }
    }

    /// Queues a segment's copies, then its estimates (`outs`: one per estimator, in
    /// `states` order), and evaluates what can be.
    pub fn write<'a>(
        &mut self,
        seg: Segment<'a>,
        outs: &[Solved],
        w: &mut Chunker<'a>,
    ) -> Result<(), LogError> {
        for c in seg.copies {
            match c {
                Copy::Channel {
                    channel,
                    id,
                    schema_id,
                } => w.copy_channel_as(&channel, id, schema_id),
                Copy::Message(m) => w.copy_message(&m),
                Copy::Chunk(raw) => w.copy_chunk(raw),
                Copy::Record(r) => w.copy_record(r),
            }
            .map_err(stopped)?;
        }
        for (t, p) in seg.truth {
            self.truth.push(t, p);
        }
        self.encode(&seg.batch, outs, w)?;
        self.evaluate(seg.last);
        Ok(())
    }

    /// Encodes, writes and counts a batch's estimates (`outs`: one per estimator, in
    /// `states` order), and keeps their positions for the ground-truth comparison.
    pub fn encode(
        &mut self,
        b: &Batch,
        outs: &[Solved],
        w: &mut dyn MessageSink,
    ) -> Result<(), LogError> {
        let (s, n) = (b.len(), self.n);
        if s == 0 {
            return Ok(());
        }
        // A rejected batch: every sample failed.
        let usable: Vec<bool> = outs.iter().map(|o| o.out.poses.len() == s * n).collect();
        for (st, ok) in self.states.iter_mut().zip(&usable) {
            if !ok {
                st.fail(s as u64, "the solver rejected the batch".into());
            }
        }
        let mut enc = Encoding {
            model: self.model,
            n,
            m: self.m,
            frame: &self.frame,
            pose_msg: &mut self.pose_msg,
        };
        let buf = &mut self.buf;
        for k in 0..s {
            let (t, log_time) = (b.t[k], b.log_time[k]);
            let mut positions = [[f64::NAN; 3]; ESTIMATORS];
            // Entries in name order, as the diagnostics message lists them.
            let mut diag: [Option<(usize, fast_encode::DiagFields)>; ESTIMATORS] =
                [None; ESTIMATORS];
            let mut poses: [Option<EncodedPose>; ESTIMATORS] = [None; ESTIMATORS];
            for (j, (st, solved)) in self.states.iter_mut().zip(outs).enumerate() {
                if !usable[j] {
                    continue;
                }
                let (fields, pose) =
                    encode_estimate(&mut enc, st, solved, k, (t, log_time), buf, w)?;
                if let Some(pose) = &pose
                    && fields.converged
                {
                    positions[j] = pose.position;
                }
                poses[j] = pose;
                diag[st.estimator.name_rank()] = Some((j, fields));
            }
            if let Some(csv) = &mut self.csv {
                let rows = csv_entries(&poses, &diag, outs, k, self.states.len());
                csv.row(t, &rows)?;
            }
            fast_encode::diag_start(buf, t);
            for (j, mut fields) in diag.into_iter().flatten() {
                let err = outs[j].out.errors[k].map(|e| e.to_string());
                fields.error = err.as_deref();
                fast_encode::diag_entry(buf, self.states[j].estimator.name(), &fields);
            }
            fast_encode::diag_end(buf);
            w.message(self.diag_id, log_time, buf)?;
            if let Some(sc) = &mut self.scene {
                sc.write(outs, &usable, k, (t, log_time), buf, w)?;
            }
            self.pending.push_back((t, positions));
        }
        Ok(())
    }

    /// Matches the pending estimates whose ground truth has been read (all of them when
    /// `all`) to the nearest ground-truth pose, then forgets the truth no estimate can need.
    fn evaluate(&mut self, all: bool) {
        if self.truth.seen() == 0 && !all {
            // Keep nothing while no truth has been seen: estimates before the first truth
            // message are matched at the end.
            let pending = &mut self.pending;
            if pending.len() > MAX_PENDING {
                // Logs without ground truth: do not hold estimates forever.
                let newest = pending.back().map_or(0, |p| p.0);
                while pending
                    .front()
                    .is_some_and(|p| p.0.saturating_add(TRUTH_KEPT_NS) < newest)
                {
                    pending.pop_front();
                }
            }
            return;
        }
        let tol = self.tolerance_ns;
        let latest = self.truth.latest().unwrap_or(0);
        while let Some(&(t, _)) = self.pending.front() {
            let waiting = t.saturating_add(tol) >= latest && self.pending.len() <= MAX_PENDING;
            if !all && waiting {
                break;
            }
            let Some((t, poses)) = self.pending.pop_front() else {
                break;
            };
            self.evaluated = self.evaluated.max(t);
            let Some(g) = self.truth.nearest(t, tol) else {
                continue;
            };
            self.matched += 1;
            for (s, p) in self.states.iter_mut().zip(&poses) {
                s.acc.add([p[0] - g[0], p[1] - g[1], p[2] - g[2]]);
            }
        }
        let keep = tol.saturating_add(TRUTH_KEPT_NS);
        self.truth
            .forget_before(self.evaluated.saturating_sub(keep));
    }
}
