//! The filter and smoother estimators of `cdpm fuse` (docs/tracking.md §Command line): the
//! analysis crate's [`DynRobot::filter`] and [`DynRobot::smooth`] run once over every
//! sample of the log, then handed to the output stage batch by batch, in step with the
//! per-sample solvers.
//!
//! The smoother needs the whole log before its first estimate, so both run on the samples
//! of a first reading pass; the filter's estimates are causal all the same (each uses the
//! samples up to its own), the same as a filter updated sample by sample. `cdpm live` runs
//! the filter sample by sample ([`LiveFilter`]) and has no smoother.

use cdpm_analysis::{BatchOutput, DynRobot, FilterInput, FilterOutput, FilterStream};
use cdpm_core::{FilterOptions, FilterStatus, ProcessNoise, Termination};

use crate::batch::{Batch, Solved, TrackedBatch};
use crate::error::{LogError, UsageError};

/// The tracking filter's flags of `cdpm fuse` and `cdpm live`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TrackingArgs {
    /// σ of the acceleration the filter and smoother allow, linear (m/s²) and angular
    /// (rad/s²), both positive; default 1,1. Larger follows manoeuvres faster and smooths
    /// less.
    #[arg(
        long,
        value_name = "LIN,ANG",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub process_noise: Option<Vec<f64>>,
}

/// `--process-noise <lin>,<ang>`: σ of the acceleration \[m/s², rad/s²\], checked.
pub fn process_noise(values: Option<&[f64]>) -> Result<ProcessNoise<f64>, LogError> {
    let default = FilterOptions::<f64>::default().process_noise;
    match values {
        None => Ok(default),
        Some(&[linear, angular]) if [linear, angular].iter().all(|v| v.is_finite() && *v > 0.0) => {
            Ok(ProcessNoise { linear, angular })
        }
        Some(v) => Err(UsageError::value(
            "--process-noise",
            format!("{v:?}"),
            "two positive finite values (linear m/s², angular rad/s²)",
        )),
    }
}

/// The filter's or smoother's estimates of a whole log, handed out in order.
#[derive(Debug)]
pub struct Tracked {
    out: FilterOutput,
    n: usize,
    m: usize,
    /// The first sample not handed out yet.
    next: usize,
}

/// Runs the filter (`smoothed` false) or smoother over `samples`, refusing a log whose
/// estimates would take more than `max_bytes`.
pub fn track(
    robot: &DynRobot,
    samples: &Batch,
    x0: &[f64],
    process_noise: ProcessNoise<f64>,
    smoothed: bool,
    max_bytes: u64,
) -> Result<Tracked, LogError> {
    let s = samples.len();
    // The estimates, and the log's samples they are computed from.
    let input_bytes = 8 * (3 * robot.cables() + 3) + 16;
    let per_sample = (robot.tracking_bytes_per_sample(smoothed) + input_bytes) as u64;
    let needed = per_sample.saturating_mul(s as u64);
    if needed > max_bytes {
        let name = if smoothed { "smoother" } else { "filter" };
        return Err(LogError::Data(format!(
            "the {name} would hold {} MiB for the log's {s} samples ({per_sample} bytes each), more \
             than --tracking-memory {} MiB: raise it, or fuse a shorter log",
            needed.div_ceil(1 << 20),
            max_bytes >> 20
        )));
    }
    // Seconds from the first sample: full precision for the steps whatever the epoch.
    let t0 = samples.t.first().copied().unwrap_or(0);
    let times: Vec<f64> = samples.t.iter().map(|&t| seconds_from(t0, t)).collect();
    let options = FilterOptions {
        process_noise,
        ..FilterOptions::default()
    };
    let input = filter_input(robot, samples, &times, x0, options);
    let run = if smoothed {
        robot.smooth(&input)
    } else {
        robot.filter(&input)
    };
    let out =
        run.map_err(|e| LogError::Data(format!("the tracking filter refused the log: {e}")))?;
    Ok(Tracked {
        out,
        n: robot.dof(),
        m: robot.cables(),
        next: 0,
    })
}

