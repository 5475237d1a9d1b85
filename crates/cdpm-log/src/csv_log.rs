//! CSV logs in. A CSV file (a header row, one sample per row) is read as the MCAP log that
//! holds the same samples: one `sensor_msgs/msg/JointState` per row with the robot's joint
//! names, and the ground truth as `geometry_msgs/msg/PoseStamped`. `fuse`, `calibrate` and
//! `cdpm.read_log` then read it with the same pairing, counts and checks as a ROS bag, and
//! `fuse` copies the samples into its output. The MCAP is an unnamed temporary file, which
//! the OS removes when it is closed (also after a crash); its chunks are zstd-compressed
//! because `fuse` copies them whole into the output. Columns: docs/conventions.md §CSV logs.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use cdpm_analysis::RobotDescription;
use cdpm_analysis::robot_file::{CsvColumns, TimeUnit};
use mcap::records::MessageHeader;

use crate::error::LogError;
use crate::imu_input;
use crate::input::JointMap;
use crate::ros2::{self, Header, Imu, JointState, Pose, PoseStamped, Ros2Message, Time};

/// Whether `path` names a CSV log (`.csv` or `.tsv`, any case).
pub fn is_csv(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("csv") || e.eq_ignore_ascii_case("tsv"))
}

/// What reading a CSV log skipped, for the report's warnings.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CsvNotes {
    pub rows: u64,
    /// Rows without a usable time, or malformed (wrong number of fields): skipped.
    pub skipped_rows: u64,
    /// The first skipped row: its line and why.
    pub first_skipped: Option<(u64, String)>,
    /// Measurement or ground-truth cells that are not numbers (empty cells, `nan` and `NA`
    /// are missing values, not errors): read as missing.
    pub bad_values: u64,
    /// The first bad cell: line, column, text.
    pub first_bad_value: Option<(u64, String, String)>,
    /// Whether the ground-truth columns are in the header.
    pub ground_truth: bool,
}

impl CsvNotes {
    /// One line per kind of problem, empty when there was none.
    pub fn warnings(&self, path: &Path) -> Vec<String> {
        let mut w = Vec::new();
        if let Some((line, why)) = &self.first_skipped {
            w.push(format!(
                "{}: skipped {} of {} rows (the first at line {line}: {why})",
                path.display(),
                self.skipped_rows,
                self.rows
            ));
        }
        if let Some((line, col, text)) = &self.first_bad_value {
            w.push(format!(
                "{}: {} cells are not numbers and were read as missing (the first at line {line}, column {col}: {text:?})",
                path.display(),
                self.bad_values
            ));
        }
        w
    }
}

/// A column the reader uses: its index in the row, the value slot (or a ground-truth axis),
/// and the factor to SI units.
struct Column {
    index: usize,
    name: String,
    scale: f64,
}

/// The header's columns for a robot.
struct Layout {
    time: usize,
    unit: TimeUnit,
    measurements: Vec<Column>,
    truth: Option<[Column; 3]>,
    /// The attitude quaternion's columns (x, y, z, w), when the robot reads an attitude
    /// sensor and the header has all four.
    attitude: Option<[Column; 4]>,
    /// The inclinometer's roll and pitch columns, when the robot reads a tilt sensor and the
    /// header has both.
    tilt: Option<[Column; 2]>,
}

fn csv_error(path: &Path, line: Option<u64>, message: String) -> LogError {
    LogError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    }
}

