//! Reading a log's cable measurements and ground truth, message by message: the part of
//! `cdpm fuse` that `cdpm calibrate` shares. Channels are classified by topic, schema and
//! encoding; JointState (cdr) and JSON messages become [`Partial`]s, paired into samples, and
//! `sensor_msgs/msg/Imu` orientations are paired with them (`imu_input`).

use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::Path;

use cdpm_analysis::RobotDescription;
use clap::Args;
use mcap::{Channel, Message};
use serde::Serialize;

use crate::channels::JSON_MESSAGE_ENCODING;
use crate::csv_log;
use crate::error::{LogError, UsageError};
use crate::imu_input::{ImuCounts, ImuPairing, Reads};
use crate::input::{
    JSON_SAMPLE_SCHEMA_NAME, JointMap, JsonSample, Pairer, Partial, read_joint_state,
};
use crate::joint_names::JointPatternArgs;
use crate::mcap_io::{McapFile, SummaryChannel, summary_channels};
use crate::ros2::{self, Imu, JointState, PoseStamped};

/// Counts of what was read and what was wrong with it.
#[derive(Debug, Clone, Default, Serialize)]
pub struct InputCounts {
    pub messages: u64,
    pub measurement_messages: u64,
    pub samples: u64,
    pub ground_truth_messages: u64,
    pub undecodable_messages: u64,
    /// JointState messages whose `name` and `position` lengths differ.
    pub joint_count_mismatches: u64,
    /// Joint names not mapped to a cable (distinct names).
    pub unknown_joints: Vec<String>,
    pub nan_values: u64,
    /// JSON samples whose `attitude` is not a unit quaternion (read without attitude).
    pub invalid_attitudes: u64,
    /// JSON samples whose `tilt` is not two finite values (read without tilt).
    pub invalid_tilts: u64,
    /// Expected measurements absent from a sample (dropped joints or messages).
    pub missing_measurements: u64,
    /// Samples lacking some expected measurement.
    pub incomplete_samples: u64,
    /// Samples whose time is before the previous sample's.
    pub out_of_order_samples: u64,
    /// Messages merged into a sample with another message (split lengths/angles).
    pub paired_messages: u64,
    /// Measurement topics asked for but absent from the log.
    pub missing_topics: Vec<String>,
    /// Channels on the measurement topics that are neither JointState/cdr nor JSON, and on
    /// the Imu topic that are not `sensor_msgs/msg/Imu` (cdr).
    pub unusable_channels: Vec<String>,
    /// Measurement topics found by their schema (JointState, `cdpm.CableSample`) because
    /// none of the configured ones is in the log.
    pub discovered_topics: Vec<String>,
    /// Distinct joint names in the log's JointState messages (counted up to 4096), and how
    /// many of them carry a measurement the robot has.
    pub joint_names: u64,
    pub joint_names_used: u64,
    /// Every channel read: topic, schema, encoding, messages, and what cdpm made of it.
    pub channels: Vec<ChannelCount>,
    /// The Imu topic's messages and the samples paired with one.
    pub imu: ImuCounts,
    /// The inclinometer's Imu topic, when the robot reads one.
    pub tilt: ImuCounts,
    /// Per cable and measurement (`[length, θ, φ]` per cable), the samples that carried a
    /// value.
    #[serde(skip)]
    pub values_per_slot: Vec<u64>,
    /// The slots the robot has a sensor for, and their joint names (in slot order).
    #[serde(skip)]
    pub expected_slots: Vec<bool>,
    #[serde(skip)]
    pub expected_joints: Vec<String>,
    /// The distinct joint names of the log, sorted (at most 4096).
    #[serde(skip)]
    pub joint_name_list: Vec<String>,
}

/// One channel of the log and how many of its messages were read.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ChannelCount {
    pub topic: String,
    pub schema: String,
    pub message_encoding: String,
    pub messages: u64,
    /// `measurements`, `ground truth`, `attitude` or `other`.
    pub role: &'static str,
}

