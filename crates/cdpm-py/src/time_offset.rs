//! `Robot.time_offset`: the constant time offset between the length and the angle stream of
//! a log (`cdpm_analysis::time_offset`), arrays converted here and the GIL released while
//! it runs.

use cdpm_analysis::time_offset::{TimeOffsetError, TimeOffsetInput};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::read_times;
use crate::errors::{Error, Kind};
use crate::robot::Robot;

fn error(e: TimeOffsetError) -> PyErr {
    match e {
        TimeOffsetError::Input(m) => Error::value(m).into(),
        other => Error::new(Kind::Solve, other.to_string()).into(),
    }
}

/// The arguments of `Robot.time_offset`, as given: each stream and its times.
pub(crate) struct TimeOffsetArgs<'a, 'py> {
    pub lengths: &'a Bound<'py, PyAny>,
    pub angles: &'a Bound<'py, PyAny>,
    pub length_times: &'a Bound<'py, PyAny>,
    pub angle_times: &'a Bound<'py, PyAny>,
    pub max_offset: f64,
}

impl Robot {
    pub(crate) fn time_offset_impl<'py>(
        &self,
        py: Python<'py>,
        args: TimeOffsetArgs<'_, 'py>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let l = self.samples(Some(args.lengths), None)?;
        let a = self.samples(None, Some(args.angles))?;
        let lt = read_times(args.length_times, "length_times", l.n)?;
        let at = read_times(args.angle_times, "angle_times", a.n)?;
        let robot = &self.inner;
        let lengths = l.lengths.unwrap_or_default();
        let input = TimeOffsetInput {
            length_times: &lt,
            lengths: &lengths,
            angle_times: &at,
            theta: a.theta.as_deref(),
            phi: a.phi.as_deref(),
            max_offset: args.max_offset,
        };
        let r = py.detach(|| robot.time_offset(&input)).map_err(error)?;
        let d = PyDict::new(py);
        d.set_item("offset", r.offset)?;
        d.set_item("sigma", r.sigma)?;
        d.set_item("cost", r.cost)?;
        d.set_item("samples", r.samples)?;
        d.set_item("evaluations", r.evaluations)?;
        Ok(d)
    }
}
