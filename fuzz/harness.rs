//! What each fuzz target does with its input, shared by the `cargo fuzz` targets
//! (`fuzz_targets/*.rs`) and the stable replay of the corpora and regression inputs
//! (`crates/cdpm-log/tests/fuzz_replay.rs`, which includes this file by path).
//!
//! Every function must return without panicking, hanging or allocating without bound,
//! whatever the bytes: an error for the user is an `Err` value, never a panic.

#![allow(dead_code)]

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::sync::Arc;

use cdpm_analysis::robot_file::{AngleUnit, CsvColumns, LengthUnit, TimeUnit};
use cdpm_analysis::{DynRobot, RobotDescription};
use cdpm_log::fuzzing::{
    JSON_SAMPLE_SCHEMA_NAME, JointMap, JointPatterns, LogInput, csv_bytes_as_mcap, read_joint_state,
};
use cdpm_log::mcap_io::{McapEvent, McapWalker, scan, summary_channels, summary_max_ids};
use cdpm_log::robot::{COGIRO_TOML, FOUR_CABLE_PULLEYS_TOML};
use cdpm_log::ros2::{self, JointState, PoseStamped, Ros2Message};
use mcap::{Channel, Message, Schema};

/// What a target does with one input.
pub type Target = fn(&[u8]);

/// The targets, by name (the corpus and regression folders are named the same).
pub const TARGETS: &[(&str, Target)] = &[
    ("mcap_file", mcap_file),
    ("mcap_chunk", mcap_chunk),
    ("joint_state", joint_state),
    ("json_sample", json_sample),
    ("robot_file", robot_file),
    ("csv_log", csv_log),
];

/// The reader of `fuse` and `calibrate` for the CoGiRo robot, as `open_log` builds it with
/// the default topics and joint names.
fn cogiro_input() -> LogInput {
    let desc = RobotDescription::from_toml_str(COGIRO_TOML, "builtin:cogiro").expect("builtin");
    let map = JointMap::new(&desc, &JointPatterns::default());
    LogInput::new(
        map,
        desc.log.joint_states.clone(),
        desc.log.ground_truth.clone(),
        desc.log.pairing_tolerance_ns,
    )
}

/// A whole MCAP file: the walker (as `fuse` runs it, with chunk ends), the measurement and
/// ground-truth reader on every message, the summary readers, and `info`'s statistics.
pub fn mcap_file(data: &[u8]) {
    let mut input = cogiro_input();
    input.discover(summary_channels(data).as_deref());
    let _ = summary_max_ids(data);
    let mut out = Vec::new();
    for event in McapWalker::new(data).with_chunk_ends() {
        match event {
            Ok(McapEvent::Channel(c)) => input.channel(&c),
            Ok(McapEvent::Message(m)) => input.message(&m, &mut out),
            Ok(_) => {}
            Err(e) => {
                let _ = e.to_string();
            }
        }
        let _ = input.take_truth();
        out.clear();
    }
    input.finish(&mut out);
    let stats = scan(data);
    if let Some(e) = &stats.error {
        let _ = e.to_string();
    }
}

/// `data` as the records of one chunk in an otherwise well-formed file, so that mutations
/// reach the chunk's record decoders instead of the file's framing. The first byte chooses
/// the chunk's compression: none, or zstd / lz4 applied here (then the size and CRC match
/// and the decompressed records are what is fuzzed), or `data` itself declared zstd or lz4
/// (the decompressors on arbitrary bytes).
pub fn mcap_chunk(data: &[u8]) {
    let Some((&mode, records)) = data.split_first() else {
        return;
    };
    let known = records.len() as u64;
    let (compression, payload, size) = match mode % 5 {
        0 => ("", records.to_vec(), known),
        1 => match zstd::bulk::compress(records, 1) {
            Ok(c) => ("zstd", c, known),
            Err(_) => return,
        },
        2 => ("lz4", lz4_compress(records), known),
        3 => ("zstd", records.to_vec(), declared_size(records)),
        _ => ("lz4", records.to_vec(), declared_size(records)),
    };
    // The CRC of the records when they are known and the high bit is clear; else 0 (the
    // reader then does not check it).
    let crc = if mode % 5 < 3 && mode & 0x80 == 0 {
        crc32fast::hash(records)
    } else {
        0
    };
    mcap_file(&file_with_chunk(compression, &payload, size, crc));
}

