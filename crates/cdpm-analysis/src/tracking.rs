//! The tracking filter and smoother over a batch of samples (docs/conventions.md §Tracking
//! filter): the core's [`Filter`] run once through a log, optionally followed by the
//! fixed-interval smoother, with the estimates laid out as flat arrays for the front ends.

mod smooth;

use cdpm_core::{CoreError, Filter, FilterOptions, FilterStatus, Measurement, Pose, Robot};

use crate::samples::Readings;

/// A batch for [`DynRobot::filter`](crate::DynRobot::filter) and
/// [`DynRobot::smooth`](crate::DynRobot::smooth): the samples' readings, their times and
/// the filter's start.
#[derive(Debug, Clone, Copy)]
pub struct FilterInput<'a> {
    pub readings: Readings<'a>,
    /// `S` sample times, seconds, not decreasing.
    pub times: &'a [f64],
    /// The start of the fused solve that initialises the filter: `N` values.
    pub x0: &'a [f64],
    pub options: FilterOptions<f64>,
}

/// The filter's estimate after each sample (the smoother's: given all samples). A sample the filter refused (a time earlier
/// than the previous one, an impossible length) has NaN estimates, no status and its
/// error in `errors`; the filter goes on from its state before that sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FilterOutput {
    /// `S × N` poses (the model's coordinates).
    pub poses: Vec<f64>,
    /// `S × N` twists `[ṗ; ω]` in the model's coordinates.
    pub twists: Vec<f64>,
    /// `S × 2N × 2N` covariances of `[pose error; twist]`: blocks pose, pose × twist,
    /// twist × pose, twist.
    pub covariance: Vec<f64>,
    pub status: Vec<Option<FilterStatus>>,
    /// Measurements folded in at each sample.
    pub used: Vec<u32>,
    /// `S × M × 3` (`[length, θ, φ]` per cable): the measurements the gate rejected.
    pub rejected: Vec<bool>,
    /// `S`: the gate rejected the sample's attitude reading.
    pub rejected_attitude: Vec<bool>,
    /// `S`: the gate rejected the sample's tilt reading.
    pub rejected_tilt: Vec<bool>,
    pub errors: Vec<Option<CoreError>>,
}

impl FilterOutput {
    /// The first refused sample and its error.
    pub fn first_error(&self) -> Option<(usize, CoreError)> {
        self.errors
            .iter()
            .enumerate()
            .find_map(|(k, e)| e.map(|e| (k, e)))
    }
}

/// The bytes [`run`] holds per sample: the output's entries and, when `smoothed`, what the
/// backward pass keeps.
pub(crate) fn bytes_per_sample<const M: usize, const N: usize>(smoothed: bool) -> usize {
    let output = size_of::<f64>() * (2 * N + 4 * N * N)
        + size_of::<Option<FilterStatus>>()
        + size_of::<u32>()
        + size_of::<bool>() * (3 * M + 2)
        + size_of::<Option<CoreError>>();
    let kept = if smoothed {
        size_of::<Option<smooth::Kept<N>>>()
    } else {
        0
    };
    output + kept
}

/// Run the filter over the batch (shapes checked by the caller), then the smoother
/// backwards over it when `smoothed`.
pub(crate) fn run<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    input: &FilterInput,
    smoothed: bool,
    out: &mut FilterOutput,
) -> Result<(), CoreError> {
    let mut stepper = Stepper::new(robot, input.x0, input.options)?;
    let s = input.readings.samples;
    out.poses.reserve(s * N);
    out.twists.reserve(s * N);
    out.covariance.reserve(s * 4 * N * N);
    let mut kept = Vec::with_capacity(if smoothed { s } else { 0 });
    for k in 0..s {
        let kept_k = stepper.step(input, k, out);
        if smoothed {
            kept.push(kept_k);
        }
    }
    if smoothed {
        smooth::smooth(robot, &kept, out);
    }
    Ok(())
}

/// A filter and its robot: one sample at a time into a [`FilterOutput`].
pub(crate) struct Stepper<const M: usize, const N: usize> {
    robot: Robot<f64, M, N>,
    filter: Filter<f64, M, N>,
}

impl<const M: usize, const N: usize> Stepper<M, N> {
    /// A filter that starts with a fused solve from `x0` (`N` values).
    pub(crate) fn new(
        robot: &Robot<f64, M, N>,
        x0: &[f64],
        options: FilterOptions<f64>,
    ) -> Result<Self, CoreError> {
        let x0 = nalgebra::SVector::<f64, N>::from_column_slice(&x0[..N]);
        let start = Pose::from_coordinates(robot.model(), &x0)?;
        Ok(Stepper {
            robot: *robot,
            filter: Filter::new(*robot, options, start)?,
        })
    }

    /// Folds in sample `k` of `input` and appends its estimate (or its refusal) to `out`;
    /// what the smoother keeps of it.
    pub(crate) fn step(
        &mut self,
        input: &FilterInput,
        k: usize,
        out: &mut FilterOutput,
    ) -> Option<smooth::Kept<N>> {
        let robot = &self.robot;
        let z = input.readings.at(robot, k);
        match self.filter.update(&z, input.times[k]) {
            Ok(r) => {
                let kept = (r.status != FilterStatus::NoFix).then(|| smooth::Kept {
                    pose: r.state.pose,
                    prediction: self.filter.prediction().copied(),
                });
                out.poses.extend(robot.coordinates(&r.state.pose).iter());
                out.twists.extend(r.state.twist.iter());
                for i in 0..2 * N {
                    for j in 0..2 * N {
                        out.covariance.push(match (i < N, j < N) {
                            (true, true) => r.state.pose_covariance[(i, j)],
                            (true, false) => r.state.cross_covariance[(i, j - N)],
                            (false, true) => r.state.cross_covariance[(j, i - N)],
                            (false, false) => r.state.twist_covariance[(i - N, j - N)],
                        });
                    }
                }
                out.status.push(Some(r.status));
                out.used.push(r.used as u32);
                for i in 0..M {
                    for m in Measurement::ALL {
                        out.rejected.push(r.rejected.get(i, m));
                    }
                }
                out.rejected_attitude.push(r.rejected.attitude);
                out.rejected_tilt.push(r.rejected.tilt);
                out.errors.push(None);
                kept
            }
            Err(e) => {
                out.poses.extend(std::iter::repeat_n(f64::NAN, N));
                out.twists.extend(std::iter::repeat_n(f64::NAN, N));
                out.covariance
                    .extend(std::iter::repeat_n(f64::NAN, 4 * N * N));
                out.status.push(None);
                out.used.push(0);
                out.rejected.extend(std::iter::repeat_n(false, 3 * M));
                out.rejected_attitude.push(false);
                out.rejected_tilt.push(false);
                out.errors.push(Some(e));
                None
            }
        }
    }
}

/// The filter going on across calls, for the dynamic robot (see
/// [`DynRobot::filter_stream`](crate::DynRobot::filter_stream)).
pub(crate) trait FilterStep: Send {
    /// Folds in every sample of `input` (shapes checked by the caller) and appends their
    /// estimates to `out`.
    fn update(&mut self, input: &FilterInput, out: &mut FilterOutput);
}

impl<const M: usize, const N: usize> FilterStep for Stepper<M, N> {
    fn update(&mut self, input: &FilterInput, out: &mut FilterOutput) {
        for k in 0..input.readings.samples {
            self.step(input, k, out);
        }
    }
}
