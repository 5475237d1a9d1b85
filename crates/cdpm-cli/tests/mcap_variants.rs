//! Every shape of valid MCAP file: without summary, without chunks, with uncompressed or lz4
//! chunks, with record padding and private records, attachments and metadata, schemaless
//! channels, schema and channel records repeated, with and without message indexes and
//! statistics, and empty. Each is built from the messages of a simulated CoGiRo log (by the
//! mcap crate's writer where its options reach, by hand where they do not), then
//!
//! - `cdpm info` must read it completely (exit 0) and count, per channel, the messages that
//!   the mcap crate's own reader counts in the same file;
//! - `cdpm fuse` must process it (exit 0, a complete output with one pose per sample for
//!   every estimator), or, for the files without usable measurements, exit 1 with the
//!   documented "no cable measurement found" message and write nothing. Never a panic.

mod common;

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use common::{cdpm, code, listing, s, simulate, stderr, text};
use mcap::records::{self, Metadata};
use mcap::{Attachment, Channel, Message, Schema, WriteOptions};

const COGIRO: &str = "builtin:cogiro";
const SAMPLES: usize = 40;

/// One message of the source log, owned.
struct Msg {
    topic: String,
    schema_name: String,
    schema: Vec<u8>,
    encoding: String,
    log_time: u64,
    data: Vec<u8>,
}

/// The messages of a simulated CoGiRo log (JointState and ground truth), read by the mcap
/// crate.
fn source(dir: &Path) -> Vec<Msg> {
    let path = simulate(
        dir,
        "sim.mcap",
        COGIRO,
        &["--samples", &SAMPLES.to_string()],
    );
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().unwrap();
            Msg {
                topic: m.channel.topic.clone(),
                schema_name: schema.name.clone(),
                schema: schema.data.to_vec(),
                encoding: m.channel.message_encoding.clone(),
                log_time: m.log_time,
                data: m.data.to_vec(),
            }
        })
        .collect()
}

/// What goes into a file besides the source messages.
#[derive(Default, Clone, Copy)]
struct Extras {
    /// Attachments and metadata records before, between and after the messages.
    attachments_and_metadata: bool,
    /// A schemaless JSON channel with a few messages.
    schemaless_channel: bool,
    /// The measurements themselves on a schemaless channel (nothing usable for `fuse`).
    schemaless_measurements: bool,
    /// No messages at all.
    empty: bool,
}

