//! The chunked writer against the mcap crate: same messages, valid summary, indexes and
//! CRCs, the same bytes on any number of threads.

use std::collections::BTreeMap;

use mcap::records::{Record, op};

use super::*;
use crate::channels::MessageChannels as _;
use crate::foxglove;
use crate::ros2::{JointState, PoseWithCovarianceStamped};

const T0: u64 = 1_700_000_000_000_000_000;

/// The input: a small bag, with a channel carrying metadata and a schemaless one.
fn input() -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .chunk_size(Some(700))
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let s = w
        .add_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            b"float64[] position",
        )
        .unwrap();
    let meta = BTreeMap::from([(
        "offered_qos_profiles".to_string(),
        "- history: 3".to_string(),
    )]);
    let js = w.add_channel(s, "/joint_states", "cdr", &meta).unwrap();
    let raw = w
        .add_channel(0, "/raw", "application/octet-stream", &BTreeMap::new())
        .unwrap();
    for i in 0..120u64 {
        let t = T0 + i * 1_000_000;
        let h = |channel_id, sequence| mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: t,
            publish_time: t + 5,
        };
        w.write_to_known_channel(&h(js, i as u32 * 2), &vec![i as u8; 20 + (i as usize % 7)])
            .unwrap();
        if i % 3 == 0 {
            w.write_to_known_channel(&h(raw, 7), b"r").unwrap();
        }
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// What a reader sees of a message.
pub(crate) type Seen = (String, Option<String>, String, u32, u64, u64, Vec<u8>);

pub(crate) fn seen(bytes: &[u8]) -> Vec<Seen> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (
                m.channel.topic.clone(),
                m.channel.schema.as_ref().map(|s| s.name.clone()),
                m.channel.message_encoding.clone(),
                m.sequence,
                m.log_time,
                m.publish_time,
                m.data.to_vec(),
            )
        })
        .collect()
}

/// Copies `input` through and adds two channels, as `fuse` does; returns the file.
fn write(
    dir: &Path,
    name: &str,
    input: &[u8],
    options: &ChunkOptions,
    parallel: bool,
    threads: usize,
) -> Vec<u8> {
    let out = dir.join(name);
    let file = McapFileWriter::create(&out, options).unwrap();
    let (written, ()) = with_chunk_writer(file, options, parallel, threads, |c| {
        let pose = c
            .add_ros2_channel::<PoseWithCovarianceStamped>("/cdpm/fusion")
            .unwrap();
        // The poses in chunks of their own, compressed otherwise.
        let group = c.add_group(match options.compression {
            ChunkCompression::Zstd(_) => ChunkCompression::Zstd(-3),
            _ => ChunkCompression::None,
        });
        c.set_group(pose, group);
        let fox = c
            .add_foxglove_channel::<foxglove::PoseInFrame>("/cdpm/fusion/foxglove")
            .unwrap();
        for ev in crate::mcap_io::McapWalker::new(input) {
            if let crate::mcap_io::McapEvent::Message(m) = ev.unwrap() {
                c.copy_message(&m).unwrap();
                if m.channel.topic == "/joint_states" {
                    c.write_raw(pose, m.log_time, m.log_time, &m.data[..9])
                        .unwrap();
                    c.write_raw(fox, m.log_time, m.log_time, b"{}").unwrap();
                }
            }
        }
    });
    assert_eq!(written.unwrap().persist().unwrap(), out);
    std::fs::read(&out).unwrap()
}

/// The same through the mcap crate's writer.
fn write_with_mcap(dir: &Path, input: &[u8]) -> Vec<u8> {
    let out = dir.join("mcap.mcap");
    let mut w = crate::mcap_io::AtomicMcapWriter::create(&out).unwrap();
    let pose = w
        .add_ros2_channel::<PoseWithCovarianceStamped>("/cdpm/fusion")
        .unwrap();
    let fox = w
        .add_foxglove_channel::<foxglove::PoseInFrame>("/cdpm/fusion/foxglove")
        .unwrap();
    for ev in crate::mcap_io::McapWalker::new(input) {
        if let crate::mcap_io::McapEvent::Message(m) = ev.unwrap() {
            w.copy_message(&m).unwrap();
            if m.channel.topic == "/joint_states" {
                w.write_raw(pose, m.log_time, m.log_time, &m.data[..9])
                    .unwrap();
                w.write_raw(fox, m.log_time, m.log_time, b"{}").unwrap();
            }
        }
    }
    w.finish().unwrap();
    std::fs::read(&out).unwrap()
}

