//! A log's samples in memory, read exactly as `cdpm fuse` reads them (topics, joint names,
//! pairing of split messages, ground-truth matching): what `cdpm calibrate` and Python's
//! `cdpm.read_log` use.

use std::path::Path;

use cdpm_analysis::RobotDescription;

use crate::error::LogError;
use crate::input::Partial;
pub use crate::log_input::LogQuery;
use crate::log_input::{InputCounts, OpenedLog, open_log};
use crate::mcap_io::McapEvent;
use crate::metrics::Truth;
use crate::verdict;

/// Every sample of a log, in read order.
#[derive(Debug, Clone)]
pub struct LogSamples {
    /// What was read and what was wrong with it (as in `cdpm fuse --report`).
    pub counts: InputCounts,
    pub cables: usize,
    /// Sample times (header stamp, else log time) \[ns\].
    pub times_ns: Vec<u64>,
    /// `samples × cables × 3`: length \[m\], θ, φ \[rad\] of each cable as logged (sensor
    /// offsets not removed); NaN where the sample has no value.
    pub values: Vec<f64>,
    /// `samples × 3`: the attitude reading (rotation vector \[rad\]) of the Imu message paired
    /// with each sample (the nearest within the pairing tolerance); NaN where none is or the
    /// robot reads no Imu.
    pub attitude: Vec<f64>,
    /// `samples × 2`: the tilt reading (roll, pitch \[rad\]) paired with each sample; NaN
    /// where none is or the robot reads no inclinometer.
    pub tilt: Vec<f64>,
    /// `samples × 3`: the ground-truth position matched to each sample (the nearest in time
    /// within the pairing tolerance, as `fuse` matches it); NaN where none is.
    pub truth: Vec<f64>,
    /// Every ground-truth message read: times \[ns\] and positions, in time order.
    pub truth_times_ns: Vec<u64>,
    pub truth_positions: Vec<[f64; 3]>,
    /// The ground-truth topic read and the pairing tolerance used \[ns\].
    pub ground_truth_topic: String,
    pub tolerance_ns: u64,
    /// What reading skipped (rows and cells of a CSV log).
    pub warnings: Vec<String>,
}

impl LogSamples {
    pub fn samples(&self) -> usize {
        self.times_ns.len()
    }
}

/// Reads every sample of the log at `path` for the robot `desc`. A file that cannot be read
/// to its end, or that holds no sample, is an error (with what the log holds).
pub fn read_samples(
    path: &Path,
    desc: &RobotDescription,
    query: &LogQuery,
) -> Result<LogSamples, LogError> {
    let patterns = query.joints.patterns()?;
    let OpenedLog {
        file,
        mut input,
        gt_topic,
        tolerance_ns,
        notes,
    } = open_log(path, desc, query)?;
    let topics = input.topics().to_vec();
    let mut samples: Vec<Partial> = Vec::new();
    let mut truth = Truth::default();
    let mut truth_read = Vec::new();
    for ev in file.walk() {
        match ev {
            Err(e) => {
                return Err(LogError::Input {
                    path: path.to_path_buf(),
                    source: Box::new(e),
                });
            }
            Ok(McapEvent::Channel(c)) => input.channel(&c),
            Ok(McapEvent::Message(msg)) => input.message(&msg, &mut samples),
            Ok(_) => {}
        }
        for (t, p) in input.take_truth() {
            truth.push(t, p);
            truth_read.push((t, p));
        }
    }
    input.finish(&mut samples);
    if samples.is_empty() {
        return Err(verdict::no_measurements(
            path,
            &input.counts,
            &patterns,
            &topics,
        ));
    }
    let m = desc.cables.len();
    let mut matched = Vec::with_capacity(3 * samples.len());
    for p in &samples {
        matched.extend(truth.nearest(p.t, tolerance_ns).unwrap_or([f64::NAN; 3]));
    }
    truth_read.sort_by_key(|s| s.0);
    Ok(LogSamples {
        counts: input.counts,
        cables: m,
        times_ns: samples.iter().map(|p| p.t).collect(),
        attitude: samples.iter().flat_map(|p| p.attitude).collect(),
        tilt: samples.iter().flat_map(|p| p.tilt).collect(),
        values: samples.into_iter().flat_map(|p| p.values).collect(),
        truth: matched,
        truth_times_ns: truth_read.iter().map(|s| s.0).collect(),
        truth_positions: truth_read.into_iter().map(|s| s.1).collect(),
        ground_truth_topic: gt_topic,
        tolerance_ns,
        warnings: notes,
    })
}