impl InputCounts {
    /// What the log holds, one channel a line (for messages when nothing usable was found).
    pub(crate) fn holdings(&self) -> String {
        if self.channels.is_empty() {
            return format!("the log holds no channel ({} messages read)", self.messages);
        }
        let mut s = String::from("the log holds:");
        for c in &self.channels {
            let schema = if c.schema.is_empty() {
                "no schema"
            } else {
                &c.schema
            };
            s.push_str(&format!(
                "\n  {} ({schema}, {}): {} messages{}",
                c.topic,
                c.message_encoding,
                c.messages,
                if c.role == "other" {
                    String::new()
                } else {
                    format!(", read as {}", c.role)
                }
            ));
        }
        s
    }
}

/// Where to find the measurements in a log; `None` and empty fields take the robot file's
/// `[log]` section, as the flags of `cdpm fuse` do (the default: the flags' defaults).
#[derive(Debug, Clone, Default)]
pub struct LogQuery {
    /// Joint-name patterns (`--length-joint` …).
    pub joints: JointPatternArgs,
    /// Measurement topics (`--topic`).
    pub topics: Vec<String>,
    /// Ground-truth topic (`--ground-truth`).
    pub ground_truth: Option<String>,
    /// Pairing tolerance in ms (`--pairing-tolerance-ms`).
    pub pairing_tolerance_ms: Option<f64>,
}

/// The flags that say where `cdpm fuse` and `cdpm calibrate` find the measurements in a log
/// (the ground-truth topic is `fuse`'s alone).
#[derive(Debug, Clone, Args)]
pub struct LogArgs {
    /// Measurement topic(s) (JointState or JSON); overrides the robot file's `[log] joint_states`.
    #[arg(long, value_name = "TOPIC")]
    pub topic: Vec<String>,
    /// Messages this close in time form one sample (ms); default: the robot file's.
    #[arg(long, value_name = "MS")]
    pub pairing_tolerance_ms: Option<f64>,
    #[command(flatten)]
    pub joints: JointPatternArgs,
}

impl LogArgs {
    /// The query of these flags, with `ground_truth` (none: the robot file's).
    pub fn query(&self, ground_truth: Option<String>) -> LogQuery {
        LogQuery {
            joints: self.joints.clone(),
            topics: self.topic.clone(),
            ground_truth,
            pairing_tolerance_ms: self.pairing_tolerance_ms,
        }
    }
}

/// A log opened by [`open_log`].
pub struct OpenedLog {
    pub file: McapFile,
    /// The reader of its measurements and ground truth.
    pub input: LogInput,
    /// The ground-truth topic it reads.
    pub gt_topic: String,
    /// Messages this close in time form one sample \[ns\].
    pub tolerance_ns: u64,
    /// What reading the input skipped (CSV logs), as warnings.
    pub notes: Vec<String>,
}

