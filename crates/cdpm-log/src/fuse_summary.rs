//! `cdpm fuse`'s text and JSON results: the error table against the paper's, the summary,
//! the warnings, the report file.

use std::path::Path;

use cdpm_core::Method;

use crate::error::LogError;
use crate::estimator::Estimator;
use crate::outputs;
use crate::report::FuseReport;

/// The paper's results for an estimator (Table I rms, max; Table II rms, max) \[cm\].
pub trait PaperResults {
    fn paper(self) -> [f64; 4];
}

impl PaperResults for Method {
    fn paper(self) -> [f64; 4] {
        match self {
            Method::Lengths => [3.92, 5.01, 1.52, 6.32],
            Method::Angles => [4.18, 10.52, 3.90, 12.3],
            Method::Fusion => [3.19, 4.16, 1.25, 3.48],
        }
    }
}

/// The paper has no filter or smoother: NaN.
impl PaperResults for Estimator {
    fn paper(self) -> [f64; 4] {
        self.method().map_or([f64::NAN; 4], Method::paper)
    }
}

/// The Table-I/II style comparison; `with_paper` adds the paper's numbers.
pub fn error_table(report: &FuseReport, with_paper: bool) -> String {
    let mut rows = Vec::new();
    let f = |v: f64| {
        if v.is_finite() {
            format!("{v:.2}")
        } else {
            "-".into()
        }
    };
    for e in &report.estimators {
        let Some(err) = &e.errors else { continue };
        let mut row = vec![
            match e.estimator {
                Estimator::Solve(Method::Lengths) => "lengths only".to_string(),
                Estimator::Solve(Method::Angles) => "angles only".to_string(),
                e => e.name().to_string(),
            },
            f(err.raw.rms_cm),
            f(err.raw.max_cm),
            f(err.aligned.rms_cm),
            f(err.aligned.max_cm),
        ];
        if with_paper {
            let p = e.estimator.paper();
            row.extend(p.iter().map(|&v| f(v)));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return String::new();
    }
    let mut header = vec![
        "estimator",
        "raw rms",
        "raw max",
        "aligned rms",
        "aligned max",
    ];
    if with_paper {
        header.extend(["paper I rms", "I max", "II rms", "II max"]);
    }
    let mut s = format!(
        "position error vs ground truth [cm] ({} samples matched on {}; raw = Table I, \
         aligned = Table II: initial offset removed)\n",
        report.ground_truth_matched, report.ground_truth_topic
    );
    s.push_str(&crate::format::table("  ", &header, &rows));
    s
}

/// The flagged measurements per estimator and cable, if any, and the robust loss's flags.
fn flags_text(r: &FuseReport) -> String {
    let mut s = String::new();
    for e in &r.estimators {
        if let Some(k) = r.loss_scale {
            s.push_str(&format!(
                "  {}: {} loss (k = {k} σ) flagged {} measurements in {} samples\n",
                e.estimator.name(),
                r.loss,
                e.loss_flagged,
                e.samples_loss_flagged
            ));
        }
        let flagged: Vec<String> = e
            .flags
            .iter()
            .flat_map(|f| {
                [("length", f.length), ("theta", f.theta), ("phi", f.phi)]
                    .into_iter()
                    .filter(|(_, n)| *n > 0)
                    .map(move |(m, n)| format!("cable {} {m}: {n}", f.cable))
            })
            .collect();
        if !flagged.is_empty() {
            s.push_str(&format!(
                "  {}: samples whose worst measurement is beyond {} σ: {}\n",
                e.estimator.name(),
                r.outlier_threshold,
                flagged.join(", ")
            ));
        }
    }
    s
}

/// The text summary of a report.
pub fn summary_text(r: &FuseReport, with_paper: bool) -> String {
    let c = &r.input_counts;
    let mut s = format!(
        "fused {} samples from {} measurement messages ({} messages read) in {:.2} s\n",
        c.samples, c.measurement_messages, c.messages, r.seconds
    );
    s.push_str(&format!("wrote {}\n", r.output));
    let mut est_rows = Vec::new();
    for e in &r.estimators {
        est_rows.push(vec![
            e.estimator.name().to_string(),
            e.converged.to_string(),
            e.not_converged.to_string(),
            e.failed.to_string(),
            e.not_fitting.to_string(),
            // The filter and smoother do not iterate.
            match e.estimator.is_tracking() {
                true => "-".to_string(),
                false => format!("{:.2}", e.mean_iterations),
            },
        ]);
    }
    s.push_str(&crate::format::table(
        "  ",
        &[
            "estimator",
            "converged",
            "not converged",
            "failed",
            "not fitting σ",
            "mean iterations",
        ],
        &est_rows,
    ));
    s.push_str(&flags_text(r));
    let mut notes = Vec::new();
    let mut note = |n: u64, what: &str| {
        if n > 0 {
            notes.push(format!("{n} {what}"));
        }
    };
    note(c.undecodable_messages, "undecodable messages (skipped)");
    note(
        c.joint_count_mismatches,
        "messages with mismatched joint counts",
    );
    note(c.nan_values, "non-finite values (treated as missing)");
    note(
        c.invalid_attitudes,
        "attitudes that are not unit quaternions (read as none)",
    );
    note(
        c.invalid_tilts,
        "tilts that are not two finite values (read as none)",
    );
    note(c.missing_measurements, "missing measurements");
    note(c.incomplete_samples, "incomplete samples");
    note(c.out_of_order_samples, "out-of-order samples");
    note(c.paired_messages, "messages paired by timestamp");
    for n in notes {
        s.push_str(&format!("  note: {n}\n"));
    }
    if !c.unknown_joints.is_empty() {
        s.push_str(&format!(
            "  note: joints not used: {}\n",
            c.unknown_joints.join(", ")
        ));
    }
    for t in &c.missing_topics {
        s.push_str(&format!("  note: topic {t} is not in the log\n"));
    }
    for t in &c.unusable_channels {
        s.push_str(&format!("  note: channel {t} cannot be read\n"));
    }
    let table = error_table(r, with_paper);
    if table.is_empty() {
        s.push_str(&format!(
            "no ground truth on {} (no error table)\n",
            r.ground_truth_topic
        ));
    } else {
        s.push_str(&table);
    }
    s
}

/// Writes a report as pretty JSON (complete or not at all).
pub fn write_report(path: &Path, r: &FuseReport) -> Result<(), LogError> {
    let mut text = serde_json::to_string_pretty(r).unwrap_or_default();
    text.push('\n');
    outputs::write_atomic(path, text.as_bytes())
}

/// The warnings of a finished run, for stderr.
pub fn warnings(r: &FuseReport) -> String {
    let mut s = String::new();
    let samples = r.input_counts.samples;
    let mut imu = r.input_counts.imu.warnings(samples);
    imu.extend(r.input_counts.tilt.warnings(samples));
    for w in r.input_warnings.iter().chain(&imu) {
        s.push_str(&format!("cdpm: warning: {w}\n"));
    }
    if !r.mismatch.is_empty() {
        s.push_str("cdpm: warning: the robot file probably does not match the log (--strict makes this an error):\n");
        for m in &r.mismatch {
            s.push_str(&format!("  {m}\n"));
        }
    }
    if !r.input_counts.discovered_topics.is_empty() {
        s.push_str(&format!(
            "cdpm: note: measurements read from {}, found by their schema (the robot file's topics are not in the log)\n",
            r.input_counts.discovered_topics.join(", ")
        ));
    }
    s
}