impl Layout {
    fn new(
        path: &Path,
        header: &csv::ByteRecord,
        cols: &CsvColumns,
        map: &JointMap,
        reads: (bool, bool),
    ) -> Result<Self, LogError> {
        let (reads_attitude, reads_tilt) = reads;
        let names: Vec<String> = header
            .iter()
            .map(|f| String::from_utf8_lossy(f).trim().to_string())
            .collect();
        let mut first: HashMap<&str, usize> = HashMap::new();
        for (i, n) in names.iter().enumerate() {
            let used = *n == cols.time || map.resolve(std::slice::from_ref(n)).1 == 0;
            if first.insert(n, i).is_some() && used {
                return Err(csv_error(
                    path,
                    Some(1),
                    format!("column {n:?} appears twice in the header"),
                ));
            }
        }
        let listed = || names.join(", ");
        let Some(&time) = first.get(cols.time.as_str()) else {
            return Err(csv_error(
                path,
                Some(1),
                format!(
                    "no time column {:?} (set [log.csv] time in the robot file); the header has: {}",
                    cols.time,
                    listed()
                ),
            ));
        };
        let (slots, _) = map.resolve(&names);
        let length = cols.length_unit.metres();
        let angle = cols.angle_unit.radians();
        let measurements: Vec<Column> = slots
            .iter()
            .enumerate()
            .filter_map(|(index, s)| {
                s.map(|s| Column {
                    index,
                    name: names[index].clone(),
                    scale: if s % 3 == 0 { length } else { angle },
                })
            })
            .collect();
        if measurements.is_empty() {
            let expected: Vec<&str> = (0..map.expected.len())
                .filter(|&s| map.expected[s])
                .filter_map(|s| map.name_of(s))
                .collect();
            return Err(LogError::NoMeasurements {
                input: path.to_path_buf(),
                reason: format!(
                    "no column is named as a measurement of the robot (expected e.g. {})",
                    expected.join(", ")
                ),
                holds: format!("the header has: {}", listed()),
            });
        }
        // A group of columns is read when all of its columns are in the header.
        let group = |wanted: &[String], scale: f64| -> Option<Vec<Column>> {
            wanted
                .iter()
                .map(|n| {
                    first.get(n.as_str()).map(|&index| Column {
                        index,
                        name: names[index].clone(),
                        scale,
                    })
                })
                .collect()
        };
        fn fixed<const K: usize>(v: Option<Vec<Column>>) -> Option<[Column; K]> {
            v.and_then(|v| v.try_into().ok())
        }
        Ok(Layout {
            time,
            unit: cols.time_unit,
            measurements,
            truth: fixed(group(&cols.ground_truth, length)),
            attitude: fixed(group(&cols.attitude, 1.0).filter(|_| reads_attitude)),
            tilt: fixed(group(&cols.tilt, angle).filter(|_| reads_tilt)),
        })
    }
}

/// The value of a cell: `Ok(None)` when missing (empty, `nan`, `NA`), `Err` when not a number.
fn cell(field: &[u8]) -> Result<Option<f64>, ()> {
    let s = std::str::from_utf8(field).map_err(|_| ())?.trim();
    if s.is_empty() || s.eq_ignore_ascii_case("nan") || s.eq_ignore_ascii_case("na") {
        return Ok(None);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        _ => Err(()),
    }
}

/// A time cell in nanoseconds. Decimal text is converted exactly (no rounding through
/// `f64`, which would cost microseconds at epoch times); exponent notation goes through
/// `f64`.
pub(crate) fn parse_time(field: &[u8], unit: TimeUnit) -> Result<u64, String> {
    let s = std::str::from_utf8(field)
        .map_err(|_| "the time is not text".to_string())?
        .trim();
    let bad = || format!("time {s:?} is not a non-negative number");
    if s.is_empty() {
        return Err("no time".into());
    }
    let per = unit.nanos();
    if s.contains(['e', 'E']) {
        let v: f64 = s.parse().map_err(|_| bad())?;
        let ns = v * per as f64;
        return if ns.is_finite() && (0.0..1.8e19).contains(&ns) {
            Ok(ns.round() as u64)
        } else {
            Err(bad())
        };
    }
    let s = s.strip_prefix('+').unwrap_or(s);
    let (int, frac) = s.split_once('.').unwrap_or((s, ""));
    let digits = |d: &str| d.bytes().all(|b| b.is_ascii_digit());
    if (int.is_empty() && frac.is_empty()) || !digits(int) || !digits(frac) {
        return Err(bad());
    }
    let whole: u64 = if int.is_empty() {
        0
    } else {
        int.parse().map_err(|_| bad())?
    };
    // The fraction's digits that the unit resolves (the rest are below a nanosecond).
    let places = per.ilog10() as usize;
    let mut part = 0u64;
    for k in 0..places {
        let d = frac.as_bytes().get(k).map_or(0, |b| u64::from(b - b'0'));
        part = part * 10 + d;
    }
    whole
        .checked_mul(per)
        .and_then(|w| w.checked_add(part))
        .ok_or_else(|| format!("time {s:?} is beyond the year 2554"))
}

