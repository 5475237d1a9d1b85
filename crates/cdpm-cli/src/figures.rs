//! Figures drawn from a fused log, shared by `cdpm demo` and `cdpm reproduce`.

use std::path::Path;

use crate::error::{CliError, LogError};
use crate::svg::{self, Stroke};
use cdpm_log::mcap_io::{McapEvent, McapFile};
use cdpm_log::metrics::Truth;
use cdpm_log::ros2::{self, PoseStamped, PoseWithCovarianceStamped};

/// The estimators' pose topics and how each is drawn. Distinct strokes, not only colours, so
/// that a line that lies under another one still shows.
const ESTIMATORS: [(&str, &str, &str, Stroke); 3] = [
    ("/cdpm/lengths", "lengths only", "#1f77b4", Stroke::Dashed),
    ("/cdpm/angles", "angles only", "#2ca02c", Stroke::Dotted),
    ("/cdpm/fusion", "fusion", "#d62728", Stroke::Solid),
];

/// Ground truth and estimates read from a fused log: (time [s from the first message],
/// position).
struct Tracks {
    truth: Vec<(f64, [f64; 2])>,
    est: [Vec<(f64, [f64; 2])>; 3],
    /// The truth by log time [ns], for the errors.
    lookup: Truth,
    /// Log time of the first message [ns].
    t0: u64,
}

fn read_tracks(fused: &Path) -> Result<Tracks, CliError> {
    let file = McapFile::open(fused).map_err(|source| LogError::Input {
        path: fused.to_path_buf(),
        source: Box::new(source),
    })?;
    let mut tr = Tracks {
        truth: Vec::new(),
        est: Default::default(),
        lookup: Truth::default(),
        t0: 0,
    };
    let mut first = None;
    for ev in file.walk() {
        let Ok(McapEvent::Message(m)) = ev else {
            continue;
        };
        let z = *first.get_or_insert(m.log_time);
        let t = m.log_time.saturating_sub(z) as f64 * 1e-9;
        let topic = m.channel.topic.as_str();
        if topic == "/ground_truth" {
            if let Ok(p) = ros2::decode::<PoseStamped>(&m.data) {
                let q = p.pose.position;
                tr.truth.push((t, [q.x, q.y]));
                tr.lookup.push(m.log_time, [q.x, q.y, q.z]);
            }
        } else if let Some(k) = ESTIMATORS.iter().position(|e| e.0 == topic)
            && let Ok(p) = ros2::decode::<PoseWithCovarianceStamped>(&m.data)
        {
            let q = p.pose.pose.position;
            tr.est[k].push((t, [q.x, q.y]));
        }
    }
    tr.t0 = first.unwrap_or(0);
    Ok(tr)
}

/// x and y over time from a fused log: truth and the estimators raw (the paper's Fig. 7),
/// with the initial offset removed (Fig. 8), and each estimator's error against the truth
/// at the same instant (within 5 ms), in centimetres.
pub fn trajectory_svg(fused: &Path, title: &str) -> Result<String, CliError> {
    let tr = read_tracks(fused)?;
    let first_truth = tr.truth.first().map(|t| t.1);
    let mut panels = Vec::new();
    for (kind, axis) in [(0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1)] {
        let name = ["x", "y"][axis];
        let mut series = Vec::new();
        if kind < 2 {
            series.push(svg::Series {
                label: "ground truth",
                colour: "#000000",
                stroke: Stroke::Wide,
                points: tr.truth.iter().map(|(t, p)| (*t, p[axis])).collect(),
            });
        }
        for (k, &(_, label, colour, stroke)) in ESTIMATORS.iter().enumerate() {
            let est = &tr.est[k];
            let points = match kind {
                0 => est.iter().map(|(t, p)| (*t, p[axis])).collect(),
                1 => {
                    let off = match (est.first(), first_truth) {
                        (Some(e), Some(g)) => e.1[axis] - g[axis],
                        _ => 0.0,
                    };
                    est.iter().map(|(t, p)| (*t, p[axis] - off)).collect()
                }
                _ => est
                    .iter()
                    .map(|(t, p)| {
                        let ns = tr.t0 + (t * 1e9).round() as u64;
                        let e = tr
                            .lookup
                            .nearest(ns, 5_000_000)
                            .map_or(f64::NAN, |g| 100.0 * (p[axis] - g[axis]));
                        (*t, e)
                    })
                    .collect(),
            };
            series.push(svg::Series {
                label,
                colour,
                stroke,
                points,
            });
        }
        let (title, y_label) = match kind {
            0 => (format!("{name}, raw (Fig. 7)"), format!("{name} [m]")),
            1 => (
                format!("{name}, initial offset removed (Fig. 8)"),
                format!("{name} [m]"),
            ),
            _ => (
                format!("{name} error against the ground truth, raw"),
                format!("{name} error [cm]"),
            ),
        };
        panels.push((title, y_label, series));
    }
    let panels: Vec<svg::Panel> = panels
        .into_iter()
        .map(|(title, y_label, series)| svg::Panel {
            title,
            y_label,
            series,
        })
        .collect();
    Ok(svg::plot(title, "time [s]", &panels))
}
