//! `cdpm info`: what an MCAP file holds, and what cdpm can use from it.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use serde::Serialize;

use crate::error::{CliError, LogError, print_stdout};
use cdpm_log::format;
use cdpm_log::input::read_joint_state;
use cdpm_log::joint_names::JointPatternArgs;
use cdpm_log::joint_names::JointPatterns;
use cdpm_log::mcap_io::{ChannelStats, FileStats, McapFile, scan};
use cdpm_log::ros2::{self, JointState, PoseStamped};

/// Help text after the options.
pub const AFTER_HELP: &str = "\
The whole file is read once (every chunk decompressed, so damage anywhere is found); only the \
first message of each JointState and PoseStamped channel is decoded. Messages are taken in file \
order; times are log times.

Exit codes:
  0  the file was read completely
  1  the file is unreadable, truncated or corrupt: what could be read is printed first, then
     the error (byte offset, last good log time) on stderr
  2  usage error (bad arguments)";

/// Arguments of `cdpm info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The MCAP file (a ROS 2 bag's .mcap, a Foxglove recording, a cdpm output).
    #[arg(value_name = "INPUT.mcap")]
    pub input: PathBuf,
    /// Topic of the ground-truth poses (geometry_msgs/msg/PoseStamped).
    #[arg(long, value_name = "TOPIC", default_value = "/ground_truth")]
    pub ground_truth: String,
    #[command(flatten)]
    pub joints: JointPatternArgs,
    /// Output format: text for people, json for scripts.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Text,
    Json,
}

/// Runs `cdpm info`.
pub fn run(args: &InfoArgs) -> Result<(), CliError> {
    let patterns = args.joints.patterns()?;
    let file = McapFile::open(&args.input).map_err(|source| LogError::Input {
        path: args.input.clone(),
        source: Box::new(source),
    })?;
    let mut stats = scan(file.bytes());
    let report = InfoReport::new(
        &args.input,
        file.bytes().len() as u64,
        &stats,
        &patterns,
        args,
    );
    let text = match args.format {
        Format::Text => report.to_text(),
        Format::Json => {
            let mut s = serde_json::to_string_pretty(&report).expect("the report serialises");
            s.push('\n');
            s
        }
    };
    print_stdout(&text)?;
    match stats.error.take() {
        Some(source) => Err(CliError::Log(LogError::Input {
            path: args.input.clone(),
            source: Box::new(source),
        })),
        None => Ok(()),
    }
}

/// Everything `cdpm info` prints (the JSON output is this, serialised).
#[derive(Debug, Serialize)]
pub struct InfoReport {
    pub file: String,
    pub size_bytes: u64,
    pub profile: Option<String>,
    pub library: Option<String>,
    pub message_count: u64,
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    pub channels: Vec<ChannelReport>,
    pub usable: Usable,
    /// Set when the file could not be read to the end.
    pub error: Option<String>,
    /// Byte offset where reading stopped.
    pub error_offset: Option<u64>,
    /// The file ends early (rather than holding bad bytes).
    pub truncated: bool,
    /// The damage is only in the summary section: every message was read.
    pub damage_in_summary_only: bool,
}

/// One channel.
#[derive(Debug, Serialize)]
pub struct ChannelReport {
    pub id: u16,
    pub topic: String,
    pub schema: Option<String>,
    pub schema_encoding: Option<String>,
    pub message_encoding: String,
    pub message_count: u64,
    pub first_ns: Option<u64>,
    pub last_ns: Option<u64>,
    pub rate_hz: Option<f64>,
    pub out_of_order: u64,
}

/// What cdpm can use.
#[derive(Debug, Serialize)]
pub struct Usable {
    pub joint_states: Vec<JointStateUse>,
    pub ground_truth: Vec<GroundTruthUse>,
    /// The topic looked for as ground truth, and whether it is there and usable.
    pub ground_truth_topic: String,
    pub ground_truth_found: bool,
}

/// A `sensor_msgs/msg/JointState` channel.
#[derive(Debug, Serialize)]
pub struct JointStateUse {
    pub topic: String,
    pub message_count: u64,
    /// Joint names of the first message.
    pub joints: Vec<String>,
    pub cables: Vec<CableUse>,
    pub cable_count: usize,
    pub missing_cables: Vec<u32>,
    pub unmatched_joints: Vec<String>,
    /// Why (part of) the channel cannot be used.
    pub problems: Vec<String>,
}

/// One cable found in a JointState channel.
#[derive(Debug, Serialize)]
pub struct CableUse {
    pub cable: u32,
    pub length: bool,
    pub theta: bool,
    pub phi: bool,
}

/// A `geometry_msgs/msg/PoseStamped` channel.
#[derive(Debug, Serialize)]
pub struct GroundTruthUse {
    pub topic: String,
    pub message_count: u64,
    pub frame_id: Option<String>,
    pub is_default_topic: bool,
    pub problems: Vec<String>,
}

