//! `cdpm fuse`: pose estimates over a log, written next to the input's messages.

use std::path::{Path, PathBuf};
use std::time::Instant;

use cdpm_analysis::DynRobot;
use cdpm_core::{DEFAULT_CAUCHY, DEFAULT_HUBER, Loss, Method, SolverOptions};

use crate::calibrate_input::LossArg;
use clap::{Args, ValueEnum};

use crate::batch::Batch;
use crate::copy_through::CopyThrough;
use crate::csv_out::{self, CsvOut};
use crate::error::{LogError, Stage, UsageError, print_stdout};
use crate::estimator::{Estimator, estimator_parser};
use crate::log_input::{LogArgs, LogInput, LogQuery, OpenedLog, open_log};
use crate::mcap_io::{
    ChunkCompression, ChunkOptions, CopyIds, Finished, McapFile, McapFileWriter, WriterStopped,
    summary_max_ids, with_chunk_writer,
};
use crate::output_channels::{OutputPlan, output_stage};
use crate::pipeline::{
    self, EstimatorState, FIT_PROBABILITY, OUTLIER_THRESHOLD, OutputStage, Segment, SolveStage,
};
use crate::robot::{StartArgs, initial_pose};
use crate::tracking_stage::{self, Tracked, TrackingArgs};
use crate::{outputs, robot, verdict};

use super::fuse_read::{ReadOutcome, progress_bar, read_segments};
pub use super::fuse_summary::{PaperResults, error_table, summary_text, warnings, write_report};

/// Help text after the options.
pub const AFTER_HELP: &str = "\
Input: sensor_msgs/msg/JointState (cdr) on the robot file's [log] joint_states topics (or \
--topic), joints named by the robot file or the --*-joint patterns; or the JSON input channel \
(schema cdpm.CableSample, see the README). Without --topic, when none of the robot file's \
topics is in the log, the JointState and cdpm.CableSample channels are used whatever their \
topic. Lengths and angles may come in separate messages or topics: messages within the \
pairing tolerance form one sample.

Output: every input message, attachment and metadata record copied through (unless \
--no-copy), and per estimator \
/cdpm/<estimator> (geometry_msgs/msg/PoseWithCovarianceStamped, cdr), \
/cdpm/<estimator>/foxglove (foxglove.PoseInFrame, protobuf), for filter and smoother \
/cdpm/<estimator>/twist (geometry_msgs/msg/TwistWithCovarianceStamped, cdr: [ṗ; ω] in the \
world frame), and /cdpm/diagnostics (json: \
converged, iterations, cost, fits, outlier per estimator); at --scene-rate (30 Hz of log time by \
default) the robot's 3-D scene /cdpm/scene (foxglove.SceneUpdate: anchors, cables coloured by \
their normalised residual, platform, 3-sigma position ellipsoid of the fused estimate) and \
/cdpm/<estimator>/transform (foxglove.FrameTransform, world frame to cdpm_<estimator>). The output is written to a \
temporary file next to it and renamed when complete. The input's chunks are copied as they are stored (still \
compressed) when its channels can keep their IDs, which is the usual case; otherwise, and for \
a damaged chunk, message by message. The poses get chunks of their own.

Speed and size: the reader, each estimator, the chunk compressors and the file writer run on \
their own threads; --sequential runs them in turn on one thread and writes the same bytes. \
After the solver, compression is most of the work: the defaults are zstd level 1 for the \
chunks of Foxglove messages and diagnostics and -3 for pose chunks; higher levels give smaller files for more work, lower levels \
and --compression none the opposite, lz4 is larger for about as much work (measured: \
docs/performance.md in the repository).

Filter and smoother (--estimators …,filter,smoother; docs/tracking.md in the repository): \
the tracking filter over pose and twist, causal, and the smoother, which uses the whole \
log for each estimate; both use the fusion's measurements, --process-noise sets their \
acceleration σ. They run on every sample of the log at once, read in a first pass: the \
log is read twice, and their estimates are held in memory (about 1.5 kB per sample for \
the filter and 3 kB for the smoother on a spatial rigid body; over --tracking-memory the \
run stops before any output). `cdpm live` has neither.

Ground truth: with a geometry_msgs/msg/PoseStamped topic (default /ground_truth), the rms and \
max position error per estimator are printed, raw (Table I of the paper) and after removing the \
initial offset (Table II: the mean error of the first --align-samples matched samples).

