//! One estimator's output channels and counts over a run.

use std::collections::BTreeMap;

use cdpm_core::Measurement;
use serde::Serialize;

use crate::estimator::Estimator;
use crate::metrics::ErrorAccumulator;

/// Flags ([`OUTLIER_THRESHOLD`](super::OUTLIER_THRESHOLD)) of one cable's measurements over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct CableFlags {
    /// Cable number, from 1.
    pub cable: usize,
    pub length: u64,
    pub theta: u64,
    pub phi: u64,
}

/// Distinct failure reasons kept per estimator (the rest are counted under "other").
const MAX_REASONS: usize = 16;

/// One estimator's output channels and counts.
#[derive(Debug, Clone)]
pub struct EstimatorState {
    pub estimator: Estimator,
    pub(super) pose_id: u16,
    pub(super) fox_id: u16,
    /// `/cdpm/<estimator>/twist` (TwistWithCovarianceStamped), for the tracking estimators.
    pub twist_id: Option<u16>,
    pub acc: ErrorAccumulator,
    pub converged: u64,
    pub not_converged: u64,
    pub failed: u64,
    pub iterations: u64,
    /// Estimates whose cost passes / fails the χ² test ([`FIT_PROBABILITY`](super::FIT_PROBABILITY)).
    pub fitting: u64,
    pub not_fitting: u64,
    /// Per cable, the samples whose worst measurement was flagged.
    pub flags: Vec<CableFlags>,
    /// Measurements flagged by the robust loss's final weights, and samples with any.
    pub loss_flagged: u64,
    pub samples_loss_flagged: u64,
    /// Why samples failed: the solver's message, and how many samples.
    pub failures: BTreeMap<String, u64>,
}

impl EstimatorState {
    /// An estimator writing on the output channels `pose_id` (PoseWithCovarianceStamped) and
    /// `fox_id` (PoseInFrame).
    pub fn new(estimator: Estimator, pose_id: u16, fox_id: u16, align_samples: usize) -> Self {
        EstimatorState {
            estimator,
            pose_id,
            fox_id,
            twist_id: None,
            acc: ErrorAccumulator::new(align_samples),
            converged: 0,
            not_converged: 0,
            failed: 0,
            iterations: 0,
            fitting: 0,
            not_fitting: 0,
            flags: Vec::new(),
            loss_flagged: 0,
            samples_loss_flagged: 0,
            failures: BTreeMap::new(),
        }
    }

    pub(super) fn fail(&mut self, samples: u64, reason: String) {
        self.failed += samples;
        let key = if self.failures.len() < MAX_REASONS || self.failures.contains_key(&reason) {
            reason
        } else {
            "other reasons".to_string()
        };
        *self.failures.entry(key).or_insert(0) += samples;
    }

    pub(super) fn flag(&mut self, cable: usize, m: Measurement, cables: usize) {
        if self.flags.is_empty() {
            self.flags = (1..=cables)
                .map(|cable| CableFlags {
                    cable,
                    ..CableFlags::default()
                })
                .collect();
        }
        let f = &mut self.flags[cable];
        match m {
            Measurement::Length => f.length += 1,
            Measurement::Theta => f.theta += 1,
            Measurement::Phi => f.phi += 1,
        }
    }
}

/// The most estimators a run has (each at most once).
pub(super) const ESTIMATORS: usize = Estimator::ALL.len();
