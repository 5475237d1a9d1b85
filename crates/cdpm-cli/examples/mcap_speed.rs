//! Reads and rewrites an MCAP file with cdpm's own reader and chunked writer and with the
//! `mcap` crate's, and prints the time of each, for docs/performance.md:
//!
//! ```sh
//! cargo run --release -p cdpm-cli --example mcap_speed -- read-cdpm hour.mcap
//! cargo run --release -p cdpm-cli --example mcap_speed -- read-crate hour.mcap
//! cargo run --release -p cdpm-cli --example mcap_speed -- write-cdpm hour.mcap out.mcap
//! cargo run --release -p cdpm-cli --example mcap_speed -- write-crate hour.mcap out.mcap
//! ```
//!
//! Reading: every chunk decompressed and its CRC checked, every message visited. Writing:
//! every message of the input written again (zstd level 1, 1 MiB chunks, chunks compressed
//! on two threads), from messages read beforehand into memory. Each prints its wall time and
//! the process's CPU time (user + system, all threads).

use std::time::Instant;

use cdpm_cli::mcap_io::{
    ChunkOptions, MAX_CHUNK_SIZE, McapEvent, McapFile, McapFileWriter, with_chunk_writer,
};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

fn read_cdpm(file: &McapFile) -> (u64, u64) {
    let (mut n, mut bytes) = (0u64, 0u64);
    for e in file.walk() {
        if let McapEvent::Message(m) = e.expect("a sound file") {
            n += 1;
            bytes += m.data.len() as u64;
        }
    }
    (n, bytes)
}

fn read_crate(buf: &[u8]) -> (u64, u64) {
    let opts = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(MAX_CHUNK_SIZE as usize);
    let mut reader = LinearReader::new_with_options(opts);
    let (mut n, mut bytes) = (0u64, 0u64);
    let mut rest = buf;
    while let Some(event) = reader.next_event() {
        match event.expect("a sound file") {
            LinearReadEvent::ReadRequest(want) => {
                let k = want.min(rest.len());
                reader.insert(k).copy_from_slice(&rest[..k]);
                reader.notify_read(k);
                rest = &rest[k..];
            }
            LinearReadEvent::Record { opcode, data } => {
                if opcode == mcap::records::op::MESSAGE {
                    n += 1;
                    // Header: channel 2, sequence 4, log time 8, publish time 8.
                    bytes += (data.len() - 22) as u64;
                }
            }
        }
    }
    (n, bytes)
}

/// The input's messages: (channel, topic, schema, log time, publish time, data).
struct Messages<'a> {
    channels: Vec<std::sync::Arc<mcap::Channel<'a>>>,
    messages: Vec<mcap::Message<'a>>,
}

fn load(file: &McapFile) -> Messages<'_> {
    let mut channels = Vec::new();
    let mut messages = Vec::new();
    for e in file.walk() {
        match e.expect("a sound file") {
            McapEvent::Channel(c) => channels.push(c),
            McapEvent::Message(m) => messages.push(m),
            _ => {}
        }
    }
    Messages { channels, messages }
}

fn write_cdpm(m: &Messages<'_>, out: &str) {
    let opts = ChunkOptions::default();
    let file = McapFileWriter::create(out, &opts).expect("output");
    let (done, r) = with_chunk_writer(file, &opts, true, 2, |w| {
        for c in &m.channels {
            w.copy_channel(c)?;
        }
        for msg in &m.messages {
            w.copy_message(msg)?;
        }
        Ok::<(), cdpm_cli::mcap_io::WriterStopped>(())
    });
    r.expect("written");
    done.expect("finished").persist().expect("persisted");
}

fn write_crate(m: &Messages<'_>, out: &str) {
    let opts = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(1)
        .chunk_size(Some(1 << 20))
        .compression_threads(2);
    let mut w =
        cdpm_cli::mcap_io::AtomicMcapWriter::create_with_options(out, opts).expect("output");
    let mut ids = std::collections::HashMap::new();
    for c in &m.channels {
        ids.insert(c.id, w.copy_channel(c).expect("channel"));
    }
    for msg in &m.messages {
        w.write_raw(
            ids[&msg.channel.id],
            msg.log_time,
            msg.publish_time,
            &msg.data,
        )
        .expect("message");
    }
    w.finish().expect("finished");
}

/// User + system CPU time of the process so far \[s\] (all threads): less affected by other
/// jobs on the machine than the wall time.
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(u.ru_utime) + s(u.ru_stime)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (what, input) = (args[0].as_str(), args[1].as_str());
    let file = McapFile::open(input).expect("input");
    let (t, cpu) = (Instant::now(), cpu_seconds());
    match what {
        "read-cdpm" => {
            let (n, b) = read_cdpm(&file);
            println!("{what}: {n} messages, {b} bytes of message data");
        }
        "read-crate" => {
            let (n, b) = read_crate(file.bytes());
            println!("{what}: {n} messages, {b} bytes of message data");
        }
        "write-cdpm" | "write-crate" => {
            let m = load(&file);
            let (t, cpu) = (Instant::now(), cpu_seconds());
            if what == "write-cdpm" {
                write_cdpm(&m, &args[2]);
            } else {
                write_crate(&m, &args[2]);
            }
            println!(
                "{what}: {} messages in {:.2} s wall, {:.2} s CPU",
                m.messages.len(),
                t.elapsed().as_secs_f64(),
                cpu_seconds() - cpu
            );
            return;
        }
        _ => panic!("read-cdpm | read-crate | write-cdpm | write-crate"),
    }
    println!(
        "{:.2} s wall, {:.2} s CPU",
        t.elapsed().as_secs_f64(),
        cpu_seconds() - cpu
    );
}
