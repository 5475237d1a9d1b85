//! The data that passes between the stages of `cdpm fuse` and `cdpm live`: the samples
//! waiting for the estimators ([`Batch`]) and one estimator's results of them ([`Solved`]).

use cdpm_analysis::{BatchOutput, DynRobot, Readings};
use cdpm_core::FilterStatus;

use crate::input::Partial;

/// Samples waiting for the solver, as the row-major arrays of a `cdpm_analysis::BatchInput`.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Batch {
    pub t: Vec<u64>,
    pub log_time: Vec<u64>,
    pub lengths: Vec<f64>,
    pub theta: Vec<f64>,
    pub phi: Vec<f64>,
    /// `S × 3` attitude readings (NaN: none).
    pub attitude: Vec<f64>,
    /// `S × 2` tilt readings, roll and pitch (NaN: none).
    pub tilt: Vec<f64>,
}

impl Batch {
    /// The number of samples `S`.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the batch holds no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The batch's readings as `robot`'s estimators and filter take them: no θ for a planar
    /// robot, and platform readings only for a robot with that sensor (its file's section,
    /// or an Imu topic, see `robot::with_imu`); another would take the NaN readings as a
    /// sensor of default σ.
    pub fn readings(&self, robot: &DynRobot) -> Readings<'_> {
        Readings {
            samples: self.len(),
            lengths: Some(&self.lengths),
            theta: (!robot.model().is_planar()).then_some(&self.theta[..]),
            phi: Some(&self.phi),
            attitude: robot.has_attitude().then_some(&self.attitude[..]),
            tilt: robot.has_tilt().then_some(&self.tilt[..]),
        }
    }
    /// Appends a sample.
    pub fn push(&mut self, p: &Partial) {
        self.t.push(p.t);
        self.log_time.push(p.log_time);
        for v in p.values.chunks_exact(3) {
            self.lengths.push(v[0]);
            self.theta.push(v[1]);
            self.phi.push(v[2]);
        }
        self.attitude.extend(p.attitude);
        self.tilt.extend(p.tilt);
    }
    /// Appends the samples of another batch.
    pub fn append(&mut self, other: &Batch) {
        self.t.extend_from_slice(&other.t);
        self.log_time.extend_from_slice(&other.log_time);
        self.lengths.extend_from_slice(&other.lengths);
        self.theta.extend_from_slice(&other.theta);
        self.phi.extend_from_slice(&other.phi);
        self.attitude.extend_from_slice(&other.attitude);
        self.tilt.extend_from_slice(&other.tilt);
    }
}

/// One estimator's results of a batch, and which estimates pass the χ² test.
#[derive(Debug, Clone, Default)]
pub struct Solved {
    pub out: BatchOutput,
    pub fits: Vec<bool>,
    /// The twists of the filter and smoother (none for the solvers).
    pub track: Option<TrackedBatch>,
}

/// The part of a batch only the tracking estimators have.
#[derive(Debug, Clone, Default)]
pub struct TrackedBatch {
    /// `S × N` twists in the model's twist coordinates (docs/conventions.md §Tracking filter).
    pub twists: Vec<f64>,
    /// `S × N × N` twist covariances.
    pub twist_covariance: Vec<f64>,
    pub status: Vec<Option<FilterStatus>>,
}
