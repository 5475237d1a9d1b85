//! `cdpm simulate`: a realistic synthetic log, the way to try cdpm without a robot.
//!
//! The error model ([`ErrorModel`]) follows the paper's experiment (Sec. VI): lengths off by
//! ~1 cm (encoder initialisation, backlash), angles by ~2° (initialisation), plus encoder
//! quantisation, white noise, dropouts, and a vision-like ground truth with ~1 mm noise.

use std::path::PathBuf;

use cdpm_analysis::DynRobot;
use cdpm_core::PoseModel;
use clap::{Args, ValueEnum};
use serde::Serialize;

use crate::channels::{MessageChannels as _, WriteMessages as _};
use crate::error::{CliError, print_stdout};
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

/// The trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Trajectory {
    /// A slow Lissajous figure (x at 1×, y at 2× the base frequency; z and rotations
    /// slower still).
    Lissajous,
    /// A circle.
    Circle,
    /// Straight moves between random points with rests (quasi-static pick and place).
    Steps,
}

/// The sensor and ground-truth error model. Defaults follow the paper's Sec. VI.
#[derive(Debug, Clone, Args, Serialize)]
pub struct ErrorModel {
    /// σ of each cable's constant length offset at encoder initialisation (m).
    #[arg(long, default_value_t = 0.01)]
    pub length_offset: f64,
    /// Backlash: the length reads ±half of this depending on the direction of motion (m).
    #[arg(long, default_value_t = 0.004)]
    pub backlash: f64,
    /// σ of the white noise on lengths (m).
    #[arg(long, default_value_t = 0.0005)]
    pub length_noise: f64,
    /// Length encoder resolution (quantisation step, m); 0 for none.
    #[arg(long, default_value_t = 0.0001)]
    pub length_resolution: f64,
    /// σ of each angle sensor's constant offset at initialisation, in rad (default 2°).
    #[arg(long, default_value_t = 0.0349)]
    pub angle_offset: f64,
    /// σ of the white noise on angles, in rad (default 0.1°).
    #[arg(long, default_value_t = 0.00175)]
    pub angle_noise: f64,
    /// Angle encoder resolution, in rad (default 12 bits per turn); 0 for none.
    #[arg(long, default_value_t = std::f64::consts::TAU / 4096.0)]
    pub angle_resolution: f64,
    /// Probability that one joint is left out of a message.
    #[arg(long, default_value_t = 0.002)]
    pub joint_dropout: f64,
    /// Probability that a whole message is lost.
    #[arg(long, default_value_t = 0.001)]
    pub message_dropout: f64,
    /// σ of the ground-truth position noise of the vision system (m).
    #[arg(long, default_value_t = 0.001)]
    pub truth_noise: f64,
}

impl Default for ErrorModel {
    fn default() -> Self {
        ErrorModel {
            length_offset: 0.01,
            backlash: 0.004,
            length_noise: 0.0005,
            length_resolution: 0.0001,
            angle_offset: 0.0349,
            angle_noise: 0.00175,
            angle_resolution: std::f64::consts::TAU / 4096.0,
            joint_dropout: 0.002,
            message_dropout: 0.001,
            truth_noise: 0.001,
        }
    }
}

impl ErrorModel {
    /// No error at all (for tests).
    pub fn none() -> Self {
        ErrorModel {
            length_offset: 0.0,
            backlash: 0.0,
            length_noise: 0.0,
            length_resolution: 0.0,
            angle_offset: 0.0,
            angle_noise: 0.0,
            angle_resolution: 0.0,
            joint_dropout: 0.0,
            message_dropout: 0.0,
            truth_noise: 0.0,
        }
    }
    fn check(&self) -> Result<(), CliError> {
        let v = [
            ("--length-offset", self.length_offset),
            ("--backlash", self.backlash),
            ("--length-noise", self.length_noise),
            ("--length-resolution", self.length_resolution),
            ("--angle-offset", self.angle_offset),
            ("--angle-noise", self.angle_noise),
            ("--angle-resolution", self.angle_resolution),
            ("--truth-noise", self.truth_noise),
        ];
        for (name, x) in v {
            if !(x.is_finite() && x >= 0.0) {
                return Err(CliError::Usage(format!("{name} must be ≥ 0, got {x}")));
            }
        }
        for (name, p) in [
            ("--joint-dropout", self.joint_dropout),
            ("--message-dropout", self.message_dropout),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(CliError::Usage(format!(
                    "{name} is a probability in [0, 1], got {p}"
                )));
            }
        }
        Ok(())
    }
}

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

