//! The one mapping from Rust errors to Python exceptions (polars' `error.rs` pattern).
//!
//! `CdpmError` is the base of every cdpm exception. Its subclasses also derive from the
//! built-in class a Python user would catch (`ValueError`, `OSError`), so
//! `except ValueError` keeps working. pyo3's `create_exception!` takes one base, so the
//! two-base subclasses are made once with `type(name, bases, dict)` and cached.

use cdpm_analysis::calibration::CalibrationError;
use cdpm_analysis::regions::RegionError;
use cdpm_analysis::statics::{Infeasibility, StaticsError};
use cdpm_analysis::{AnyError, RobotFileError, ShapeError as DynShapeError};
use cdpm_core::CoreError;
use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

pyo3::create_exception!(
    cdpm,
    CdpmError,
    PyException,
    "Base class of every error raised by cdpm."
);

/// The kinds of cdpm exception below `CdpmError`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// An array of the wrong shape (or not convertible to a float array).
    Shape,
    /// A value out of range: NaN pose, σ ≤ 0, unknown method name, bad option.
    Value,
    /// A robot description that is invalid (from arrays, a dict or a TOML file).
    Robot,
    /// A robot file that cannot be read or written.
    RobotFile,
    /// A degenerate pose or geometry (zero-length cable, undefined angle).
    Geometry,
    /// A sample that cannot be solved (too few measurements, singular, no closed form).
    Solve,
    /// An error region without a bounding box (too few or dependent measurements).
    Unbounded,
    /// A pose that no admissible cable tensions hold (statics).
    Infeasible,
    /// A log that cannot be read or holds nothing usable, or an output not written.
    Log,
}

impl Kind {
    const ALL: [Kind; 9] = [
        Kind::Shape,
        Kind::Value,
        Kind::Robot,
        Kind::RobotFile,
        Kind::Geometry,
        Kind::Solve,
        Kind::Unbounded,
        Kind::Infeasible,
        Kind::Log,
    ];

    /// Python class name.
    pub const fn name(self) -> &'static str {
        match self {
            Kind::Shape => "ShapeError",
            Kind::Value => "InvalidValueError",
            Kind::Robot => "RobotError",
            Kind::RobotFile => "RobotFileError",
            Kind::Geometry => "GeometryError",
            Kind::Solve => "SolveError",
            Kind::Unbounded => "UnboundedRegionError",
            Kind::Infeasible => "InfeasiblePoseError",
            Kind::Log => "LogError",
        }
    }

    const fn doc(self) -> &'static str {
        match self {
            Kind::Shape => "An array argument has the wrong shape or cannot be read as floats.",
            Kind::Value => {
                "An argument has a value out of range (NaN pose, sigma <= 0, unknown name)."
            }
            Kind::Robot => "The robot description is invalid.",
            Kind::RobotFile => "A robot file cannot be read or written.",
            Kind::Geometry => {
                "The pose or geometry is degenerate (zero-length cable, undefined angle)."
            }
            Kind::Solve => {
                "A sample cannot be solved (too few measurements, singular, no closed form)."
            }
            Kind::Unbounded => {
                "The error region is unbounded: too few or linearly dependent measurements."
            }
            Kind::Infeasible => {
                "No admissible cable tensions hold the platform at this pose; `reason` says why."
            }
            Kind::Log => {
                "A log cannot be read or holds nothing usable, or an output cannot be written."
            }
        }
    }
}

static TYPES: PyOnceLock<Vec<Py<PyType>>> = PyOnceLock::new();

fn types(py: Python<'_>) -> PyResult<&Vec<Py<PyType>>> {
    TYPES.get_or_try_init(py, || {
        let base = py.get_type::<CdpmError>();
        Kind::ALL
            .iter()
            .map(|&k| {
                let builtin = match k {
                    Kind::RobotFile | Kind::Log => py.get_type::<PyOSError>(),
                    _ => py.get_type::<PyValueError>(),
                };
                let bases = PyTuple::new(py, [base.clone(), builtin])?;
                let dict = PyDict::new(py);
                dict.set_item("__module__", "cdpm")?;
                dict.set_item("__doc__", k.doc())?;
                let t = py.get_type::<PyType>().call1((k.name(), bases, dict))?;
                Ok(t.cast_into::<PyType>()?.unbind())
            })
            .collect()
    })
}

/// The Python class of `kind`.
pub fn exception_type(py: Python<'_>, kind: Kind) -> PyResult<Bound<'_, PyType>> {
    let i = Kind::ALL.iter().position(|&k| k == kind).unwrap_or(0);
    Ok(types(py)?[i].bind(py).clone())
}

/// Add `CdpmError` and its subclasses to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("CdpmError", py.get_type::<CdpmError>())?;
    for k in Kind::ALL {
        m.add(k.name(), exception_type(py, k)?)?;
    }
    Ok(())
}

