//! `cdpm live`'s input: `cdpm.CableSample` JSON objects (see [`crate::input`]), one per line
//! of a stream (stdin, a file, a pipe) or one per UDP datagram, read on a thread of their own
//! so that the live loop can stop on a signal while a read blocks.

use std::io::BufRead;
use std::net::UdpSocket;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use crate::input::{JsonSample, Partial};

/// Lines (or datagrams) read but not yet taken by the live loop. Enough for a burst of a
/// few seconds at sensor rates, bounded so that a stalled loop holds no unbounded memory.
const QUEUE: usize = 4096;

/// The largest datagram read (a UDP payload's maximum).
const MAX_DATAGRAM: usize = 65_507;

/// One line of the input, as read.
#[derive(Debug, Clone)]
pub struct Line {
    /// Its number, from 1 (the datagram's number for UDP).
    pub number: u64,
    pub text: String,
    /// When it was read: the start of its latency.
    pub received: Instant,
    /// The same moment as nanoseconds since the Unix epoch: the log time of its messages,
    /// and its sample time when it has no `timestamp_ns`.
    pub received_ns: u64,
}

/// What the reader thread hands on.
#[derive(Debug)]
pub enum Event {
    Line(Line),
    /// The input ended (EOF on a stream; never for UDP).
    End,
    /// The input could not be read on; nothing more comes.
    Failed(std::io::Error),
}

/// Why a line is not a sample.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LineError {
    #[error("not a cdpm.CableSample JSON object: {0}")]
    Json(String),
    #[error("`{field}` has {got} entries, the robot has {cables} cables")]
    WrongLength {
        field: &'static str,
        got: usize,
        cables: usize,
    },
    #[error("no measurement in it (every value is null or missing)")]
    Empty,
    #[error("`attitude` is not a unit quaternion [x, y, z, w]")]
    Attitude,
    #[error("`tilt` is not two numbers [roll, pitch]")]
    Tilt,
}

/// Nanoseconds since the Unix epoch now (0 before it).
pub(crate) fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// The sample of a line for a robot of `m` cables; `Ok(None)` for a blank line.
pub fn parse_line(line: &Line, m: usize) -> Result<Option<Partial>, LineError> {
    let text = line.text.trim();
    if text.is_empty() {
        return Ok(None);
    }
    let j: JsonSample = serde_json::from_str(text).map_err(|e| LineError::Json(e.to_string()))?;
    for (field, arr) in [
        ("lengths", &j.lengths),
        ("theta", &j.theta),
        ("phi", &j.phi),
    ] {
        if let Some(a) = arr
            && a.len() != m
        {
            return Err(LineError::WrongLength {
                field,
                got: a.len(),
                cables: m,
            });
        }
    }
    // JSON has no NaN: every given value is finite.
    let (p, issues) = j.to_partial(line.received_ns, m);
    if !p.given.contains(&true) {
        return Err(LineError::Empty);
    }
    if issues.invalid_attitude {
        return Err(LineError::Attitude);
    }
    if issues.invalid_tilt {
        return Err(LineError::Tilt);
    }
    Ok(Some(p))
}

fn line(number: u64, text: String) -> Line {
    Line {
        number,
        text,
        received: Instant::now(),
        received_ns: now_ns(),
    }
}

/// Reads `input` line by line on a thread; the receiver gets each line, then [`Event::End`]
/// or [`Event::Failed`].
pub fn spawn_stream(input: Box<dyn BufRead + Send>) -> std::io::Result<Receiver<Event>> {
    let (tx, rx) = sync_channel(QUEUE);
    std::thread::Builder::new()
        .name("cdpm-live-input".into())
        .spawn(move || read_stream(input, &tx))?;
    Ok(rx)
}

