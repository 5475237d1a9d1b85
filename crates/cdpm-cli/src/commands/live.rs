//! `cdpm live`: pose estimates of measurements as they come, served over the Foxglove
//! WebSocket protocol (and optionally recorded to MCAP).
//!
//! Each sample is estimated as `cdpm fuse` estimates it — the same solvers, warm-started
//! from the previous converged pose, the same χ² test and outlier rule — and its messages
//! are the ones `cdpm fuse` writes, on the same topics with the same schemas
//! (`output_channels.rs`).

use std::io::BufRead;
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Duration;

use cdpm_analysis::DynRobot;

use cdpm_log::estimator::{Estimator, live_estimator_parser};
use clap::Args;

use crate::commands::fuse::{estimator_order, scene_period, solve_stage};
use crate::error::{CliError, LogError, UsageError};
use cdpm_log::batch::{Batch, Solved};
use cdpm_log::latency::Latency;
use cdpm_log::live_input::{self, Event, Line, parse_line};
use cdpm_log::live_sink::LiveSink;
use cdpm_log::mcap_io::AtomicMcapWriter;
use cdpm_log::output_channels::{OutputPlan, output_stage};
use cdpm_log::pipeline::{OutputStage, SolveStage};
use cdpm_log::robot::{StartArgs, initial_pose};
use cdpm_log::tracking_stage::{self, LiveFilter, TrackingArgs};
use cdpm_log::{outputs, robot, temp_output};

/// Help text after the options.
pub const AFTER_HELP: &str = "\
Input: one cdpm.CableSample JSON object per line on stdin (or --input FILE), or per UDP \
datagram with --udp: {\"timestamp_ns\": ..., \"lengths\": [...], \"theta\": [...], \"phi\": [...]}, \
one entry per cable in the robot file's order, null for a missing measurement, lengths in \
metres, angles in radians; without timestamp_ns the sample time is the time it was read. A robot \
with an attitude sensor also reads \"attitude\": [x, y, z, w] (the sensor's orientation in the \
fixed frame, a unit quaternion), one with an inclinometer \"tilt\": [roll, pitch] (rad). Each \
line is one sample. A line that is not such a sample is reported on stderr with its number and \
skipped; the count is in the summary. EOF on the input ends the run.

Output: a Foxglove WebSocket server (ws://, loopback by default: --bind 0.0.0.0:8765 serves \
other machines) with the channels `cdpm fuse` writes: per estimator /cdpm/<estimator> \
(geometry_msgs/msg/PoseWithCovarianceStamped, cdr), /cdpm/<estimator>/foxglove \
(foxglove.PoseInFrame), /cdpm/diagnostics (json), and at --scene-rate (Hz of sample time) \
/cdpm/scene (foxglove.SceneUpdate) and /cdpm/<estimator>/transform (foxglove.FrameTransform). \
The estimators are the per-sample ones (lengths, angles, fusion) and the tracking filter \
(filter, updated with each sample, with its twist on /cdpm/filter/twist); the smoother needs \
the whole log and is `cdpm fuse`'s. \
In Foxglove: Open connection, Foxglove WebSocket, the URL printed on stderr. Messages for a \
client that cannot keep up are dropped (oldest first), never queued without bound.

--record OUT.mcap writes the same messages to an MCAP file (log time: when each sample was \
read), completed and moved onto its path at the end of the input or on SIGINT/SIGTERM/SIGHUP \
(a second signal ends at once, removing it).

On stderr at the end: samples, skipped lines, each estimator's converged and failed samples, \
and the latency from a sample read to its messages handed to the server (median, p99, max).

Exit codes:
  0  the input ended (or a stop signal came) after at least one sample
  1  no sample was estimated, the input could not be read on, or the recording could not be \
written (a recording is then not left behind)
  2  usage error (bad arguments, invalid robot file, a --record path that is an input or \
cannot be written, an address that cannot be bound), found before any work";

/// Arguments of `cdpm live`.
#[derive(Debug, Clone, Args)]
pub struct LiveArgs {
    #[arg(long, value_name = "ROBOT.toml", help = robot::ROBOT_HELP)]
    pub robot: PathBuf,
    /// Read samples from this file (`-`: stdin), one JSON object per line.
    #[arg(long, value_name = "FILE", default_value = "-", conflicts_with = "udp")]
    pub input: PathBuf,
    /// Read samples from UDP datagrams on this address, one JSON object each.
    #[arg(long, value_name = "HOST:PORT")]
    pub udp: Option<SocketAddr>,
    /// Serve the Foxglove WebSocket protocol on this address (port 0: any free port).
    #[arg(long, value_name = "HOST:PORT", default_value = "127.0.0.1:8765")]
    pub bind: SocketAddr,
    /// Also write every message to this MCAP file.
    #[arg(long, value_name = "OUT.mcap")]
    pub record: Option<PathBuf>,
    /// Estimators to run, comma-separated: per sample `lengths`, `angles`, `fusion`, and
    /// `filter` (the tracking filter, updated with each sample; the smoother needs the whole
    /// log and is `cdpm fuse`'s).
    #[arg(
        long,
        value_parser = live_estimator_parser(),
        value_delimiter = ',',
        default_value = "lengths,angles,fusion"
    )]
    pub estimators: Vec<Estimator>,
    #[command(flatten)]
    pub tracking: TrackingArgs,
    #[command(flatten)]
    pub start: StartArgs,
    /// Plain Gauss–Newton, as in the paper (see `cdpm fuse --help`).
    #[arg(long)]
    pub gauss_newton: bool,
    /// Rate of the robot's 3-D scene and of the transforms, in Hz of sample time; 0 sends
    /// neither.
    #[arg(long, value_name = "HZ", default_value_t = 30.0)]
    pub scene_rate: f64,
}