/// The filter of `cdpm live`: each batch (a line's sample) folded in as it comes.
pub struct LiveFilter<'r> {
    robot: &'r DynRobot,
    stream: FilterStream<'r>,
    /// The first sample's time \[ns\]: filter times are seconds from it.
    t0: Option<u64>,
}

impl<'r> LiveFilter<'r> {
    pub fn new(
        robot: &'r DynRobot,
        x0: &[f64],
        process_noise: ProcessNoise<f64>,
    ) -> Result<Self, LogError> {
        let options = FilterOptions {
            process_noise,
            ..FilterOptions::default()
        };
        let stream = robot
            .filter_stream(x0, options)
            .map_err(|e| LogError::Data(format!("the tracking filter cannot start: {e}")))?;
        Ok(LiveFilter {
            robot,
            stream,
            t0: None,
        })
    }

    /// The filter's estimates of `batch`, as [`Tracked::next_batch`] hands them out.
    pub fn next(&mut self, batch: &Batch) -> Solved {
        let t0 = *self.t0.get_or_insert(batch.t.first().copied().unwrap_or(0));
        let times: Vec<f64> = batch.t.iter().map(|&t| seconds_from(t0, t)).collect();
        // The stream has its start and options: `x0` and `options` are not read.
        let input = filter_input(self.robot, batch, &times, &[], FilterOptions::default());
        // The shapes are the batch's own: an error here would be a bug; no estimate then.
        let out = self.stream.update(&input).unwrap_or_default();
        let mut tracked = Tracked {
            out,
            n: self.robot.dof(),
            m: self.robot.cables(),
            next: 0,
        };
        tracked.next_batch(batch.len())
    }
}

/// The filter's input of `batch`'s samples at `times` \[s\] ([`Batch::readings`]).
fn filter_input<'a>(
    robot: &DynRobot,
    batch: &'a Batch,
    times: &'a [f64],
    x0: &'a [f64],
    options: FilterOptions<f64>,
) -> FilterInput<'a> {
    FilterInput {
        readings: batch.readings(robot),
        times,
        x0,
        options,
    }
}

/// `t` \[ns\] as seconds from `t0`, negative before it: full precision for the steps
/// whatever the epoch.
fn seconds_from(t0: u64, t: u64) -> f64 {
    if t >= t0 {
        (t - t0) as f64 * 1e-9
    } else {
        -((t0 - t) as f64 * 1e-9)
    }
}

impl Tracked {
    /// No estimates: every batch asked of it counts as failed.
    pub fn empty() -> Self {
        Tracked {
            out: FilterOutput::default(),
            n: 0,
            m: 0,
            next: 0,
        }
    }