/// The source messages written by the mcap crate with `opts`.
fn write(msgs: &[Msg], opts: WriteOptions, extras: Extras) -> Vec<u8> {
    let mut w = opts.create(Cursor::new(Vec::new())).unwrap();
    let mut channels: BTreeMap<String, Arc<Channel<'static>>> = BTreeMap::new();
    let attach = |w: &mut mcap::Writer<Cursor<Vec<u8>>>, i: u64| {
        w.attach(&Attachment {
            log_time: i,
            create_time: i,
            name: format!("calibration-{i}.yaml"),
            media_type: "application/yaml".into(),
            data: std::borrow::Cow::Owned(vec![b'x'; 100 + i as usize]),
        })
        .unwrap();
        w.write_metadata(&Metadata {
            name: format!("rosbag2-{i}"),
            metadata: BTreeMap::from([("serialized_bag_info".into(), "{}".into())]),
        })
        .unwrap();
    };
    if extras.attachments_and_metadata {
        attach(&mut w, 0);
    }
    let n = if extras.empty { 0 } else { msgs.len() };
    for (i, m) in msgs[..n].iter().enumerate() {
        let id = channels.len() as u16 + 1;
        let ch = channels.entry(m.topic.clone()).or_insert_with(|| {
            let schema = (!extras.schemaless_measurements).then(|| {
                Arc::new(Schema {
                    id,
                    name: m.schema_name.clone(),
                    encoding: "ros2msg".into(),
                    data: std::borrow::Cow::Owned(m.schema.clone()),
                })
            });
            Arc::new(Channel {
                id,
                topic: m.topic.clone(),
                schema,
                message_encoding: m.encoding.clone(),
                metadata: BTreeMap::new(),
            })
        });
        w.write(&Message {
            channel: ch.clone(),
            sequence: i as u32,
            log_time: m.log_time,
            publish_time: m.log_time,
            data: std::borrow::Cow::Borrowed(&m.data),
        })
        .unwrap();
        if extras.schemaless_channel && i % 10 == 0 {
            let id = channels.len() as u16 + 1;
            let notes = channels
                .entry("/notes".into())
                .or_insert_with(|| {
                    Arc::new(Channel {
                        id,
                        topic: "/notes".into(),
                        schema: None,
                        message_encoding: "json".into(),
                        metadata: BTreeMap::new(),
                    })
                })
                .clone();
            w.write(&Message {
                channel: notes,
                sequence: 0,
                log_time: m.log_time,
                publish_time: m.log_time,
                data: std::borrow::Cow::Borrowed(br#"{"note": "operator moved the platform"}"#),
            })
            .unwrap();
        }
        if extras.attachments_and_metadata && i == n / 2 {
            attach(&mut w, 1);
        }
    }
    if extras.attachments_and_metadata {
        attach(&mut w, 2);
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn opts() -> WriteOptions {
    WriteOptions::new().profile("ros2").library("cdpm-test")
}

/// Options that leave out the whole summary section.
fn no_summary(o: WriteOptions) -> WriteOptions {
    o.emit_summary_records(false)
        .emit_summary_offsets(false)
        .emit_statistics(false)
        .emit_chunk_indexes(false)
        .emit_attachment_indexes(false)
        .emit_metadata_indexes(false)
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

/// What the mcap crate's writer cannot make: an unchunked file without summary in which
/// every schema and channel record is written again before each message, each record
/// carries 7 bytes of padding after its fields (readers must skip them: the MCAP
/// specification lets later versions append fields), and private records (opcode ≥ 0x80)
/// sit between the messages.
fn by_hand(msgs: &[Msg]) -> Vec<u8> {
    let pad = [0u8; 7];
    let mut f = mcap::MAGIC.to_vec();
    let mut body = Vec::new();
    string(&mut body, "ros2");
    string(&mut body, "cdpm-test-by-hand");
    body.extend_from_slice(&pad);
    record(&mut f, 0x01, &body);
    let mut ids: BTreeMap<String, u16> = BTreeMap::new();
    for (i, m) in msgs.iter().enumerate() {
        let next = ids.len() as u16 + 1;
        let id = *ids.entry(m.topic.clone()).or_insert(next);
        let mut schema = id.to_le_bytes().to_vec();
        string(&mut schema, &m.schema_name);
        string(&mut schema, "ros2msg");
        schema.extend_from_slice(&(m.schema.len() as u32).to_le_bytes());
        schema.extend_from_slice(&m.schema);
        schema.extend_from_slice(&pad);
        record(&mut f, 0x03, &schema);
        let mut channel = id.to_le_bytes().to_vec();
        channel.extend_from_slice(&id.to_le_bytes());
        string(&mut channel, &m.topic);
        string(&mut channel, &m.encoding);
        channel.extend_from_slice(&0u32.to_le_bytes());
        channel.extend_from_slice(&pad);
        record(&mut f, 0x04, &channel);
        let mut message = id.to_le_bytes().to_vec();
        message.extend_from_slice(&(i as u32).to_le_bytes());
        message.extend_from_slice(&m.log_time.to_le_bytes());
        message.extend_from_slice(&m.log_time.to_le_bytes());
        message.extend_from_slice(&m.data);
        record(&mut f, 0x05, &message);
        record(&mut f, 0x80 + (i % 0x7f) as u8, b"a private record");
    }
    record(&mut f, 0x0f, &0u32.to_le_bytes());
    record(&mut f, 0x02, &[0u8; 20]);
    f.extend_from_slice(mcap::MAGIC);
    f
}

/// Messages per topic as the mcap crate reads them.
fn official_counts(bytes: &[u8]) -> BTreeMap<String, u64> {
    let mut counts = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

fn json(o: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(o)))
}

/// `cdpm info` reads the whole file and counts what the mcap crate counts.
fn check_info(path: &Path, bytes: &[u8]) {
    let o = cdpm(&["info", s(path), "--format", "json"]);
    code(&o, 0);
    let v = json(&o);
    let expected = official_counts(bytes);
    let mut counted = BTreeMap::new();
    for c in v["channels"].as_array().unwrap() {
        let n = c["message_count"].as_u64().unwrap();
        if n > 0 {
            *counted
                .entry(c["topic"].as_str().unwrap().to_string())
                .or_insert(0) += n;
        }
    }
    assert_eq!(counted, expected, "{}", path.display());
    assert_eq!(
        v["message_count"].as_u64().unwrap(),
        expected.values().sum::<u64>(),
        "{}",
        path.display()
    );
}

/// `cdpm fuse` makes a complete output with a pose per sample for every estimator.
fn check_fuse_ok(path: &Path, out_dir: &Path) {
    let out = out_dir.join(format!(
        "{}.fused.mcap",
        path.file_stem().unwrap().to_string_lossy()
    ));
    let o = cdpm(&["fuse", s(path), "--robot", COGIRO, "-o", s(&out), "-q"]);
    code(&o, 0);
    let bytes = std::fs::read(&out).unwrap();
    let counts = official_counts(&bytes);
    for est in ["lengths", "angles", "fusion"] {
        assert_eq!(
            counts.get(&format!("/cdpm/{est}")).copied(),
            Some(SAMPLES as u64),
            "{}: {counts:?}",
            path.display()
        );
    }
}

/// `cdpm fuse` fails as documented for a file without usable measurements.
fn check_fuse_nothing_usable(path: &Path, out_dir: &Path) {
    let out = out_dir.join("nothing.mcap");
    let before = listing(out_dir);
    let o = cdpm(&["fuse", s(path), "--robot", COGIRO, "-o", s(&out), "-q"]);
    code(&o, 1);
    assert!(
        stderr(&o).contains("no cable measurement found"),
        "{}",
        text(&o)
    );
    assert_eq!(listing(out_dir), before, "{}", text(&o));
}

fn variants(msgs: &[Msg]) -> Vec<(&'static str, Vec<u8>, bool)> {
    let x = Extras::default();
    let all = Extras {
        attachments_and_metadata: true,
        schemaless_channel: true,
        ..x
    };
    vec![
        ("default", write(msgs, opts(), x), true),
        ("no-chunks", write(msgs, opts().use_chunks(false), x), true),
        ("no-summary", write(msgs, no_summary(opts()), x), true),
        (
            "no-summary-no-chunks",
            write(msgs, no_summary(opts()).use_chunks(false), x),
            true,
        ),
        (
            "no-message-indexes",
            write(msgs, opts().emit_message_indexes(false), x),
            true,
        ),
        (
            "no-statistics",
            write(msgs, opts().emit_statistics(false), x),
            true,
        ),
        (
            "no-indexes-at-all",
            write(
                msgs,
                opts()
                    .emit_message_indexes(false)
                    .emit_chunk_indexes(false)
                    .emit_summary_offsets(false),
                x,
            ),
            true,
        ),
        (
            "uncompressed-chunks",
            write(msgs, opts().compression(None), x),
            true,
        ),
        (
            "lz4-chunks",
            write(msgs, opts().compression(Some(mcap::Compression::Lz4)), x),
            true,
        ),
        (
            // Chunks of about 2 KiB: every chunk repeats the schema and channel records of
            // the messages it holds.
            "small-chunks-repeating-schemas-and-channels",
            write(msgs, opts().chunk_size(Some(2048)), x),
            true,
        ),
        (
            "summary-without-repeated-records",
            write(msgs, opts().repeat_channels(false).repeat_schemas(false), x),
            true,
        ),
        ("no-crcs", write(msgs, no_crcs(opts()), x), true),
        (
            "attachments-metadata-schemaless",
            write(msgs, opts(), all),
            true,
        ),
        (
            "attachments-metadata-schemaless-no-chunks-no-summary",
            write(msgs, no_summary(opts()).use_chunks(false), all),
            true,
        ),
        ("by-hand-padding-private-repeats", by_hand(msgs), true),
        (
            "schemaless-measurements",
            write(
                msgs,
                opts(),
                Extras {
                    schemaless_measurements: true,
                    ..x
                },
            ),
            false,
        ),
        (
            "empty",
            write(msgs, opts(), Extras { empty: true, ..x }),
            false,
        ),
        (
            "empty-no-summary",
            write(msgs, no_summary(opts()), Extras { empty: true, ..x }),
            false,
        ),
        (
            "empty-with-attachments",
            write(msgs, opts(), Extras { empty: true, ..all }),
            false,
        ),
    ]
}

fn no_crcs(o: WriteOptions) -> WriteOptions {
    o.calculate_chunk_crcs(false)
        .calculate_data_section_crc(false)
        .calculate_summary_section_crc(false)
        .calculate_attachment_crcs(false)
}

#[test]
fn info_and_fuse_read_every_valid_shape_of_file() {
    let dir = tempfile::tempdir().unwrap();
    let msgs = source(dir.path());
    assert_eq!(msgs.len(), 2 * SAMPLES);
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    for (name, bytes, usable) in variants(&msgs) {
        let path: PathBuf = dir.path().join(format!("{name}.mcap"));
        std::fs::write(&path, &bytes).unwrap();
        check_info(&path, &bytes);
        if usable {
            check_fuse_ok(&path, &out_dir);
        } else {
            check_fuse_nothing_usable(&path, &out_dir);
        }
    }
}

/// The writer's options do what their names say (so that the variants above differ).
#[test]
fn the_variants_have_the_shapes_they_are_named_for() {
    let dir = tempfile::tempdir().unwrap();
    let msgs = source(dir.path());
    let opcodes = |bytes: &[u8]| -> Vec<u8> {
        mcap::read::LinearReader::new(bytes)
            .unwrap()
            .map(|r| r.unwrap().opcode())
            .collect()
    };
    let has = |v: &[u8], op: u8| v.contains(&op);
    for (name, bytes, _) in variants(&msgs) {
        let ops = opcodes(&bytes);
        let chunked = has(&ops, records::op::CHUNK);
        let summary = mcap::Summary::read(&bytes).unwrap();
        match name {
            "no-chunks" | "by-hand-padding-private-repeats" => assert!(!chunked, "{name}"),
            "default" => {
                assert!(chunked && has(&ops, records::op::MESSAGE_INDEX), "{name}");
                assert!(
                    summary.as_ref().is_some_and(|s| s.stats.is_some()),
                    "{name}"
                );
            }
            "no-summary" | "no-summary-no-chunks" | "empty-no-summary" => {
                assert!(!has(&ops, records::op::STATISTICS), "{name}");
                assert!(!has(&ops, records::op::CHUNK_INDEX), "{name}");
                assert!(!has(&ops, records::op::SUMMARY_OFFSET), "{name}");
            }
            "no-message-indexes" => assert!(!has(&ops, records::op::MESSAGE_INDEX), "{name}"),
            "no-statistics" => assert!(!has(&ops, records::op::STATISTICS), "{name}"),
            "small-chunks-repeating-schemas-and-channels" => {
                let chunks = ops.iter().filter(|&&o| o == records::op::CHUNK).count();
                assert!(chunks > 10, "{name}: {chunks} chunks");
            }
            "attachments-metadata-schemaless" => {
                assert!(has(&ops, records::op::ATTACHMENT), "{name}");
                assert!(has(&ops, records::op::METADATA), "{name}");
            }
            _ => {}
        }
    }
}