/// A declared uncompressed size from the data's first bytes, kept below 16 MiB.
fn declared_size(records: &[u8]) -> u64 {
    let mut b = [0u8; 4];
    for (d, s) in b.iter_mut().zip(records) {
        *d = *s;
    }
    u64::from(u32::from_le_bytes(b) & 0x00ff_ffff)
}

fn lz4_compress(records: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut enc = lz4::EncoderBuilder::new()
        .build(Vec::new())
        .expect("lz4 encoder");
    enc.write_all(records).expect("lz4 into memory");
    let (out, result) = enc.finish();
    result.expect("lz4 finish");
    out
}

fn record(out: &mut Vec<u8>, opcode: u8, body: &[u8]) {
    out.push(opcode);
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(body);
}

fn string(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// Magic, header, one chunk, data end, footer without summary, magic.
pub fn file_with_chunk(compression: &str, payload: &[u8], size: u64, crc: u32) -> Vec<u8> {
    let mut f = mcap::MAGIC.to_vec();
    let mut header = Vec::new();
    string(&mut header, "");
    string(&mut header, "cdpm-fuzz");
    record(&mut f, 0x01, &header);
    let mut chunk = Vec::new();
    chunk.extend_from_slice(&0u64.to_le_bytes());
    chunk.extend_from_slice(&u64::MAX.to_le_bytes());
    chunk.extend_from_slice(&size.to_le_bytes());
    chunk.extend_from_slice(&crc.to_le_bytes());
    string(&mut chunk, compression);
    chunk.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    chunk.extend_from_slice(payload);
    record(&mut f, 0x06, &chunk);
    record(&mut f, 0x0f, &0u32.to_le_bytes());
    let mut footer = Vec::new();
    footer.extend_from_slice(&[0u8; 20]);
    record(&mut f, 0x02, &footer);
    f.extend_from_slice(mcap::MAGIC);
    f
}

/// A channel of the CoGiRo reader's measurement topic, with `schema` and `encoding`.
fn measurement_channel(
    schema: &str,
    encoding: &str,
    schema_encoding: &str,
) -> Arc<Channel<'static>> {
    Arc::new(Channel {
        id: 1,
        topic: "/joint_states".into(),
        schema: Some(Arc::new(Schema {
            id: 1,
            name: schema.into(),
            encoding: schema_encoding.into(),
            data: Cow::Borrowed(&[]),
        })),
        message_encoding: encoding.into(),
        metadata: BTreeMap::new(),
    })
}

/// Splits `data` into messages: each a 2-byte length and a 1-byte log-time step, then its
/// bytes (the last one takes what is left), and hands them to the reader on `channel`.
fn messages_on(channel: Arc<Channel<'static>>, data: &[u8], each: impl Fn(&[u8])) {
    let mut input = cogiro_input();
    input.channel(&channel);
    let mut out = Vec::new();
    let mut rest = data;
    let mut log_time = 1_000_000_000u64;
    while !rest.is_empty() {
        let (len, step, body) = match rest {
            [a, b, s, body @ ..] => (usize::from(u16::from_le_bytes([*a, *b])), *s, body),
            _ => (rest.len(), 0, rest),
        };
        let (msg, next) = body.split_at(len.min(body.len()));
        each(msg);
        log_time += u64::from(step) * 100_000;
        let m = Message {
            channel: channel.clone(),
            sequence: 0,
            log_time,
            publish_time: log_time,
            data: Cow::Borrowed(msg),
        };
        input.message(&m, &mut out);
        out.clear();
        rest = next;
    }
    input.finish(&mut out);
}

