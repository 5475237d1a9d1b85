//! The workspace map of Fig. 5: the three regions of the paper's comparison (lengths only,
//! angles only, their intersection) at every pose of a grid, and the fusion gain.

use cdpm_core::{Method, Pose, Robot};
use nalgebra::Vector3;
use rayon::prelude::*;

use super::{
    BoxMethod, ErrorBounds, RegionError, Result, RowSet, box_half_widths, box_volume, polygon_area,
    robot_rows, vertices_box,
};

/// Options of [`workspace_map`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MapOptions {
    pub box_method: BoxMethod,
}

/// One region of one pose of a workspace map.
#[derive(Debug, Clone, PartialEq)]
pub enum RegionSummary {
    /// A bounded region.
    Bounded {
        /// `[lo, hi]` per pose coordinate.
        bbox: Vec<[f64; 2]>,
        /// `(hi − lo)/2` per pose coordinate.
        half_widths: Vec<f64>,
        /// Area of the exact polygon for n = 2; volume of the bounding box otherwise.
        measure: f64,
        /// The exact polygon (counter-clockwise vertices) for n = 2; `None` otherwise.
        polygon: Option<Vec<[f64; 2]>>,
    },
    /// Too few independent measurements here (e.g. lengths on the anchor line y = 0); the
    /// message says how many rows of which rank.
    Unbounded(String),
    /// The bounds contradict each other (cannot happen with `lo ≤ 0 ≤ hi`); the message
    /// says which.
    Empty(String),
    /// The kinematics is undefined here (zero-length cable, undefined angle), the robot has
    /// no sensor of the kind, or the solver failed.
    Undefined(String),
}

impl RegionSummary {
    /// The measure (area / box volume) if bounded.
    pub fn measure(&self) -> Option<f64> {
        match self {
            RegionSummary::Bounded { measure, .. } => Some(*measure),
            _ => None,
        }
    }

    /// The half-widths if bounded.
    pub fn half_widths(&self) -> Option<&[f64]> {
        match self {
            RegionSummary::Bounded { half_widths, .. } => Some(half_widths),
            _ => None,
        }
    }

    /// `bounded`, `unbounded`, `empty` or `undefined`.
    pub fn status(&self) -> &'static str {
        match self {
            RegionSummary::Bounded { .. } => "bounded",
            RegionSummary::Unbounded(_) => "unbounded",
            RegionSummary::Empty(_) => "empty",
            RegionSummary::Undefined(_) => "undefined",
        }
    }

    /// Why the region is not bounded (`None` if it is).
    pub fn reason(&self) -> Option<&str> {
        match self {
            RegionSummary::Bounded { .. } => None,
            RegionSummary::Unbounded(r) | RegionSummary::Empty(r) | RegionSummary::Undefined(r) => {
                Some(r)
            }
        }
    }
}

/// One pose of a workspace map: the three regions of the paper's comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct MapEntry {
    pub pose: Pose<f64>,
    pub lengths: RegionSummary,
    pub angles: RegionSummary,
    pub fusion: RegionSummary,
    /// Fused measure divided by the smaller bounded single-sensor measure (≤ 1; smaller is a
    /// bigger gain). `None` when the fused region or both single regions are not bounded, or
    /// the smaller single measure is zero.
    pub fusion_gain: Option<f64>,
}

fn summarise(rs: Result<RowSet>, opts: &MapOptions) -> RegionSummary {
    let rs = match rs {
        Ok(r) if r.rows() == 0 => {
            return RegionSummary::Undefined("no sensor of this kind on the robot".into());
        }
        Ok(r) => r,
        Err(e) => return classify(e),
    };
    let n = rs.dof();
    let res = if n == 2 && opts.box_method == BoxMethod::Auto {
        rs.error_polygon()
            .map(|p| (vertices_box(&p), polygon_area(&p), Some(p)))
    } else {
        rs.error_box_lp().and_then(|b| {
            if n == 2 {
                let p = rs.error_polygon()?;
                Ok((b, polygon_area(&p), Some(p)))
            } else {
                let v = box_volume(&b);
                Ok((b, v, None))
            }
        })
    };
    match res {
        Ok((bbox, measure, polygon)) => RegionSummary::Bounded {
            half_widths: box_half_widths(&bbox),
            bbox,
            measure,
            polygon,
        },
        Err(e) => classify(e),
    }
}

fn classify(e: RegionError) -> RegionSummary {
    match e {
        RegionError::Unbounded { .. } => RegionSummary::Unbounded(e.to_string()),
        RegionError::Infeasible | RegionError::EmptyBounds { .. } => {
            RegionSummary::Empty(e.to_string())
        }
        e => RegionSummary::Undefined(e.to_string()),
    }
}

/// The error regions of lengths, angles and fusion at every pose (the paper's Fig. 5), in
/// parallel over all cores (rayon). Entries are in the order of `poses`.
pub fn workspace_map<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    poses: &[Pose<f64>],
    bounds: &ErrorBounds,
    opts: &MapOptions,
) -> Result<Vec<MapEntry>> {
    bounds.check()?;
    Ok(poses
        .par_iter()
        .map(|pose| {
            let l = robot_rows(robot, pose, Method::Lengths, bounds);
            let a = robot_rows(robot, pose, Method::Angles, bounds);
            // The fused region is the intersection of the two (eq. 21): their rows stacked,
            // lengths first.
            let f = match (&l, &a) {
                (Ok(l), Ok(a)) => l.intersect(a),
                (Err(e), _) | (_, Err(e)) => Err(e.clone()),
            };
            let lengths = summarise(l, opts);
            let angles = summarise(a, opts);
            let fusion = summarise(f, opts);
            let best_single = [lengths.measure(), angles.measure()]
                .into_iter()
                .flatten()
                .reduce(f64::min);
            let fusion_gain = match (fusion.measure(), best_single) {
                (Some(f), Some(s)) if s > 0.0 => Some(f / s),
                _ => None,
            };
            MapEntry {
                pose: *pose,
                lengths,
                angles,
                fusion,
                fusion_gain,
            }
        })
        .collect())
}

/// Median, smallest and largest fusion gain of a map.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GainSummary {
    /// Poses with a finite gain.
    pub poses: usize,
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

/// The [`GainSummary`] of the finite ones of `gains` (`None` if there are none), e.g. of
/// `map.iter().map(|e| e.fusion_gain)`.
pub fn gain_summary(gains: impl IntoIterator<Item = Option<f64>>) -> Option<GainSummary> {
    let mut g: Vec<f64> = gains
        .into_iter()
        .flatten()
        .filter(|v| v.is_finite())
        .collect();
    if g.is_empty() {
        return None;
    }
    g.sort_by(f64::total_cmp);
    let n = g.len();
    let median = if n % 2 == 1 {
        g[n / 2]
    } else {
        0.5 * (g[n / 2 - 1] + g[n / 2])
    };
    Some(GainSummary {
        poses: n,
        median,
        min: g[0],
        max: g[n - 1],
    })
}

/// A `nx × ny` grid of planar positions over `[x0, x1] × [y0, y1]` (row-major in y, then x;
/// endpoints included; a single point per axis when the count is 1), identity orientation.
pub fn planar_grid(x: [f64; 2], y: [f64; 2], nx: usize, ny: usize) -> Vec<Pose<f64>> {
    let lin = crate::workspace::grid_coordinate;
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            out.push(Pose::from_position(Vector3::new(
                lin(x, nx, i),
                lin(y, ny, j),
                0.0,
            )));
        }
    }
    out
}
