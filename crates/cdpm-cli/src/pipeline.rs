//! The stages of `cdpm fuse` after reading — solving and output — and how they run: all on
//! one thread, or as a pipeline over the machine's cores.
//!
//! The reader cuts the log into [`Segment`]s: the input messages read since the previous
//! segment (to copy through), the samples they completed (one solver [`Batch`]) and the
//! ground truth they held. Each estimator is a warm-started sequence independent of the
//! others, so in the pipeline each one solves the batches in order on its own thread
//! ([`SolveStage`]), while the reader reads on. The [`OutputStage`] takes the segments in
//! order, waits for every estimator's results of that segment's batch, and appends the
//! copies, then the encoded estimates, to the output's open chunk; full chunks are compressed
//! and written on other threads ([`crate::mcap_io::with_chunk_writer`]). Threads are
//! connected by bounded channels, so memory stays bounded when one stage is slower (the
//! angles-only estimator usually is: it takes about four times the iterations of the others).
//!
//! Every stage sees the same data in the same order whichever way it runs, and nothing
//! depends on timing (the ground truth an evaluation sees is the truth read before its
//! segment ended, not whatever has been read by then), so the pipeline writes the same
//! file, byte for byte, and the same report as one thread; the tests check it.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::mpsc::sync_channel;

use std::collections::BTreeMap;

use cdpm_analysis::{BatchInput, BatchOutput, DynRobot};
use cdpm_core::{FilterStatus, Measurement, Method, PoseModel, SolverOptions};
use serde::Serialize;

use crate::batch::{Batch, Solved, TrackedBatch};
use crate::copy_through::Copy;
use crate::csv_out::{CsvEstimate, CsvOut};
use crate::error::{CliError, Stage};
use crate::estimator::Estimator;
use crate::fast_encode;
use crate::foxglove;
use crate::mcap_io::{Chunker, WriteError, WriterStopped};
use crate::metrics::{ErrorAccumulator, Truth};
use crate::robot;
use crate::ros2::{Time, TwistWithCovarianceStamped};
use crate::scene::{self, Scene};
use crate::tracking_stage::Tracked;

/// Segments (and batches, and results) in flight between two threads. A few, so that a
/// stage that is briefly slower does not stall the others; few, because each holds a batch
/// of samples and their input messages.
const DEPTH: usize = 4;

/// What the reader hands on: see the module documentation.
pub struct Segment<'a> {
    /// The input to copy through, in read order (empty with `--no-copy`).
    pub copies: Vec<Copy<'a>>,
    pub batch: Arc<Batch>,
    /// Ground truth read since the previous segment, in read order.
    pub truth: Vec<(u64, [f64; 3])>,
    /// The end of the input: evaluate everything left.
    pub last: bool,
}

/// The probability of the χ² test of each estimate (`fits` in the diagnostics): the
/// core's, so that the CLI, Python and `SolveReport::consistent` agree.
pub use cdpm_core::FIT_PROBABILITY;

pub use crate::outliers::OUTLIER_THRESHOLD;

/// Where the [`OutputStage`] writes its encoded messages: the chunks of `cdpm fuse`'s MCAP
/// output, or `cdpm live`'s WebSocket server and recording.
pub trait MessageSink {
    /// Writes `data` on `channel` (an ID the sink gave when the channel was added) at
    /// `log_time` \[ns\].
    fn message(&mut self, channel: u16, log_time: u64, data: &[u8]) -> Result<(), CliError>;
}

impl MessageSink for Chunker<'_> {
    fn message(&mut self, channel: u16, log_time: u64, data: &[u8]) -> Result<(), CliError> {
        self.write_raw(channel, log_time, log_time, data)
            .map_err(stopped)
    }
}

/// One estimator's warm-started sequence of batches.
pub struct SolveStage<'r> {
    robot: &'r DynRobot,
    estimator: Method,
    options: SolverOptions<f64>,
    /// The start of the next batch: the last converged pose so far.
    x0: Vec<f64>,
    /// The filter's or smoother's estimates of the whole log, handed out instead of
    /// solving.
    tracked: Option<Tracked>,
}

