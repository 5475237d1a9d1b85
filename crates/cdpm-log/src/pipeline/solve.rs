//! The solve stage: one estimator's warm-started sequence of batches.

use cdpm_analysis::{BatchInput, BatchOutput, DynRobot};
use cdpm_core::{FIT_PROBABILITY, Method, SolverOptions};

use crate::batch::{Batch, Solved};
use crate::tracking_stage::Tracked;

/// One estimator's warm-started sequence of batches.
pub struct SolveStage<'r> {
    robot: &'r DynRobot,
    estimator: Method,
    options: SolverOptions<f64>,
    /// The start of the next batch: the last converged pose so far.
    x0: Vec<f64>,
    /// The filter's or smoother's estimates of the whole log, handed out instead of
    /// solving.
    tracked: Option<Tracked>,
}

impl<'r> SolveStage<'r> {
    pub fn new(
        robot: &'r DynRobot,
        estimator: Method,
        options: SolverOptions<f64>,
        x0: Vec<f64>,
    ) -> Self {
        SolveStage {
            robot,
            estimator,
            options,
            x0,
            tracked: None,
        }
    }

    /// A stage that hands out the filter's or smoother's estimates of the log.
    pub fn tracked(robot: &'r DynRobot, tracked: Tracked) -> Self {
        SolveStage {
            tracked: Some(tracked),
            ..SolveStage::new(robot, Method::Fusion, SolverOptions::default(), Vec::new())
        }
    }

    /// Solves a batch, each sample warm-started from the previous converged one, and tests
    /// each estimate's cost ([`FIT_PROBABILITY`]). A batch the robot rejects (wrong shape;
    /// cannot happen for batches built by [`Batch::push`]) gives an empty output, counted as
    /// failed samples by the [`OutputStage`].
    pub fn solve(&mut self, b: &Batch) -> Solved {
        if let Some(t) = &mut self.tracked {
            return t.next_batch(b.len());
        }
        let out = self.estimate(b);
        let fits = (0..out.cost.len())
            .map(|k| self.robot.fits(&out, k, FIT_PROBABILITY))
            .collect();
        Solved {
            out,
            fits,
            track: None,
        }
    }

    fn estimate(&mut self, b: &Batch) -> BatchOutput {
        let s = b.len();
        if s == 0 {
            return BatchOutput::default();
        }
        let input = BatchInput {
            readings: b.readings(self.robot),
            x0: &self.x0,
            warm_start: true,
            method: self.estimator,
            options: self.options,
        };
        let out = self.robot.estimate(&input).unwrap_or_default();
        let n = self.robot.dof();
        if out.poses.len() == s * n
            && let Some(k) = (0..s).rev().find(|&k| out.converged(k))
        {
            self.x0.clear();
            self.x0.extend_from_slice(&out.poses[k * n..(k + 1) * n]);
        }
        out
    }
}
