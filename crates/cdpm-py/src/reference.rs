//! `cdpm.calibrate(..., reference=...)`: argument conversion around
//! `cdpm_analysis::calibration::reference` (through `DynRobot`). No algorithm here.

use cdpm_analysis::DynRobot;
use cdpm_analysis::calibration::reference::{
    self, ReferenceCalibration, ReferenceLog, ReferenceOptions, ResidualRms, Slot,
};
use cdpm_analysis::calibration::{OnUnobservable, UnobservableDirection};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{fmt_shape, read, reject_inf, to_numpy};
use crate::errors::{Error, Result};
use crate::estimate::Samples;
use crate::robot::Robot;

/// The reference arguments of `calibrate`.
pub(crate) struct ReferenceArgs<'a, 'py> {
    pub reference: &'a Bound<'py, PyAny>,
    pub reference_times: Option<&'a Bound<'py, PyAny>>,
    pub times: Option<&'a Bound<'py, PyAny>>,
    pub attitude: Option<&'a Bound<'py, PyAny>>,
    pub options: ReferenceOptions,
}

/// A `(n, k)` array (`k = 0`: `(n,)`) of `name`, as flat values and `n`.
fn table(obj: &Bound<'_, PyAny>, name: &str, k: usize, what: &str) -> PyResult<(Vec<f64>, usize)> {
    let a = read(obj, name)?;
    let ok = match (k, a.shape.as_slice()) {
        (0, [_]) => true,
        (k, [_, c]) => *c == k,
        _ => false,
    };
    if !ok {
        let want = if k == 0 {
            "(n,)".to_string()
        } else {
            format!("(n, {k})")
        };
        return Err(Error::shape(format!(
            "{name}: expected shape {want} ({what}), got {}",
            fmt_shape(&a.shape)
        ))
        .into());
    }
    Ok((a.data, a.shape[0]))
}

/// The on_unobservable option (`None`: raise, the reference calibration's default).
pub(crate) fn on_unobservable(v: Option<&str>, default: OnUnobservable) -> Result<OnUnobservable> {
    match v {
        None => Ok(default),
        Some("fix") => Ok(OnUnobservable::Fix),
        Some("raise" | "error") => Ok(OnUnobservable::Error),
        Some(other) => Err(Error::value(format!(
            "on_unobservable: expected 'fix' or 'raise', got {other:?}"
        ))),
    }
}

/// Calibration against reference poses: `(calibrated robot, report dict)`.
pub(crate) fn calibrate<'py>(
    py: Python<'py>,
    robot: &Robot,
    samples: Samples,
    args: ReferenceArgs<'_, 'py>,
) -> PyResult<(Robot, Bound<'py, PyDict>)> {
    if samples.single {
        return Err(Error::shape(
            "reference calibration needs a batch of samples ((S, M) lengths / (S, M, 2) angles)",
        )
        .into());
    }
    let s = samples.n;
    let Some(times) = args.times else {
        return Err(Error::value("reference: times= (the samples' times, s) is required").into());
    };
    let Some(reference_times) = args.reference_times else {
        return Err(Error::value("reference: reference_times= is required").into());
    };
    let (times, n) = table(times, "times", 0, "one time per sample, s")?;
    if n != s {
        return Err(Error::shape(format!("times: {n} times for {s} samples")).into());
    }
    let (rt, nr) = table(
        reference_times,
        "reference_times",
        0,
        "one time per pose, s",
    )?;
    let (poses, np) = table(args.reference, "reference", 7, "x y z qx qy qz qw per pose")?;
    if np != nr {
        return Err(Error::shape(format!("reference: {np} poses for {nr} reference_times")).into());
    }
    let attitude = match args.attitude.filter(|a| !a.is_none()) {
        Some(obj) => {
            let a = read(obj, "attitude")?;
            reject_inf(&a, "attitude")?;
            if a.shape != [s, 3] {
                return Err(Error::shape(format!(
                    "attitude: expected shape ({s}, 3) (a rotation vector per sample), got {}",
                    fmt_shape(&a.shape)
                ))
                .into());
            }
            Some(a.data)
        }
        None => None,
    };
    let desc = robot.inner.description();
    let opts = args.options;
    let cal = py
        .detach(|| {
            let log = ReferenceLog {
                times: &times,
                lengths: samples.lengths.as_deref(),
                theta: samples.theta.as_deref(),
                phi: samples.phi.as_deref(),
                attitude: attitude.as_deref(),
                reference_times: &rt,
                reference: &poses,
            };
            reference::calibrate_reference(desc, &log, &opts)
        })
        .map_err(Error::calibration)?;
    let report = report_dict(py, &cal)?;
    let inner = DynRobot::new(cal.robot).map_err(Error::from)?;
    Ok((Robot { inner }, report))
}

fn rms_dict<'py>(py: Python<'py>, r: &ResidualRms) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("samples", r.samples)?;
    d.set_item("length", r.length)?;
    d.set_item("theta", r.theta)?;
    d.set_item("phi", r.phi)?;
    d.set_item("attitude", r.attitude)?;
    d.set_item("normalised", r.normalised)?;
    Ok(d)
}

