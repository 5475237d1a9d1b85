//! The platform's path: the trajectories and their way points.

use cdpm_core::PoseModel;
use serde::Serialize;

use super::Rng;

/// The trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Trajectory {
    /// A slow Lissajous figure (x at 1×, y at 2× the base frequency; z and rotations
    /// slower still).
    Lissajous,
    /// A circle.
    Circle,
    /// Straight moves between random points with rests (quasi-static pick and place).
    Steps,
}

/// The seconds of one leg of [`Trajectory::Steps`]: 2 s of motion, 1 s of rest.
const LEG: f64 = 3.0;

/// A trajectory about a centre, with its way points drawn.
pub(super) struct Path {
    trajectory: Trajectory,
    centre: Vec<f64>,
    amplitude: f64,
    period: f64,
    /// Way points of [`Trajectory::Steps`] (drawn for every trajectory, so that the other
    /// draws do not depend on it), one per leg.
    steps: Vec<[f64; 3]>,
}

impl Path {
    pub(super) fn new(
        trajectory: Trajectory,
        centre: Vec<f64>,
        amplitude: f64,
        period: f64,
        duration: f64,
        rng: &mut Rng,
    ) -> Self {
        let steps = (0..(duration / LEG).ceil() as usize + 2)
            .map(|k| {
                if k == 0 {
                    [0.0; 3]
                } else {
                    std::array::from_fn(|_| amplitude * (2.0 * rng.uniform() - 1.0))
                }
            })
            .collect();
        Path {
            trajectory,
            centre,
            amplitude,
            period,
            steps,
        }
    }

    /// The true pose at time `t` [s].
    pub(super) fn pose(&self, model: PoseModel, t: f64) -> Vec<f64> {
        let w = std::f64::consts::TAU / self.period;
        let amp = self.amplitude;
        let mut x = self.centre.clone();
        // Offsets along the two horizontal axes (planar: x and y).
        let (dx, dy, dz) = match self.trajectory {
            Trajectory::Lissajous => (
                amp * (w * t).sin(),
                0.6 * amp * (2.0 * w * t).sin(),
                0.3 * amp * (0.5 * w * t).sin(),
            ),
            Trajectory::Circle => (amp * (w * t).cos() - amp, amp * (w * t).sin(), 0.0),
            Trajectory::Steps => {
                let d = self.step_offset(t);
                (d[0], d[1], d[2])
            }
        };
        x[0] += dx;
        x[1] += dy;
        if !model.is_planar() {
            x[2] += dz;
        }
        match model {
            PoseModel::PlanarRigid => x[2] = 0.1 * (w * t).sin(),
            PoseModel::SpatialRigid => {
                x[3] = 0.03 * (0.7 * w * t).sin();
                x[4] = 0.03 * (1.3 * w * t).cos() - 0.03;
                x[5] = 0.1 * (w * t).sin();
            }
            _ => {}
        }
        x
    }

    /// Step trajectory: move for 2 s between way points, rest 1 s at each (smoothstep).
    fn step_offset(&self, t: f64) -> [f64; 3] {
        let steps = &self.steps;
        let i = ((t / LEG).floor() as usize).min(steps.len().saturating_sub(2));
        let (a, b) = (&steps[i], &steps[(i + 1).min(steps.len() - 1)]);
        let s = ((t - i as f64 * LEG) / 2.0).clamp(0.0, 1.0);
        let s = s * s * (3.0 - 2.0 * s);
        std::array::from_fn(|k| a[k] + s * (b[k] - a[k]))
    }
}
