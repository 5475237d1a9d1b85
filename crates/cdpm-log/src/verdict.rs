//! What a finished `fuse` run means: whether the log held measurements of the robot's cables,
//! whether the estimators solved anything, and whether the robot file matches the log.
//!
//! A run is an error (exit 1, nothing written) when the log holds no usable measurement or
//! no estimator solved any sample; the message says why, from what was counted while
//! reading. A run that solved samples but shows the signs of a robot file that does not
//! describe the log's robot is reported with a plain warning ([`mismatch`]): most of the
//! log's joint names unused, cables of the robot without any measurement, or estimates whose
//! cost most of the time exceeds what the robot's σ explain.

use std::collections::BTreeSet;
use std::path::Path;

use cdpm_analysis::DynRobot;

use crate::error::LogError;
use crate::joint_names::JointPatterns;
use crate::log_input::InputCounts;
use crate::pipeline::FIT_PROBABILITY;
use crate::report::EstimatorReport;

/// Share of the solved samples that must fail the χ² test for [`mismatch`] to say so.
pub const MISFIT_SHARE: f64 = 0.5;

/// Cable numbers as a short list: `1–8`, `1, 3, 5–6`.
fn ranges(cables: &BTreeSet<u32>) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut it = cables.iter().copied().peekable();
    while let Some(a) = it.next() {
        let mut b = a;
        while it.peek() == Some(&(b + 1)) {
            b += 1;
            it.next();
        }
        parts.push(if a == b {
            a.to_string()
        } else {
            format!("{a}–{b}")
        });
    }
    parts.join(", ")
}

/// Up to `n` names, then how many more.
fn some_names(names: &[String], n: usize) -> String {
    let mut s = names.iter().take(n).cloned().collect::<Vec<_>>().join(", ");
    if names.len() > n {
        s.push_str(&format!(" and {} more", names.len() - n));
    }
    s
}

/// The cable numbers the log's joint names carry under the patterns.
fn log_cables(counts: &InputCounts, patterns: &JointPatterns) -> BTreeSet<u32> {
    patterns
        .match_names(&counts.joint_name_list)
        .cables
        .into_keys()
        .collect()
}

/// The robot's cables (from 1) of which the log has no measurement the robot uses.
fn unmeasured_cables(counts: &InputCounts, robot: &DynRobot) -> BTreeSet<u32> {
    let expected = &counts.expected_slots;
    (0..robot.cables())
        .filter(|&i| {
            (0..3).all(|k| {
                !expected.get(3 * i + k).copied().unwrap_or(false)
                    || counts.values_per_slot.get(3 * i + k).copied().unwrap_or(0) == 0
            })
        })
        .map(|i| i as u32 + 1)
        .collect()
}

/// How the cable counts of the robot and the log differ, if they do.
fn cable_counts(
    counts: &InputCounts,
    robot: &DynRobot,
    patterns: &JointPatterns,
) -> Option<String> {
    let m = robot.cables() as u32;
    let in_log = log_cables(counts, patterns);
    let beyond: BTreeSet<u32> = in_log.iter().copied().filter(|&i| i > m).collect();
    if !beyond.is_empty() {
        return Some(format!(
            "the robot file has {m} cables but the log names joints of cables {}",
            ranges(&in_log)
        ));
    }
    let missing = unmeasured_cables(counts, robot);
    if !missing.is_empty() && counts.samples > 0 {
        return Some(format!(
            "the robot file has {m} cables but the log has no measurement of cables {}{}",
            ranges(&missing),
            if in_log.is_empty() {
                String::new()
            } else {
                format!(" (its joints name cables {})", ranges(&in_log))
            }
        ));
    }
    None
}