impl InfoReport {
    fn new(
        path: &std::path::Path,
        size: u64,
        stats: &FileStats,
        patterns: &JointPatterns,
        args: &InfoArgs,
    ) -> Self {
        let channels = stats
            .channels
            .iter()
            .map(|c| ChannelReport {
                id: c.id,
                topic: c.topic.clone(),
                schema: c.schema_name.clone(),
                schema_encoding: c.schema_encoding.clone(),
                message_encoding: c.message_encoding.clone(),
                message_count: c.message_count,
                first_ns: c.first_log_time,
                last_ns: c.last_log_time,
                rate_hz: c.rate_hz(),
                out_of_order: c.out_of_order,
            })
            .collect();
        let joint_states: Vec<JointStateUse> = stats
            .channels
            .iter()
            .filter(|c| {
                c.schema_name
                    .as_deref()
                    .is_some_and(ros2::is_type::<JointState>)
            })
            .map(|c| joint_state_use(c, patterns))
            .collect();
        let ground_truth: Vec<GroundTruthUse> = stats
            .channels
            .iter()
            .filter(|c| {
                c.schema_name
                    .as_deref()
                    .is_some_and(ros2::is_type::<PoseStamped>)
            })
            .map(|c| ground_truth_use(c, &args.ground_truth))
            .collect();
        let ground_truth_found = ground_truth
            .iter()
            .any(|g| g.is_default_topic && g.problems.is_empty() && g.message_count > 0);
        Self {
            file: path.display().to_string(),
            size_bytes: size,
            profile: stats.header.as_ref().map(|h| h.profile.clone()),
            library: stats.header.as_ref().map(|h| h.library.clone()),
            message_count: stats.message_count,
            start_ns: stats.first_log_time,
            end_ns: stats.last_log_time,
            channels,
            usable: Usable {
                joint_states,
                ground_truth,
                ground_truth_topic: args.ground_truth.clone(),
                ground_truth_found,
            },
            error: stats.error.as_ref().map(|e| e.to_string()),
            error_offset: stats.error.as_ref().map(|e| e.offset),
            truncated: stats.error.as_ref().is_some_and(|e| e.is_truncation()),
            damage_in_summary_only: stats.error.as_ref().is_some_and(|e| e.in_summary),
        }
    }

    /// The human-readable form.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        self.header_text(&mut s);
        self.channels_text(&mut s);
        self.joint_states_text(&mut s);
        self.ground_truth_text(&mut s);
        s
    }

    /// File, profile, library, message count and time range, damage.
    fn header_text(&self, s: &mut String) {
        let line = |s: &mut String, k: &str, v: &str| s.push_str(&format!("{k:<10}{v}\n"));
        line(
            s,
            "file:",
            &format!("{} ({})", self.file, format::bytes(self.size_bytes)),
        );
        let or_none = |v: &Option<String>| match v.as_deref() {
            None => "(no header)".to_string(),
            Some("") => "(empty)".to_string(),
            Some(v) => v.to_string(),
        };
        line(s, "profile:", &or_none(&self.profile));
        line(s, "library:", &or_none(&self.library));
        let range = match (self.start_ns, self.end_ns) {
            (Some(a), Some(b)) => format!(
                ", {} to {} ({})",
                format::utc(a),
                format::utc(b),
                format::seconds(b - a)
            ),
            _ => String::new(),
        };
        line(
            s,
            "messages:",
            &format!(
                "{} in {} channels{range}",
                self.message_count,
                self.channels.len()
            ),
        );
        if let Some(offset) = self.error_offset {
            let what = if self.damage_in_summary_only {
                "in the summary section, after all messages"
            } else if self.truncated {
                "truncated: what follows is what comes before"
            } else {
                "corrupt: what follows is what comes before"
            };
            let v = format!("at byte {offset}, {what} (the error is on stderr)");
            line(s, "damaged:", &v);
        }
    }

    /// The channel table.
    fn channels_text(&self, s: &mut String) {
        s.push_str("\nchannels:\n");
        if self.channels.is_empty() {
            s.push_str("  (none)\n");
        } else {
            let start = self.start_ns.unwrap_or(0);
            let rel = |t: Option<u64>| {
                t.map_or("-".into(), |t| format!("+{:.3}", (t - start) as f64 * 1e-9))
            };
            let rows: Vec<Vec<String>> = self
                .channels
                .iter()
                .map(|c| {
                    vec![
                        c.id.to_string(),
                        c.topic.clone(),
                        c.schema.clone().unwrap_or_else(|| "(no schema)".into()),
                        format!(
                            "{}/{}",
                            c.schema_encoding.as_deref().unwrap_or("-"),
                            c.message_encoding
                        ),
                        c.message_count.to_string(),
                        rel(c.first_ns),
                        rel(c.last_ns),
                        c.rate_hz.map_or("-".into(), |r| format!("{r:.2}")),
                    ]
                })
                .collect();
            let header = [
                "id",
                "topic",
                "schema",
                "encoding",
                "messages",
                "first (s)",
                "last (s)",
                "rate (Hz)",
            ];
            s.push_str(&format::table("  ", &header, &rows));
            for c in self.channels.iter().filter(|c| c.out_of_order > 0) {
                s.push_str(&format!(
                    "  note: {} has {} messages whose log time steps back\n",
                    c.topic, c.out_of_order
                ));
            }
        }
    }

    /// The JointState channels and the cables they measure.
    fn joint_states_text(&self, s: &mut String) {
        s.push_str("\nwhat cdpm can use:\n");
        s.push_str("  cable measurements (sensor_msgs/msg/JointState):\n");
        if self.usable.joint_states.is_empty() {
            s.push_str("    none: no JointState channel\n");
        }
        for j in &self.usable.joint_states {
            let cables: Vec<String> = j
                .cables
                .iter()
                .map(|c| {
                    let mut m = Vec::new();
                    c.length.then(|| m.push("length"));
                    c.theta.then(|| m.push("theta"));
                    c.phi.then(|| m.push("phi"));
                    format!("cable{} {}", c.cable, m.join("+"))
                })
                .collect();
            s.push_str(&format!(
                "    {}: {} cables, {} messages\n",
                j.topic, j.cable_count, j.message_count
            ));
            if !cables.is_empty() {
                s.push_str(&format!("      {}\n", cables.join(", ")));
            }
            if !j.missing_cables.is_empty() {
                s.push_str(&format!(
                    "      missing cable numbers: {:?}\n",
                    j.missing_cables
                ));
            }
            if !j.unmatched_joints.is_empty() {
                s.push_str(&format!(
                    "      other joints: {}\n",
                    j.unmatched_joints.join(", ")
                ));
            }
            for p in &j.problems {
                s.push_str(&format!("      problem: {p}\n"));
            }
        }
    }

    /// The ground-truth channels.
    fn ground_truth_text(&self, s: &mut String) {
        s.push_str("  ground truth (geometry_msgs/msg/PoseStamped):\n");
        for g in &self.usable.ground_truth {
            let frame = g
                .frame_id
                .as_deref()
                .map_or(String::new(), |f| format!(", frame `{f}`"));
            let default = if g.is_default_topic {
                " (ground-truth topic)"
            } else {
                ""
            };
            s.push_str(&format!(
                "    {}{default}: {} messages{frame}\n",
                g.topic, g.message_count
            ));
            for p in &g.problems {
                s.push_str(&format!("      problem: {p}\n"));
            }
        }
        if !self.usable.ground_truth_found {
            s.push_str(&format!(
                "    no usable PoseStamped channel on `{}` (choose another with --ground-truth)\n",
                self.usable.ground_truth_topic
            ));
        }
    }
}