/// A small seeded generator (SplitMix64) and normal deviates (Box–Muller): the stream
/// depends only on the seed, on every platform.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng {
            state: seed ^ 0x5DEE_CE66_D1CE_4E5B,
            spare: None,
        }
    }
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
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

/// Constant offsets of the simulated sensors, per cable [m, rad].
#[derive(Debug, Clone, Default, Serialize)]
pub struct SensorOffsets {
    pub length: Vec<f64>,
    pub theta: Vec<f64>,
    pub phi: Vec<f64>,
}

fn quantise(v: f64, step: f64) -> f64 {
    if step > 0.0 {
        (v / step).round() * step
    } else {
        v
    }
}

/// The true pose at time `t` [s].
fn pose_at(
    traj: Trajectory,
    model: PoseModel,
    centre: &[f64],
    amp: f64,
    period: f64,
    t: f64,
    steps: &[(f64, Vec<f64>)],
) -> Vec<f64> {
    let w = std::f64::consts::TAU / period;
    let n = centre.len();
    let mut x = centre.to_vec();
    let planar = model.is_planar();
    // Offsets along the two horizontal axes (planar: x and y).
    let (dx, dy, dz) = match traj {
        Traj::Lissajous => (
            amp * (w * t).sin(),
            0.6 * amp * (2.0 * w * t).sin(),
            0.3 * amp * (0.5 * w * t).sin(),
        ),
        Traj::Circle => (amp * (w * t).cos() - amp, amp * (w * t).sin(), 0.0),
        Traj::Steps => {
            let d = step_offset(steps, t);
            (d[0], d[1], d[2])
        }
    };
    x[0] += dx;
    x[1] += dy;
    if !planar {
        x[2] += dz;
    }
    match model {
        PoseModel::PlanarRigid => x[2] = 0.1 * (w * t).sin(),
        PoseModel::SpatialRigid => {
            x[3] = 0.03 * (0.7 * w * t).sin();
            x[4] = 0.03 * (1.3 * w * t).cos() - 0.03;
            x[5] = 0.1 * (w * t).sin();
        }
        _ => {}
    }
    debug_assert_eq!(x.len(), n);
    x
}

type Traj = Trajectory;

/// Step trajectory: move for 2 s between way points, rest 1 s at each (smoothstep).
fn step_offset(steps: &[(f64, Vec<f64>)], t: f64) -> [f64; 3] {
    let seg = 3.0;
    let i = ((t / seg).floor() as usize).min(steps.len().saturating_sub(2));
    let (a, b) = (&steps[i].1, &steps[(i + 1).min(steps.len() - 1)].1);
    let s = ((t - i as f64 * seg) / 2.0).clamp(0.0, 1.0);
    let s = s * s * (3.0 - 2.0 * s);
    [
        a[0] + s * (b[0] - a[0]),
        a[1] + s * (b[1] - a[1]),
        a[2] + s * (b[2] - a[2]),
    ]
}

