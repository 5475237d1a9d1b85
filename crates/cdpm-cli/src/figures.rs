//! Figures drawn from a fused log, shared by `cdpm demo` and `cdpm reproduce`.

use std::path::Path;

use crate::error::CliError;
use crate::mcap_io::{McapEvent, McapFile};
use crate::ros2::{self, PoseStamped, PoseWithCovarianceStamped};
use crate::svg;

/// x and y over time: truth and the estimators, raw (top) and with the initial offset
/// removed (bottom), from a fused log.
pub fn trajectory_svg(fused: &Path) -> Result<String, CliError> {
    let file = McapFile::open(fused).map_err(|source| CliError::Input {
        path: fused.to_path_buf(),
        source: Box::new(source),
    })?;
    let mut truth: Vec<(f64, [f64; 2])> = Vec::new();
    let mut est: Vec<Vec<(f64, [f64; 2])>> = vec![Vec::new(); 3];
    let mut t0 = None;
    let mut rel = |ns: u64| {
        let z = *t0.get_or_insert(ns);
        (ns.saturating_sub(z)) as f64 * 1e-9
    };
    for ev in file.walk() {
        let Ok(McapEvent::Message(m)) = ev else {
            continue;
        };
        let topic = m.channel.topic.as_str();
        if topic == "/ground_truth" {
            if let Ok(p) = ros2::decode::<PoseStamped>(&m.data) {
                truth.push((rel(m.log_time), [p.pose.position.x, p.pose.position.y]));
            }
        } else if let Some(k) = ["/cdpm/lengths", "/cdpm/angles", "/cdpm/fusion"]
            .iter()
            .position(|t| *t == topic)
            && let Ok(p) = ros2::decode::<PoseWithCovarianceStamped>(&m.data)
        {
            let q = p.pose.pose.position;
            est[k].push((rel(m.log_time), [q.x, q.y]));
        }
    }
    let labels = ["lengths only", "angles only", "fusion"];
    let colours = ["#1f77b4", "#2ca02c", "#d62728"];
    let first_truth = truth.first().map(|t| t.1);
    let mut panels = Vec::new();
    for (aligned, axis) in [(false, 0), (false, 1), (true, 0), (true, 1)] {
        let name = ["x", "y"][axis];
        let mut series = vec![svg::Series {
            label: "ground truth",
            colour: "black",
            dashed: true,
            points: truth.iter().map(|(t, p)| (*t, p[axis])).collect(),
        }];
        for k in 0..3 {
            let off = match (aligned, est[k].first(), first_truth) {
                (true, Some(e), Some(g)) => e.1[axis] - g[axis],
                _ => 0.0,
            };
            series.push(svg::Series {
                label: labels[k],
                colour: colours[k],
                dashed: false,
                points: est[k].iter().map(|(t, p)| (*t, p[axis] - off)).collect(),
            });
        }
        panels.push((
            if aligned {
                format!("{name}, initial offset removed (Fig. 8)")
            } else {
                format!("{name}, raw (Fig. 7)")
            },
            format!("{name} [m]"),
            series,
        ));
    }
    let panels: Vec<svg::Panel> = panels
        .iter()
        .map(|(title, y, series)| svg::Panel {
            title,
            y_label: y,
            series: series
                .iter()
                .map(|s| svg::Series {
                    label: s.label,
                    colour: s.colour,
                    dashed: s.dashed,
                    points: s.points.clone(),
                })
                .collect(),
        })
        .collect();
    Ok(svg::plot(
        "cdpm demo: pose of the end-effector, ground truth and the three estimators",
        "time [s]",
        &panels,
    ))
}
