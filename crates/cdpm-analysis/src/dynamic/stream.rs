//! The tracking filter fed sample by sample, for live input: [`DynRobot::filter_stream`].

use crate::Readings;
use cdpm_core::FilterOptions;

use super::{AnyError, Corrected, DynRobot, ShapeError};
use crate::tracking::{FilterInput, FilterOutput, FilterStep};

/// A tracking filter that goes on from one call of [`FilterStream::update`] to the next,
/// as [`DynRobot::filter`] goes through a batch: the same estimates for the same samples
/// however they are split into calls.
pub struct FilterStream<'r> {
    robot: &'r DynRobot,
    step: Box<dyn FilterStep + 'r>,
}

impl DynRobot {
    /// Starts the tracking filter (docs/conventions.md §Tracking filter) for samples that
    /// come one batch at a time; `x0` (`N` values) is the start of the fused solve that
    /// initialises it. Readings of platform sensors the robot file does not describe are
    /// refused by [`FilterStream::update`] (the batch API adds a default sensor instead).
    pub fn filter_stream(
        &self,
        x0: &[f64],
        options: FilterOptions<f64>,
    ) -> Result<FilterStream<'_>, AnyError> {
        self.check_pose(x0, "x0")?;
        Ok(FilterStream {
            robot: self,
            step: self.ops.filter_stream(x0, options)?,
        })
    }
}

impl FilterStream<'_> {
    /// Folds in the samples of `input` (its `x0` and `options` are not used: the stream's
    /// are) and returns their estimates. Shapes are checked and the description's sensor
    /// model removed as in [`DynRobot::filter`]; times go on from the previous call.
    pub fn update(&mut self, input: &FilterInput) -> Result<FilterOutput, AnyError> {
        let robot = self.robot;
        robot.check_filter_shapes(input)?;
        if robot
            .for_platform_arrays(
                input.readings.samples,
                input.readings.attitude,
                input.readings.tilt,
            )?
            .is_some()
        {
            let argument = if input.readings.attitude.is_some() && !robot.has_attitude() {
                "attitude"
            } else {
                "tilt"
            };
            return Err(ShapeError {
                argument,
                message: "the robot file describes no such sensor: add its section to stream \
                          its readings"
                    .into(),
            }
            .into());
        }
        let mut corrected = None;
        let input = robot.filter_input_corrected(input, &mut corrected);
        let mut out = FilterOutput::default();
        self.step.update(&input, &mut out);
        Ok(out)
    }
}

impl DynRobot {
    /// The shape checks of a filter batch: the cable arrays and one time per sample.
    pub(super) fn check_filter_shapes(&self, input: &FilterInput) -> Result<(), AnyError> {
        let s = input.readings.samples;
        self.check_cable_arrays(
            s,
            [
                input.readings.lengths,
                input.readings.theta,
                input.readings.phi,
            ],
        )?;
        if input.times.len() != s {
            return Err(ShapeError {
                argument: "times",
                message: format!("expected {s} sample times, got {}", input.times.len()),
            }
            .into());
        }
        Ok(())
    }

    /// `input` with the description's sensor model removed from its readings (kept in
    /// `corrected`), or as it is when the model is the identity.
    pub(super) fn filter_input_corrected<'a>(
        &self,
        input: &FilterInput<'a>,
        corrected: &'a mut Option<Corrected>,
    ) -> FilterInput<'a> {
        if !self.desc.has_sensor_corrections() {
            return *input;
        }
        let c = corrected.insert(self.correct_measurements(
            input.readings.lengths,
            input.readings.theta,
            input.readings.phi,
        ));
        FilterInput {
            readings: Readings {
                lengths: c.lengths.as_deref(),
                theta: c.theta.as_deref(),
                phi: c.phi.as_deref(),
                ..input.readings
            },
            ..*input
        }
    }
}
