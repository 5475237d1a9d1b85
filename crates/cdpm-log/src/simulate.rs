//! `cdpm simulate`: a realistic synthetic log, the way to try cdpm without a robot.
//!
//! The error model ([`ErrorModel`]) follows the paper's experiment (Sec. VI): lengths off by
//! ~1 cm (encoder initialisation, backlash), angles by ~2° (initialisation), plus encoder
//! quantisation, white noise, dropouts, and a vision-like ground truth with ~1 mm noise.

use std::path::PathBuf;

use cdpm_analysis::DynRobot;
use cdpm_analysis::simulation::{Motion, Readings, SimulatedSample, Simulation, SimulationError};
use clap::Args;
use serde::Serialize;

pub use cdpm_analysis::simulation::{ErrorModel, SensorOffsets, Trajectory};

use crate::channels::{MessageChannels as _, WriteMessages as _};
use crate::error::{LogError, UsageError, print_stdout};
use crate::imu_input;
use crate::input::{JSON_SAMPLE_SCHEMA_NAME, JsonSample, json_sample_schema};
use crate::mcap_io::AtomicMcapWriter;
use crate::robot;
use crate::ros2::{Header, Imu, JointState, Pose, PoseStamped, Time};

/// Help text after the options.
pub const AFTER_HELP: &str = "\
Writes sensor_msgs/msg/JointState (cdr, as rosbag2 records it) on /joint_states — joints \
cable<i>_length, cable<i>_theta (spatial robots), cable<i>_phi — and the true pose with \
vision-like noise as geometry_msgs/msg/PoseStamped on /ground_truth. With --split-topics, \
lengths go on /joint_states/lengths and angles on /joint_states/angles, stamped up to \
--split-jitter-ms apart (pass both topics to `cdpm fuse --topic`). With --json, the \
measurements are the JSON input channel instead (topic /cable_samples). A robot with an \
attitude sensor also gets sensor_msgs/msg/Imu orientations (noise at the sensor's σ, about \
the platform's axes) on its Imu topic (the robot file's [log] imu, default /imu/data).

The same --seed gives the same file, byte for byte.

Exit codes:
  0  success
  1  the output could not be written
  2  usage error (bad arguments, invalid robot file)";

/// Arguments of `cdpm simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    #[arg(long, value_name = "ROBOT.toml", help = robot::ROBOT_HELP)]
    pub robot: PathBuf,
    /// The output MCAP file.
    #[arg(short, long, value_name = "SIM.mcap")]
    pub output: PathBuf,
    #[arg(long, value_enum, default_value_t = Trajectory::Lissajous)]
    pub trajectory: Trajectory,
    /// Random seed: the same seed writes the same file.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sample rate (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Number of samples.
    #[arg(long, default_value_t = 6000)]
    pub samples: u64,
    /// Period of one trajectory loop (s).
    #[arg(long, default_value_t = 30.0)]
    pub period: f64,
    /// Trajectory size: its half-width (m); default: a quarter of the anchors' span.
    #[arg(long)]
    pub amplitude: Option<f64>,
    /// Lengths and angles on separate topics, stamped apart.
    #[arg(long)]
    pub split_topics: bool,
    /// Largest stamp difference between the two halves of a split sample (ms).
    #[arg(long, default_value_t = 0.2)]
    pub split_jitter_ms: f64,
    /// Write the JSON input channel (/cable_samples) instead of JointState.
    #[arg(long)]
    pub json: bool,
    /// Start time [ns since the epoch].
    #[arg(long, default_value_t = 1_700_000_000_000_000_000)]
    pub start_ns: u64,
    #[command(flatten)]
    pub errors: ErrorModel,
}

impl SimulateArgs {
    /// `cdpm simulate --robot ROBOT -o OUTPUT` with every other flag at its command-line
    /// default, read from the clap definition itself (for `demo`, `reproduce` and tests,
    /// which override what they need).
    pub fn new(robot: impl Into<PathBuf>, output: impl Into<PathBuf>) -> Self {
        let argv: [std::ffi::OsString; 4] = [
            "--robot".into(),
            robot.into().into_os_string(),
            "--output".into(),
            output.into().into_os_string(),
        ];
        super::args_with_defaults("simulate", &argv)
    }
}

/// What `simulate` reports.
#[derive(Debug, Clone, Serialize)]
pub struct SimulateReport {
    pub output: String,
    pub samples: u64,
    pub messages: u64,
    pub dropped_messages: u64,
    pub dropped_joints: u64,
    pub topics: Vec<String>,
    pub duration_s: f64,
    /// The constant sensor offsets drawn for this run, per cable, in the sense of the robot
    /// file's `length_offset` / `theta_offset` / `phi_offset` (reading = model + offset): what
    /// a calibration of the log should find, up to the backlash's mean.
    pub offsets: SensorOffsets,
}