/// The error of a run that found no sample: why, and what the log holds.
pub fn no_measurements(
    input: &Path,
    counts: &InputCounts,
    patterns: &JointPatterns,
    topics: &[String],
) -> LogError {
    let reason = if counts.measurement_messages == 0 {
        let looked = if counts.discovered_topics.is_empty() {
            topics.join(", ")
        } else {
            counts.discovered_topics.join(", ")
        };
        let mut r = format!(
            "no sensor_msgs/msg/JointState (cdr) or cdpm.CableSample (json) message on {looked}"
        );
        if counts.undecodable_messages > 0 {
            r.push_str(&format!(
                " ({} undecodable messages there)",
                counts.undecodable_messages
            ));
        }
        r.push_str("; --topic names the measurement topics");
        r
    } else {
        let cables = log_cables(counts, patterns);
        format!(
            "none of the robot file's joints ({}) is in the log's {} JointState messages, whose \
             joints are {}{}; the robot file's joint_length/_theta/_phi or --length-joint, \
             --theta-joint, --phi-joint name them",
            some_names(&counts.expected_joints, 6),
            counts.measurement_messages,
            some_names(&counts.joint_name_list, 8),
            if cables.is_empty() {
                String::new()
            } else {
                format!(" (cables {})", ranges(&cables))
            }
        )
    };
    LogError::NoMeasurements {
        input: input.to_path_buf(),
        reason,
        holds: counts.holdings(),
    }
}

/// The error of a run in which samples were read but no estimator solved any: why.
pub fn nothing_solved(
    input: &Path,
    counts: &InputCounts,
    estimators: &[EstimatorReport],
    robot: &DynRobot,
    patterns: &JointPatterns,
) -> Option<LogError> {
    if estimators.iter().any(|e| e.converged + e.not_converged > 0) {
        return None;
    }
    let mut reasons = Vec::new();
    if let Some(r) = cable_counts(counts, robot, patterns) {
        reasons.push(r);
    }
    if let Some(topic) = &counts.imu.topic
        && counts.imu.samples_with_attitude == 0
    {
        reasons.push(format!(
            "no sample has an attitude reading ({} sensor_msgs/msg/Imu messages on {topic})",
            counts.imu.messages
        ));
    }
    if let Some(topic) = &counts.tilt.topic
        && counts.tilt.samples_with_tilt == 0
    {
        reasons.push(format!(
            "no sample has a tilt reading ({} sensor_msgs/msg/Imu messages on {topic})",
            counts.tilt.messages
        ));
    }
    for e in estimators {
        if let Some(f) = e.failures.first() {
            reasons.push(format!(
                "{}: {} ({} samples)",
                e.estimator.name(),
                f.reason,
                f.samples
            ));
        }
    }
    Some(LogError::NothingSolved {
        input: input.to_path_buf(),
        samples: counts.samples,
        reason: reasons.join("; "),
    })
}

/// The signs that the robot file does not describe the log's robot, one sentence each
/// (none for a run that shows none).
pub fn mismatch(
    counts: &InputCounts,
    estimators: &[EstimatorReport],
    robot: &DynRobot,
    patterns: &JointPatterns,
) -> Vec<String> {
    let mut signs = Vec::new();
    if counts.joint_names > 0 && 2 * counts.joint_names_used < counts.joint_names {
        signs.push(format!(
            "only {} of the log's {} joint names are measurements of this robot",
            counts.joint_names_used, counts.joint_names
        ));
    }
    if let Some(r) = cable_counts(counts, robot, patterns) {
        signs.push(r);
    }
    for e in estimators {
        let solved = e.fitting + e.not_fitting;
        if solved > 0 && e.not_fitting as f64 > MISFIT_SHARE * solved as f64 {
            signs.push(format!(
                "{}: the residuals exceed what the robot's σ explain in {:.0} % of the {} \
                 samples solved (χ² test at p = {FIT_PROBABILITY})",
                e.estimator.name(),
                100.0 * e.not_fitting as f64 / solved as f64,
                solved
            ));
        }
    }
    signs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cable_ranges() {
        let s = |v: &[u32]| ranges(&v.iter().copied().collect());
        assert_eq!(s(&[1, 2, 3, 4, 5, 6, 7, 8]), "1–8");
        assert_eq!(s(&[1, 3, 5, 6]), "1, 3, 5–6");
        assert_eq!(s(&[]), "");
    }
}