/// Writes a simulated log.
pub fn simulate(args: &SimulateArgs, robot: &DynRobot) -> Result<SimulateReport, CliError> {
    let amp = check(args, robot)?;
    let e = &args.errors;
    let model = robot.model();
    let m = robot.cables();
    let centre = robot::workspace_centre(robot);
    let mut rng = Rng::new(args.seed);
    let mut sensors = SimulatedSensors::new(robot, e, &mut rng);
    let duration = args.samples as f64 / args.rate;
    let steps: Vec<(f64, Vec<f64>)> = (0..(duration / 3.0).ceil() as usize + 2)
        .map(|k| {
            let v = if k == 0 {
                vec![0.0; 3]
            } else {
                (0..3).map(|_| amp * (2.0 * rng.uniform() - 1.0)).collect()
            };
            (k as f64 * 3.0, v)
        })
        .collect();
    let mut w = AtomicMcapWriter::create(&args.output)?;
    let (channels, mut topics) = Channels::open(&mut w, args, model.is_planar())?;
    let imu = SimulatedImu::open(&mut w, robot, &mut topics)?;
    let names = joint_names(robot);
    let frame = robot.description().log.frame_id.clone();
    let mut report = SimulateReport {
        output: args.output.display().to_string(),
        samples: args.samples,
        messages: 0,
        dropped_messages: 0,
        dropped_joints: 0,
        topics,
        duration_s: duration,
        offsets: sensors.offsets.clone(),
    };
    let dt_ns = 1e9 / args.rate;
    for k in 0..args.samples {
        let t_s = k as f64 / args.rate;
        let t_ns = args.start_ns + (k as f64 * dt_ns).round() as u64;
        let x = pose_at(
            args.trajectory,
            model,
            &centre,
            amp,
            args.period,
            t_s,
            &steps,
        );
        let h = robot.measure(&x).map_err(|err| {
            CliError::Data(format!("the trajectory leaves the robot's model: {err}"))
        })?;
        let reading = sensors.read(&h, &mut rng, &mut report);
        let lost = rng.uniform() < e.message_dropout;
        let jitter = if args.split_topics {
            (rng.uniform() * args.split_jitter_ms.max(0.0) * 1e6) as u64
        } else {
            0
        };
        if lost {
            report.dropped_messages += 1;
        } else {
            report.messages += channels.write(&mut w, &names, &reading, (t_ns, jitter), m)?;
        }
        // Ground truth: every sample, vision-like noise.
        let (p, q) = robot::to_position_quaternion(model, &x);
        let mut pn = [0.0; 3];
        for (j, v) in pn.iter_mut().enumerate() {
            *v = p[j]
                + if model.is_planar() && j == 2 {
                    0.0
                } else {
                    e.truth_noise * rng.normal()
                };
        }
        w.write_ros2(channels.truth, t_ns, &truth_message(t_ns, &frame, pn, q))?;
        report.messages += 1;
        if let Some(imu) = &imu {
            // Drawn after everything else: robots without an attitude sensor keep their logs.
            match imu.message(robot, &x, t_ns, e.message_dropout, &mut rng)? {
                Some(msg) => {
                    w.write_ros2(imu.channel, t_ns, &msg)?;
                    report.messages += 1;
                }
                None => report.dropped_messages += 1,
            }
        }
    }
    w.finish()?;
    Ok(report)
}

/// Checks the arguments; returns the trajectory's amplitude [m].
fn check(args: &SimulateArgs, robot: &DynRobot) -> Result<f64, CliError> {
    args.errors.check()?;
    if !(args.rate.is_finite() && args.rate > 0.0 && args.rate <= 1e6) {
        return Err(CliError::Usage(format!(
            "--rate must be in (0, 1e6] Hz, got {}",
            args.rate
        )));
    }
    if !(args.period.is_finite() && args.period > 0.0) {
        return Err(CliError::Usage("--period must be > 0".into()));
    }
    let amp = args
        .amplitude
        .unwrap_or_else(|| robot::workspace_scale(robot));
    if !(amp.is_finite() && amp >= 0.0) {
        return Err(CliError::Usage("--amplitude must be ≥ 0".into()));
    }
    Ok(amp)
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

/// One sample's simulated readings per cable (none: no sensor, or dropped).
struct Reading {
    length: Vec<Option<f64>>,
    theta: Vec<Option<f64>>,
    phi: Vec<Option<f64>>,
}

/// The simulated sensors' state: the robot's sensors, the error model, the constant
/// offsets drawn at the start, and the backlash's direction of motion per cable.
struct SimulatedSensors<'a> {
    sensors: Vec<cdpm_core::CableSensors<f64>>,
    errors: &'a ErrorModel,
    planar: bool,
    offsets: SensorOffsets,
    prev_len: Option<Vec<f64>>,
    direction: Vec<f64>,
}

impl<'a> SimulatedSensors<'a> {
    fn new(robot: &DynRobot, errors: &'a ErrorModel, rng: &mut Rng) -> Self {
        let m = robot.cables();
        let mut draw = |sd: f64| -> Vec<f64> { (0..m).map(|_| sd * rng.normal()).collect() };
        let offsets = SensorOffsets {
            length: draw(errors.length_offset),
            theta: draw(errors.angle_offset),
            phi: draw(errors.angle_offset),
        };
        SimulatedSensors {
            sensors: (0..m)
                .map(|i| robot.description().cable_sensors(i))
                .collect(),
            errors,
            planar: robot.model().is_planar(),
            offsets,
            prev_len: None,
            direction: vec![1.0; m],
        }
    }

