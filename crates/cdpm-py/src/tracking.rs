//! `Robot.filter` and `Robot.smooth`: the tracking filter (and the smoother after it)
//! through a batch (docs/conventions.md §Tracking filter), arrays converted once by the
//! estimators' shared conversion and the GIL released while `DynRobot` runs it.

use cdpm_analysis::{FilterInput, FilterOutput};
use cdpm_core::{FilterOptions, ProcessNoise};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{batch_shape, read_times, require_positive, to_numpy, to_numpy_of};
use crate::errors::Error;
use crate::estimate::{EstimatorArgs, raises};
use crate::robot::Robot;

/// `process_noise`: one σ for both, or `(linear m/s², angular rad/s²)`.
fn process_noise(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<ProcessNoise<f64>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let (linear, angular) = if let Ok(v) = obj.extract::<f64>() {
        (v, v)
    } else if let Ok(p) = obj.extract::<(f64, f64)>() {
        p
    } else {
        return Err(Error::value(
            "process_noise: expected a float or (linear m/s², angular rad/s²)",
        )
        .into());
    };
    require_positive(linear, "process_noise")?;
    require_positive(angular, "process_noise")?;
    Ok(Some(ProcessNoise { linear, angular }))
}

/// The tracking keywords of `filter` and `smooth`.
#[derive(Clone, Copy)]
pub(crate) struct TrackArgs<'a, 'py> {
    pub times: &'a Bound<'py, PyAny>,
    pub process_noise: Option<&'a Bound<'py, PyAny>>,
    pub gate_probability: Option<f64>,
    pub reinit_after: usize,
}

impl Robot {
    /// `filter` (`smoothed = false`) or `smooth`.
    pub(crate) fn filter_impl<'py>(
        &self,
        py: Python<'py>,
        given: EstimatorArgs<'_, 'py>,
        track: TrackArgs<'_, 'py>,
        smoothed: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let raise = raises(given.on_error)?;
        let args = self.measurement_args(&given)?;
        let s = &args.samples;
        let t = read_times(track.times, "times", s.n)?;
        let x0 = self.start(given.x0, 1)?;
        let mut options = FilterOptions::<f64> {
            method: args.method,
            gate_probability: track.gate_probability,
            reinit_after: track.reinit_after,
            ..Default::default()
        };
        if let Some(p) = process_noise(track.process_noise)? {
            options.process_noise = p;
        }
        if track
            .gate_probability
            .is_some_and(|p| !(p > 0.0 && p < 1.0))
        {
            return Err(Error::value("gate_probability: must lie in (0, 1) or be None").into());
        }
        if track.reinit_after == 0 {
            return Err(Error::value("reinit_after: must be at least 1").into());
        }
        let input = FilterInput {
            readings: s.readings(),
            times: &t,
            x0: &x0,
            options,
        };
        let robot = args.robot.as_ref();
        let (out, name): (_, &str) = if smoothed {
            (py.detach(|| robot.smooth(&input)), "smooth")
        } else {
            (py.detach(|| robot.filter(&input)), "filter")
        };
        let out: FilterOutput = out.map_err(|e| Error::any(e, name))?;
        if let Some((k, e)) = out.first_error().filter(|_| raise) {
            let at = if s.single {
                "sample".to_string()
            } else {
                format!("sample {k}")
            };
            return Err(Error::core(e, &at).into());
        }
        let (dof, m) = (self.inner.dof(), self.inner.cables());
        let with = |item: &[usize]| batch_shape(s.n, s.single, item);
        let status: Vec<&'static str> = out
            .status
            .iter()
            .map(|st| st.map_or("error", |st| st.name()))
            .collect();
        let used: Vec<i64> = out.used.iter().map(|&u| i64::from(u)).collect();
        let d = PyDict::new(py);
        d.set_item("poses", to_numpy(py, out.poses, &with(&[dof]))?)?;
        d.set_item("velocities", to_numpy(py, out.twists, &with(&[dof]))?)?;
        d.set_item(
            "covariances",
            to_numpy(py, out.covariance, &with(&[2 * dof, 2 * dof]))?,
        )?;
        d.set_item("rejected", to_numpy_of(py, out.rejected, &with(&[m, 3]))?)?;
        d.set_item(
            "rejected_attitude",
            to_numpy_of(py, out.rejected_attitude, &with(&[]))?,
        )?;
        d.set_item(
            "rejected_tilt",
            to_numpy_of(py, out.rejected_tilt, &with(&[]))?,
        )?;
        d.set_item("used", to_numpy_of(py, used, &with(&[]))?)?;
        d.set_item("status", status)?;
        let errors: Vec<Option<String>> = out
            .errors
            .iter()
            .map(|e| e.map(|e| e.to_string()))
            .collect();
        d.set_item("errors", errors)?;
        Ok(d)
    }
}
