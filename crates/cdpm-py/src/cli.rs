//! The wheel's `cdpm` command: the CLI's own entry point, run in the Python process.

use std::ffi::OsString;

use pyo3::prelude::*;

/// Runs the `cdpm` command line `argv` (program name first) and returns its exit code.
/// The console script `cdpm` (`cdpm._cli:main`) calls this with `sys.argv`.
#[pyfunction]
pub fn _cli_main(py: Python<'_>, argv: Vec<OsString>) -> u8 {
    py.detach(|| cdpm_cli::run(argv))
}