Checks: each estimate's cost is tested against what the robot's σ explain (χ² with the \
measurements' degrees of freedom at p = 0.999: `fits` in /cdpm/diagnostics); a measurement \
whose normalised residual w (z − h(x)) exceeds 5 is flagged there (`outlier`: cable, sensor, \
every residual of the sample) and counted per cable and sensor in the report. A run whose log \
names joints the robot does not have, leaves most of its joints unused, lacks cables of the \
robot, or whose estimates mostly do not fit, is reported as a probable robot/log mismatch \
(stderr and the report's `mismatch`); --strict makes that an error.

Exit codes:
  0  success
  1  the input is unreadable or holds no usable measurement, no estimator solved any sample \
(the message says why), --strict found a robot/log mismatch, or the output could not be \
written: nothing is written. A truncated or corrupt input whose readable part holds samples is \
the exception: that part is processed and written, and where reading stopped is on stderr.
  2  usage error (bad arguments, invalid robot file, an output that is the input, the robot \
file or the report, a directory, or in a folder that is missing or not writable), found \
before any work";

/// Output chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OutputCompression {
    Zstd,
    Lz4,
    None,
}

/// Arguments of `cdpm fuse`.
#[derive(Debug, Clone, Args)]
pub struct FuseArgs {
    /// The log: a ROS 2 bag's .mcap, a Foxglove recording, `cdpm simulate`'s output, or a
    /// CSV log (.csv, .tsv: a header row, one sample per row, columns as the robot file's
    /// [log.csv] section says).
    #[arg(value_name = "INPUT.mcap|INPUT.csv")]
    pub input: PathBuf,
    #[arg(long, value_name = "ROBOT.toml", help = robot::ROBOT_HELP)]
    pub robot: PathBuf,
    /// The output: an MCAP file (the input's messages and the estimates), or, for a name
    /// ending in .csv or .tsv, a CSV file of the estimates (one row per sample).
    #[arg(short, long, value_name = "OUT.mcap|OUT.csv")]
    pub output: PathBuf,
    /// Estimators to run, comma-separated: per sample `lengths`, `angles`, `fusion`; across
    /// samples `filter` (causal) and `smoother` (the whole log).
    #[arg(
        long,
        value_parser = estimator_parser(),
        value_delimiter = ',',
        default_value = "lengths,angles,fusion"
    )]
    pub estimators: Vec<Estimator>,
    #[command(flatten)]
    pub tracking: TrackingArgs,
    /// Memory the filter and smoother may hold for the log's estimates, MiB.
    #[arg(long, value_name = "MIB", default_value_t = 4096)]
    pub tracking_memory: u64,
    #[command(flatten)]
    pub log: LogArgs,
    /// Ground-truth topic (geometry_msgs/msg/PoseStamped); default: the robot file's.
    #[arg(long, value_name = "TOPIC")]
    pub ground_truth: Option<String>,
    #[command(flatten)]
    pub start: StartArgs,
    /// Write the error report (and counts) as JSON.
    #[arg(long, value_name = "REPORT.json")]
    pub report: Option<PathBuf>,
    /// Matched samples averaged for the initial offset of the aligned errors (Table II).
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub align_samples: usize,
    /// Do not copy the input's messages into the output.
    #[arg(long)]
    pub no_copy: bool,
    /// Output chunk compression.
    #[arg(long, value_enum, default_value_t = OutputCompression::Zstd)]
    pub compression: OutputCompression,
    /// zstd level of the chunks of Foxglove messages and diagnostics and of input
    /// messages copied one by one: higher is smaller and slower, negative levels are zstd's
    /// fast modes (see the README for sizes and times).
    #[arg(
        long,
        value_name = "LEVEL",
        default_value_t = 1,
        allow_negative_numbers = true
    )]
    pub compression_level: i32,
    /// zstd level of the chunks of `/cdpm/<estimator>` poses. They are mostly the covariance's
    /// 36 doubles, which compress little at any level, so they get chunks of their own at a
    /// fast level.
    #[arg(long, value_name = "LEVEL", default_value_t = -3, allow_negative_numbers = true)]
    pub pose_compression_level: i32,
    /// Uncompressed size of the output's chunks in bytes (size and time depend little on it
    /// between 256 KiB and 4 MiB).
    #[arg(long, value_name = "BYTES", default_value_t = 1 << 20)]
    pub chunk_size: usize,
    /// Samples per solver batch.
    #[arg(long, default_value_t = 4096, hide = true)]
    pub batch: usize,
    /// Run every stage on one thread. The output is the same, byte for byte; by default the
    /// reader, each estimator and the writer run on their own threads.
    #[arg(long)]
    pub sequential: bool,
    /// Plain Gauss–Newton, as in the paper: no Newton steps where Gauss–Newton converges
    /// slowly. The same optimum in more iterations (angles only on CoGiRo: about 11 per
    /// sample instead of 4); for comparison.
    #[arg(long)]
    pub gauss_newton: bool,
    /// Loss on each normalised residual: squared (least squares, eq. 19), or huber / cauchy,
    /// robust against a slipped cable or a jumped encoder (iteratively reweighted
    /// Gauss–Newton; docs/conventions.md §Robust loss). The summary and report count the
    /// measurements whose final weight flags them.
    #[arg(long, value_enum, default_value_t = LossArg::Squared)]
    pub loss: LossArg,
    /// Threshold of the Huber / Cauchy loss in units of σ (default 1.345 for huber, 2.385
    /// for cauchy).
    #[arg(long, value_name = "K")]
    pub loss_scale: Option<f64>,
    /// Exit 1 (and write nothing) when the robot file probably does not match the log:
    /// most of the log's joint names unused, cables without measurements, or residuals
    /// beyond what the robot's σ explain in most samples. Without it, that is a warning.
    #[arg(long)]
    pub strict: bool,
    /// Display rate of the robot's 3-D scene (`/cdpm/scene`, foxglove.SceneUpdate) and of
    /// each estimator's transform (`/cdpm/<estimator>/transform`, foxglove.FrameTransform),
    /// in Hz of log time; 0 writes neither.
    #[arg(long, value_name = "HZ", default_value_t = 30.0)]
    pub scene_rate: f64,
    /// Print nothing on stdout but the final summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

