//! `cdpm.Robot`, the type: a `cdpm_analysis::DynRobot` behind a frozen Python class, and
//! the array conversions its methods share. Its Python methods are in `robot_methods.rs`;
//! construction in `describe.rs`, estimation in `estimate.rs`, analysis in `analysis.rs`.

use cdpm_analysis::DynRobot;
use pyo3::prelude::*;

use crate::arrays::{F64Array, batch, batch_shape, read, require_finite, to_numpy};
use crate::errors::Error;

/// `S × 3` attitude and `S × 2` tilt readings, for the platform sensors a robot has.
pub(crate) type PlatformReadings = (Option<Vec<f64>>, Option<Vec<f64>>);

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

    /// `h(x)` of every pose (`S × M × 3`) and, with `platform`, the platform sensors'
    /// readings (`S × 3` attitude, `S × 2` tilt, for the sensors the robot has).
    pub(crate) fn measure_with_platform(
        &self,
        py: Python<'_>,
        obj: &Bound<'_, PyAny>,
        platform: bool,
    ) -> PyResult<(Measured<'_>, PlatformReadings)> {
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
        let measured = Measured {
            robot: &self.inner,
            h: out,
            n,
            single,
        };
        Ok((measured, readings))
    }
}

/// `h(x)` of a batch of poses (`S × M × 3`), split into the arrays `Robot.measure` returns.
pub(crate) struct Measured<'a> {
    robot: &'a DynRobot,
    h: Vec<f64>,
    pub n: usize,
    pub single: bool,
}

impl Measured<'_> {
    /// Cable lengths ρ: `(S, m)`, `(m,)` for one pose.
    pub(crate) fn lengths<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let l: Vec<f64> = self.h.chunks_exact(3).map(|c| c[0]).collect();
        to_numpy(py, l, &self.shape(&[self.robot.cables()]))
    }

    /// Cable angles: `(S, m, 2)` (θ, φ) spatial, `(S, m)` φ planar.
    pub(crate) fn angles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.robot.cables();
        if self.robot.model().is_planar() {
            let phi: Vec<f64> = self.h.chunks_exact(3).map(|c| c[2]).collect();
            to_numpy(py, phi, &self.shape(&[m]))
        } else {
            let tp: Vec<f64> = self.h.chunks_exact(3).flat_map(|c| [c[1], c[2]]).collect();
            to_numpy(py, tp, &self.shape(&[m, 2]))
        }
    }

    /// The shape of a per-pose result of shape `item`.
    pub(crate) fn shape(&self, item: &[usize]) -> Vec<usize> {
        batch_shape(self.n, self.single, item)
    }
}
