//! `cdpm.Robot`, the type: a `cdpm_analysis::DynRobot` behind a frozen Python class, and
//! the array conversions its methods share. Its Python methods are in `robot_methods.rs`;
//! construction in `describe.rs`, estimation in `estimate.rs`, analysis in `analysis.rs`.

use cdpm_analysis::DynRobot;
use pyo3::prelude::*;

use crate::arrays::{F64Array, batch, batch_shape, read, require_finite, to_numpy};
use crate::errors::Error;

/// A cable-driven parallel robot: anchors, anchor frames, attachments, sensors.
#[pyclass(module = "cdpm", frozen, name = "Robot")]
pub struct Robot {
    pub(crate) inner: DynRobot,
}

impl Robot {
    /// `(S × dof)` poses of an argument, and whether it was one pose.
    pub(crate) fn poses(
        &self,
        obj: &Bound<'_, PyAny>,
        name: &str,
    ) -> PyResult<(F64Array, usize, bool)> {
        let a = read(obj, name)?;
        let what = format!("{} poses", self.inner.model().name());
        let (n, single) = batch(&a, &[self.inner.dof()], name, &what)?;
        require_finite(&a, name)?;
        Ok((a, n, single))
    }

    /// `h(x)` of every pose: `S × M × 3`.
    pub(crate) fn measure_all(
        &self,
        py: Python<'_>,
        obj: &Bound<'_, PyAny>,
    ) -> PyResult<(Vec<f64>, usize, bool)> {
        let (h, _, n, single) = self.measure_with_platform(py, obj, false)?;
        Ok((h, n, single))
    }

    /// `h(x)` of every pose (`S × M × 3`) and, with `platform`, the platform sensors'
    /// readings (`S × 3` attitude, `S × 2` tilt, for the sensors the robot has).
    #[allow(clippy::type_complexity)]
    pub(crate) fn measure_with_platform(
        &self,
        py: Python<'_>,
        obj: &Bound<'_, PyAny>,
        platform: bool,
    ) -> PyResult<(Vec<f64>, (Option<Vec<f64>>, Option<Vec<f64>>), usize, bool)> {
        let (a, n, single) = self.poses(obj, "poses")?;
        let mut out = vec![0.0; n * 3 * self.inner.cables()];
        let res = py.detach(|| {
            self.inner.measure_batch(&a.data, &mut out)?;
            if platform {
                self.inner.measure_platform_batch(&a.data)
            } else {
                Ok((None, None))
            }
        });
        let readings = res.map_err(|(k, e)| {
            let at = if single {
                "poses".to_string()
            } else {
                format!("poses[{k}]")
            };
            Error::any(e, &at)
        })?;
        Ok((out, readings, n, single))
    }

    pub(crate) fn lengths_of<'py>(
        &self,
        py: Python<'py>,
        h: &[f64],
        n: usize,
        single: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let l: Vec<f64> = h.chunks_exact(3).map(|c| c[0]).collect();
        to_numpy(py, l, &batch_shape(n, single, &[self.inner.cables()]))
    }

    pub(crate) fn angles_of<'py>(
        &self,
        py: Python<'py>,
        h: &[f64],
        n: usize,
        single: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self.inner.cables();
        if self.inner.model().is_planar() {
            let phi: Vec<f64> = h.chunks_exact(3).map(|c| c[2]).collect();
            to_numpy(py, phi, &batch_shape(n, single, &[m]))
        } else {
            let tp: Vec<f64> = h.chunks_exact(3).flat_map(|c| [c[1], c[2]]).collect();
            to_numpy(py, tp, &batch_shape(n, single, &[m, 2]))
        }
    }
}