/// Bad lines reported one by one; after these, only counted.
const MAX_WARNINGS: u64 = 50;

/// How often the loop looks at the stop flag while no line comes.
const POLL: Duration = Duration::from_millis(100);

/// What a run did.
#[derive(Debug, Default)]
struct Counts {
    samples: u64,
    bad_lines: u64,
    latency: Latency,
}

/// Runs `cdpm live`; see [`AFTER_HELP`].
pub fn run(args: &LiveArgs) -> Result<(), CliError> {
    let record = match &args.record {
        Some(p) => Some(check_record_path(args, p)?),
        None => None,
    };
    let robot = robot::load(&args.robot)?;
    let estimators = estimator_order(&args.estimators)?;
    let process_noise = tracking_stage::process_noise(args.tracking.process_noise.as_deref())?;
    let x0 = initial_pose(&robot, args.start.initial.as_deref())?;
    let mut filter = estimators
        .contains(&Estimator::Filter)
        .then(|| LiveFilter::new(&robot, &x0, process_noise))
        .transpose()?;
    let plan = OutputPlan {
        estimators: &estimators,
        align_samples: 1,
        tolerance_ns: 0,
        scene_period_ns: scene_period(args.scene_rate)?,
    };
    let input = open_input(args)?;
    let recording = record.map(AtomicMcapWriter::create).transpose()?;
    let mut sink = LiveSink::new(recording);
    let mut output = output_stage(&mut sink, &robot, &plan, |_, _| {})?;
    let (server, addr) = sink.serve(args.bind)?;
    eprintln!(
        "cdpm live: listening on ws://{addr} (Foxglove: Open connection, Foxglove WebSocket)"
    );
    let stop = Arc::new(AtomicBool::new(false));
    // Held to the end: a stop signal while the recording is finished does not remove it.
    let _graceful = temp_output::stop_gracefully(stop.clone());
    let input = spawn_input(input)?;
    let mut solvers: Vec<SolveStage<'_>> = estimators
        .iter()
        .filter_map(|e| e.method())
        .map(|m| solve_stage(&robot, m, args.gauss_newton, cdpm_core::Loss::Squared, &x0))
        .collect();
    let mut counts = Counts::default();
    let ended = live_loop(&input, &stop, &mut counts, |line| {
        let mut stages = Stages {
            estimators: &estimators,
            solvers: &mut solvers,
            filter: filter.as_mut(),
        };
        estimate_line(line, &robot, &mut stages, &mut output, &mut sink)
    });
    server.stop().wait_blocking();
    eprint!("{}", summary(&counts, &output, stop.load(Ordering::SeqCst)));
    // A failed write to the recording: the error, and no recording.
    let input_failed = ended?;
    if counts.samples == 0 {
        let recorded = if args.record.is_some() {
            ": nothing recorded"
        } else {
            ""
        };
        return Err(CliError::Log(LogError::Data(format!(
            "no sample estimated ({} lines skipped){recorded}",
            counts.bad_lines
        ))));
    }
    // What was estimated before the input failed is recorded all the same.
    if let Some(path) = sink.finish()? {
        eprintln!(
            "cdpm live: recorded {} samples to {}",
            counts.samples,
            path.display()
        );
    }
    match input_failed {
        Some(e) => Err(CliError::Log(LogError::Data(format!(
            "the input could not be read on: {e}"
        )))),
        None => Ok(()),
    }
}

/// The `--record` path, checked against the inputs.
fn check_record_path(args: &LiveArgs, path: &Path) -> Result<PathBuf, CliError> {
    let mut inputs: Vec<(&str, &Path)> = Vec::new();
    if !robot::is_builtin(&args.robot) {
        inputs.push(("--robot file", &args.robot));
    }
    if args.udp.is_none() && args.input != Path::new("-") {
        inputs.push(("--input", &args.input));
    }
    Ok(outputs::check_output(path, &inputs)?)
}

/// `--input` or `--udp`, opened.
enum Source {
    Stream(Box<dyn BufRead + Send>),
    Udp(UdpSocket),
}