impl FuseArgs {
    /// The arguments `cdpm fuse INPUT --robot ROBOT -o OUTPUT` gets with every other flag at
    /// its command-line default, read from the clap definition itself (for `demo`,
    /// `reproduce` and tests, which fuse their own logs and override what they need).
    pub fn new(input: PathBuf, robot: PathBuf, output: PathBuf) -> Self {
        crate::io_args_with_defaults("fuse", input, robot, output)
    }

    /// Where the measurements and the ground truth are in the log.
    pub fn log_query(&self) -> LogQuery {
        self.log.query(self.ground_truth.clone())
    }
}

pub use crate::report::{CopyCounts, EstimatorReport, FailureCount, FuseReport, InputCounts};

/// What the arguments ask of the stages, checked.
struct Plan {
    estimators: Vec<Estimator>,
    process_noise: cdpm_core::ProcessNoise<f64>,
    x_init: Vec<f64>,
    chunk_options: ChunkOptions,
    pose_compression: ChunkCompression,
    /// The time between two scenes \[ns\]; `None`: no scene.
    scene_period_ns: Option<u64>,
}

impl Plan {
    fn new(args: &FuseArgs, robot: &DynRobot) -> Result<Self, LogError> {
        let estimators = estimator_order(&args.estimators)?;
        let process_noise = tracking_stage::process_noise(args.tracking.process_noise.as_deref())?;
        let x_init = initial_pose(robot, args.start.initial.as_deref())?;
        let levels = zstd::compression_level_range();
        for (flag, level) in [
            ("--compression-level", args.compression_level),
            ("--pose-compression-level", args.pose_compression_level),
        ] {
            if !levels.contains(&level) {
                return Err(UsageError::value(
                    flag,
                    level,
                    format!("zstd levels go from {} to {}", levels.start(), levels.end()),
                ));
            }
        }
        let scene_period_ns = scene_period(args.scene_rate)?;
        let compression = |level| match args.compression {
            OutputCompression::Zstd => ChunkCompression::Zstd(level),
            OutputCompression::Lz4 => ChunkCompression::Lz4,
            OutputCompression::None => ChunkCompression::None,
        };
        Ok(Plan {
            estimators,
            process_noise,
            x_init,
            pose_compression: compression(args.pose_compression_level),
            scene_period_ns,
            chunk_options: ChunkOptions {
                compression: compression(args.compression_level),
                chunk_size: args.chunk_size.clamp(1 << 10, 1 << 28),
                ..ChunkOptions::default()
            },
        })
    }
}