/// Writes a simulated log.
pub fn simulate(args: &SimulateArgs, robot: &DynRobot) -> Result<SimulateReport, LogError> {
    let motion = Motion {
        trajectory: args.trajectory,
        rate: args.rate,
        samples: args.samples,
        period: args.period,
        amplitude: args.amplitude,
        split_jitter: args.split_topics.then_some(args.split_jitter_ms * 1e-3),
    };
    let mut sim =
        Simulation::new(robot, motion, args.errors.clone(), args.seed).map_err(usage_error)?;
    let m = robot.cables();
    let mut w = AtomicMcapWriter::create(&args.output)?;
    let (channels, mut topics) = Channels::open(&mut w, args, robot.model().is_planar())?;
    let imu = match (sim.attitude_sigma(), robot.description().imu_topic()) {
        (Some(sigma), Some(topic)) => {
            topics.push(topic.to_string());
            Some((w.add_ros2_channel::<Imu>(topic)?, sigma))
        }
        _ => None,
    };
    let names = joint_names(robot);
    let frame = robot.description().log.frame_id.clone();
    let mut report = SimulateReport {
        output: args.output.display().to_string(),
        samples: args.samples,
        messages: 0,
        dropped_messages: 0,
        dropped_joints: 0,
        topics,
        duration_s: sim.duration(),
        offsets: sim.offsets().clone(),
    };
    let dt_ns = 1e9 / args.rate;
    let mut k = 0u64;
    while let Some(sample) = sim.next_sample() {
        let sample: SimulatedSample = sample.map_err(|e| LogError::Data(e.to_string()))?;
        let t_ns = args.start_ns + (k as f64 * dt_ns).round() as u64;
        k += 1;
        if sample.lost {
            report.dropped_messages += 1;
        } else {
            let jitter_ns = (sample.angle_delay * 1e9) as u64;
            let times = (t_ns, jitter_ns);
            report.messages += channels.write(&mut w, &names, &sample.readings, times, m)?;
        }
        let truth = truth_message(t_ns, &frame, sample.truth_position, sample.truth_quaternion);
        w.write_ros2(channels.truth, t_ns, &truth)?;
        report.messages += 1;
        if let (Some((channel, sigma)), Some(reading)) = (imu, sample.attitude) {
            match reading {
                Some(r) => {
                    w.write_ros2(channel, t_ns, &imu_input::message(t_ns, "imu", r, sigma))?;
                    report.messages += 1;
                }
                None => report.dropped_messages += 1,
            }
        }
    }
    report.dropped_joints = sim.dropped().joints;
    w.finish()?;
    Ok(report)
}

/// A simulation parameter out of range, named by its flag.
fn usage_error(e: SimulationError) -> LogError {
    match e {
        SimulationError::Invalid {
            name,
            expected,
            value,
        } => {
            // The library's parameters are in SI units; --split-jitter-ms is in ms.
            let (flag, value) = match name {
                "split_jitter" => ("split-jitter-ms".to_string(), value * 1e3),
                n => (n.replace('_', "-"), value),
            };
            UsageError::value(format!("--{flag}"), value, format!("must be {expected}"))
        }
        other => LogError::Usage(other.into()),
    }
}

/// Each cable's joint names: length, θ, φ.
fn joint_names(robot: &DynRobot) -> Vec<[String; 3]> {
    let d = robot.description();
    (0..robot.cables())
        .map(|i| {
            [
                d.joint_name(i, cdpm_core::Measurement::Length),
                d.joint_name(i, cdpm_core::Measurement::Theta),
                d.joint_name(i, cdpm_core::Measurement::Phi),
            ]
        })
        .collect()
}

/// The log's channels: the measurements (JSON, one JointState topic, or lengths and
/// angles apart) and the ground truth.
struct Channels {
    main: u16,
    /// The angles' topic with `--split-topics`.
    angles: Option<u16>,
    json: bool,
    planar: bool,
    truth: u16,
}

