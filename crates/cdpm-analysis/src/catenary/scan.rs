//! The worst straight-cable error over a planar workspace (the paper's Sec. VI check): at
//! every pose of a square grid, the two cables' tensions from the straight-cable statics of
//! the platform's weight, and the elastic catenary of each cable at its tension.

use super::{CableProperties, CatenaryError, Span, StraightCableErrors, straight_cable_errors};
use crate::statics::two_cable_tensions;

/// A square grid of planar positions: `[origin + step·i, origin + step·j]` for
/// `i, j = 0 … round(extent / step)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarScan {
    pub origin: [f64; 2],
    pub extent: f64,
    pub step: f64,
}

/// The pose and cable of the largest angle error of a scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanWorst {
    pub pose: [f64; 2],
    /// Index of the cable (0 or 1).
    pub cable: usize,
    pub tension: f64,
    pub errors: StraightCableErrors,
}

/// The largest `|angle error|` of the straight-cable model over `scan` for a two-cable
/// planar robot with `anchors` holding a point platform of weight `weight` \[N\], among the
/// poses where both cables pull with at least `t_min` \[N\]. `None` if no pose qualifies.
/// Costs two catenary solves per qualifying pose.
pub fn worst_angle_error(
    anchors: [[f64; 2]; 2],
    props: CableProperties,
    weight: f64,
    scan: PlanarScan,
    t_min: f64,
) -> Result<Option<ScanWorst>, CatenaryError> {
    let n = (scan.extent / scan.step).round() as usize;
    let mut worst: Option<ScanWorst> = None;
    for i in 0..=n {
        for j in 0..=n {
            let p = [
                scan.origin[0] + scan.step * i as f64,
                scan.origin[1] + scan.step * j as f64,
            ];
            let Some((t1, t2)) = two_cable_tensions(anchors, p, weight) else {
                continue;
            };
            if t1.min(t2) < t_min {
                continue;
            }
            for (cable, (a, t)) in [(anchors[0], t1), (anchors[1], t2)].into_iter().enumerate() {
                let errors = straight_cable_errors(Span::planar(a, p)?, props, t)?;
                // Compared in degrees, as reported.
                let best = worst.map_or(0.0, |w| w.errors.angle.abs().to_degrees());
                if errors.angle.abs().to_degrees() > best {
                    worst = Some(ScanWorst {
                        pose: p,
                        cable,
                        tension: t,
                        errors,
                    });
                }
            }
        }
    }
    Ok(worst)
}
