//! Conversion of Python arguments to flat `f64` buffers and back, with shape and value
//! checks whose messages name the argument (and, for batches, the sample).

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyDict;

use crate::errors::{Error, Kind};

/// A C-contiguous float64 copy of an argument.
#[derive(Debug, Clone)]
pub struct F64Array {
    pub data: Vec<f64>,
    pub shape: Vec<usize>,
}

static ASCONTIGUOUS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
static ISCOMPLEX: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// `numpy.ascontiguousarray(obj, dtype=float64)`, copied out. Anything numpy cannot turn
/// into a float array (ragged lists, strings, None) is a `ShapeError` naming `name`.
pub fn read(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<F64Array> {
    let py = obj.py();
    // numpy would drop the imaginary parts with only a warning.
    let iscomplex = ISCOMPLEX.get_or_try_init(py, || -> PyResult<_> {
        Ok(py.import("numpy")?.getattr("iscomplexobj")?.unbind())
    })?;
    // What iscomplexobj cannot read (ragged lists …) gets its message from the conversion.
    let complex = iscomplex
        .bind(py)
        .call1((obj,))
        .and_then(|c| c.is_truthy())
        .unwrap_or(false);
    if complex {
        return Err(Error::value(format!(
            "{name}: complex values are not accepted (pass the real part if that is what is meant)"
        ))
        .into());
    }
    let f = ASCONTIGUOUS.get_or_try_init(py, || -> PyResult<_> {
        Ok(py.import("numpy")?.getattr("ascontiguousarray")?.unbind())
    })?;
    let kw = PyDict::new(py);
    kw.set_item("dtype", "float64")?;
    let arr = f
        .bind(py)
        .call((obj,), Some(&kw))
        .map_err(|e| {
            Error::shape(format!(
                "{name}: cannot be read as an array of floats ({})",
                e.value(py)
            ))
        })?
        .cast_into::<numpy::PyArrayDyn<f64>>()
        .map_err(|_| Error::shape(format!("{name}: not an array of floats")))?;
    let shape = arr.shape().to_vec();
    let ro = arr.readonly();
    let data = ro
        .as_slice()
        .map_err(|e| Error::shape(format!("{name}: {e}")))?
        .to_vec();
    Ok(F64Array { data, shape })
}

/// Render a shape the way numpy prints it.
pub fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A batch of per-sample items of shape `item`: either one item (returns `(1, true)`) or
/// `(N, *item)` (returns `(N, false)`).
pub fn batch(a: &F64Array, item: &[usize], name: &str, what: &str) -> Result<(usize, bool), Error> {
    if a.shape == item {
        return Ok((1, true));
    }
    if a.shape.len() == item.len() + 1 && a.shape[1..] == *item {
        return Ok((a.shape[0], false));
    }
    let mut batched = vec![0usize];
    batched.extend_from_slice(item);
    let batched = fmt_shape(&batched).replacen('0', "N", 1);
    Err(Error::shape(format!(
        "{name}: expected shape {} or {batched} ({what}), got {}",
        fmt_shape(item),
        fmt_shape(&a.shape)
    )))
}

/// The shape of a batch result: `item` for one sample, `(n, *item)` otherwise (`single` as
/// returned by [`batch`]).
pub fn batch_shape(n: usize, single: bool, item: &[usize]) -> Vec<usize> {
    let mut s = if single { vec![] } else { vec![n] };
    s.extend_from_slice(item);
    s
}

/// The index of element `flat` of a batch as `[k]` or `[k, i, …]`, `item` being the
/// per-sample shape.
pub fn index_of(flat: usize, shape: &[usize]) -> String {
    let mut idx = vec![0; shape.len()];
    let mut r = flat;
    for (d, &n) in shape.iter().enumerate().rev() {
        let n = n.max(1);
        idx[d] = r % n;
        r /= n;
    }
    format!(
        "[{}]",
        idx.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// `n` finite sample times \[s\] of the argument `name` (shape `(n,)`), else a typed error.
pub fn read_times(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let t = read(obj, name)?;
    if t.data.len() != n || t.shape.len() > 1 {
        return Err(Error::shape(format!(
            "{name}: expected {n} sample times (shape ({n},)), got shape {}",
            fmt_shape(&t.shape)
        ))
        .into());
    }
    require_finite(&t, name)?;
    Ok(t.data)
}

/// Every value finite, else an `InvalidValueError` naming the element.
pub fn require_finite(a: &F64Array, name: &str) -> Result<(), Error> {
    match a.data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(Error::value(format!(
            "{name}{}: must be finite, got {}",
            index_of(k, &a.shape),
            a.data[k]
        ))),
    }
}

/// A scalar argument that must be finite and > 0 (a σ, a tolerance), else an
/// `InvalidValueError` naming it.
pub fn require_positive(v: f64, name: &str) -> Result<(), Error> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::value(format!(
            "{name}: must be finite and > 0, got {v}"
        )))
    }
}

/// Infinite values are errors; NaN is allowed (it marks a missing measurement).
pub fn reject_inf(a: &F64Array, name: &str) -> Result<(), Error> {
    match a.data.iter().position(|v| v.is_infinite()) {
        None => Ok(()),
        Some(k) => Err(Error::new(
            Kind::Value,
            format!(
                "{name}{}: must be finite or NaN (missing), got {}",
                index_of(k, &a.shape),
                a.data[k]
            ),
        )),
    }
}

/// A new float64 array of `shape` that takes over `data` (no copy).
pub fn to_numpy<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    to_numpy_of(py, data, shape)
}

/// Same, for any numpy element type.
pub fn to_numpy_of<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, data)
        .reshape(shape.to_vec())?
        .into_any())
}