impl<'r> SolveStage<'r> {
    pub fn new(
        robot: &'r DynRobot,
        estimator: Method,
        options: SolverOptions<f64>,
        x0: Vec<f64>,
    ) -> Self {
        SolveStage {
            robot,
            estimator,
            options,
            x0,
            tracked: None,
        }
    }

    /// A stage that hands out the filter's or smoother's estimates of the log.
    pub fn tracked(robot: &'r DynRobot, tracked: Tracked) -> Self {
        SolveStage {
            tracked: Some(tracked),
            ..SolveStage::new(robot, Method::Fusion, SolverOptions::default(), Vec::new())
        }
    }

    /// Solves a batch, each sample warm-started from the previous converged one, and tests
    /// each estimate's cost ([`FIT_PROBABILITY`]). A batch the robot rejects (wrong shape;
    /// cannot happen for batches built by [`Batch::push`]) gives an empty output, counted as
    /// failed samples by the [`OutputStage`].
    pub fn solve(&mut self, b: &Batch) -> Solved {
        if let Some(t) = &mut self.tracked {
            return t.next_batch(b.len());
        }
        let out = self.estimate(b);
        let fits = (0..out.cost.len())
            .map(|k| self.robot.fits(&out, k, FIT_PROBABILITY))
            .collect();
        Solved {
            out,
            fits,
            track: None,
        }
    }

    fn estimate(&mut self, b: &Batch) -> BatchOutput {
        let s = b.len();
        if s == 0 {
            return BatchOutput::default();
        }
        let planar = self.robot.model().is_planar();
        let input = BatchInput {
            samples: s,
            lengths: Some(&b.lengths),
            theta: (!planar).then_some(&b.theta[..]),
            phi: Some(&b.phi),
            // A robot that reads an Imu has the attitude sensor (see `robot::with_imu`); the
            // rest would take NaN readings as a sensor of default σ, rebuilt every batch.
            attitude: self.robot.has_attitude().then_some(&b.attitude[..]),
            tilt: self.robot.has_tilt().then_some(&b.tilt[..]),
            x0: &self.x0,
            warm_start: true,
            method: self.estimator,
            options: self.options,
        };
        let out = self.robot.estimate(&input).unwrap_or_default();
        let n = self.robot.dof();
        if out.poses.len() == s * n
            && let Some(k) = (0..s).rev().find(|&k| out.converged(k))
        {
            self.x0.clear();
            self.x0.extend_from_slice(&out.poses[k * n..(k + 1) * n]);
        }
        out
    }
}

/// Flags ([`OUTLIER_THRESHOLD`]) of one cable's measurements over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct CableFlags {
    /// Cable number, from 1.
    pub cable: usize,
    pub length: u64,
    pub theta: u64,
    pub phi: u64,
}

/// Distinct failure reasons kept per estimator (the rest are counted under "other").
const MAX_REASONS: usize = 16;

/// One estimator's output channels and counts.
#[derive(Debug, Clone)]
pub struct EstimatorState {
    pub estimator: Estimator,
    pose_id: u16,
    fox_id: u16,
    /// `/cdpm/<estimator>/twist` (TwistWithCovarianceStamped), for the tracking estimators.
    pub twist_id: Option<u16>,
    pub acc: ErrorAccumulator,
    pub converged: u64,
    pub not_converged: u64,
    pub failed: u64,
    pub iterations: u64,
    /// Estimates whose cost passes / fails the χ² test ([`FIT_PROBABILITY`]).
    pub fitting: u64,
    pub not_fitting: u64,
    /// Per cable, the samples whose worst measurement was flagged.
    pub flags: Vec<CableFlags>,
    /// Measurements flagged by the robust loss's final weights, and samples with any.
    pub loss_flagged: u64,
    pub samples_loss_flagged: u64,
    /// Why samples failed: the solver's message, and how many samples.
    pub failures: BTreeMap<String, u64>,
}

impl EstimatorState {
    /// An estimator writing on the output channels `pose_id` (PoseWithCovarianceStamped) and
    /// `fox_id` (PoseInFrame).
    pub fn new(estimator: Estimator, pose_id: u16, fox_id: u16, align_samples: usize) -> Self {
        EstimatorState {
            estimator,
            pose_id,
            fox_id,
            twist_id: None,
            acc: ErrorAccumulator::new(align_samples),
            converged: 0,
            not_converged: 0,
            failed: 0,
            iterations: 0,
            fitting: 0,
            not_fitting: 0,
            flags: Vec::new(),
            loss_flagged: 0,
            samples_loss_flagged: 0,
            failures: BTreeMap::new(),
        }
    }

