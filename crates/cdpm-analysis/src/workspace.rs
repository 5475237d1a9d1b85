//! The workspace a robot's anchors span: their bounding box, a central pose below them, the
//! size of trajectories that stay inside, and the default grid of a region map. These are
//! the defaults that the `cdpm` commands and the region maps start from when the caller
//! gives none.

use crate::RobotDescription;

#[cfg(doc)]
use crate::DynRobot;

/// The axis-aligned box of the anchors `a_i` and their centroid, in F (3-D; a planar
/// robot's third coordinate is 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnchorBox {
    /// Smallest anchor coordinate per axis.
    pub lo: [f64; 3],
    /// Largest anchor coordinate per axis.
    pub hi: [f64; 3],
    /// Mean of the anchors.
    pub centroid: [f64; 3],
}

impl AnchorBox {
    /// The box of `robot`'s anchors (a [`DynRobot`] or a [`RobotDescription`]).
    pub fn of(robot: &impl AsRef<RobotDescription>) -> Self {
        let cables = &robot.as_ref().cables;
        let n = cables.len() as f64;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut centroid = [0.0; 3];
        for c in cables {
            for (k, v) in c.anchor.iter().enumerate().take(3) {
                centroid[k] += v / n;
                lo[k] = lo[k].min(*v);
                hi[k] = hi[k].max(*v);
            }
        }
        // A planar robot has no third coordinate: its box is flat at 0.
        for k in 0..3 {
            if !lo[k].is_finite() {
                lo[k] = 0.0;
                hi[k] = 0.0;
            }
        }
        AnchorBox { lo, hi, centroid }
    }

    /// `hi − lo` along axis `k` (0, 1 or 2).
    pub fn span(&self, k: usize) -> f64 {
        (self.hi[k] - self.lo[k]).max(0.0)
    }
}

/// A central pose of the workspace: below the anchors' centroid by half their horizontal
/// span (planar: along −Y; spatial: by 0.4 of the smaller horizontal span along −Z), no
/// rotation. Spans under 0.5 m count as 0.5 m. The default start of the estimators and the
/// centre of simulated trajectories.
pub fn workspace_centre(robot: &impl AsRef<RobotDescription>) -> Vec<f64> {
    let b = AnchorBox::of(robot);
    let c = b.centroid;
    let mut x = vec![0.0; robot.as_ref().dof()];
    if robot.as_ref().model().is_planar() {
        let s = b.span(0).max(0.5);
        x[0] = c[0];
        x[1] = c[1] - 0.5 * s;
    } else {
        let s = b.span(0).min(b.span(1)).max(0.5);
        x[0] = c[0];
        x[1] = c[1];
        x[2] = c[2] - 0.4 * s;
    }
    x
}

/// The half-width of trajectories that stay well inside the workspace: a quarter of the
/// anchors' span along X (planar), a fifth of the smaller horizontal span (spatial); at
/// least 5 cm.
pub fn workspace_scale(robot: &impl AsRef<RobotDescription>) -> f64 {
    let b = AnchorBox::of(robot);
    let (lo, hi) = (b.lo, b.hi);
    if robot.as_ref().model().is_planar() {
        ((hi[0] - lo[0]) * 0.25).max(0.05)
    } else {
        ((hi[0] - lo[0]).min(hi[1] - lo[1]) * 0.2).max(0.05)
    }
}

/// The default ranges `([x0, x1], [y0, y1])` of a region map's grid: the anchors' span
/// along X with 10 % margins; along Y, planar: 10 %–90 % of that span below the anchors,
/// spatial: the anchors' span with 10 % margins. Spans under 0.5 m count as 0.5 m.
pub fn default_grid_ranges(robot: &impl AsRef<RobotDescription>) -> ([f64; 2], [f64; 2]) {
    let AnchorBox { lo, hi, .. } = AnchorBox::of(robot);
    let sx = (hi[0] - lo[0]).max(0.5);
    let dx = [lo[0] + 0.1 * sx, hi[0] - 0.1 * sx];
    let dy = if robot.as_ref().model().is_planar() {
        [lo[1] - 0.9 * sx, lo[1] - 0.1 * sx]
    } else {
        let sy = (hi[1] - lo[1]).max(0.5);
        [lo[1] + 0.1 * sy, hi[1] - 0.1 * sy]
    };
    (dx, dy)
}

/// A `nx × ny` grid of full pose vectors over `[x0, x1] × [y0, y1]` in the first two pose
/// coordinates, every other coordinate that of [`workspace_centre`] (row-major in y, then
/// x; endpoints included; the mid-point when a count is 1).
pub fn grid_poses(
    robot: &impl AsRef<RobotDescription>,
    x: [f64; 2],
    y: [f64; 2],
    nx: usize,
    ny: usize,
) -> Vec<Vec<f64>> {
    let centre = workspace_centre(robot);
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let mut p = centre.clone();
            p[0] = grid_coordinate(x, nx, i);
            p[1] = grid_coordinate(y, ny, j);
            out.push(p);
        }
    }
    out
}

/// The `i`-th of `n` evenly spaced values over `[r0, r1]`, endpoints included (the mid-point
/// when `n` is 1).
pub(crate) fn grid_coordinate(r: [f64; 2], n: usize, i: usize) -> f64 {
    if n <= 1 {
        0.5 * (r[0] + r[1])
    } else {
        r[0] + (r[1] - r[0]) * i as f64 / (n - 1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DynRobot, RobotDescription};

    fn planar() -> DynRobot {
        let d = RobotDescription::from_toml_str(
            "model = \"planar_point\"\n[[cable]]\nanchor = [0.0, 0.0]\n[[cable]]\nanchor = [2.0, 1.0]\n",
            "t",
        )
        .unwrap();
        DynRobot::new(d).unwrap()
    }

    #[test]
    fn planar_box_centre_and_grid() {
        let r = planar();
        let b = AnchorBox::of(&r);
        assert_eq!((b.lo, b.hi), ([0.0, 0.0, 0.0], [2.0, 1.0, 0.0]));
        assert_eq!(b.centroid, [1.0, 0.5, 0.0]);
        // Half the 2 m span below the centroid.
        assert_eq!(workspace_centre(&r), vec![1.0, -0.5]);
        assert_eq!(workspace_scale(&r), 0.5);
        let (x, y) = default_grid_ranges(&r);
        assert_eq!(x, [0.2, 1.8]);
        assert!((y[0] + 1.8).abs() < 1e-12 && (y[1] + 0.2).abs() < 1e-12);
        let g = grid_poses(&r, [0.0, 1.0], [-1.0, -0.5], 3, 2);
        assert_eq!(g.len(), 6);
        assert_eq!(g[1], vec![0.5, -1.0]);
        assert_eq!(g[5], vec![1.0, -0.5]);
        assert_eq!(
            grid_poses(&r, [0.0, 1.0], [-1.0, -0.5], 1, 1)[0],
            vec![0.5, -0.75]
        );
    }
}