/// Where the converted samples go.
struct Sink<W: Write + Seek> {
    w: mcap::Writer<BufWriter<W>>,
    joints: u16,
    truth: u16,
    /// The Imu channel, for a log with attitude columns.
    imu: Option<u16>,
    /// The inclinometer's Imu channel, for a log with tilt columns.
    tilt: Option<u16>,
    seq: u32,
    frame: String,
}

impl<W: Write + Seek> Sink<W> {
    fn new(
        file: W,
        topic: &str,
        gt_topic: &str,
        platform_topics: [Option<&str>; 2],
        frame: &str,
    ) -> Result<Self, mcap::McapError> {
        let [imu_topic, tilt_topic] = platform_topics;
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(Some(mcap::Compression::Zstd))
            .create(BufWriter::new(file))?;
        let mut channel = |type_name: &str, text: String, topic: &str| {
            let schema = w.add_schema(type_name, "ros2msg", text.as_bytes())?;
            w.add_channel(schema, topic, "cdr", &BTreeMap::new())
        };
        let joints = channel(
            JointState::TYPE_NAME,
            ros2::schema_text::<JointState>(),
            topic,
        )?;
        let truth = channel(
            PoseStamped::TYPE_NAME,
            ros2::schema_text::<PoseStamped>(),
            gt_topic,
        )?;
        let mut imu_channel = |topic: Option<&str>| match topic {
            Some(t) => channel(Imu::TYPE_NAME, ros2::schema_text::<Imu>(), t).map(Some),
            None => Ok(None),
        };
        let imu = imu_channel(imu_topic)?;
        let tilt = imu_channel(tilt_topic)?;
        Ok(Sink {
            w,
            joints,
            truth,
            imu,
            tilt,
            seq: 0,
            frame: frame.to_string(),
        })
    }

    fn write(&mut self, channel_id: u16, t: u64, data: &[u8]) -> Result<(), mcap::McapError> {
        self.seq = self.seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: self.seq,
            log_time: t,
            publish_time: t,
        };
        self.w.write_to_known_channel(&header, data)
    }

    /// The row's attitude and tilt as Imu messages, when the log has their columns.
    fn platform(
        &mut self,
        layout: &Layout,
        cells: &mut impl FnMut(&Column) -> Option<f64>,
        t: u64,
    ) -> Result<(), mcap::McapError> {
        let mut quaternions = [None, None];
        if let (Some(att), Some(channel)) = (&layout.attitude, self.imu)
            && let [Some(x), Some(y), Some(z), Some(w)] = att.each_ref().map(&mut *cells)
        {
            // The reader refuses a quaternion far from unit norm (imu_input.rs).
            quaternions[0] = Some((channel, [x, y, z, w]));
        }
        if let (Some(tilt), Some(channel)) = (&layout.tilt, self.tilt)
            && let [Some(roll), Some(pitch)] = tilt.each_ref().map(&mut *cells)
        {
            quaternions[1] = Some((channel, imu_input::tilt_orientation([roll, pitch])));
        }
        for (channel, q) in quaternions.into_iter().flatten() {
            let msg = imu_input::quaternion_message(t, &self.frame, q);
            let data =
                ros2::encode(&msg).map_err(|e| mcap::McapError::Io(std::io::Error::other(e)))?;
            self.write(channel, t, &data)?;
        }
        Ok(())
    }

    fn truth(&mut self, t: u64, p: [f64; 3]) -> Result<(), mcap::McapError> {
        let msg = PoseStamped {
            header: Header {
                stamp: Time::from_nanos(t),
                frame_id: self.frame.clone(),
            },
            pose: Pose::new(p, [0.0, 0.0, 0.0, 1.0]),
        };
        let data = ros2::encode(&msg).map_err(|e| mcap::McapError::Io(std::io::Error::other(e)))?;
        self.write(self.truth, t, &data)
    }
}

