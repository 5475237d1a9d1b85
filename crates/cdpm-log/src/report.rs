//! What `cdpm fuse` reports (`--report` writes it as JSON), per run and per estimator.

use crate::estimator::Estimator;
use serde::Serialize;

use crate::metrics::EstimatorErrors;
use crate::pipeline::CableFlags;

pub use crate::log_input::InputCounts;

/// Results of one estimator.
#[derive(Debug, Clone, Serialize)]
pub struct EstimatorReport {
    pub estimator: Estimator,
    pub converged: u64,
    pub not_converged: u64,
    pub failed: u64,
    pub mean_iterations: f64,
    /// Estimates whose cost is / is not what the robot's σ explain (χ² test at
    /// `fit_probability`).
    pub fitting: u64,
    pub not_fitting: u64,
    /// Per cable, the samples whose worst-fitting measurement was this cable's length, θ or
    /// φ with a normalised residual above `outlier_threshold` (empty when none was).
    pub flags: Vec<CableFlags>,
    /// Measurements flagged by the robust loss (`--loss`; final weight below a 5σ
    /// residual's, docs/conventions.md §Robust loss), and the samples with any; 0 for the
    /// squared loss.
    pub loss_flagged: u64,
    pub samples_loss_flagged: u64,
    /// Why samples failed, most frequent first.
    pub failures: Vec<FailureCount>,
    /// Against ground truth, when there is some.
    pub errors: Option<EstimatorErrors>,
}

/// A reason samples failed, and how many.
#[derive(Debug, Clone, Serialize)]
pub struct FailureCount {
    pub reason: String,
    pub samples: u64,
}

/// How the input went into the output: its chunks as they were stored where their channels
/// kept their IDs, else message by message.
#[derive(Debug, Clone, Serialize)]
pub struct CopyCounts {
    pub chunks_copied_whole: u64,
    pub messages_copied_one_by_one: u64,
    /// Attachment and metadata records, copied as stored.
    pub attachments_and_metadata: u64,
}

/// Everything `fuse` reports (`--report` writes this).
#[derive(Debug, Clone, Serialize)]
pub struct FuseReport {
    pub input: String,
    pub output: String,
    pub robot: String,
    pub input_counts: InputCounts,
    pub ground_truth_topic: String,
    pub ground_truth_matched: u64,
    /// How the input was copied into the output (none with `--no-copy`).
    pub copied: Option<CopyCounts>,
    pub align_samples: usize,
    /// The probability of each estimate's χ² test.
    pub fit_probability: f64,
    /// The normalised residual above which a measurement is flagged.
    pub outlier_threshold: f64,
    /// The loss of every estimator: "squared", "huber" or "cauchy", and its threshold in
    /// units of σ (none for squared).
    pub loss: String,
    pub loss_scale: Option<f64>,
    pub estimators: Vec<EstimatorReport>,
    /// Why the robot file probably does not match the log (empty when nothing says so).
    pub mismatch: Vec<String>,
    pub seconds: f64,
    /// Where reading stopped, if the input is damaged.
    pub read_error: Option<String>,
    /// What reading the input skipped (rows and cells of a CSV log).
    pub input_warnings: Vec<String>,
}
