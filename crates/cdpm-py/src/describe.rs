//! Building a `Robot` from arrays, robot files and dicts: argument conversion only; the
//! description format and its validation are `cdpm_analysis::robot_file`'s.

use cdpm_analysis::robot_file::ModelName;
use cdpm_analysis::{DynRobot, RobotDescription};
use cdpm_core::{Method, PoseModel};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

use crate::arrays::{fmt_shape, read, require_finite, require_positive};
use crate::errors::{Error, Result};
use crate::robot::Robot;

pub fn parse_method(method: &str) -> Result<Method> {
    Method::ALL
        .into_iter()
        .find(|m| m.name() == method)
        .ok_or_else(|| {
            Error::value(format!(
                "method: expected 'fusion', 'lengths' or 'angles', got {method:?}"
            ))
        })
}

/// `(m, dim)` points as one `Vec` per cable.
pub(crate) fn points(
    obj: &Bound<'_, PyAny>,
    name: &str,
    dim: usize,
    m: Option<usize>,
) -> PyResult<Vec<Vec<f64>>> {
    let a = read(obj, name)?;
    let ok = a.shape.len() == 2 && a.shape[1] == dim && m.is_none_or(|m| a.shape[0] == m);
    if !ok {
        let rows = m.map_or("m".to_string(), |m| m.to_string());
        return Err(Error::shape(format!(
            "{name}: expected shape ({rows}, {dim}), got {}",
            fmt_shape(&a.shape)
        ))
        .into());
    }
    require_finite(&a, name)?;
    Ok(a.data.chunks_exact(dim).map(<[f64]>::to_vec).collect())
}

/// `(m, 3, 3)` rotation matrices, as rows.
pub(crate) fn frames(
    obj: Option<&Bound<'_, PyAny>>,
    m: usize,
) -> PyResult<Option<Vec<[[f64; 3]; 3]>>> {
    let Some(obj) = obj else { return Ok(None) };
    let a = read(obj, "anchor_frames")?;
    if a.shape != [m, 3, 3] {
        return Err(Error::shape(format!(
            "anchor_frames: expected shape ({m}, 3, 3), got {}",
            fmt_shape(&a.shape)
        ))
        .into());
    }
    require_finite(&a, "anchor_frames")?;
    Ok(Some(
        a.data
            .chunks_exact(9)
            .map(|q| [[q[0], q[1], q[2]], [q[3], q[4], q[5]], [q[6], q[7], q[8]]])
            .collect(),
    ))
}

/// `pulley_radius`: one radius for every cable or one per cable, each finite and ≥ 0.
fn pulley_radii(obj: Option<&Bound<'_, PyAny>>, m: usize) -> PyResult<Option<Vec<f64>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let a = read(obj, "pulley_radius")?;
    let r = match a.shape.as_slice() {
        [n] if *n == m => a.data,
        // numpy reads a scalar as shape (1,).
        [] | [1] => vec![a.data[0]; m],
        _ => {
            return Err(Error::shape(format!(
                "pulley_radius: expected one value or ({m},), one per cable, got shape {}",
                fmt_shape(&a.shape)
            ))
            .into());
        }
    };
    if let Some((i, v)) = r
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
    {
        return Err(Error::value(format!(
            "pulley_radius[{i}]: must be finite and >= 0 [m], got {v}"
        ))
        .into());
    }
    Ok(Some(r))
}

/// The arguments of `Robot.planar_point`, `Robot.planar` and `Robot.spatial`, as given.
pub(crate) struct RobotParts<'a, 'py> {
    pub anchors: &'a Bound<'py, PyAny>,
    pub attachments: Option<&'a Bound<'py, PyAny>>,
    pub anchor_frames: Option<&'a Bound<'py, PyAny>>,
    pub sigma_length: f64,
    pub sigma_angle: f64,
    pub name: Option<String>,
    pub pulley_radius: Option<&'a Bound<'py, PyAny>>,
}

impl Robot {
    /// The robot of `desc`; what the load-time check found degenerate for some estimators
    /// is raised as a `UserWarning` (an error under `warnings.simplefilter("error")`).
    pub(crate) fn from_description(desc: RobotDescription) -> PyResult<Self> {
        let inner = DynRobot::new(desc).map_err(Error::from)?;
        if !inner.warnings().is_empty() {
            Python::attach(|py| -> PyResult<()> {
                let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
                for w in inner.warnings() {
                    let text = std::ffi::CString::new(w.replace('\0', " ")).unwrap_or_default();
                    PyErr::warn(py, &category, &text, 1)?;
                }
                Ok(())
            })?;
        }
        Ok(Robot { inner })
    }

    pub(crate) fn from_parts(model: ModelName, parts: RobotParts<'_, '_>) -> PyResult<Self> {
        let dim = if PoseModel::from(model).is_planar() {
            2
        } else {
            3
        };
        let a = points(parts.anchors, "anchors", dim, None)?;
        let m = a.len();
        let r = parts
            .attachments
            .map(|o| points(o, "attachments", dim, Some(m)))
            .transpose()?;
        let f = frames(parts.anchor_frames, m)?;
        let (sigma_length, sigma_angle) = (parts.sigma_length, parts.sigma_angle);
        for (n, v) in [("sigma_length", sigma_length), ("sigma_angle", sigma_angle)] {
            require_positive(v, n)?;
        }
        let mut desc = RobotDescription::from_arrays(model, a, r, f, sigma_length, sigma_angle)
            .map_err(Error::from)?;
        desc.name = parts.name;
        if let Some(r) = pulley_radii(parts.pulley_radius, m)? {
            for (c, r) in desc.cables.iter_mut().zip(r) {
                c.pulley_radius = Some(r);
            }
        }
        Self::from_description(desc)
    }
}

static JSON: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

pub(crate) fn json(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    Ok(JSON
        .get_or_try_init(py, || -> PyResult<_> { Ok(py.import("json")?.unbind()) })?
        .bind(py))
}

/// `json.dumps(default=...)` hook: numpy arrays and scalars become lists and floats.
#[pyfunction]
pub(crate) fn _json_default(o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    Ok(o.call_method0("tolist")?.unbind())
}

/// Rebuild a robot from `Robot.to_dict()` JSON (pickle support).
#[pyfunction]
pub fn _robot_from_json(text: &str) -> PyResult<Robot> {
    let desc = RobotDescription::from_json_str(text, "robot").map_err(Error::from)?;
    Robot::from_description(desc)
}

/// A robust loss by name (docs/conventions.md §Robust loss), its threshold in units of σ.
pub(crate) fn parse_loss(
    loss: &str,
    threshold: f64,
) -> crate::errors::Result<cdpm_core::Loss<f64>> {
    match loss {
        "squared" | "linear" => Ok(cdpm_core::Loss::Squared),
        "huber" => Ok(cdpm_core::Loss::Huber(threshold)),
        "cauchy" => Ok(cdpm_core::Loss::Cauchy(threshold)),
        _ => Err(crate::errors::Error::value(format!(
            "loss: expected 'huber', 'cauchy' or 'squared', got {loss:?}"
        ))),
    }
}
