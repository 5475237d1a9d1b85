//! `Robot.filter` and `Robot.smooth`: the tracking filter (and the smoother after it)
//! through a batch (docs/conventions.md §Tracking filter), arrays converted once by the
//! estimators' shared conversion and the GIL released while `DynRobot` runs it.

use cdpm_analysis::{FilterInput, FilterOutput};
use cdpm_core::{FilterOptions, ProcessNoise};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{batch_shape, read_times, require_positive, to_numpy, to_numpy_of};
use crate::errors::Error;
use crate::estimate::{PlatformArgs, raises};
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

impl Robot {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn filter_impl<'py>(
        &self,
        py: Python<'py>,
        lengths: Option<&Bound<'py, PyAny>>,
        angles: Option<&Bound<'py, PyAny>>,
        times: &Bound<'py, PyAny>,
        x0: Option<&Bound<'py, PyAny>>,
        method: &str,
        sigma_length: Option<f64>,
        sigma_angle: Option<f64>,
        noise: Option<&Bound<'py, PyAny>>,
        gate_probability: Option<f64>,
        reinit_after: usize,
        on_error: &str,
        smoothed: bool,
        platform: PlatformArgs<'_, 'py>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let raise = raises(on_error)?;
        let args =
            self.measurement_args(lengths, angles, method, sigma_length, sigma_angle, platform)?;
        let s = &args.samples;
        let t = read_times(times, "times", s.n)?;
        let x0 = self.start(x0, 1)?;
        let mut options = FilterOptions::<f64> {
            method: args.method,
            gate_probability,
            reinit_after,
            ..Default::default()
        };
        if let Some(p) = process_noise(noise)? {
            options.process_noise = p;
        }
        if gate_probability.is_some_and(|p| !(p > 0.0 && p < 1.0)) {
            return Err(Error::value("gate_probability: must lie in (0, 1) or be None").into());
        }
        if reinit_after == 0 {
            return Err(Error::value("reinit_after: must be at least 1").into());
        }
        let input = FilterInput {
            samples: s.n,
            lengths: s.lengths.as_deref(),
            theta: s.theta.as_deref(),
            phi: s.phi.as_deref(),
            attitude: s.attitude.as_deref(),
            tilt: s.tilt.as_deref(),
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