/// Reads the CSV log at `path` into an unnamed temporary MCAP file (see the module
/// documentation): JointState on `topic`, ground truth on `gt_topic`, the attitude columns
/// as `sensor_msgs/msg/Imu` on the robot's Imu topic.
pub(crate) fn csv_as_mcap(
    path: &Path,
    desc: &RobotDescription,
    map: &JointMap,
    topics: (&str, &str),
) -> Result<(File, CsvNotes), LogError> {
    let source = File::open(path).map_err(|e| csv_error(path, None, e.to_string()))?;
    let io = |e: std::io::Error| csv_error(path, None, e.to_string());
    let mapped = match source.metadata().map_err(io)?.len() {
        0 => None,
        // SAFETY: read-only and private, as the MCAP reader's map (mcap_io/read.rs).
        _ => Some(unsafe { memmap2::Mmap::map(&source) }.map_err(io)?),
    };
    let bytes: &[u8] = mapped.as_deref().unwrap_or(&[]);
    let temp = tempfile::tempfile().map_err(|e| temp_error(path, e))?;
    let (mut file, notes) = csv_bytes_as_mcap(bytes, path, desc, map, topics, temp)?;
    file.rewind().map_err(|e| temp_error(path, e))?;
    Ok((file, notes))
}

/// `csv_as_mcap` on the bytes of a CSV log (`path` names it in errors), writing the MCAP
/// to `out`.
pub fn csv_bytes_as_mcap<W: Write + Seek>(
    bytes: &[u8],
    path: &Path,
    desc: &RobotDescription,
    map: &JointMap,
    topics: (&str, &str),
    out: W,
) -> Result<(W, CsvNotes), LogError> {
    let cols = desc.log.csv.clone().unwrap_or_default();
    let delimiter = cols.delimiter_byte().unwrap_or(b',');
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(delimiter)
        .flexible(true)
        .comment(Some(b'#'))
        .from_reader(bytes);
    let header = reader
        .byte_headers()
        .map_err(|e| csv_error(path, Some(1), e.to_string()))?
        .clone();
    let mut lines = Lines::default();
    let (imu_topic, tilt_topic) = (desc.imu_topic(), desc.tilt_topic());
    let reads = (imu_topic.is_some(), tilt_topic.is_some());
    let layout = Layout::new(path, &header, &cols, map, reads)?;
    let mcap_error = |e: mcap::McapError| temp_error(path, std::io::Error::other(e));
    let imu_topic = imu_topic.filter(|_| layout.attitude.is_some());
    let tilt_topic = tilt_topic.filter(|_| layout.tilt.is_some());
    if imu_topic.is_some() && imu_topic == tilt_topic {
        return Err(csv_error(
            path,
            Some(1),
            "attitude and tilt columns need different topics ([log] imu and tilt in the robot file)"
                .into(),
        ));
    }
    let frame = &desc.log.frame_id;
    let mut sink =
        Sink::new(out, topics.0, topics.1, [imu_topic, tilt_topic], frame).map_err(mcap_error)?;
    let mut notes = CsvNotes {
        ground_truth: layout.truth.is_some(),
        ..CsvNotes::default()
    };
    let mut record = csv::ByteRecord::new();
    let mut msg = JointState::default();
    loop {
        let at = reader.position().byte();
        match reader.read_byte_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                notes.rows += 1;
                let line = lines.of_record(bytes, at);
                skip(&mut notes, line, e.to_string());
                continue;
            }
        }
        notes.rows += 1;
        let line = lines.of_record(bytes, record.position().map_or(at, |p| p.byte()));
        if record.len() != header.len() {
            let why = format!("{} fields, the header has {}", record.len(), header.len());
            skip(&mut notes, line, why);
            continue;
        }
        let t = match parse_time(&record[layout.time], layout.unit) {
            Ok(t) => t,
            Err(why) => {
                skip(&mut notes, line, why);
                continue;
            }
        };
        msg.header.stamp = Time::from_nanos(t);
        msg.name.clear();
        msg.position.clear();
        for c in &layout.measurements {
            if let Some(v) = value(&mut notes, line, c, &record[c.index]) {
                msg.name.push(c.name.clone());
                msg.position.push(v);
            }
        }
        let data = ros2::encode(&msg).map_err(|e| temp_error(path, std::io::Error::other(e)))?;
        sink.write(sink.joints, t, &data).map_err(mcap_error)?;
        if let Some(truth) = &layout.truth {
            let p = truth
                .each_ref()
                .map(|c| value(&mut notes, line, c, &record[c.index]));
            if let [Some(x), Some(y), Some(z)] = p {
                sink.truth(t, [x, y, z]).map_err(mcap_error)?;
            }
        }
        let mut cells = |c: &Column| value(&mut notes, line, c, &record[c.index]);
        sink.platform(&layout, &mut cells, t).map_err(mcap_error)?;
    }
    sink.w.finish().map_err(mcap_error)?;
    let out = sink
        .w
        .into_inner()
        .into_inner()
        .map_err(|e| temp_error(path, e.into_error()))?;
    Ok((out, notes))
}

