//! `cdpm.simulate`: the simulated logs of `cdpm_analysis::simulation` (what `cdpm simulate`
//! writes to MCAP) as arrays; this file converts arguments and results only.

use cdpm_analysis::simulation::{
    ErrorModel, Motion, SimulatedSample, Simulation, SimulationError, Trajectory,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{to_numpy, to_numpy_of};
use crate::errors::Error;
use crate::robot::Robot;

fn trajectory(name: &str) -> PyResult<Trajectory> {
    match name {
        "lissajous" => Ok(Trajectory::Lissajous),
        "circle" => Ok(Trajectory::Circle),
        "steps" => Ok(Trajectory::Steps),
        other => Err(Error::value(format!(
            "trajectory: expected \"lissajous\", \"circle\" or \"steps\", got {other:?}"
        ))
        .into()),
    }
}

/// The error model: the defaults (the paper's Sec. VI), "none", or a dict of fields that
/// override the defaults.
fn error_model(errors: Option<&Bound<'_, PyAny>>) -> PyResult<ErrorModel> {
    let Some(obj) = errors else {
        return Ok(ErrorModel::default());
    };
    if let Ok(s) = obj.extract::<String>() {
        return match s.as_str() {
            "none" => Ok(ErrorModel::none()),
            _ => {
                Err(Error::value(format!("errors: expected a dict or \"none\", got {s:?}")).into())
            }
        };
    }
    let dict = obj
        .cast::<PyDict>()
        .map_err(|_| Error::value("errors: expected a dict or \"none\""))?;
    let mut e = ErrorModel::default();
    for (key, value) in dict.iter() {
        let key: String = key.extract()?;
        let v: f64 = value
            .extract()
            .map_err(|_| Error::value(format!("errors[{key:?}]: expected a number")))?;
        let field = match key.as_str() {
            "length_offset" => &mut e.length_offset,
            "backlash" => &mut e.backlash,
            "length_noise" => &mut e.length_noise,
            "length_resolution" => &mut e.length_resolution,
            "angle_offset" => &mut e.angle_offset,
            "angle_noise" => &mut e.angle_noise,
            "angle_resolution" => &mut e.angle_resolution,
            "joint_dropout" => &mut e.joint_dropout,
            "message_dropout" => &mut e.message_dropout,
            "truth_noise" => &mut e.truth_noise,
            "attitude_noise" => {
                e.attitude_noise = Some(v);
                continue;
            }
            other => return Err(Error::value(format!("errors: unknown field {other:?}")).into()),
        };
        *field = v;
    }
    Ok(e)
}

fn simulation_error(e: SimulationError) -> PyErr {
    match e {
        SimulationError::Model(m) => Error::value(m).into(),
        other => Error::value(other.to_string()).into(),
    }
}

/// Every sample of a simulation, with the GIL released.
fn run(sim: &mut Simulation<'_>) -> Result<Vec<SimulatedSample>, SimulationError> {
    std::iter::from_fn(|| sim.next_sample()).collect()
}

/// A simulated log (docs/real-robots.md, Simulated logs): the true poses of a trajectory
/// and what the robot's sensors read along it, with the error sources of a real robot.
#[pyfunction]
#[pyo3(signature = (robot, *, samples=6000, rate=100.0, trajectory="lissajous", period=30.0, amplitude=None, seed=1, errors=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    robot: &Bound<'py, Robot>,
    samples: u64,
    rate: f64,
    trajectory: &str,
    period: f64,
    amplitude: Option<f64>,
    seed: u64,
    errors: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let motion = Motion {
        trajectory: self::trajectory(trajectory)?,
        rate,
        samples,
        period,
        amplitude,
        split_jitter: None,
    };
    // Arrays of 6 M values per sample at most: refuse what could not be held.
    if samples > 100_000_000 {
        return Err(Error::value(format!("samples: at most 1e8, got {samples}")).into());
    }
    let errors = error_model(errors)?;
    let r = robot.get();
    let dynrobot = &r.inner;
    let mut sim = Simulation::new(dynrobot, motion, errors, seed).map_err(simulation_error)?;
    let out = py.detach(|| run(&mut sim)).map_err(simulation_error)?;
    let (n, m, dof) = (out.len(), dynrobot.cables(), dynrobot.model().dof());
    let planar = dynrobot.model().is_planar();
    let nan = |v: Option<f64>, lost: bool| {
        if lost {
            f64::NAN
        } else {
            v.unwrap_or(f64::NAN)
        }
    };
    let d = PyDict::new(py);
    d.set_item(
        "times",
        to_numpy(py, out.iter().map(|s| s.time).collect(), &[n])?,
    )?;
    let poses = out.iter().flat_map(|s| s.pose.iter().copied()).collect();
    d.set_item("poses", to_numpy(py, poses, &[n, dof])?)?;
    let lengths = out
        .iter()
        .flat_map(|s| s.readings.length.iter().map(|&v| nan(v, s.lost)))
        .collect();
    d.set_item("lengths", to_numpy(py, lengths, &[n, m])?)?;
    if planar {
        let phi = out
            .iter()
            .flat_map(|s| s.readings.phi.iter().map(|&v| nan(v, s.lost)))
            .collect();
        d.set_item("angles", to_numpy(py, phi, &[n, m])?)?;
    } else {
        let tp = out
            .iter()
            .flat_map(|s| {
                let r = &s.readings;
                (0..m).flat_map(move |i| [nan(r.theta[i], s.lost), nan(r.phi[i], s.lost)])
            })
            .collect();
        d.set_item("angles", to_numpy(py, tp, &[n, m, 2])?)?;
    }
    let attitude = out
        .iter()
        .flat_map(|s| s.attitude.flatten().unwrap_or([f64::NAN; 3]))
        .collect();
    d.set_item("attitude", to_numpy(py, attitude, &[n, 3])?)?;
    let truth = out.iter().flat_map(|s| s.truth_position).collect();
    d.set_item("ground_truth", to_numpy(py, truth, &[n, 3])?)?;
    let lost: Vec<bool> = out.iter().map(|s| s.lost).collect();
    d.set_item("lost", to_numpy_of(py, lost, &[n])?)?;
    let offsets = PyDict::new(py);
    let o = sim.offsets();
    offsets.set_item("length", to_numpy(py, o.length.clone(), &[m])?)?;
    offsets.set_item("theta", to_numpy(py, o.theta.clone(), &[m])?)?;
    offsets.set_item("phi", to_numpy(py, o.phi.clone(), &[m])?)?;
    d.set_item("offsets", offsets)?;
    d.set_item("dropped_joints", sim.dropped().joints)?;
    Ok(d)
}