/// The estimators in the paper's order, then filter and smoother, each once
/// (`--estimators`).
pub fn estimator_order(list: &[Estimator]) -> Result<Vec<Estimator>, LogError> {
    let mut estimators = list.to_vec();
    estimators.sort_by_key(|e| e.index());
    estimators.dedup();
    if estimators.is_empty() {
        return Err(UsageError::combination(
            "--estimators",
            "no estimator selected",
        ));
    }
    Ok(estimators)
}

/// The time between two scenes \[ns\] at `--scene-rate` `rate` \[Hz\]; `None` at 0.
pub fn scene_period(rate: f64) -> Result<Option<u64>, LogError> {
    if !(rate.is_finite() && (0.0..=1e6).contains(&rate)) {
        return Err(UsageError::value(
            "--scene-rate",
            rate,
            "a rate from 0 (no scene) to 1e6 Hz",
        ));
    }
    Ok((rate > 0.0).then(|| ((1e9 / rate).round() as u64).max(1)))
}

/// The loss of `--loss` and `--loss-scale` (a usage error for a threshold that is not
/// finite and > 0).
pub(crate) fn loss_of(loss: LossArg, scale: Option<f64>) -> Result<Loss<f64>, LogError> {
    let l = match loss {
        LossArg::Squared => Loss::Squared,
        LossArg::Huber => Loss::Huber(scale.unwrap_or(DEFAULT_HUBER)),
        LossArg::Cauchy => Loss::Cauchy(scale.unwrap_or(DEFAULT_CAUCHY)),
    };
    if !l.is_valid() || scale.is_some_and(|k| !(k.is_finite() && k > 0.0)) {
        return Err(UsageError::value(
            "--loss-scale",
            scale.unwrap_or(f64::NAN),
            "a threshold in units of σ, finite and > 0",
        ));
    }
    Ok(l)
}

/// One estimator's warm-started solver over a run (`--gauss-newton`: no Newton steps;
/// `loss` from `--loss`).
pub fn solve_stage<'r>(
    robot: &'r DynRobot,
    estimator: Method,
    gauss_newton: bool,
    loss: Loss<f64>,
    x0: &[f64],
) -> SolveStage<'r> {
    let options = SolverOptions {
        newton: !gauss_newton,
        loss,
        ..SolverOptions::default()
    };
    SolveStage::new(robot, estimator, options, x0.to_vec())
}

/// Checks the output and report paths against the inputs and each other, before any work;
/// returns the output path to write.
pub fn check_paths(args: &FuseArgs) -> Result<PathBuf, LogError> {
    let mut inputs: Vec<(&str, &Path)> = vec![("input", &args.input)];
    if !robot::is_builtin(&args.robot) {
        inputs.push(("--robot file", &args.robot));
    }
    let out = outputs::check_output(&args.output, &inputs)?;
    if let Some(report) = &args.report {
        inputs.push(("output", &args.output));
        outputs::check_output(report, &inputs)?;
    }
    Ok(out)
}

/// What the stages left: the complete output (not yet moved onto its path), what reading
/// left, and the output stage's counts.
struct Ran {
    finished: Finished,
    read: ReadOutcome,
    output: OutputStage,
}

