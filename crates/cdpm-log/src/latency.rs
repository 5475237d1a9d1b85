//! A latency histogram in constant memory, for a run of any length: buckets 2 % wide on a
//! log scale from 1 µs, so that a quantile is known to 2 %.

use std::time::Duration;

/// Bucket `k` holds latencies in `[1.02^k, 1.02^(k+1))` µs; the last one everything above
/// (1.02^1200 µs ≈ 6 hours).
const BUCKETS: usize = 1200;
const RATIO: f64 = 1.02;

/// Counts of latencies per bucket, with the exact mean and maximum.
#[derive(Debug, Clone)]
pub struct Latency {
    counts: Vec<u64>,
    samples: u64,
    sum_us: f64,
    max_us: f64,
}

impl Default for Latency {
    fn default() -> Self {
        Latency {
            counts: vec![0; BUCKETS],
            samples: 0,
            sum_us: 0.0,
            max_us: 0.0,
        }
    }
}

impl Latency {
    pub fn add(&mut self, d: Duration) {
        let us = d.as_secs_f64() * 1e6;
        let k = if us < 1.0 {
            0
        } else {
            ((us.ln() / RATIO.ln()) as usize).min(BUCKETS - 1)
        };
        self.counts[k] += 1;
        self.samples += 1;
        self.sum_us += us;
        self.max_us = self.max_us.max(us);
    }

    pub(crate) fn mean_us(&self) -> f64 {
        if self.samples == 0 {
            f64::NAN
        } else {
            self.sum_us / self.samples as f64
        }
    }

    pub(crate) fn max_us(&self) -> f64 {
        self.max_us
    }

    /// The `q` quantile \[µs\] (the upper edge of its bucket, at most the maximum); NaN
    /// without samples.
    pub(crate) fn quantile_us(&self, q: f64) -> f64 {
        if self.samples == 0 {
            return f64::NAN;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.samples as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (k, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return RATIO.powi(k as i32 + 1).min(self.max_us);
            }
        }
        self.max_us
    }

    /// `median 120 µs, p99 310 µs, max 900 µs (N samples)`.
    pub fn summary(&self) -> String {
        format!(
            "median {:.0} µs, p99 {:.0} µs, max {:.0} µs, mean {:.0} µs ({} samples)",
            self.quantile_us(0.5),
            self.quantile_us(0.99),
            self.max_us(),
            self.mean_us(),
            self.samples
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_within_two_percent() {
        let mut l = Latency::default();
        assert!(l.quantile_us(0.5).is_nan());
        // 1..=1000 µs: the median is 500 µs, p99 990 µs.
        for us in 1..=1000u64 {
            l.add(Duration::from_micros(us));
        }
        for (q, want) in [(0.5, 500.0), (0.99, 990.0), (1.0, 1000.0)] {
            let got = l.quantile_us(q);
            assert!(got >= want * 0.98 && got <= want * 1.021, "{q}: {got}");
        }
        assert_eq!(l.max_us(), 1000.0);
        assert!((l.mean_us() - 500.5).abs() < 1e-9);
        l.add(Duration::from_secs(1_000_000));
        assert_eq!(l.samples, 1001);
        l.add(Duration::from_nanos(10));
        assert!(l.quantile_us(0.0) <= RATIO);
    }
}