    /// The estimates of the next `s` samples, as a solver's batch output: the pose block of
    /// the covariance, "converged" where the filter has an estimate, no cost, no residuals
    /// (`fits`: the gate accepted every measurement of the sample); the twists apart.
    pub(crate) fn next_batch(&mut self, s: usize) -> Solved {
        let (n, m) = (self.n, self.m);
        let k0 = self.next;
        let total = self.out.status.len();
        if k0 + s > total {
            // More samples than the first pass read: cannot happen (both passes read the
            // same samples); an empty output counts them as failed.
            return Solved::default();
        }
        self.next += s;
        let o = &self.out;
        let mut b = BatchOutput {
            poses: o.poses[k0 * n..(k0 + s) * n].to_vec(),
            termination: Vec::with_capacity(s),
            iterations: vec![0; s],
            cost: vec![f64::NAN; s],
            covariance: Vec::with_capacity(s * n * n),
            errors: o.errors[k0..k0 + s].to_vec(),
            measurements: o.used[k0..k0 + s].to_vec(),
            residuals: vec![f64::NAN; s * 3 * m],
            attitude_residuals: vec![f64::NAN; s * 3],
            tilt_residuals: vec![f64::NAN; s * 2],
            // No residuals, so no loss weights (NaN as the residuals) and nothing flagged.
            weights: vec![f64::NAN; s * 3 * m],
            attitude_weights: vec![f64::NAN; s * 3],
            tilt_weights: vec![f64::NAN; s * 2],
            flagged: vec![false; s * 3 * m],
            attitude_flagged: vec![false; s * 3],
            tilt_flagged: vec![false; s * 2],
            minima: vec![0; s],
        };
        let mut t = TrackedBatch {
            twists: o.twists[k0 * n..(k0 + s) * n].to_vec(),
            twist_covariance: Vec::with_capacity(s * n * n),
            status: o.status[k0..k0 + s].to_vec(),
        };
        let mut fits = Vec::with_capacity(s);
        let n2 = 2 * n;
        for k in k0..k0 + s {
            let c = &o.covariance[k * n2 * n2..(k + 1) * n2 * n2];
            for i in 0..n {
                b.covariance.extend_from_slice(&c[i * n2..i * n2 + n]);
            }
            for i in n..n2 {
                t.twist_covariance
                    .extend_from_slice(&c[i * n2 + n..(i + 1) * n2]);
            }
            let estimated = matches!(o.status[k], Some(st) if st != FilterStatus::NoFix);
            // Not a solver's termination: marks the samples with an estimate.
            b.termination
                .push(estimated.then_some(Termination::StepTolerance));
            let rejected = o.rejected[k * 3 * m..(k + 1) * 3 * m].iter().any(|&r| r)
                || o.rejected_attitude[k]
                || o.rejected_tilt[k];
            fits.push(estimated && !rejected);
        }
        Solved {
            out: b,
            fits,
            track: Some(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-sample output of a 2-DOF robot with 1 cable, covariance entries `100 k + 10 i + j`.
    fn output() -> Tracked {
        let (n, s) = (2, 2);
        let mut out = FilterOutput::default();
        for k in 0..s {
            out.poses.extend([k as f64, 10.0 + k as f64]);
            out.twists.extend([0.5 * k as f64, -1.0]);
            for i in 0..2 * n {
                for j in 0..2 * n {
                    out.covariance.push((100 * k + 10 * i + j) as f64);
                }
            }
            out.used.push(3);
            out.errors.push(None);
            out.rejected_attitude.push(false);
            out.rejected_tilt.push(false);
        }
        out.status = vec![Some(FilterStatus::NoFix), Some(FilterStatus::Tracking)];
        out.rejected = vec![false, false, false, false, true, false];
        Tracked {
            out,
            n,
            m: 1,
            next: 0,
        }
    }

    #[test]
    fn batches_split_the_covariance_into_its_pose_and_twist_blocks() {
        let mut t = output();
        let first = t.next_batch(1);
        assert_eq!(first.out.poses, [0.0, 10.0]);
        assert_eq!(first.out.covariance, [0.0, 1.0, 10.0, 11.0]);
        let track = first.track.as_ref().unwrap();
        assert_eq!(track.twist_covariance, [22.0, 23.0, 32.0, 33.0]);
        assert_eq!(track.twists, [0.0, -1.0]);
        // No fix: no estimate, so not "converged" and not fitting.
        assert!(!first.out.converged(0) && first.fits == [false]);
        let second = t.next_batch(1);
        assert_eq!(second.out.covariance, [100.0, 101.0, 110.0, 111.0]);
        assert_eq!(
            second.track.unwrap().twist_covariance,
            [122.0, 123.0, 132.0, 133.0]
        );
        // Tracking, but the gate rejected its length: an estimate that does not fit.
        assert!(second.out.converged(0) && second.fits == [false]);
        assert_eq!(second.out.measurements, [3]);
        // Past the end: an empty output, which the output stage counts as failed.
        assert!(t.next_batch(1).out.poses.is_empty());
    }

    #[test]
    fn process_noise_is_two_positive_values() {
        let d = process_noise(None).unwrap();
        assert_eq!((d.linear, d.angular), (1.0, 1.0));
        let p = process_noise(Some(&[3.0, 0.5])).unwrap();
        assert_eq!((p.linear, p.angular), (3.0, 0.5));
        for bad in [
            &[1.0][..],
            &[0.0, 1.0],
            &[1.0, -1.0],
            &[f64::NAN, 1.0],
            &[1.0, 2.0, 3.0],
        ] {
            assert!(
                matches!(process_noise(Some(bad)), Err(LogError::Usage(_))),
                "{bad:?}"
            );
        }
    }
}