/// Reads, solves and writes; see the module documentation of [`crate::pipeline`].
fn run_stages(
    args: &FuseArgs,
    robot: &DynRobot,
    plan: &Plan,
    log: (McapFile, LogInput, u64),
    tracked: Vec<Option<Tracked>>,
    target: &Path,
) -> Result<Ran, LogError> {
    let (file, input, tol) = log;
    let batch = args.batch.clamp(1, 1 << 20);
    let loss = loss_of(args.loss, args.loss_scale)?;
    let solvers = plan
        .estimators
        .iter()
        .zip(tracked)
        .map(|(&est, tracked)| match (est.method(), tracked) {
            (_, Some(t)) => SolveStage::tracked(robot, t),
            (Some(m), None) => solve_stage(robot, m, args.gauss_newton, loss, &plan.x_init),
            // `tracked` holds an entry for every tracking estimator.
            (None, None) => SolveStage::tracked(robot, Tracked::empty()),
        })
        .collect();
    let parallel = !args.sequential;
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get().min(8));
    let opts = &plan.chunk_options;
    // A CSV output is written beside the MCAP one, which is then left unwritten.
    let csv = match csv_out::is_csv(target) {
        true => Some(CsvOut::create(target, &plan.estimators)?),
        false => None,
    };
    let out_file = McapFileWriter::create(target, opts)?;
    let progress = progress_bar(file.bytes().len() as u64);
    let file = &file;
    let (written, staged) = with_chunk_writer(out_file, opts, parallel, threads, |w| {
        if !args.no_copy
            && let Some((schema, channel)) = summary_max_ids(file.bytes())
            && schema.max(channel) < 60_000
        {
            // Ours after the input's: the input's channels keep their IDs, and its chunks can
            // be copied whole.
            w.first_ids(schema + 1, channel + 1);
        }
        let poses = w.add_group(plan.pose_compression);
        let channels = OutputPlan {
            estimators: &plan.estimators,
            align_samples: args.align_samples,
            tolerance_ns: tol,
            scene_period_ns: plan.scene_period_ns,
        };
        // The poses are mostly covariance, which compresses little: chunks of their own.
        let mut output = output_stage(w, robot, &channels, |w, id| w.set_group(id, poses))?;
        let copy = (!args.no_copy).then(|| CopyThrough::new(CopyIds::new(w.ids())));
        output.csv = csv;
        let (read, looped) = pipeline::run(parallel, solvers, &mut output, w, |submit| {
            read_segments(file, input, batch, copy, &progress, submit)
        });
        Ok::<_, WriterStopped>((output, read, looped))
    });
    progress.finish_and_clear();
    // A write error stops the stages: the writer's error is the one to report.
    let finished = written?;
    let (output, read, looped) = staged.map_err(|_| LogError::Stopped(Stage::Writer))?;
    looped?;
    Ok(Ran {
        finished,
        read,
        output,
    })
}

/// One estimator's report from its final state.
fn estimator_report(s: EstimatorState, has_truth: bool) -> EstimatorReport {
    let solved = s.converged + s.not_converged;
    let mut failures: Vec<FailureCount> = s
        .failures
        .into_iter()
        .map(|(reason, samples)| FailureCount { reason, samples })
        .collect();
    failures.sort_by(|a, b| b.samples.cmp(&a.samples).then(a.reason.cmp(&b.reason)));
    EstimatorReport {
        estimator: s.estimator,
        converged: s.converged,
        not_converged: s.not_converged,
        failed: s.failed,
        mean_iterations: if solved == 0 {
            0.0
        } else {
            s.iterations as f64 / solved as f64
        },
        fitting: s.fitting,
        not_fitting: s.not_fitting,
        flags: s.flags,
        loss_flagged: s.loss_flagged,
        samples_loss_flagged: s.samples_loss_flagged,
        failures,
        errors: has_truth.then(|| s.acc.finish()),
    }
}

/// Runs the estimators over a log; returns the report (also when the input is damaged: then
/// `read_error` is set, and the output holds what was read). A run that found no sample, or
/// in which no estimator solved any (or, with `--strict`, whose robot file probably does not
/// match the log), is an error and writes nothing.
pub fn fuse(args: &FuseArgs, robot: &DynRobot) -> Result<FuseReport, LogError> {
    let started = Instant::now();
    let target = check_paths(args)?;
    loss_of(args.loss, args.loss_scale)?;
    let plan = Plan::new(args, robot)?;
    let patterns = args.log.joints.patterns()?;
    let OpenedLog {
        file,
        input,
        gt_topic,
        tolerance_ns,
        notes,
    } = open_log(&args.input, robot.description(), &args.log_query())?;
    let topics = input.topics().to_vec();
    let tracked = tracking_estimates(args, robot, &plan)?;
    let ran = run_stages(
        args,
        robot,
        &plan,
        (file, input, tolerance_ns),
        tracked,
        &target,
    )?;
    let ReadOutcome {
        input,
        error: read_error,
        copied,
    } = ran.read;
    let counts = input.counts;
    if counts.samples == 0 {
        // Nothing to show: a damaged file's own error, else what the log holds.
        return Err(match read_error {
            Some(e) => LogError::Input {
                path: args.input.clone(),
                source: Box::new(e),
            },
            None => verdict::no_measurements(&args.input, &counts, &patterns, &topics),
        });
    }
    let OutputStage {
        states,
        truth,
        matched,
        csv,
        ..
    } = ran.output;
    let has_truth = truth.seen() > 0;
    let estimators: Vec<EstimatorReport> = states
        .into_iter()
        .map(|s| estimator_report(s, has_truth))
        .collect();
    if let Some(e) = verdict::nothing_solved(&args.input, &counts, &estimators, robot, &patterns) {
        return Err(e);
    }
    let mismatch = verdict::mismatch(&counts, &estimators, robot, &patterns);
    if args.strict && !mismatch.is_empty() {
        return Err(LogError::RobotMismatch {
            input: args.input.clone(),
            reason: mismatch.join("; "),
        });
    }
    let out = match csv {
        Some(csv) => csv.finish()?,
        None => ran.finished.persist()?,
    };
    Ok(FuseReport {
        input: args.input.display().to_string(),
        output: out.display().to_string(),
        robot: robot
            .description()
            .name
            .clone()
            .unwrap_or_else(|| args.robot.display().to_string()),
        input_counts: counts,
        ground_truth_topic: gt_topic,
        ground_truth_matched: matched,
        copied,
        align_samples: args.align_samples.max(1),
        fit_probability: FIT_PROBABILITY,
        outlier_threshold: OUTLIER_THRESHOLD,
        loss: args
            .loss
            .to_possible_value()
            .map_or("squared".into(), |v| v.get_name().to_string()),
        loss_scale: loss_of(args.loss, args.loss_scale)?.threshold(),
        estimators,
        mismatch,
        seconds: started.elapsed().as_secs_f64(),
        read_error: read_error.map(|e| e.to_string()),
        input_warnings: notes,
    })
}