    fn fail(&mut self, samples: u64, reason: String) {
        self.failed += samples;
        let key = if self.failures.len() < MAX_REASONS || self.failures.contains_key(&reason) {
            reason
        } else {
            "other reasons".to_string()
        };
        *self.failures.entry(key).or_insert(0) += samples;
    }

    fn flag(&mut self, cable: usize, m: Measurement, cables: usize) {
        if self.flags.is_empty() {
            self.flags = (1..=cables)
                .map(|cable| CableFlags {
                    cable,
                    ..CableFlags::default()
                })
                .collect();
        }
        let f = &mut self.flags[cable];
        match m {
            Measurement::Length => f.length += 1,
            Measurement::Theta => f.theta += 1,
            Measurement::Phi => f.phi += 1,
        }
    }
}

/// The estimated positions of one sample (NaN when not converged), per estimator, kept until
/// the ground truth around its time has been read.
type Positions = (u64, [[f64; 3]; ESTIMATORS]);

/// The most estimators a run has (each at most once).
const ESTIMATORS: usize = Estimator::ALL.len();

/// Estimates waiting for their ground truth beyond which the oldest is evaluated with the
/// truth read so far (a truth topic that stopped, or lags far behind).
const MAX_PENDING: usize = 1 << 16;

/// Ground truth kept before the newest evaluated estimate, for estimates that come out of
/// order \[ns\].
const TRUTH_KEPT_NS: u64 = 10_000_000_000;

/// What the encoders of one estimate need from the [`OutputStage`].
struct Encoding<'s> {
    model: PoseModel,
    n: usize,
    m: usize,
    frame: &'s str,
    /// The reused `foxglove.PoseInFrame` (its frame id set once).
    pose_msg: &'s mut foxglove::PoseInFrame,
}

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

/// The robot's scene ([`crate::scene`]) and each estimator's `foxglove.FrameTransform`,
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
    ) -> Result<(), CliError> {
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
    ) -> Result<(), CliError> {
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
    ) -> Result<(), CliError> {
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

/// An estimate as written: position, quaternion (x, y, z, w), ROS covariance.
#[derive(Debug, Clone, Copy)]
struct EncodedPose {
    position: [f64; 3],
    quaternion: [f64; 4],
    covariance: [f64; 36],
}

/// The CSV entries of sample `k`, in `states` order: the pose written, else why there is none.
fn csv_entries<'p>(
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
fn encode_estimate<'o>(
    enc: &mut Encoding<'_>,
    st: &mut EstimatorState,
    solved: &'o Solved,
    k: usize,
    times: (u64, u64),
    buf: &mut Vec<u8>,
    w: &mut dyn MessageSink,
) -> Result<(fast_encode::DiagFields<'o>, Option<EncodedPose>), CliError> {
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

/// Encoding into a `Vec` cannot run out of room, the only failure of protobuf encoding; kept
/// as an error all the same.
fn encode_error(e: impl std::error::Error + Send + Sync + 'static) -> CliError {
    CliError::Output(WriteError::Encode(Box::new(e)))
}

fn stopped(_: WriterStopped) -> CliError {
    CliError::Stopped(Stage::Writer)
}

/// Hands a segment on; `false` when the stages after the reader have stopped (a write
/// error), and the reader should stop too.
pub type Submit<'s, 'a> = dyn FnMut(Segment<'a>) -> bool + 's;

/// Runs `read`, which reads the input and hands each segment to the `Submit` it is given,
/// and the solve and output stages on the segments; returns what `read` returned and the
/// stages' outcome (the first error of the output stage).
///
/// `parallel`: the reader on its own thread, each solve stage on its own, the output stage
/// on the caller's; otherwise every stage in turn on the caller's thread. The output is the
/// same either way.
pub fn run<'a, R: Send>(
    parallel: bool,
    solvers: Vec<SolveStage<'_>>,
    output: &mut OutputStage,
    w: &mut Chunker<'a>,
    read: impl FnOnce(&mut Submit<'_, 'a>) -> R + Send,
) -> (R, Result<(), CliError>) {
    if parallel {
        run_parallel(solvers, output, w, read)
    } else {
        run_sequential(solvers, output, w, read)
    }
}

fn run_sequential<'a, R>(
    mut solvers: Vec<SolveStage<'_>>,
    output: &mut OutputStage,
    w: &mut Chunker<'a>,
    read: impl FnOnce(&mut Submit<'_, 'a>) -> R,
) -> (R, Result<(), CliError>) {
    let mut result = Ok(());
    let r = read(&mut |seg: Segment<'a>| {
        let outs: Vec<Solved> = solvers.iter_mut().map(|s| s.solve(&seg.batch)).collect();
        match output.write(seg, &outs, w) {
            Ok(()) => true,
            Err(e) => {
                result = Err(e);
                false
            }
        }
    });
    (r, result)
}

