use std::collections::BTreeMap;
use std::io::Cursor;

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};

use super::*;
use crate::channels::{MessageChannels as _, WriteMessages as _};
use crate::foxglove;
use crate::ros2::{
    self, Header, JointState, PoseStamped, PoseWithCovarianceStamped, Ros2Message, Time,
};

const T0: u64 = 1_700_000_000_000_000_000;
const DT: u64 = 10_000_000;

fn joint_state(i: usize) -> JointState {
    JointState {
        header: Header {
            stamp: Time::from_nanos(T0 + i as u64 * DT),
            frame_id: String::new(),
        },
        name: vec![
            "cable1_length".into(),
            "cable2_length".into(),
            "cable1_theta".into(),
        ],
        position: vec![1.0 + i as f64, 2.0, 0.1],
        velocity: vec![],
        effort: vec![],
    }
}

/// `n` JointState messages at 100 Hz and `ceil(n / 2)` PoseStamped at 50 Hz, interleaved.
fn fixture(options: WriteOptions, n: usize) -> Vec<u8> {
    let mut w = options.create(Cursor::new(Vec::new())).unwrap();
    let js_text = ros2::schema_text::<JointState>();
    let ps_text = ros2::schema_text::<PoseStamped>();
    let js = w
        .add_schema(JointState::TYPE_NAME, "ros2msg", js_text.as_bytes())
        .unwrap();
    let ps = w
        .add_schema(PoseStamped::TYPE_NAME, "ros2msg", ps_text.as_bytes())
        .unwrap();
    let js = w
        .add_channel(js, "/joint_states", "cdr", &BTreeMap::new())
        .unwrap();
    let ps = w
        .add_channel(ps, "/ground_truth", "cdr", &BTreeMap::new())
        .unwrap();
    for i in 0..n {
        let t = T0 + i as u64 * DT;
        let header = |channel_id| MessageHeader {
            channel_id,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        let data = ros2::encode(&joint_state(i)).unwrap();
        w.write_to_known_channel(&header(js), &data).unwrap();
        if i % 2 == 0 {
            let mut p = PoseStamped::default();
            p.header.frame_id = "world".into();
            p.pose.position.x = i as f64;
            let data = ros2::encode(&p).unwrap();
            w.write_to_known_channel(&header(ps), &data).unwrap();
        }
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn chunked(compression: Option<Compression>) -> WriteOptions {
    WriteOptions::new()
        .profile("ros2")
        .compression(compression)
        .chunk_size(Some(1024))
}

fn unchunked() -> WriteOptions {
    WriteOptions::new().profile("ros2").use_chunks(false)
}

#[test]
fn good_files_are_read_completely() {
    for options in [
        chunked(Some(Compression::Zstd)),
        chunked(Some(Compression::Lz4)),
        chunked(None),
        unchunked(),
    ] {
        let bytes = fixture(options, 101);
        let stats = scan(&bytes);
        assert!(stats.error.is_none(), "{:?}", stats.error);
        assert_eq!(stats.header.as_ref().unwrap().profile, "ros2");
        assert_eq!(stats.message_count, 101 + 51);
        assert_eq!(stats.first_log_time, Some(T0));
        assert_eq!(stats.last_log_time, Some(T0 + 100 * DT));
        let js = &stats.channels[0];
        assert_eq!(js.topic, "/joint_states");
        assert_eq!(
            js.schema_name.as_deref(),
            Some("sensor_msgs/msg/JointState")
        );
        assert_eq!(js.schema_encoding.as_deref(), Some("ros2msg"));
        assert_eq!(js.message_encoding, "cdr");
        assert_eq!(js.message_count, 101);
        assert_eq!(js.out_of_order, 0);
        assert!((js.rate_hz().unwrap() - 100.0).abs() < 1e-9);
        let first: JointState = ros2::decode(js.first_message.as_ref().unwrap()).unwrap();
        assert_eq!(first, joint_state(0));
        let gt = &stats.channels[1];
        assert_eq!(gt.message_count, 51);
        assert!((gt.rate_hz().unwrap() - 50.0).abs() < 1e-9);

        // The walker hands out the messages in file order, linked to their channel.
        let mut times = Vec::new();
        for event in McapWalker::new(&bytes) {
            if let McapEvent::Message(m) = event.unwrap()
                && m.channel.topic == "/joint_states"
            {
                let msg: JointState = ros2::decode(&m.data).unwrap();
                assert_eq!(msg, joint_state(times.len()));
                times.push(m.log_time);
            }
        }
        assert_eq!(times.len(), 101);
        assert!(times.windows(2).all(|w| w[0] < w[1]));
    }
}

#[test]
fn truncated_files_give_what_was_read_and_where() {
    for options in [chunked(Some(Compression::Zstd)), unchunked()] {
        let bytes = fixture(options, 60);
        let full = scan(&bytes).message_count;
        let mut previous = 0;
        let step = 7;
        for cut in (0..bytes.len()).step_by(step) {
            let stats = scan(&bytes[..cut]);
            let err = stats
                .error
                .as_ref()
                .unwrap_or_else(|| panic!("no error for a cut at {cut} of {}", bytes.len()));
            assert!(err.offset <= cut as u64, "cut {cut}: {err}");
            assert_eq!(err.messages_read, stats.message_count, "cut {cut}");
            assert!(stats.message_count >= previous, "cut {cut}: fewer messages");
            assert!(stats.message_count <= full);
            previous = stats.message_count;
            if cut > 8 {
                assert!(err.is_truncation(), "cut {cut}: {err}");
                assert!(
                    err.to_string()
                        .starts_with(&format!("at byte {}", err.offset))
                );
            }
            if stats.message_count > 0 {
                assert_eq!(err.last_log_time, stats.last_log_time);
            }
        }
        // Late cuts (in the summary section) keep every message.
        assert_eq!(previous, full, "a cut in the summary keeps all messages");
    }
}

#[test]
fn unchunked_cut_after_a_message_keeps_every_message_before_it() {
    let bytes = fixture(unchunked(), 10);
    // Find where each message record ends by walking with the real walker on growing cuts.
    let full = scan(&bytes);
    assert_eq!(full.message_count, 15);
    let mut counts = Vec::new();
    for cut in 0..=bytes.len() {
        counts.push(scan(&bytes[..cut]).message_count);
    }
    assert_eq!(*counts.last().unwrap(), 15);
    // Every count from 0 to 15 is reached at some cut, one message at a time.
    for w in counts.windows(2) {
        assert!(w[1] == w[0] || w[1] == w[0] + 1);
    }
}

#[test]
fn garbage_is_rejected_with_a_clear_error() {
    let cases: [(&[u8], &str); 5] = [
        (b"", "empty"),
        (b"\x89MC", "shorter than the 8-byte magic"),
        (b"this is not an MCAP file at all", "not an MCAP file"),
        (
            b"\x89MCAP0\r\n\x01\xff\xff\xff\xff\xff\xff\xff\xff",
            "declares",
        ),
        (
            b"\x89MCAP0\r\n\x05\x00\x00\x00\x00\x00\x00\x00\x00",
            "not a Header",
        ),
    ];
    for (bytes, expected) in cases {
        let stats = scan(bytes);
        let err = stats.error.unwrap();
        assert!(err.to_string().contains(expected), "{bytes:?}: {err}");
        assert_eq!(stats.message_count, 0);
    }
    // Pseudo-random bytes after a valid start.
    let mut bytes = fixture(chunked(Some(Compression::Zstd)), 5)[..8].to_vec();
    let mut x = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..4096 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        bytes.push(x as u8);
    }
    assert!(scan(&bytes).error.is_some());
}

#[test]
fn corrupt_bytes_are_found() {
    let bytes = fixture(chunked(Some(Compression::Zstd)), 200);
    let full = scan(&bytes).message_count;
    let mut found = 0;
    // Flip bytes through the data section: each flip must either be detected or leave a file
    // that still reads (e.g. a flipped byte in an index), never panic.
    for at in (9..bytes.len() - 8).step_by(97) {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5a;
        let stats = scan(&bad);
        if let Some(err) = &stats.error {
            found += 1;
            // A flipped length moves the damage to where the walk goes wrong, later on.
            assert!(err.offset < bad.len() as u64, "flip at {at}: {err}");
            assert!(err.messages_read <= full);
        } else {
            assert!(stats.message_count <= full + 1);
        }
    }
    assert!(found > 0);
    // A corrupt uncompressed chunk is caught by its CRC.
    let bytes = fixture(chunked(None), 50);
    let mut bad = bytes.clone();
    let at = bytes.len() / 3;
    bad[at] ^= 0xff;
    let err = scan(&bad).error.expect("CRC or parse failure");
    assert!(err.offset < at as u64, "{err}");
}

#[test]
fn open_reports_missing_and_empty_files() {
    let dir = tempfile::tempdir().unwrap();
    let missing = McapFile::open(dir.path().join("nope.mcap")).err().unwrap();
    assert!(matches!(missing.kind, ReadErrorKind::Io(_)));
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let file = McapFile::open(&empty).unwrap();
    let err = scan(file.bytes()).error.unwrap();
    assert!(matches!(err.kind, ReadErrorKind::Empty));
    let good = dir.path().join("good.mcap");
    std::fs::write(&good, fixture(unchunked(), 3)).unwrap();
    let file = McapFile::open(&good).unwrap();
    assert_eq!(file.path(), good);
    assert_eq!(
        file.walk()
            .filter(|e| matches!(e, Ok(McapEvent::Message(_))))
            .count(),
        5
    );
}

fn leftovers(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn atomic_writer_copies_and_adds_channels() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture(chunked(Some(Compression::Zstd)), 20);
    let out = dir.path().join("out.mcap");
    let mut w = AtomicMcapWriter::create(&out).unwrap();
    let est = w
        .add_ros2_channel::<PoseWithCovarianceStamped>("/cdpm/pose")
        .unwrap();
    let fox = w
        .add_foxglove_channel::<foxglove::PoseInFrame>("/cdpm/pose_foxglove")
        .unwrap();
    for event in McapWalker::new(&input) {
        if let McapEvent::Message(m) = event.unwrap() {
            w.copy_message(&m).unwrap();
            if m.channel.topic == "/joint_states" {
                let mut msg = PoseWithCovarianceStamped::default();
                msg.header.stamp = Time::from_nanos(m.log_time);
                msg.pose.covariance[0] = 1e-4;
                w.write_ros2(est, m.log_time, &msg).unwrap();
                let pif = foxglove::PoseInFrame {
                    timestamp: Some(foxglove::timestamp(m.log_time)),
                    frame_id: "world".into(),
                    ..Default::default()
                };
                w.write_foxglove(fox, m.log_time, &pif).unwrap();
            }
        }
    }
    // Nothing under the output name until finish.
    assert!(!out.exists());
    assert_eq!(w.finish().unwrap(), out);
    assert_eq!(leftovers(dir.path()), vec!["out.mcap".to_string()]);

    let file = McapFile::open(&out).unwrap();
    let stats = scan(file.bytes());
    assert!(stats.error.is_none(), "{:?}", stats.error);
    let by_topic: BTreeMap<_, _> = stats
        .channels
        .iter()
        .map(|c| (c.topic.as_str(), c))
        .collect();
    assert_eq!(by_topic["/joint_states"].message_count, 20);
    assert_eq!(by_topic["/ground_truth"].message_count, 10);
    assert_eq!(by_topic["/cdpm/pose"].message_count, 20);
    assert_eq!(
        by_topic["/cdpm/pose"].schema_name.as_deref(),
        Some("geometry_msgs/msg/PoseWithCovarianceStamped")
    );
    let fox = by_topic["/cdpm/pose_foxglove"];
    assert_eq!(fox.schema_encoding.as_deref(), Some("protobuf"));
    assert_eq!(fox.message_encoding, "protobuf");
    let v = <foxglove::PoseInFrame as ::foxglove::Decode>::decode(
        &fox.first_message.as_ref().unwrap()[..],
    )
    .unwrap();
    assert_eq!(v.frame_id, "world");
    assert_eq!(v.timestamp, Some(foxglove::timestamp(T0)));
    let first: PoseWithCovarianceStamped =
        ros2::decode(by_topic["/cdpm/pose"].first_message.as_ref().unwrap()).unwrap();
    assert_eq!(first.pose.covariance[0], 1e-4);
    assert_eq!(first.header.stamp, Time::from_nanos(T0));
}

#[test]
fn atomic_writer_leaves_nothing_behind_on_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.mcap");
    // An earlier output stays as it was.
    std::fs::write(&out, b"previous").unwrap();
    {
        let mut w = AtomicMcapWriter::create(&out).unwrap();
        let id = w.add_ros2_channel::<JointState>("/j").unwrap();
        w.write_ros2(id, T0, &joint_state(0)).unwrap();
        let err = w.write_raw(id + 7, T0, T0, b"x").unwrap_err();
        assert!(matches!(err, WriteError::UnknownChannel(_)), "{err}");
        // Dropped here without finish, as on an error return.
    }
    assert_eq!(std::fs::read(&out).unwrap(), b"previous");
    assert_eq!(leftovers(dir.path()), vec!["out.mcap".to_string()]);

    // Renaming onto a directory fails: the temporary file is removed too.
    let target = dir.path().join("a_dir");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("keep"), b"").unwrap();
    let w = AtomicMcapWriter::create(&target).unwrap();
    let err = w.finish().unwrap_err();
    assert!(matches!(err, WriteError::Persist { .. }), "{err}");
    let mut left = leftovers(dir.path());
    left.sort();
    assert_eq!(left, vec!["a_dir".to_string(), "out.mcap".to_string()]);

    // A missing directory is reported as such.
    let err = AtomicMcapWriter::create(dir.path().join("no/such/dir/out.mcap"))
        .err()
        .unwrap();
    assert!(err.to_string().contains("no/such/dir"), "{err}");
}

#[test]
fn every_cut_and_every_byte_flip_is_handled() {
    for options in [
        chunked(Some(Compression::Zstd)),
        chunked(Some(Compression::Lz4)),
        unchunked(),
    ] {
        let bytes = fixture(options, 8);
        let full = scan(&bytes).message_count;
        for cut in 0..bytes.len() {
            let stats = scan(&bytes[..cut]);
            assert!(stats.error.is_some(), "cut {cut}");
            assert!(stats.message_count <= full);
        }
        let mut bad = bytes.clone();
        for at in 0..bytes.len() {
            bad[at] ^= 0xff;
            let stats = scan(&bad);
            // Either read (a payload or index byte changed) or a clean error; never a panic or
            // an absurd allocation.
            assert!(stats.message_count <= full + 1, "flip at {at}");
            if let Some(err) = stats.error {
                assert!(!err.to_string().is_empty());
            }
            bad[at] = bytes[at];
        }
    }
}