fn joint_state_use(c: &ChannelStats, patterns: &JointPatterns) -> JointStateUse {
    let mut problems = Vec::new();
    let mut joints = Vec::new();
    if c.message_encoding != ros2::MESSAGE_ENCODING {
        problems.push(format!(
            "message encoding is `{}`, cdpm reads only `cdr`",
            c.message_encoding
        ));
    } else if let Some(data) = &c.first_message {
        match read_joint_state(data).and_then(|v| Ok((v.names()?, v.positions.len()))) {
            Ok((names, positions)) => {
                if positions != names.len() {
                    problems.push(format!(
                        "the first message has {} names but {positions} positions",
                        names.len(),
                    ));
                }
                joints = names;
            }
            Err(e) => problems.push(format!("the first message does not decode: {e}")),
        }
    } else {
        problems.push("no message".into());
    }
    let map = patterns.match_names(&joints);
    if !map.duplicates.is_empty() {
        problems.push(format!(
            "duplicate joint names: {}",
            map.duplicates.join(", ")
        ));
    }
    if problems.is_empty() && map.cables.is_empty() {
        problems.push(format!(
            "no joint name matches `{}`, `{}` or `{}`",
            patterns.length, patterns.theta, patterns.phi
        ));
    }
    JointStateUse {
        topic: c.topic.clone(),
        message_count: c.message_count,
        cable_count: map.cables.len(),
        missing_cables: map.gaps(),
        cables: map
            .cables
            .iter()
            .map(|(&cable, j)| CableUse {
                cable,
                length: j.length.is_some(),
                theta: j.theta.is_some(),
                phi: j.phi.is_some(),
            })
            .collect(),
        unmatched_joints: map.unmatched,
        joints,
        problems,
    }
}

fn ground_truth_use(c: &ChannelStats, default_topic: &str) -> GroundTruthUse {
    let mut problems = Vec::new();
    let mut frame_id = None;
    if c.message_encoding != ros2::MESSAGE_ENCODING {
        problems.push(format!(
            "message encoding is `{}`, cdpm reads only `cdr`",
            c.message_encoding
        ));
    } else if let Some(data) = &c.first_message {
        match ros2::decode::<PoseStamped>(data) {
            Ok(msg) => frame_id = Some(msg.header.frame_id),
            Err(e) => problems.push(format!("the first message does not decode: {e}")),
        }
    }
    GroundTruthUse {
        topic: c.topic.clone(),
        message_count: c.message_count,
        frame_id,
        is_default_topic: c.topic == default_topic,
        problems,
    }
}