/// Opens the log at `path` as `fuse` and `calibrate` read it: the measurement topics,
/// ground-truth topic and pairing tolerance of the robot file's `[log]` section unless
/// `query` overrides them. Bad patterns or a negative tolerance are usage errors,
/// found before the file is opened; a file that cannot be opened is an input error.
///
/// Without `topic`, when none of the robot file's measurement topics is in the log, the
/// JointState (cdr) and `cdpm.CableSample` (json) channels are used whatever their topic:
/// those the summary lists, or, in a file without one (a cut recording), those met before any
/// channel on a configured topic.
///
/// A CSV log ([`crate::csv_log`]) is read as the MCAP log of its rows; each row is one sample,
/// so its pairing tolerance is 0 unless `pairing_tolerance_ms` sets one (rows with the same
/// time and different columns still pair).
pub fn open_log(
    path: &Path,
    desc: &RobotDescription,
    query: &LogQuery,
) -> Result<OpenedLog, LogError> {
    let patterns = query.joints.patterns()?;
    let map = JointMap::new(desc, &patterns);
    let discover = query.topics.is_empty();
    let topics: Vec<String> = if discover {
        desc.log.joint_states.clone()
    } else {
        query.topics.clone()
    };
    let gt_topic = (query.ground_truth.clone()).unwrap_or_else(|| desc.log.ground_truth.clone());
    let tolerance_ns = match query.pairing_tolerance_ms {
        Some(ms) if ms.is_finite() && ms >= 0.0 => (ms * 1e6) as u64,
        Some(ms) => {
            return Err(UsageError::value(
                "--pairing-tolerance-ms",
                ms,
                "must be ≥ 0",
            ));
        }
        None if csv_log::is_csv(path) => 0,
        None => desc.log.pairing_tolerance_ns,
    };
    let input_error = |source| LogError::Input {
        path: path.to_path_buf(),
        source: Box::new(source),
    };
    let mut notes = Vec::new();
    let file = if csv_log::is_csv(path) {
        let topic = topics.first().map_or("/joint_states", String::as_str);
        let (temp, csv) = csv_log::csv_as_mcap(path, desc, &map, (topic, &gt_topic))?;
        notes = csv.warnings(path);
        McapFile::from_file(path.to_path_buf(), &temp).map_err(input_error)?
    } else {
        McapFile::open(path).map_err(input_error)?
    };
    let mut input = LogInput::new(map, topics, gt_topic.clone(), tolerance_ns);
    if let Some(imu) = desc.imu_topic() {
        input.read_imu(imu);
    }
    if let Some(tilt) = desc.tilt_topic() {
        input.read_tilt(tilt);
    }
    if discover {
        input.discover(summary_channels(file.bytes()).as_deref());
    }
    Ok(OpenedLog {
        file,
        input,
        gt_topic,
        tolerance_ns,
        notes,
    })
}

/// Per input channel: what it is to us.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Measurements,
    Json,
    Truth,
    Imu,
    Other,
}

impl Role {
    fn name(self) -> &'static str {
        match self {
            Role::Measurements | Role::Json => "measurements",
            Role::Truth => "ground truth",
            Role::Imu => "attitude",
            Role::Other => "other",
        }
    }
}

/// How measurement topics that are not configured are found.
enum Discovery {
    /// Only the configured topics.
    Off,
    /// The summary's JointState / CableSample topics (none of the configured ones is there).
    Topics(Vec<String>),
    /// No summary: such channels met before any configured one.
    UntilConfigured,
}

/// Whether a channel carries cable measurements by its schema and encoding.
fn measurement_role(schema: &str, encoding: &str) -> Option<Role> {
    if encoding == ros2::MESSAGE_ENCODING && ros2::is_type::<JointState>(schema) {
        Some(Role::Measurements)
    } else if encoding == JSON_MESSAGE_ENCODING && schema == JSON_SAMPLE_SCHEMA_NAME {
        Some(Role::Json)
    } else {
        None
    }
}

/// Most distinct joint names kept for the counts.
const MAX_JOINT_NAMES: usize = 4096;

/// The decoded-name cache of a JointState channel.
#[derive(Default)]
struct NameCache {
    raw: Vec<u8>,
    slots: Vec<Option<usize>>,
}

/// The measurement and ground-truth reader of one log.
pub struct LogInput {
    map: JointMap,
    topics: Vec<String>,
    gt_topic: String,
    m: usize,
    pub counts: InputCounts,
    /// Ground truth read since [`LogInput::take_truth`] was last called, in read order.
    truth: Vec<(u64, [f64; 3])>,
    unknown: BTreeSet<String>,
    joint_names: HashSet<String>,
    used_names: HashSet<String>,
    /// Per channel ID: its role and its entry in `counts.channels`.
    roles: HashMap<u16, (Role, usize)>,
    discovery: Discovery,
    configured_seen: bool,
    caches: HashMap<u16, NameCache>,
    seen_topics: HashSet<String>,
    pairer: Pairer,
    /// The Imu reader, when the robot reads one: samples wait in it for their attitude.
    imu: Option<ImuPairing>,
    /// The inclinometer's reader, when the robot reads one: samples then wait in it for
    /// their tilt.
    tilt: Option<ImuPairing>,
    ready: Vec<Partial>,
    last_t: Option<u64>,
}