/// Line numbers of records. The csv reader's own positions point at the end of the previous
/// record (CRLF files) or at comment lines before the record, so the record's first line is
/// found from there: past line ends, blank lines and comments.
#[derive(Debug, Default)]
struct Lines {
    /// A byte offset and the number of line ends before it.
    at: usize,
    ends: u64,
}

impl Lines {
    fn of_record(&mut self, bytes: &[u8], from: u64) -> u64 {
        let from = (from as usize).min(bytes.len());
        if from < self.at {
            *self = Lines::default();
        }
        self.ends += bytes[self.at..from].iter().filter(|&&b| b == b'\n').count() as u64;
        self.at = from;
        let (mut i, mut ends) = (from, self.ends);
        let line_start = |i: usize| i == 0 || bytes[i - 1] == b'\n';
        while i < bytes.len() {
            match bytes[i] {
                b'\r' => i += 1,
                b'\n' => {
                    i += 1;
                    ends += 1;
                }
                b'#' if line_start(i) => {
                    let rest = &bytes[i..];
                    match rest.iter().position(|&b| b == b'\n') {
                        Some(n) => {
                            i += n + 1;
                            ends += 1;
                        }
                        None => i = bytes.len(),
                    }
                }
                _ => break,
            }
        }
        ends + 1
    }
}

fn skip(notes: &mut CsvNotes, line: u64, why: String) {
    notes.skipped_rows += 1;
    notes.first_skipped.get_or_insert((line, why));
}

/// A cell's value in SI units, counting a cell that is not a number.
fn value(notes: &mut CsvNotes, line: u64, c: &Column, field: &[u8]) -> Option<f64> {
    match cell(field) {
        Ok(v) => v.map(|v| v * c.scale),
        Err(()) => {
            notes.bad_values += 1;
            notes.first_bad_value.get_or_insert_with(|| {
                let text = String::from_utf8_lossy(field).into_owned();
                (line, c.name.clone(), text)
            });
            None
        }
    }
}

fn temp_error(path: &Path, e: std::io::Error) -> LogError {
    LogError::Csv {
        path: PathBuf::from(path),
        line: None,
        message: format!("cannot write its samples to a temporary file: {e}"),
    }
}

#[cfg(test)]
#[path = "csv_log_tests.rs"]
mod tests;