/// The filter's and smoother's estimates of the whole log, per estimator of the plan (none
/// for the solvers), from a first pass over the log; nothing to do (no pass) without them.
fn tracking_estimates(
    args: &FuseArgs,
    robot: &DynRobot,
    plan: &Plan,
) -> Result<Vec<Option<Tracked>>, LogError> {
    if !plan.estimators.iter().any(|e| e.is_tracking()) {
        return Ok(plan.estimators.iter().map(|_| None).collect());
    }
    let opened = open_log(&args.input, robot.description(), &args.log_query())?;
    let mut all = Batch::default();
    let hidden = indicatif::ProgressBar::hidden();
    // The same reader as the main pass: the same samples in the same order. Where a damaged
    // input stops is reported by the main pass.
    read_segments(
        &opened.file,
        opened.input,
        args.batch.clamp(1, 1 << 20),
        None,
        &hidden,
        &mut |seg: Segment<'_>| {
            all.append(&seg.batch);
            true
        },
    );
    let max_bytes = args.tracking_memory.saturating_mul(1 << 20);
    plan.estimators
        .iter()
        .map(|e| match e {
            Estimator::Filter | Estimator::Smoother => tracking_stage::track(
                robot,
                &all,
                &plan.x_init,
                plan.process_noise,
                *e == Estimator::Smoother,
                max_bytes,
            )
            .map(Some),
            Estimator::Solve(_) => Ok(None),
        })
        .collect()
}

/// Runs `cdpm fuse`.
pub fn run(args: &FuseArgs) -> Result<(), LogError> {
    // The paths first: a bad one is reported before the robot file is even read.
    check_paths(args)?;
    let robot = robot::load(&args.robot)?;
    let report = fuse(args, &robot)?;
    if let Some(p) = &args.report {
        write_report(p, &report)?;
    }
    eprint!("{}", warnings(&report));
    let text = summary_text(&report, false);
    if args.quiet {
        print_stdout(text.lines().next().unwrap_or_default())?;
        print_stdout("\n")?;
    } else {
        print_stdout(&text)?;
    }
    finish_status(&report)
}

