//! Python bindings of cdpm (`import cdpm`): thin wrappers around `cdpm_analysis::DynRobot`
//! that convert numpy arrays and map errors to typed exceptions. No algorithm lives here.

mod analysis;
mod arrays;
mod cli;
mod describe;
mod errors;
mod estimate;
mod logs;
mod reference;
mod robot;
mod robot_methods;
mod simulate;
mod time_offset;
mod tracking;

use pyo3::prelude::*;
use pyo3::types::PyCFunction;

use crate::arrays::{batch, batch_shape, read, require_finite, to_numpy};

/// `S(e)` of eq. (18) for ZYX Euler angles `e = [yaw, pitch, roll]`: ω = S(e) ė.
/// `e` is (3,) → (3, 3), or (N, 3) → (N, 3, 3).
#[pyfunction]
fn euler_rate_map<'py>(py: Python<'py>, e: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let a = read(e, "e")?;
    let (n, single) = batch(&a, &[3], "e", "ZYX Euler angles")?;
    require_finite(&a, "e")?;
    let data = a
        .data
        .chunks_exact(3)
        .flat_map(|e| {
            let s = cdpm_core::euler_rate_map(&nalgebra::Vector3::new(e[0], e[1], e[2]));
            (0..3).flat_map(move |r| (0..3).map(move |c| s[(r, c)]))
        })
        .collect();
    to_numpy(py, data, &batch_shape(n, single, &[3, 3]))
}

/// A function for the package's own use: an attribute of the module but not in its
/// `__all__`, which holds the public names (`cdpm/__init__.py` re-exports exactly those).
pub(crate) fn add_private(m: &Bound<'_, PyModule>, f: Bound<'_, PyCFunction>) -> PyResult<()> {
    let name: String = f.getattr("__name__")?.extract()?;
    m.setattr(name.as_str(), f)
}

#[pymodule]
fn _cdpm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_SIGMA_LENGTH", cdpm_core::DEFAULT_SIGMA_LENGTH)?;
    m.add("DEFAULT_SIGMA_ANGLE", cdpm_core::DEFAULT_SIGMA_ANGLE)?;
    errors::register(m)?;
    robot_methods::register(m)?;
    m.add_class::<estimate::Estimate>()?;
    m.add_function(wrap_pyfunction!(euler_rate_map, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::workspace_map, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::calibrate, m)?)?;
    add_private(m, wrap_pyfunction!(cli::_cli_main, m)?)?;
    m.add_function(wrap_pyfunction!(logs::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::fuse_log, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add("STANDARD_GRAVITY", cdpm_analysis::statics::STANDARD_GRAVITY)?;
    Ok(())
}