impl LogInput {
    /// A reader of the measurement `topics` (mapped by `map`) and of the ground-truth topic;
    /// messages within `tolerance_ns` are paired.
    pub fn new(map: JointMap, topics: Vec<String>, gt_topic: String, tolerance_ns: u64) -> Self {
        let m = map.cables;
        let pairer = Pairer::new(tolerance_ns, map.expected.clone());
        let counts = InputCounts {
            values_per_slot: vec![0; 3 * m],
            ..InputCounts::default()
        };
        LogInput {
            map,
            topics,
            gt_topic,
            m,
            counts,
            truth: Vec::new(),
            unknown: BTreeSet::new(),
            joint_names: HashSet::new(),
            used_names: HashSet::new(),
            roles: HashMap::new(),
            discovery: Discovery::Off,
            configured_seen: false,
            caches: HashMap::new(),
            seen_topics: HashSet::new(),
            pairer,
            imu: None,
            tilt: None,
            ready: Vec::new(),
            last_t: None,
        }
    }

    /// Reads the platform's orientation from the `sensor_msgs/msg/Imu` messages on `topic`:
    /// each sample then gets the one nearest to it in time within the pairing tolerance.
    pub fn read_imu(&mut self, topic: &str) {
        let tol = self.pairer.tolerance_ns();
        let window = self.pairer.window_ns();
        self.imu = Some(ImuPairing::new(
            topic.to_string(),
            Reads::Attitude,
            tol,
            window,
        ));
    }

    /// Reads the inclinometer's roll and pitch from the orientations of the
    /// `sensor_msgs/msg/Imu` messages on `topic` (the attitude's topic too, if it is the
    /// same), paired with the samples as the attitude is.
    pub fn read_tilt(&mut self, topic: &str) {
        let tol = self.pairer.tolerance_ns();
        let window = self.pairer.window_ns();
        self.tilt = Some(ImuPairing::new(topic.to_string(), Reads::Tilt, tol, window));
    }

    /// The configured measurement topics.
    pub fn topics(&self) -> &[String] {
        &self.topics
    }

    /// Turns on the discovery of measurement channels by schema (see [`open_log`]), from
    /// the file's summary channels if it has a summary.
    pub fn discover(&mut self, summary: Option<&[SummaryChannel]>) {
        self.discovery = match summary {
            None => Discovery::UntilConfigured,
            Some(chs) if chs.iter().any(|c| self.topics.contains(&c.topic)) => Discovery::Off,
            Some(chs) => {
                let mut topics: Vec<String> = chs
                    .iter()
                    .filter(|c| measurement_role(&c.schema, &c.message_encoding).is_some())
                    .map(|c| c.topic.clone())
                    .collect();
                topics.sort();
                topics.dedup();
                Discovery::Topics(topics)
            }
        };
    }

    /// A channel, the first time it is seen.
    pub fn channel(&mut self, c: &Channel<'_>) {
        self.seen_topics.insert(c.topic.clone());
        let schema = c.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
        let encoding = c.message_encoding.as_str();
        let role = if self.topics.contains(&c.topic) {
            self.configured_seen = true;
            measurement_role(schema, encoding)
                .or_else(|| (encoding == JSON_MESSAGE_ENCODING).then_some(Role::Json))
                .unwrap_or_else(|| {
                    self.counts.unusable_channels.push(format!(
                        "{} ({} / {encoding})",
                        c.topic,
                        if schema.is_empty() {
                            "no schema"
                        } else {
                            schema
                        },
                    ));
                    Role::Other
                })
        } else if let Some(imu) = [&self.imu, &self.tilt]
            .into_iter()
            .flatten()
            .filter_map(|i| i.counts.topic.as_ref())
            .find(|t| **t == c.topic)
        {
            if encoding == ros2::MESSAGE_ENCODING && ros2::is_type::<Imu>(schema) {
                Role::Imu
            } else {
                self.counts.unusable_channels.push(format!(
                    "{imu} ({} / {encoding}; not sensor_msgs/msg/Imu)",
                    if schema.is_empty() {
                        "no schema"
                    } else {
                        schema
                    },
                ));
                Role::Other
            }
        } else if c.topic == self.gt_topic
            && encoding == ros2::MESSAGE_ENCODING
            && ros2::is_type::<PoseStamped>(schema)
        {
            Role::Truth
        } else {
            self.discovered(&c.topic, schema, encoding)
                .unwrap_or(Role::Other)
        };
        self.counts.channels.push(ChannelCount {
            topic: c.topic.clone(),
            schema: schema.to_string(),
            message_encoding: encoding.to_string(),
            messages: 0,
            role: role.name(),
        });
        self.roles
            .insert(c.id, (role, self.counts.channels.len() - 1));
    }