/// CDR `sensor_msgs/msg/JointState` messages: cdpm's zero-copy reader, the serde decoder, and
/// the measurement reader of `fuse` (name mapping, pairing) on a JointState channel; each
/// message's bytes are also decoded as the ground truth's `PoseStamped`.
pub fn joint_state(data: &[u8]) {
    let channel = measurement_channel(<JointState as Ros2Message>::TYPE_NAME, "cdr", "ros2msg");
    messages_on(channel, data, |msg| {
        if let Ok(v) = read_joint_state(msg) {
            let _ = v.names();
        }
        let _ = ros2::decode::<JointState>(msg);
        let _ = ros2::decode::<PoseStamped>(msg);
    });
}

/// JSON `cdpm.CableSample` messages through the measurement reader of `fuse`.
pub fn json_sample(data: &[u8]) {
    let channel = measurement_channel(JSON_SAMPLE_SCHEMA_NAME, "json", "jsonschema");
    messages_on(channel, data, |_| {});
}

/// A robot file: the first byte chooses TOML (even) or JSON (odd). A file that loads is
/// also checked as `--robot` does, and its model evaluated at its default start pose.
pub fn robot_file(data: &[u8]) {
    let Some((&kind, text)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(text) else {
        return;
    };
    let desc = if kind % 2 == 0 {
        RobotDescription::from_toml_str(text, "fuzz.toml")
    } else {
        RobotDescription::from_json_str(text, "fuzz.json")
    };
    let desc = match desc {
        Ok(d) => d,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let Ok(robot) = DynRobot::new(desc) else {
        return;
    };
    let pose = robot.default_initial_pose();
    let _ = robot.measure(&pose);
    let _ = robot.anchor_frames();
}

/// A CSV log, read as `fuse` reads one into MCAP, and that MCAP through `fuse`'s reader.
/// The first byte chooses the robot (bit 0: CoGiRo, or the four-cable robot with an attitude
/// sensor), the time unit (bits 1–2), mm and degrees (bit 3) and a tab delimiter (bit 4).
pub fn csv_log(data: &[u8]) {
    let Some((&mode, text)) = data.split_first() else {
        return;
    };
    let (toml, name) = if mode & 1 == 0 {
        (COGIRO_TOML, "builtin:cogiro")
    } else {
        (FOUR_CABLE_PULLEYS_TOML, "builtin:four_cable_pulleys")
    };
    let mut desc = RobotDescription::from_toml_str(toml, name).expect("builtin");
    let units = [TimeUnit::S, TimeUnit::Ms, TimeUnit::Us, TimeUnit::Ns];
    let mm_deg = mode & 8 != 0;
    let cols = CsvColumns {
        time_unit: units[usize::from(mode >> 1 & 3)],
        length_unit: if mm_deg {
            LengthUnit::Mm
        } else {
            LengthUnit::M
        },
        angle_unit: if mm_deg {
            AngleUnit::Deg
        } else {
            AngleUnit::Rad
        },
        delimiter: if mode & 16 != 0 { '\t' } else { ',' },
        ..CsvColumns::default()
    };
    desc.log.csv = Some(cols);
    let map = JointMap::new(&desc, &JointPatterns::default());
    let topics = ("/joint_states", desc.log.ground_truth.as_str());
    let out = std::io::Cursor::new(Vec::new());
    let path = std::path::Path::new("fuzz.csv");
    match csv_bytes_as_mcap(text, path, &desc, &map, topics, out) {
        Ok((mcap, notes)) => {
            let _ = notes.warnings(path);
            let mut input = LogInput::new(
                map,
                vec!["/joint_states".to_string()],
                desc.log.ground_truth.clone(),
                0,
            );
            if let Some(imu) = desc.imu_topic() {
                input.read_imu(imu);
            }
            if let Some(tilt) = desc.tilt_topic() {
                input.read_tilt(tilt);
            }
            let bytes = mcap.into_inner();
            let mut out = Vec::new();
            for event in McapWalker::new(&bytes) {
                match event {
                    Ok(McapEvent::Channel(c)) => input.channel(&c),
                    Ok(McapEvent::Message(m)) => input.message(&m, &mut out),
                    Ok(_) => {}
                    // What the converter writes must read back.
                    Err(e) => panic!("the MCAP of a CSV log does not read back: {e}"),
                }
                let _ = input.take_truth();
                out.clear();
            }
            input.finish(&mut out);
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
}