fn run_parallel<'a, R: Send>(
    solvers: Vec<SolveStage<'_>>,
    output: &mut OutputStage,
    w: &mut Chunker<'a>,
    read: impl FnOnce(&mut Submit<'_, 'a>) -> R + Send,
) -> (R, Result<(), CliError>) {
    std::thread::scope(|scope| {
        let (seg_tx, seg_rx) = sync_channel::<Segment<'a>>(DEPTH);
        let mut batch_txs = Vec::new();
        let mut out_rxs = Vec::new();
        for mut s in solvers {
            let (batch_tx, batch_rx) = sync_channel::<Arc<Batch>>(DEPTH);
            let (out_tx, out_rx) = sync_channel::<Solved>(DEPTH);
            // Ends when the reader is done (its sender dropped) or the output stage has
            // stopped (its receiver dropped).
            scope.spawn(move || {
                for b in batch_rx {
                    if out_tx.send(s.solve(&b)).is_err() {
                        break;
                    }
                }
            });
            batch_txs.push(batch_tx);
            out_rxs.push(out_rx);
        }
        let reader = scope.spawn(move || {
            let mut submit = |seg: Segment<'a>| {
                batch_txs
                    .iter()
                    .all(|tx| tx.send(seg.batch.clone()).is_ok())
                    && seg_tx.send(seg).is_ok()
            };
            read(&mut submit)
            // The senders drop here: the solve stages and the loop below end.
        });
        let mut result = Ok(());
        'segments: for seg in seg_rx.iter() {
            let mut outs = Vec::with_capacity(out_rxs.len());
            for rx in &out_rxs {
                match rx.recv() {
                    Ok(o) => outs.push(o),
                    // A solve stage ends early only by panicking, which the scope re-raises.
                    Err(_) => {
                        result = Err(CliError::Stopped(Stage::Solver));
                        break 'segments;
                    }
                }
            }
            if let Err(e) = output.write(seg, &outs, w) {
                result = Err(e);
                break;
            }
        }
        // On an error, the reader and solvers see their channels close and stop.
        drop(seg_rx);
        drop(out_rxs);
        let r = match reader.join() {
            Ok(r) => r,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        (r, result)
    })
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use super::*;
    use crate::commands::fuse::{FuseArgs, FuseReport, fuse};
    use crate::commands::simulate::{SimulateArgs, Trajectory, simulate};

    fn simulated(dir: &Path, spec: &str, samples: u64, split: bool) -> PathBuf {
        let robot = robot::load(Path::new(spec)).unwrap();
        let path = dir.join(format!("sim-{samples}-{split}.mcap"));
        let args = SimulateArgs {
            trajectory: Trajectory::Steps,
            seed: 11,
            rate: 200.0,
            samples,
            period: 10.0,
            split_topics: split,
            ..SimulateArgs::new(spec, path.clone())
        };
        simulate(&args, &robot).unwrap();
        path
    }

    /// The report without what differs between two runs of the same input (time, paths).
    fn comparable(r: &FuseReport) -> String {
        let mut v = serde_json::to_value(r).unwrap();
        v["seconds"] = 0.into();
        v["output"] = "".into();
        v.to_string()
    }

    /// Fuses `input` sequentially and in parallel; asserts both wrote the same bytes and the
    /// same report, and returns the report.
    fn same_both_ways(spec: &str, input: &Path, change: impl Fn(&mut FuseArgs)) -> FuseReport {
        let robot = robot::load(Path::new(spec)).unwrap();
        let dir = input.parent().unwrap();
        let mut runs = Vec::new();
        for sequential in [true, false] {
            let out = dir.join(format!("out-{sequential}.mcap"));
            let mut a = FuseArgs::new(input.to_path_buf(), spec.into(), out.clone());
            // Small batches: many segments in flight, each estimator's warm start crossing
            // many batch boundaries.
            a.batch = 37;
            a.sequential = sequential;
            change(&mut a);
            let r = fuse(&a, &robot).unwrap();
            runs.push((std::fs::read(&out).unwrap(), r));
        }
        let (par, seq) = (runs.pop().unwrap(), runs.pop().unwrap());
        assert!(seq.1.input_counts.samples > 0);
        assert!(par.0 == seq.0, "the parallel run wrote different bytes");
        assert_eq!(comparable(&par.1), comparable(&seq.1));
        par.1
    }

    #[test]
    fn parallel_writes_what_sequential_writes() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:cogiro";
        let sim = simulated(dir.path(), spec, 250, false);
        let r = same_both_ways(spec, &sim, |_| {});
        assert_eq!(r.ground_truth_matched, r.input_counts.samples);
        assert!(r.estimators.iter().all(|e| e.converged > 200));
        // Without copying, and with only two estimators.
        same_both_ways(spec, &sim, |a| {
            a.no_copy = true;
            a.estimators = vec![Method::Fusion.into(), Method::Lengths.into()];
        });
    }

    #[test]
    fn parallel_writes_what_sequential_writes_with_filter_and_smoother() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:cogiro";
        let sim = simulated(dir.path(), spec, 250, false);
        let r = same_both_ways(spec, &sim, |a| {
            a.estimators = vec![
                Estimator::Smoother,
                Method::Fusion.into(),
                Estimator::Filter,
            ];
        });
        let names: Vec<&str> = r.estimators.iter().map(|e| e.estimator.name()).collect();
        assert_eq!(names, ["fusion", "filter", "smoother"]);
        // Every sample estimated, none failed: the batches of 37 samples are handed out in
        // step with the samples.
        for e in &r.estimators[1..] {
            assert_eq!((e.converged, e.failed), (250, 0), "{}", e.estimator.name());
        }
    }

    #[test]
    fn gauss_newton_reaches_the_same_poses_in_more_iterations() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:cogiro";
        let sim = simulated(dir.path(), spec, 300, false);
        let newton = same_both_ways(spec, &sim, |a| a.estimators = vec![Method::Angles.into()]);
        let plain = same_both_ways(spec, &sim, |a| {
            a.estimators = vec![Method::Angles.into()];
            a.gauss_newton = true;
        });
        let (n, g) = (&newton.estimators[0], &plain.estimators[0]);
        assert_eq!((n.converged, g.converged), (300, 300));
        assert!(
            n.mean_iterations * 1.5 < g.mean_iterations,
            "{} vs {}",
            n.mean_iterations,
            g.mean_iterations
        );
        // The same estimates: the error tables agree to a micrometre (1e-4 cm).
        let (en, eg) = (n.errors.as_ref().unwrap(), g.errors.as_ref().unwrap());
        assert_eq!(en.raw.samples, eg.raw.samples);
        for (a, b) in [
            (en.raw.rms_cm, eg.raw.rms_cm),
            (en.raw.max_cm, eg.raw.max_cm),
            (en.aligned.rms_cm, eg.aligned.rms_cm),
        ] {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }

    #[test]
    fn parallel_matches_sequential_on_split_and_damaged_logs() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:paper_planar";
        let sim = simulated(dir.path(), spec, 700, true);
        let topics = vec![
            "/joint_states/lengths".into(),
            "/joint_states/angles".into(),
        ];
        let r = same_both_ways(spec, &sim, |a| a.topic = topics.clone());
        assert!(r.input_counts.paired_messages > 600);
        // Cut: what was read is processed the same way, and the damage reported.
        let bytes = std::fs::read(&sim).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let r = same_both_ways(spec, &cut, |a| a.topic = topics.clone());
        assert!(r.read_error.is_some());
        assert!(r.input_counts.samples > 100 && r.input_counts.samples < 700);
    }
}
