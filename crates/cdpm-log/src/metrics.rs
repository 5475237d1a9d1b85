//! Errors against ground truth, as in the paper's Tables I and II.
//!
//! For every estimated sample whose time has a ground-truth pose within the pairing
//! tolerance (the nearest one in time), the position error is `e = p_est − p_truth`.
//!
//! - **raw** (Table I): rms and max of `‖e‖` over the matched samples.
//! - **aligned** (Table II, "a realignment … so that each estimate starts at the same
//!   position"): the initial offset `e₀`, the mean of `e` over the first `K` matched samples
//!   of that estimator (`K = --align-samples`, default 1: the first sample exactly as the
//!   paper), is subtracted from every error: rms and max of `‖e − e₀‖`. The `K` samples
//!   used for `e₀` are included in the statistics.
//!
//! Errors are reported in centimetres. Samples whose estimate failed are not matched
//! (they are counted apart).

use std::collections::VecDeque;

use serde::Serialize;

/// Nearest-in-time lookup over a window of ground-truth samples: kept sorted as they come
/// (a sample earlier than the last is inserted in its place), and pruned from the front by
/// `forget_before` once no estimate can need them, so that memory stays bounded
/// over any length of log.
#[derive(Debug, Default, Clone)]
pub struct Truth {
    /// (time ns, position), sorted by time.
    samples: VecDeque<(u64, [f64; 3])>,
    /// Samples ever pushed.
    seen: u64,
}

impl Truth {
    pub fn push(&mut self, t: u64, p: [f64; 3]) {
        self.seen += 1;
        match self.samples.back() {
            Some(&(last, _)) if t < last => {
                let i = self.samples.partition_point(|s| s.0 <= t);
                self.samples.insert(i, (t, p));
            }
            _ => self.samples.push_back((t, p)),
        }
    }
    /// Samples ever pushed (also those forgotten).
    pub fn seen(&self) -> u64 {
        self.seen
    }
    /// The latest time in the window.
    pub(crate) fn latest(&self) -> Option<u64> {
        self.samples.back().map(|s| s.0)
    }
    /// Drops the samples before `t`.
    pub(crate) fn forget_before(&mut self, t: u64) {
        while self.samples.front().is_some_and(|s| s.0 < t) {
            self.samples.pop_front();
        }
    }
    /// The pose nearest to `t` within `tol`.
    pub fn nearest(&self, t: u64, tol: u64) -> Option<[f64; 3]> {
        let i = self.samples.partition_point(|s| s.0 < t);
        let mut best: Option<(u64, [f64; 3])> = None;
        for j in [i.wrapping_sub(1), i] {
            if let Some(&(ts, p)) = self.samples.get(j) {
                let d = ts.abs_diff(t);
                if d <= tol && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, p));
                }
            }
        }
        best.map(|b| b.1)
    }
}

/// rms and max of an error norm.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct ErrorStats {
    pub samples: u64,
    pub rms_cm: f64,
    pub max_cm: f64,
}

#[derive(Debug, Clone, Default)]
struct Acc {
    n: u64,
    sum_sq: f64,
    max: f64,
}

impl Acc {
    fn add(&mut self, e: f64) {
        self.n += 1;
        self.sum_sq += e * e;
        self.max = self.max.max(e);
    }
    fn stats(&self) -> ErrorStats {
        ErrorStats {
            samples: self.n,
            rms_cm: if self.n == 0 {
                f64::NAN
            } else {
                100.0 * (self.sum_sq / self.n as f64).sqrt()
            },
            max_cm: 100.0 * self.max,
        }
    }
}

/// Accumulates raw and aligned errors of one estimator.
#[derive(Debug, Clone)]
pub struct ErrorAccumulator {
    align_samples: usize,
    first: Vec<[f64; 3]>,
    offset: Option<[f64; 3]>,
    raw: Acc,
    aligned: Acc,
}

/// The errors of one estimator.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EstimatorErrors {
    pub raw: ErrorStats,
    pub aligned: ErrorStats,
    /// The initial offset `e₀` removed for `aligned` \[cm\].
    pub initial_offset_cm: Option<[f64; 3]>,
}

fn norm(e: [f64; 3]) -> f64 {
    (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
}

impl ErrorAccumulator {
    pub fn new(align_samples: usize) -> Self {
        ErrorAccumulator {
            align_samples: align_samples.max(1),
            first: Vec::new(),
            offset: None,
            raw: Acc::default(),
            aligned: Acc::default(),
        }
    }

    /// Adds the error `estimate − truth` of one sample.
    pub fn add(&mut self, e: [f64; 3]) {
        if !e.iter().all(|x| x.is_finite()) {
            return;
        }
        self.raw.add(norm(e));
        match self.offset {
            Some(o) => self
                .aligned
                .add(norm([e[0] - o[0], e[1] - o[1], e[2] - o[2]])),
            None => {
                self.first.push(e);
                if self.first.len() == self.align_samples {
                    self.settle();
                }
            }
        }
    }

    fn settle(&mut self) {
        let n = self.first.len() as f64;
        let mut o = [0.0; 3];
        for e in &self.first {
            for k in 0..3 {
                o[k] += e[k] / n;
            }
        }
        self.offset = Some(o);
        for e in std::mem::take(&mut self.first) {
            self.aligned
                .add(norm([e[0] - o[0], e[1] - o[1], e[2] - o[2]]));
        }
    }

    pub fn finish(mut self) -> EstimatorErrors {
        if self.offset.is_none() && !self.first.is_empty() {
            self.settle();
        }
        EstimatorErrors {
            raw: self.raw.stats(),
            aligned: self.aligned.stats(),
            initial_offset_cm: self.offset.map(|o| o.map(|x| 100.0 * x)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_and_aligned() {
        let mut a = ErrorAccumulator::new(1);
        a.add([0.03, 0.04, 0.0]); // 5 cm, the offset
        a.add([0.03, 0.04, 0.01]); // raw √26 cm, aligned 1 cm
        let r = a.finish();
        assert_eq!(r.raw.samples, 2);
        assert!((r.raw.max_cm - 26f64.sqrt()).abs() < 1e-9);
        assert!((r.aligned.max_cm - 1.0).abs() < 1e-9);
        assert!((r.aligned.rms_cm - 0.5f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn nearest_truth() {
        let mut t = Truth::default();
        t.push(100, [1.0; 3]);
        t.push(300, [3.0; 3]);
        t.push(200, [2.0; 3]);
        assert_eq!(t.nearest(240, 50), Some([2.0; 3]));
        assert_eq!(t.nearest(260, 50), Some([3.0; 3]));
        assert_eq!(t.nearest(1000, 50), None);
        t.forget_before(150);
        assert_eq!((t.samples.len(), t.seen()), (2, 3));
        assert_eq!(t.nearest(160, 60), Some([2.0; 3]));
        assert_eq!(t.nearest(100, 60), None);
    }
}