fn kind(slot: Slot) -> (&'static str, Option<usize>) {
    match slot {
        Slot::Offset(i, m) => (
            match m {
                cdpm_core::Measurement::Length => "LengthOffset",
                cdpm_core::Measurement::Theta => "ThetaOffset",
                cdpm_core::Measurement::Phi => "PhiOffset",
            },
            Some(i),
        ),
        Slot::Mount(_) => ("AttitudeMount", None),
        Slot::FrameRotation(_) => ("FrameRotation", None),
        Slot::FrameTranslation(_) => ("FrameTranslation", None),
        Slot::MarkerRotation(_) => ("MarkerRotation", None),
        Slot::MarkerPosition(_) => ("MarkerPosition", None),
        Slot::ClockOffset => ("ClockOffset", None),
    }
}

fn report_dict<'py>(py: Python<'py>, c: &ReferenceCalibration) -> PyResult<Bound<'py, PyDict>> {
    let r = &c.report;
    let costs = [r.initial_cost, r.final_cost];
    let d = report_start(py, r.converged, r.iterations, costs)?;
    d.set_item("residual_sigma", r.residual_sigma)?;
    let params = r.parameters.iter().map(|p| {
        let (k, cable) = kind(p.slot);
        ParameterEntry {
            name: &p.name,
            kind: k.to_string(),
            cable,
            nominal: p.initial,
            estimate: p.estimate,
            std_dev: p.std_dev,
            observable: p.std_dev.is_finite(),
        }
    });
    d.set_item("parameters", parameter_list(py, params)?)?;
    let n = r.parameters.len();
    d.set_item("covariance", to_numpy(py, r.covariance.clone(), &[n, n])?)?;
    set_observability_of!(py, &d, r)?;
    d.set_item("fit", rms_dict(py, &r.fit)?)?;
    d.set_item("held_out", rms_dict(py, &r.held_out)?)?;
    d.set_item("samples_outside_reference", r.samples_outside_reference)?;
    d.set_item("samples_unusable", r.samples_unusable)?;
    let frame = PyDict::new(py);
    frame.set_item("rotation", to_numpy(py, r.frame_rotation.to_vec(), &[4])?)?;
    frame.set_item(
        "translation",
        to_numpy(py, r.frame_translation.to_vec(), &[3])?,
    )?;
    d.set_item("reference_frame", frame)?;
    let marker = PyDict::new(py);
    marker.set_item("rotation", to_numpy(py, r.marker_rotation.to_vec(), &[4])?)?;
    marker.set_item("position", to_numpy(py, r.marker_position.to_vec(), &[3])?)?;
    d.set_item("marker", marker)?;
    d.set_item("clock_offset", r.clock_offset)?;
    Ok(d)
}

/// A calibration report's dict, begun with what every calibration reports (self-calibration
/// and reference alike): convergence, iterations, initial and final cost.
pub(crate) fn report_start<'py>(
    py: Python<'py>,
    converged: bool,
    iterations: usize,
    [initial_cost, final_cost]: [f64; 2],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("converged", converged)?;
    d.set_item("iterations", iterations)?;
    d.set_item("initial_cost", initial_cost)?;
    d.set_item("final_cost", final_cost)?;
    Ok(d)
}

/// One entry of a calibration report's `parameters` list.
pub(crate) struct ParameterEntry<'a> {
    pub name: &'a str,
    pub kind: String,
    pub cable: Option<usize>,
    pub nominal: f64,
    pub estimate: f64,
    pub std_dev: f64,
    pub observable: bool,
}

/// A calibration report's `parameters` list (self-calibration and reference alike).
pub(crate) fn parameter_list<'a, 'py>(
    py: Python<'py>,
    entries: impl IntoIterator<Item = ParameterEntry<'a>>,
) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for p in entries {
        let e = PyDict::new(py);
        e.set_item("name", p.name)?;
        e.set_item("kind", p.kind)?;
        e.set_item("cable", p.cable)?;
        e.set_item("nominal", p.nominal)?;
        e.set_item("estimate", p.estimate)?;
        e.set_item("std_dev", p.std_dev)?;
        e.set_item("observable", p.observable)?;
        list.append(e)?;
    }
    Ok(list)
}

/// [`set_observability`] from a report `$r`: both report types have these fields.
macro_rules! set_observability_of {
    ($py:expr, $d:expr, $r:expr) => {
        $crate::reference::set_observability(
            $py,
            $d,
            &$r.unobservable,
            &$r.singular_values,
            $r.condition_number,
            $r.rank,
        )
    };
}
pub(crate) use set_observability_of;

/// The observability part of a calibration report (self-calibration and reference alike):
/// the unobservable directions, the scaled normal matrix's eigenvalues, its condition
/// number and rank.
pub(crate) fn set_observability<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    unobservable: &[UnobservableDirection],
    singular_values: &[f64],
    condition_number: f64,
    rank: usize,
) -> PyResult<()> {
    let unobs = PyList::empty(py);
    for u in unobservable {
        let e = PyDict::new(py);
        e.set_item("relative_eigenvalue", u.relative_eigenvalue)?;
        e.set_item("components", u.components.clone())?;
        e.set_item("description", &u.description)?;
        unobs.append(e)?;
    }
    d.set_item("unobservable", unobs)?;
    let sv = singular_values.to_vec();
    d.set_item(
        "singular_values",
        to_numpy(py, sv, &[singular_values.len()])?,
    )?;
    d.set_item("condition_number", condition_number)?;
    d.set_item("rank", rank)?;
    Ok(())
}