/// The exit status of a finished fuse: a damaged input is an error, though what was read
/// was processed and written.
pub fn finish_status(report: &FuseReport) -> Result<(), LogError> {
    if let Some(e) = &report.read_error {
        return Err(LogError::PartlyRead {
            input: PathBuf::from(&report.input),
            reason: e.clone(),
            messages: report.input_counts.messages,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::{ErrorModel, SimulateArgs, simulate};

    fn sim_args(robot: &str, out: PathBuf, errors: ErrorModel, split: bool) -> SimulateArgs {
        SimulateArgs {
            seed: 3,
            samples: 300,
            period: 10.0,
            split_topics: split,
            errors,
            ..SimulateArgs::new(robot, out)
        }
    }

    #[test]
    fn new_takes_the_command_line_defaults() {
        let a = FuseArgs::new("in.mcap".into(), "builtin:cogiro".into(), "out.mcap".into());
        assert_eq!(a.input, PathBuf::from("in.mcap"));
        assert_eq!(a.robot, PathBuf::from("builtin:cogiro"));
        assert_eq!(a.output, PathBuf::from("out.mcap"));
        assert_eq!(a.estimators, Estimator::SOLVERS.to_vec());
        assert!(a.tracking.process_noise.is_none());
        assert_eq!(a.tracking_memory, 4096);
        assert!(a.log.topic.is_empty() && a.ground_truth.is_none() && a.start.initial.is_none());
        assert!(a.log.pairing_tolerance_ms.is_none() && a.report.is_none());
        assert_eq!(a.log.joints.length_joint, "cable<i>_length");
        assert_eq!(a.log.joints.theta_joint, "cable<i>_theta");
        assert_eq!(a.log.joints.phi_joint, "cable<i>_phi");
        assert_eq!(a.align_samples, 1);
        assert!(!a.no_copy && !a.sequential && !a.quiet && !a.gauss_newton);
        assert_eq!(a.compression, OutputCompression::Zstd);
        assert_eq!((a.compression_level, a.pose_compression_level), (1, -3));
        assert_eq!((a.chunk_size, a.batch), (1 << 20, 4096));
    }

    fn fuse_args(robot: &str, input: PathBuf, output: PathBuf, topics: &[&str]) -> FuseArgs {
        let mut a = FuseArgs {
            batch: 64,
            quiet: true,
            ..FuseArgs::new(input, robot.into(), output)
        };
        a.log.topic = topics.iter().map(|s| s.to_string()).collect();
        a
    }

    #[test]
    fn exact_measurements_give_the_truth() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:paper_planar";
        let robot = robot::load(Path::new(spec)).unwrap();
        let sim = dir.path().join("sim.mcap");
        simulate(
            &sim_args(spec, sim.clone(), ErrorModel::none(), true),
            &robot,
        )
        .unwrap();
        let out = dir.path().join("out.mcap");
        let topics = ["/joint_states/lengths", "/joint_states/angles"];
        let r = fuse(&fuse_args(spec, sim, out.clone(), &topics), &robot).unwrap();
        assert!(r.read_error.is_none());
        assert_eq!(r.input_counts.samples, 300);
        assert_eq!(r.input_counts.paired_messages, 300);
        assert_eq!(r.ground_truth_matched, 300);
        for e in &r.estimators {
            assert_eq!(e.converged, 300, "{:?}", e.estimator);
            let err = e.errors.as_ref().unwrap();
            assert!(err.raw.max_cm < 1e-6, "{:?}: {:?}", e.estimator, err);
        }
        finish_status(&r).unwrap();
        assert!(out.exists());
    }

    /// √(trace of the position block of `(AᵀΣ⁻¹A)⁻¹`) at `pose`: the rms position error an
    /// estimator has when every measurement it uses carries white noise at the robot
    /// file's σ. Derived from the Jacobian rows and the σ alone, independently of the
    /// solver and of the pipeline.
    fn predicted_rms(robot: &DynRobot, pose: &[f64], method: Method) -> f64 {
        let d = robot.description();
        assert!(
            d.cables.iter().all(|c| c.sigma_length.is_none()
                && c.sigma_theta.is_none()
                && c.sigma_phi.is_none())
        );
        assert_eq!((d.alpha_length, d.alpha_angle), (1.0, 1.0));
        let rows = robot.jacobian(pose, method).unwrap();
        let n = robot.dof();
        let mut info = nalgebra::DMatrix::<f64>::zeros(n, n);
        for (r, (_, m)) in rows.labels.iter().enumerate() {
            let sigma = match m {
                cdpm_core::Measurement::Length => d.sigma_length,
                _ => d.sigma_angle,
            };
            let a = rows.a.row(r);
            info += a.transpose() * a / (sigma * sigma);
        }
        let p = info.try_inverse().unwrap();
        let dims = if robot.model().is_planar() { 2 } else { 3 };
        (0..dims).map(|k| p[(k, k)]).sum::<f64>().sqrt()
    }

    /// White noise at the robot file's σ on every length and angle, nothing else, the
    /// platform held at the workspace centre (the simulation's `--amplitude 0`; rigid
    /// bodies still turn slowly: `rotations` lists the corners of the rotation vectors the
    /// simulation visits). Each estimator's rms position error over the 300 samples must be
    /// within ±15 % of the error the covariance predicts: the mean of 300 squared errors
    /// has a relative standard deviation of at most √(2/300) = 8 %, the rms half that, so
    /// the band is more than 3.5 σ wide, and a solver, pairing or metric off by 15 % fails.
    fn white_noise_errors_match_the_covariance(spec: &str, rotations: &[[f64; 3]]) -> FuseReport {
        let dir = tempfile::tempdir().unwrap();
        let robot = robot::load(Path::new(spec)).unwrap();
        let d = robot.description();
        let errors = ErrorModel {
            length_noise: d.sigma_length,
            angle_noise: d.sigma_angle,
            ..ErrorModel::none()
        };
        let sim = dir.path().join("sim.mcap");
        let args = SimulateArgs {
            amplitude: Some(0.0),
            ..sim_args(spec, sim.clone(), errors, false)
        };
        simulate(&args, &robot).unwrap();
        let out = dir.path().join("out.mcap");
        let r = fuse(&fuse_args(spec, sim, out, &[]), &robot).unwrap();
        assert_eq!(r.ground_truth_matched, 300);
        let centre = robot::workspace_centre(&robot);
        for e in &r.estimators {
            // Angles alone fix a large robot's pose weakly: a few solves may stop at the
            // iteration limit; the errors are those of the converged ones.
            assert!(e.converged >= 295, "{:?}: {}", e.estimator, e.converged);
            let predicted: Vec<f64> = rotations
                .iter()
                .map(|rot| {
                    let mut pose = centre.clone();
                    if pose.len() == 6 {
                        pose[3..].copy_from_slice(rot);
                    }
                    predicted_rms(&robot, &pose, e.estimator.method().unwrap())
                })
                .collect();
            let lo = predicted.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = predicted.iter().copied().fold(0.0, f64::max);
            let rms = e.errors.as_ref().unwrap().raw.rms_cm / 100.0;
            assert!(
                (0.85 * lo..=1.15 * hi).contains(&rms),
                "{spec} {:?}: rms {rms} m, predicted {lo}..{hi} m",
                e.estimator
            );
        }
        r
    }

    #[test]
    fn planar_white_noise_errors_match_the_covariance() {
        white_noise_errors_match_the_covariance("builtin:paper_planar", &[[0.0; 3]]);
    }

    #[test]
    fn spatial_white_noise_errors_match_the_covariance() {
        let mut corners = vec![];
        for rx in [-0.03, 0.03] {
            for ry in [-0.06, 0.0] {
                for rz in [-0.1, 0.1] {
                    corners.push([rx, ry, rz]);
                }
            }
        }
        white_noise_errors_match_the_covariance("builtin:cogiro", &corners);
    }

    #[test]
    fn spatial_log_cut_in_its_only_chunk_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:cogiro";
        let robot = robot::load(Path::new(spec)).unwrap();
        let sim = dir.path().join("sim.mcap");
        simulate(
            &sim_args(spec, sim.clone(), ErrorModel::default(), false),
            &robot,
        )
        .unwrap();
        let out = dir.path().join("out.mcap");
        let whole = fuse(&fuse_args(spec, sim.clone(), out, &[]), &robot).unwrap();
        assert!(whole.read_error.is_none());
        finish_status(&whole).unwrap();
        // Cut inside its only chunk: no sample can be read, so the run fails with the
        // reader's error and writes nothing (a cut log with readable samples is processed:
        // pipeline's tests).
        let bytes = std::fs::read(&sim).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let out2 = dir.path().join("out2.mcap");
        let e = fuse(&fuse_args(spec, cut, out2.clone(), &[]), &robot).unwrap_err();
        assert!(matches!(e, LogError::Input { .. }), "{e}");
        assert!(!out2.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    }

    #[test]
    fn wrong_initial_pose_is_a_usage_error() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:paper_planar";
        let robot = robot::load(Path::new(spec)).unwrap();
        let mut a = fuse_args(spec, dir.path().join("x"), dir.path().join("y"), &[]);
        a.start.initial = Some(vec![1.0, 2.0, 3.0]);
        assert!(matches!(fuse(&a, &robot), Err(LogError::Usage(_))));
    }
}