fn read_stream(mut input: Box<dyn BufRead + Send>, tx: &SyncSender<Event>) {
    let mut buf = Vec::new();
    let mut number = 0;
    loop {
        buf.clear();
        let event = match input.read_until(b'\n', &mut buf) {
            Ok(0) => Event::End,
            Ok(_) => {
                number += 1;
                // Invalid UTF-8 becomes replacement characters, which no JSON accepts
                // silently: the line is reported, not dropped.
                let text = match String::from_utf8(std::mem::take(&mut buf)) {
                    Ok(s) => s,
                    Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
                };
                Event::Line(line(number, text))
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => Event::Failed(e),
        };
        let last = !matches!(event, Event::Line(_));
        // The loop stopped listening: nothing more to do.
        if tx.send(event).is_err() || last {
            return;
        }
    }
}

/// Reads datagrams from `socket` on a thread, one line each.
pub fn spawn_udp(socket: UdpSocket) -> std::io::Result<Receiver<Event>> {
    let (tx, rx) = sync_channel(QUEUE);
    std::thread::Builder::new()
        .name("cdpm-live-udp".into())
        .spawn(move || read_udp(&socket, &tx))?;
    Ok(rx)
}

fn read_udp(socket: &UdpSocket, tx: &SyncSender<Event>) {
    let mut buf = vec![0u8; MAX_DATAGRAM];
    let mut number = 0;
    loop {
        let event = match socket.recv(&mut buf) {
            Ok(n) => {
                number += 1;
                let text = String::from_utf8_lossy(&buf[..n]).into_owned();
                Event::Line(line(number, text))
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            // An ICMP "port unreachable" of an earlier send (Linux reports it on the next
            // receive) is not the socket failing.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => continue,
            Err(e) => Event::Failed(e),
        };
        let last = !matches!(event, Event::Line(_));
        if tx.send(event).is_err() || last {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, m: usize) -> Result<Option<Partial>, LineError> {
        parse_line(&line(1, text.into()), m)
    }

    #[test]
    fn a_sample_line_gives_its_values_and_time() {
        let p = parse(
            r#"{"timestamp_ns": 17, "lengths": [1.5, null], "phi": [0.25, -0.5]}"#,
            2,
        )
        .unwrap()
        .unwrap();
        assert_eq!(p.t, 17);
        assert_eq!(p.values[0], 1.5);
        assert!(p.values[3].is_nan() && !p.given[3]);
        assert_eq!((p.values[2], p.values[5]), (0.25, -0.5));
        assert!(!p.given[1] && !p.given[4], "no theta given");
        // Without a timestamp: the time it was read.
        let l = line(3, r#"{"lengths": [1.0, 2.0]}"#.into());
        let p = parse_line(&l, 2).unwrap().unwrap();
        assert_eq!((p.t, p.log_time), (l.received_ns, l.received_ns));
    }

    #[test]
    fn bad_lines_are_typed_errors() {
        assert_eq!(parse("  \r\n", 2), Ok(None));
        assert!(matches!(parse("{not json", 2), Err(LineError::Json(_))));
        assert!(matches!(parse("[1, 2]", 2), Err(LineError::Json(_))));
        assert!(matches!(
            parse(r#"{"lengths": "long"}"#, 2),
            Err(LineError::Json(_))
        ));
        assert!(matches!(
            parse(r#"{"timestamp_ns": -5, "lengths": [1, 2]}"#, 2),
            Err(LineError::Json(_))
        ));
        assert_eq!(
            parse(r#"{"lengths": [1.0, 2.0, 3.0]}"#, 2),
            Err(LineError::WrongLength {
                field: "lengths",
                got: 3,
                cables: 2
            })
        );
        assert_eq!(
            parse(r#"{"lengths": [1, 1], "attitude": [0, 0, 0, 2]}"#, 2),
            Err(LineError::Attitude)
        );
        assert_eq!(
            parse(r#"{"lengths": [1, 1], "tilt": [0.1]}"#, 2),
            Err(LineError::Tilt)
        );
        assert_eq!(parse(r#"{"phi": [null, null]}"#, 2), Err(LineError::Empty));
        assert_eq!(parse("{}", 2), Err(LineError::Empty));
        // NaN is not JSON.
        assert!(matches!(
            parse(r#"{"lengths": [NaN, 1]}"#, 2),
            Err(LineError::Json(_))
        ));
    }

    #[test]
    fn a_stream_ends_with_end_and_numbers_its_lines() {
        let data = b"{\"lengths\": [1]}\n\xff\xfe\nlast without newline".to_vec();
        let rx = spawn_stream(Box::new(std::io::Cursor::new(data))).unwrap();
        let events: Vec<Event> = rx.iter().collect();
        assert_eq!(events.len(), 4);
        let Event::Line(l) = &events[1] else {
            panic!("{events:?}")
        };
        assert_eq!(l.number, 2);
        assert!(matches!(parse_line(l, 1), Err(LineError::Json(_))));
        let Event::Line(l) = &events[2] else {
            panic!("{events:?}")
        };
        assert_eq!((l.number, l.text.as_str()), (3, "last without newline"));
        assert!(matches!(events[3], Event::End));
    }

    #[test]
    fn udp_datagrams_are_lines() {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = socket.local_addr().unwrap();
        let rx = spawn_udp(socket).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        tx.send_to(br#"{"lengths": [2.5]}"#, addr).unwrap();
        tx.send_to(b"garbage", addr).unwrap();
        let timeout = std::time::Duration::from_secs(10);
        let Ok(Event::Line(a)) = rx.recv_timeout(timeout) else {
            panic!("no datagram")
        };
        let Ok(Event::Line(b)) = rx.recv_timeout(timeout) else {
            panic!("no second datagram")
        };
        assert_eq!(parse_line(&a, 1).unwrap().unwrap().values[0], 2.5);
        assert_eq!(b.number, 2);
        assert!(parse_line(&b, 1).is_err());
    }
}