    /// The role of a channel on a topic that is not configured, by discovery.
    fn discovered(&mut self, topic: &str, schema: &str, encoding: &str) -> Option<Role> {
        let found = match &self.discovery {
            Discovery::Off => false,
            Discovery::Topics(t) => t.iter().any(|t| t == topic),
            Discovery::UntilConfigured => !self.configured_seen,
        };
        let role = measurement_role(schema, encoding).filter(|_| found)?;
        if !self.counts.discovered_topics.iter().any(|t| t == topic) {
            self.counts.discovered_topics.push(topic.to_string());
        }
        Some(role)
    }

    /// A message (counted); the samples it completes are appended to `out`.
    pub fn message(&mut self, msg: &Message<'_>, out: &mut Vec<Partial>) {
        self.counts.messages += 1;
        self.decode(msg);
        self.drain(out, true);
    }

    fn decode(&mut self, msg: &Message<'_>) {
        let m = self.m;
        let counts = &mut self.counts;
        let role = match self.roles.get(&msg.channel.id) {
            Some(&(role, i)) => {
                counts.channels[i].messages += 1;
                role
            }
            None => Role::Other,
        };
        match role {
            Role::Other => {}
            Role::Imu => {
                for reader in [&mut self.imu, &mut self.tilt].into_iter().flatten() {
                    if reader.counts.topic.as_deref() == Some(msg.channel.topic.as_str()) {
                        reader.message(&msg.data, msg.log_time);
                    }
                }
            }
            Role::Truth => match ros2::decode::<PoseStamped>(&msg.data) {
                Ok(p) => {
                    counts.ground_truth_messages += 1;
                    let t = p.header.time_or(msg.log_time);
                    let q = p.pose.position;
                    self.truth.push((t, [q.x, q.y, q.z]));
                }
                Err(_) => counts.undecodable_messages += 1,
            },
            Role::Measurements => {
                let view = match read_joint_state(&msg.data) {
                    Ok(v) => v,
                    Err(_) => {
                        counts.undecodable_messages += 1;
                        return;
                    }
                };
                let cache = self.caches.entry(msg.channel.id).or_default();
                if cache.raw != view.names_raw {
                    let names = match view.names() {
                        Ok(nm) => nm,
                        Err(_) => {
                            counts.undecodable_messages += 1;
                            return;
                        }
                    };
                    let (slots, _) = self.map.resolve(&names);
                    for (nm, s) in names.iter().zip(&slots) {
                        if s.is_none() && self.unknown.len() < 100 {
                            self.unknown.insert(nm.clone());
                        }
                        if self.joint_names.len() < MAX_JOINT_NAMES {
                            self.joint_names.insert(nm.clone());
                        }
                        if s.is_some_and(|s| self.map.expected[s]) {
                            self.used_names.insert(nm.clone());
                        }
                    }
                    cache.raw = view.names_raw.to_vec();
                    cache.slots = slots;
                }
                counts.measurement_messages += 1;
                if view.positions.len() != view.name_count {
                    counts.joint_count_mismatches += 1;
                }
                let t = view.stamp_ns.unwrap_or(msg.log_time);
                let mut p = Partial::new(t, msg.log_time, m);
                for (s, v) in cache.slots.iter().zip(&view.positions) {
                    if let Some(s) = *s {
                        p.given[s] = true;
                        if v.is_finite() {
                            p.values[s] = *v;
                        } else {
                            counts.nan_values += 1;
                        }
                    }
                }
                // A message of none of the robot's joints (another device on the topic) is
                // no sample.
                if p.given.contains(&true) {
                    self.pairer.push(p, &mut self.ready);
                }
            }
            Role::Json => {
                let j: JsonSample = match serde_json::from_slice(&msg.data) {
                    Ok(j) => j,
                    Err(_) => {
                        counts.undecodable_messages += 1;
                        return;
                    }
                };
                counts.measurement_messages += 1;
                let (p, issues) = j.to_partial(msg.log_time, m);
                counts.joint_count_mismatches += u64::from(issues.wrong_lengths);
                counts.nan_values += issues.nan_values;
                counts.invalid_attitudes += u64::from(issues.invalid_attitude);
                counts.invalid_tilts += u64::from(issues.invalid_tilt);
                self.pairer.push(p, &mut self.ready);
            }
        }
    }