fn le_u64(b: &[u8]) -> u64 {
    u64::from_le_bytes(b[..8].try_into().unwrap())
}

/// The summary, the indexes and both CRCs check out, and lead to every message.
pub(crate) fn check_structure(bytes: &[u8], messages: &[Seen]) {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count as usize, messages.len());
    assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
    assert_eq!(stats.channel_count as usize, summary.channels.len());
    assert_eq!(stats.schema_count as usize, summary.schemas.len());
    assert_eq!(
        stats.message_start_time,
        messages.iter().map(|m| m.4).min().unwrap()
    );
    assert_eq!(
        stats.message_end_time,
        messages.iter().map(|m| m.4).max().unwrap()
    );
    let per_topic = |topic: &str| messages.iter().filter(|m| m.0 == topic).count() as u64;
    for (id, &n) in &stats.channel_message_counts {
        assert_eq!(n, per_topic(&summary.channels[id].topic));
    }
    // Every message is reachable through the chunk and message indexes: each entry points
    // at a message record of its channel and time in its (decompressed) chunk.
    let mut indexed = Vec::new();
    for ci in &summary.chunk_indexes {
        let start = ci.chunk_start_offset as usize;
        let end = start + ci.chunk_length as usize;
        assert_eq!(bytes[start], op::CHUNK);
        let Record::Chunk { header, data } =
            mcap::parse_record(op::CHUNK, &bytes[start + 9..end]).unwrap()
        else {
            panic!("no chunk at {start}")
        };
        let records = crate::mcap_io::decompress::decompress(&header, &data).unwrap();
        for (channel, entries) in summary.read_message_indexes(bytes, ci).unwrap() {
            for e in entries {
                let at = e.offset as usize;
                let len = le_u64(&records[at + 1..]) as usize;
                let Record::Message { header, data } =
                    mcap::parse_record(records[at], &records[at + 9..at + 9 + len]).unwrap()
                else {
                    panic!("no message at {at}")
                };
                assert_eq!(header.channel_id, channel.id);
                assert_eq!(header.log_time, e.log_time);
                indexed.push((
                    channel.topic.clone(),
                    header.sequence,
                    header.log_time,
                    data.to_vec(),
                ));
            }
        }
    }
    let mut all: Vec<_> = messages
        .iter()
        .map(|m| (m.0.clone(), m.3, m.4, m.6.clone()))
        .collect();
    all.sort();
    indexed.sort();
    assert_eq!(indexed, all);
    // CRCs: the data section up to the data end, the summary up to the footer's CRC field.
    let footer = mcap::read::footer(bytes).unwrap();
    let summary_start = footer.summary_start as usize;
    let footer_at = bytes.len() - 8 - 29;
    assert_eq!(bytes[footer_at], op::FOOTER);
    assert_eq!(
        crc32fast::hash(&bytes[summary_start..footer_at + 25]),
        footer.summary_crc
    );
    let data_end_at = summary_start - 13;
    assert_eq!(bytes[data_end_at], op::DATA_END);
    let Record::DataEnd(end) =
        mcap::parse_record(op::DATA_END, &bytes[data_end_at + 9..summary_start]).unwrap()
    else {
        panic!("no data end")
    };
    assert_eq!(crc32fast::hash(&bytes[..data_end_at]), end.data_section_crc);
    assert_eq!(le_u64(&bytes[data_end_at + 1..]), 4);
}