    /// The readings of the true measurements `h` (`[length, θ, φ]` per cable): offsets,
    /// backlash, noise, quantisation, dropped joints (counted in `report`).
    fn read(&mut self, h: &[f64], rng: &mut Rng, report: &mut SimulateReport) -> Reading {
        let (e, m) = (self.errors, self.sensors.len());
        // Backlash: the reading lags by half the dead band in the direction of motion.
        let lens: Vec<f64> = (0..m).map(|i| h[3 * i]).collect();
        if let Some(p) = &self.prev_len {
            for i in 0..m {
                let d = lens[i] - p[i];
                if d.abs() > 1e-9 {
                    self.direction[i] = d.signum();
                }
            }
        }
        self.prev_len = Some(lens);
        let mut r = Reading {
            length: vec![None; m],
            theta: vec![None; m],
            phi: vec![None; m],
        };
        let o = &self.offsets;
        for i in 0..m {
            let mut drop = || rng.uniform() < e.joint_dropout;
            let (dl, dth, dph) = (drop(), drop(), drop());
            let s = &self.sensors[i];
            if s.length.is_some() {
                if dl {
                    report.dropped_joints += 1;
                } else {
                    let v = h[3 * i] + o.length[i] - 0.5 * e.backlash * self.direction[i]
                        + e.length_noise * rng.normal();
                    r.length[i] = Some(quantise(v, e.length_resolution));
                }
            }
            if s.theta.is_some() && !self.planar {
                if dth {
                    report.dropped_joints += 1;
                } else {
                    let v = h[3 * i + 1] + o.theta[i] + e.angle_noise * rng.normal();
                    r.theta[i] = Some(quantise(v, e.angle_resolution));
                }
            }
            if s.phi.is_some() {
                if dph {
                    report.dropped_joints += 1;
                } else {
                    let v = h[3 * i + 2] + o.phi[i] + e.angle_noise * rng.normal();
                    r.phi[i] = Some(quantise(v, e.angle_resolution));
                }
            }
        }
        r
    }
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
    ) -> Result<(Self, Vec<String>), CliError> {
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
        r: &Reading,
        times: (u64, u64),
        m: usize,
    ) -> Result<u64, CliError> {
        let (t_ns, jitter) = times;
        if self.json {
            let j = JsonSample {
                timestamp_ns: Some(t_ns),
                lengths: Some(r.length.clone()),
                theta: (!self.planar).then(|| r.theta.clone()),
                phi: Some(r.phi.clone()),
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

/// The simulated attitude sensor: its channel and σ per platform axis.
struct SimulatedImu {
    channel: u16,
    sigma: [f64; 3],
}

impl SimulatedImu {
    /// The Imu channel of a robot with an attitude sensor (none without one).
    fn open(
        w: &mut AtomicMcapWriter,
        robot: &DynRobot,
        topics: &mut Vec<String>,
    ) -> Result<Option<Self>, CliError> {
        let d = robot.description();
        let (Some(att), Some(topic)) = (&d.attitude, d.imu_topic()) else {
            return Ok(None);
        };
        let sigma = att
            .sigmas::<3>(cdpm_analysis::robot_file::DEFAULT_SIGMA_ATTITUDE)
            .ok_or_else(|| CliError::Usage("attitude: give one σ or 3".into()))?;
        let channel = w.add_ros2_channel::<Imu>(topic)?;
        topics.push(topic.to_string());
        Ok(Some(SimulatedImu { channel, sigma }))
    }

    /// The reading at the true pose `x`, turned by Gaussian noise about the platform's
    /// axes (the residual's axes, docs/conventions.md §Attitude and tilt); none when the
    /// message is lost.
    fn message(
        &self,
        robot: &DynRobot,
        x: &[f64],
        t_ns: u64,
        dropout: f64,
        rng: &mut Rng,
    ) -> Result<Option<Imu>, CliError> {
        let e: [f64; 3] = std::array::from_fn(|k| self.sigma[k] * rng.normal());
        if rng.uniform() < dropout {
            return Ok(None);
        }
        // The platform turned by exp(ε) in its own frame: Q exp(ε).
        let q =
            nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::new(x[3], x[4], x[5]))
                * nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::from(e));
        let mut turned = x.to_vec();
        turned[3..6].copy_from_slice(q.scaled_axis().as_slice());
        let reading = robot
            .measure_platform(&turned)
            .map_err(|err| CliError::Data(format!("the attitude sensor cannot read: {err}")))?
            .attitude
            .ok_or_else(|| CliError::Data("the robot has no attitude sensor".into()))?;
        Ok(Some(imu_input::message(t_ns, "imu", reading, self.sigma)))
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
pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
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