    /// Moves the ready samples to `out`, counting them (and, while reading, the
    /// out-of-order ones).
    fn drain(&mut self, out: &mut Vec<Partial>, order: bool) {
        // Attitude, then tilt: each holds the samples until its readings around them are in.
        for reader in [&mut self.imu, &mut self.tilt].into_iter().flatten() {
            for p in self.ready.drain(..) {
                reader.hold(p);
            }
            reader.release(&mut self.ready, !order);
        }
        for p in self.ready.drain(..) {
            if order {
                if self.last_t.is_some_and(|l| p.t < l) {
                    self.counts.out_of_order_samples += 1;
                }
                self.last_t = Some(self.last_t.map_or(p.t, |l| l.max(p.t)));
            }
            self.counts.missing_measurements += p
                .given
                .iter()
                .zip(&self.map.expected)
                .filter(|(g, e)| **e && !**g)
                .count() as u64;
            for ((n, g), v) in self
                .counts
                .values_per_slot
                .iter_mut()
                .zip(&p.given)
                .zip(&p.values)
            {
                *n += u64::from(*g && v.is_finite());
            }
            self.counts.samples += 1;
            out.push(p);
        }
    }

    /// Moves out the ground truth read since the previous call, in read order.
    pub fn take_truth(&mut self) -> Vec<(u64, [f64; 3])> {
        std::mem::take(&mut self.truth)
    }

    /// The end of the input: the pending samples go to `out`; the counts are completed.
    pub fn finish(&mut self, out: &mut Vec<Partial>) {
        self.pairer.finish(&mut self.ready);
        self.drain(out, false);
        self.counts.incomplete_samples = self.pairer.incomplete;
        if let Some(imu) = &self.imu {
            self.counts.imu = imu.counts.clone();
        }
        if let Some(tilt) = &self.tilt {
            self.counts.tilt = tilt.counts.clone();
        }
        self.counts.paired_messages = self.pairer.merged;
        self.counts.unknown_joints = std::mem::take(&mut self.unknown).into_iter().collect();
        self.counts.joint_names = self.joint_names.len() as u64;
        self.counts.joint_names_used = self.used_names.len() as u64;
        let mut names: Vec<String> = self.joint_names.iter().cloned().collect();
        names.sort();
        self.counts.joint_name_list = names;
        self.counts.expected_slots = self.map.expected.clone();
        self.counts.expected_joints = (0..self.map.expected.len())
            .filter(|&s| self.map.expected[s])
            .filter_map(|s| self.map.name_of(s).map(str::to_string))
            .collect();
        self.counts.missing_topics = self
            .topics
            .iter()
            .filter(|t| !self.seen_topics.contains(*t))
            .cloned()
            .collect();
    }
}