#[test]
fn same_messages_as_the_mcap_writer_and_valid_indexes() {
    let dir = tempfile::tempdir().unwrap();
    let input = input();
    let mcap_bytes = write_with_mcap(dir.path(), &input);
    let reference = seen(&mcap_bytes);
    assert_eq!(reference.len(), 120 + 40 + 2 * 120);
    // The checks hold for the mcap crate's own files.
    check_structure(&mcap_bytes, &reference);
    for compression in [
        ChunkCompression::None,
        ChunkCompression::Zstd(1),
        ChunkCompression::Zstd(-5),
        ChunkCompression::Lz4,
    ] {
        // Small chunks: many of them, records of one message spanning the size.
        let options = ChunkOptions {
            compression,
            chunk_size: 1000,
            ..ChunkOptions::default()
        };
        let bytes = write(dir.path(), "inline.mcap", &input, &options, false, 1);
        let messages = seen(&bytes);
        // The same messages; in file order, each channel's in order (the groups' chunks
        // interleave).
        let sorted = |m: &[Seen]| {
            let mut v = m.to_vec();
            v.sort();
            v
        };
        assert!(sorted(&messages) == sorted(&reference), "{compression:?}");
        for topic in [
            "/joint_states",
            "/raw",
            "/cdpm/fusion",
            "/cdpm/fusion/foxglove",
        ] {
            let of = |m: &[Seen]| {
                m.iter()
                    .filter(|x| x.0 == topic)
                    .cloned()
                    .collect::<Vec<_>>()
            };
            assert!(of(&messages) == of(&reference), "{topic} {compression:?}");
        }
        check_structure(&bytes, &messages);
        // Our own reader reads it to the end, chunk CRCs included.
        let stats = crate::mcap_io::scan(&bytes);
        assert!(stats.error.is_none(), "{:?}", stats.error);
        assert_eq!(stats.message_count as usize, reference.len());
        // Threads change nothing.
        for threads in [1, 3] {
            let name = format!("parallel-{threads}.mcap");
            let par = write(dir.path(), &name, &input, &options, true, threads);
            assert!(par == bytes, "{compression:?} on {threads} threads");
        }
    }
}

#[test]
fn errors_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.mcap");
    std::fs::write(&out, b"previous").unwrap();
    let options = ChunkOptions::default();
    for parallel in [false, true] {
        let file = McapFileWriter::create(&out, &options).unwrap();
        let (written, r) = with_chunk_writer(file, &options, parallel, 2, |c| {
            let id = c.add_ros2_channel::<JointState>("/j").unwrap();
            c.write_raw(id, T0, T0, b"x").unwrap();
            c.write_raw(id + 7, T0, T0, b"x")
        });
        assert_eq!(r, Err(WriterStopped));
        assert!(
            matches!(written, Err(WriteError::UnknownChannel(_))),
            "{written:?}"
        );
        assert_eq!(std::fs::read(&out).unwrap(), b"previous");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1);
    }
}

#[test]
fn a_full_disk_stops_everything_and_leaves_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.mcap");
    let options = ChunkOptions {
        chunk_size: 4096,
        ..ChunkOptions::default()
    };
    for parallel in [false, true] {
        let mut file = McapFileWriter::create(&out, &options).unwrap();
        file.fail_after = Some(50_000);
        // The producer writes until told the writer stopped; it must be told (a writer that
        // stops while the queue to it is full must not leave the producer waiting).
        let (written, sent) = with_chunk_writer(file, &options, parallel, 2, |c| {
            let id = c.add_ros2_channel::<JointState>("/j").unwrap();
            let payload: Vec<u8> = (0..200u32).map(|i| (i * 7919 % 251) as u8).collect();
            let mut sent = 0u64;
            while c.write_raw(id, T0 + sent, T0 + sent, &payload).is_ok() {
                sent += 1;
                assert!(
                    sent < 10_000_000,
                    "the writer's failure never reached the producer"
                );
            }
            sent
        });
        assert!(sent > 100, "{sent}");
        let err = written.unwrap_err();
        assert!(err.to_string().contains("no space left"), "{err}");
        assert!(!out.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