/// An error on its way to Python: a kind and a message that names the argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    pub kind: Kind,
    pub message: String,
    /// A machine-readable cause, set as the exception's `reason` attribute.
    pub reason: Option<&'static str>,
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn new(kind: Kind, message: impl Into<String>) -> Self {
        Error {
            kind,
            message: message.into(),
            reason: None,
        }
    }
    pub fn shape(message: impl Into<String>) -> Self {
        Self::new(Kind::Shape, message)
    }
    pub fn value(message: impl Into<String>) -> Self {
        Self::new(Kind::Value, message)
    }

    /// A core error, prefixed with where it happened (`"lengths[3]"`, `"pose"` …).
    pub fn core(e: CoreError, context: &str) -> Self {
        let kind = match e {
            CoreError::TooFewMeasurements { .. }
            | CoreError::SingularNormalMatrix
            | CoreError::NoClosedFormSolution => Kind::Solve,
            CoreError::DegenerateGeometry { .. } => Kind::Geometry,
            CoreError::NonFiniteMeasurement { .. }
            | CoreError::InvalidSigma { .. }
            | CoreError::InvalidAlpha { .. }
            | CoreError::NonFinitePose
            | CoreError::InvalidOptions
            | CoreError::InvalidLoss
            | CoreError::CableIndex { .. }
            | CoreError::InvalidPlatformSensor { .. }
            | CoreError::PlatformMeasurement { .. }
            | CoreError::ModelMismatch { .. }
            | CoreError::MeasurementOutOfRange { .. }
            | CoreError::PoseOutOfRange
            | CoreError::InvalidTime => Kind::Value,
        };
        Self::new(kind, format!("{context}: {e}"))
    }

    /// An error of the run-time-sized robot, prefixed with `context`.
    pub fn any(e: AnyError, context: &str) -> Self {
        match e {
            AnyError::Core(c) => Self::core(c, context),
            AnyError::Shape(s) => Self::from(s),
        }
    }
}

impl From<CoreError> for Error {
    fn from(e: CoreError) -> Self {
        let kind = Self::core(e, "").kind;
        Self::new(kind, e.to_string())
    }
}

impl From<DynShapeError> for Error {
    fn from(e: DynShapeError) -> Self {
        Self::shape(e.to_string())
    }
}

impl From<RobotFileError> for Error {
    fn from(e: RobotFileError) -> Self {
        let kind = match e {
            RobotFileError::Io { .. } => Kind::RobotFile,
            RobotFileError::Parse { .. } | RobotFileError::Invalid { .. } => Kind::Robot,
        };
        Self::new(kind, e.to_string())
    }
}

impl Error {
    /// An error region that cannot be computed, prefixed with `context`.
    pub fn region(e: RegionError, context: &str) -> Self {
        let kind = match &e {
            RegionError::Core(c) => return Self::core(*c, context),
            RegionError::Unbounded { .. } => Kind::Unbounded,
            RegionError::Dimension(_) => Kind::Shape,
            RegionError::Infeasible | RegionError::EmptyBounds { .. } | RegionError::Solver(_) => {
                Kind::Solve
            }
            RegionError::NonFinite { .. }
            | RegionError::WrongDof { .. }
            | RegionError::InvalidBound { .. }
            | RegionError::TooLarge { .. }
            | RegionError::BoundScales { .. }
            | RegionError::InvalidWeight { .. } => Kind::Value,
        };
        Self::new(kind, format!("{context}: {e}"))
    }

    /// A statics failure, prefixed with `context`; infeasibility carries its reason.
    pub fn statics(e: StaticsError, context: &str) -> Self {
        let (kind, reason) = match &e {
            StaticsError::Core(c) => return Self::core(*c, context),
            StaticsError::Infeasible(i) => (
                Kind::Infeasible,
                Some(match i {
                    Infeasibility::WrenchNotInSpan { .. } => "wrench_not_in_span",
                    Infeasibility::BelowMinimum => "below_minimum",
                    Infeasibility::AboveMaximum => "above_maximum",
                }),
            ),
            StaticsError::InvalidParameter(_) => (Kind::Value, None),
            StaticsError::Solver(_) => (Kind::Solve, None),
        };
        Error {
            reason,
            ..Self::new(kind, format!("{context}: {e}"))
        }
    }

    /// A calibration failure.
    pub fn calibration(e: CalibrationError) -> Self {
        match e {
            CalibrationError::Robot(r) => Self::from(r),
            CalibrationError::Shape(s) => Self::from(s),
            e @ (CalibrationError::InvalidOption { .. }
            | CalibrationError::NothingToEstimate(_)
            | CalibrationError::Reference(_)) => Self::value(e.to_string()),
            e @ (CalibrationError::TooFewReadings { .. }
            | CalibrationError::Unobservable(_)
            | CalibrationError::Numerical(_)) => Self::new(Kind::Solve, e.to_string()),
        }
    }
}

impl Error {
    /// An error of the log library: a robot-file error as `from_toml` raises it, an error of
    /// the arguments (what the `cdpm` command exits 2 for) as an invalid value, anything else
    /// (the input, the output) as a log error.
    pub fn log(e: cdpm_log::error::LogError) -> Self {
        match e {
            cdpm_log::error::LogError::Robot(r) => Self::from(r),
            e if e.is_usage() => Self::value(e.to_string()),
            e => Self::new(Kind::Log, e.to_string()),
        }
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        Python::attach(|py| match exception_type(py, e.kind) {
            Ok(t) => {
                let err = PyErr::from_type(t, e.message);
                if let Some(r) = e.reason
                    && let Err(x) = err.value(py).setattr("reason", r)
                {
                    return x;
                }
                err
            }
            Err(err) => err,
        })
    }
}