impl Channels {
    fn open(
        w: &mut AtomicMcapWriter,
        args: &SimulateArgs,
        planar: bool,
    ) -> Result<(Self, Vec<String>), LogError> {
        let mut topics = Vec::new();
        let (main, angles) = if args.json {
            let schema = json_sample_schema();
            let id = w.add_json_channel("/cable_samples", JSON_SAMPLE_SCHEMA_NAME, &schema)?;
            topics.push("/cable_samples".to_string());
            (id, None)
        } else if args.split_topics {
            let a = w.add_ros2_channel::<JointState>("/joint_states/lengths")?;
            let b = w.add_ros2_channel::<JointState>("/joint_states/angles")?;
            topics.push("/joint_states/lengths".into());
            topics.push("/joint_states/angles".into());
            (a, Some(b))
        } else {
            topics.push("/joint_states".into());
            (w.add_ros2_channel::<JointState>("/joint_states")?, None)
        };
        let truth = w.add_ros2_channel::<PoseStamped>("/ground_truth")?;
        topics.push("/ground_truth".into());
        Ok((
            Channels {
                main,
                angles,
                json: args.json,
                planar,
                truth,
            },
            topics,
        ))
    }

    /// Writes a sample's readings at `times` (stamp, the angles' jitter with split topics);
    /// returns the number of messages written.
    fn write(
        &self,
        w: &mut AtomicMcapWriter,
        names: &[[String; 3]],
        r: &Readings,
        times: (u64, u64),
        m: usize,
    ) -> Result<u64, LogError> {
        let (t_ns, jitter) = times;
        if self.json {
            let j = JsonSample {
                timestamp_ns: Some(t_ns),
                lengths: Some(r.length.clone()),
                theta: (!self.planar).then(|| r.theta.clone()),
                phi: Some(r.phi.clone()),
                attitude: None,
                tilt: None,
            };
            let data = serde_json::to_vec(&j).unwrap_or_default();
            w.write_raw(self.main, t_ns, t_ns, &data)?;
            return Ok(1);
        }
        let joint_state = |with_len: bool, with_ang: bool, stamp: u64| {
            let mut js = JointState {
                header: Header {
                    stamp: Time::from_nanos(stamp),
                    frame_id: String::new(),
                },
                ..Default::default()
            };
            for (i, n) in names.iter().enumerate().take(m) {
                let mut add = |name: &str, v: Option<f64>| {
                    if let Some(v) = v {
                        js.name.push(name.to_string());
                        js.position.push(v);
                    }
                };
                if with_len {
                    add(&n[0], r.length[i]);
                }
                if with_ang {
                    add(&n[1], r.theta[i]);
                    add(&n[2], r.phi[i]);
                }
            }
            js
        };
        match self.angles {
            None => {
                w.write_ros2(self.main, t_ns, &joint_state(true, true, t_ns))?;
                Ok(1)
            }
            Some(angles) => {
                w.write_ros2(self.main, t_ns, &joint_state(true, false, t_ns))?;
                let ta = t_ns + jitter;
                w.write_ros2(angles, ta, &joint_state(false, true, ta))?;
                Ok(2)
            }
        }
    }
}

/// The ground-truth message of a position and quaternion (x, y, z, w).
fn truth_message(t_ns: u64, frame: &str, p: [f64; 3], q: [f64; 4]) -> PoseStamped {
    PoseStamped {
        header: Header {
            stamp: Time::from_nanos(t_ns),
            frame_id: frame.to_string(),
        },
        pose: Pose::new(p, q),
    }
}

/// Runs `cdpm simulate`.
pub fn run(args: &SimulateArgs) -> Result<(), LogError> {
    if !robot::is_builtin(&args.robot) {
        crate::outputs::check_output(&args.output, &[("--robot file", &args.robot)])?;
    } else {
        crate::outputs::check_output(&args.output, &[])?;
    }
    let robot = robot::load(&args.robot)?;
    let r = simulate(args, &robot)?;
    print_stdout(&format!(
        "wrote {}: {} samples over {:.1} s, {} messages on {} ({} messages and {} joints dropped)\n",
        r.output,
        r.samples,
        r.duration_s,
        r.messages,
        r.topics.join(", "),
        r.dropped_messages,
        r.dropped_joints
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_takes_the_command_line_defaults() {
        let a = SimulateArgs::new("builtin:paper_planar", "sim.mcap");
        assert_eq!(a.robot, PathBuf::from("builtin:paper_planar"));
        assert_eq!(a.output, PathBuf::from("sim.mcap"));
        assert_eq!(a.trajectory, Trajectory::Lissajous);
        assert_eq!(
            (a.seed, a.rate, a.samples, a.period),
            (1, 100.0, 6000, 30.0)
        );
        assert_eq!(a.amplitude, None);
        assert!(!a.split_topics && !a.json);
        assert_eq!(a.split_jitter_ms, 0.2);
        assert_eq!(a.start_ns, 1_700_000_000_000_000_000);
        // The error model's flags default to what `ErrorModel::default()` holds.
        assert_eq!(
            format!("{:?}", a.errors),
            format!("{:?}", ErrorModel::default())
        );
    }
}