/// Opens `--input` or `--udp` (errors are usage errors, before any work).
fn open_input(args: &LiveArgs) -> Result<Source, CliError> {
    if let Some(addr) = args.udp {
        let socket = UdpSocket::bind(addr).map_err(|source| {
            LogError::Usage(UsageError::Endpoint {
                flag: "--udp",
                target: addr.to_string(),
                action: "bind",
                source,
            })
        })?;
        // Before the server's "listening" line: a client that has read that knows both.
        let addr = socket.local_addr().unwrap_or(addr);
        eprintln!("cdpm live: reading UDP datagrams on {addr}");
        return Ok(Source::Udp(socket));
    }
    if args.input == Path::new("-") {
        return Ok(Source::Stream(Box::new(std::io::BufReader::new(
            std::io::stdin(),
        ))));
    }
    let f = std::fs::File::open(&args.input).map_err(|source| {
        LogError::Usage(UsageError::Endpoint {
            flag: "--input",
            target: args.input.display().to_string(),
            action: "open",
            source,
        })
    })?;
    Ok(Source::Stream(Box::new(std::io::BufReader::new(f))))
}

/// Starts reading the source on its thread. Started once the server listens, so that a
/// line's latency does not include the start.
fn spawn_input(source: Source) -> Result<Receiver<Event>, CliError> {
    let started = match source {
        Source::Udp(socket) => live_input::spawn_udp(socket),
        Source::Stream(reader) => live_input::spawn_stream(reader),
    };
    started.map_err(|e| LogError::Data(format!("cannot start reading the input: {e}")).into())
}

/// Takes lines until the input ends, fails (returned) or `stop` is set; `estimate` handles
/// each one, returning whether it was a sample (`Ok(false)`: a blank line). A line that is
/// no sample is warned about and counted. An error of `estimate` (writing) ends the loop.
fn live_loop(
    input: &Receiver<Event>,
    stop: &AtomicBool,
    counts: &mut Counts,
    mut estimate: impl FnMut(&Line) -> Result<Result<bool, live_input::LineError>, CliError>,
) -> Result<Option<std::io::Error>, CliError> {
    while !stop.load(Ordering::SeqCst) {
        let line = match input.recv_timeout(POLL) {
            Ok(Event::Line(line)) => line,
            Ok(Event::End) | Err(RecvTimeoutError::Disconnected) => return Ok(None),
            Ok(Event::Failed(e)) => return Ok(Some(e)),
            Err(RecvTimeoutError::Timeout) => continue,
        };
        match estimate(&line)? {
            Ok(true) => {
                counts.samples += 1;
                counts.latency.add(line.received.elapsed());
            }
            Ok(false) => {}
            Err(e) => {
                counts.bad_lines += 1;
                if counts.bad_lines <= MAX_WARNINGS {
                    eprintln!("cdpm live: warning: line {}: {e}; skipped", line.number);
                }
                if counts.bad_lines == MAX_WARNINGS {
                    eprintln!("cdpm live: further bad lines are counted, not shown");
                }
            }
        }
    }
    Ok(None)
}

/// The estimators of a run, in output order.
struct Stages<'a, 'r> {
    estimators: &'a [Estimator],
    /// One per solver estimator, in order.
    solvers: &'a mut [SolveStage<'r>],
    filter: Option<&'a mut LiveFilter<'r>>,
}

/// Estimates one line's sample with every estimator and hands its messages to the sink.
fn estimate_line(
    line: &Line,
    robot: &DynRobot,
    stages: &mut Stages<'_, '_>,
    output: &mut OutputStage,
    sink: &mut LiveSink,
) -> Result<Result<bool, live_input::LineError>, CliError> {
    let p = match parse_line(line, robot.cables()) {
        Ok(Some(p)) => p,
        Ok(None) => return Ok(Ok(false)),
        Err(e) => return Ok(Err(e)),
    };
    let mut batch = Batch::default();
    batch.push(&p);
    let mut solvers = stages.solvers.iter_mut();
    let outs: Vec<Solved> = stages
        .estimators
        .iter()
        .map(|e| match (e, &mut stages.filter) {
            (Estimator::Filter, Some(f)) => f.next(&batch),
            _ => solvers.next().map(|s| s.solve(&batch)).unwrap_or_default(),
        })
        .collect();
    output.encode(&batch, &outs, sink)?;
    Ok(Ok(true))
}

/// The end-of-run summary for stderr.
fn summary(counts: &Counts, output: &OutputStage, stopped: bool) -> String {
    let mut s = format!(
        "cdpm live: {} ({} samples, {} lines skipped)\n",
        if stopped { "stopped" } else { "input ended" },
        counts.samples,
        counts.bad_lines
    );
    for st in &output.states {
        s += &format!(
            "  {:<8} converged {}, not converged {}, failed {}, fitting {}\n",
            st.estimator.name(),
            st.converged,
            st.not_converged,
            st.failed,
            st.fitting
        );
    }
    if counts.samples > 0 {
        s += &format!(
            "  latency, sample read to messages out: {}\n",
            counts.latency.summary()
        );
    }
    s
}
