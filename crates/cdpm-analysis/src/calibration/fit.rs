//! The calibration's stages: which parameters to estimate, the readings in use, the
//! damped Gauss–Newton iterations on the Schur complement, and the report at the solution.

use nalgebra::SVector;

use cdpm_core::{CableSensors, Measurement, Pose, PoseModel};

use super::{
    AXES, Analysis, Blocks, Calibration, CalibrationError, CalibrationOptions, CalibrationReport,
    FixedParameter, Layout, LogData, OnUnobservable, ParameterEstimate, ParameterKind, Params,
    Problem, Reading, Reduced, analyse, check_options, default_start, write_back,
};
use crate::dynamic::{BatchInput, DynRobot};
use crate::robot_file::{CableDescription, RobotDescription};

/// Calibrates a robot whose pose model has `N` coordinates (dispatched on `dof()`).
pub(super) fn calibrate_n<const N: usize>(
    robot: &DynRobot,
    data: &LogData,
    opts: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    check_options(opts, N)?;
    let desc = robot.description();
    let model = robot.model();
    let m = robot.cables();
    robot.check_cable_arrays(data.samples, [data.lengths, data.theta, data.phi])?;
    let arrays = [
        data.lengths,
        if model.is_planar() { None } else { data.theta },
        data.phi,
    ];
    let sensors: Vec<_> = (0..m).map(|i| desc.cable_sensors(i)).collect();
    let has_data = |i: usize, kind: usize| -> bool {
        sensors[i].sigma(Measurement::ALL[kind]).is_some()
            && arrays[kind].is_some_and(|a| (0..data.samples).any(|k| a[k * m + i].is_finite()))
    };
    let (layout, fixed) = plan(desc, opts, model, &has_data)?;
    let par0 = nominal(robot);
    // Start: per-sample fused poses with the nominal robot (its own offsets removed).
    let x0 = match &opts.x0 {
        Some(x) => x.clone(),
        None => default_start(model, &par0.anchors),
    };
    let cables = crate::Readings {
        samples: data.samples,
        lengths: data.lengths,
        theta: arrays[1],
        phi: data.phi,
        ..Default::default()
    };
    let batch = robot.estimate(&BatchInput::fusion(cables, &x0))?;
    let in_use = Inputs {
        desc,
        model,
        arrays,
        sensors: &sensors,
    };
    let (readings, poses) = readings::<N>(&in_use, &batch.poses, data.samples, layout.len())?;
    let prob = Problem {
        model,
        layout,
        readings: readings.readings,
        starts: readings.starts,
        sample_of: readings.sample_of,
        opts,
    };
    let fit = iterate::<N>(&prob, par0.clone(), poses)?;
    let robot = write_back(desc, &prob.layout, &fit.par, opts);
    let report = report::<N>(&prob, &par0, fit, fixed, data.samples)?;
    DynRobot::new(robot.clone())?;
    Ok(Calibration { robot, report })
}

/// The parameters to estimate, and those asked for but fixed (with the reason): a sensor
/// without readings, the gauge of free anchors and frames, a planar frame rotation that is
/// the φ offset.
fn plan(
    desc: &RobotDescription,
    opts: &CalibrationOptions,
    model: PoseModel,
    has_data: &dyn Fn(usize, usize) -> bool,
) -> Result<(Layout, Vec<FixedParameter>), CalibrationError> {
    let m = desc.cables.len();
    let mut p = Planner {
        kinds: Vec::new(),
        index: vec![[None; 9]; m],
        fixed: Vec::new(),
        planar: model.is_planar(),
        opts,
        has_data,
    };
    for i in 0..m {
        p.offsets(desc, i);
        p.anchor(i);
        p.frame(i);
    }
    let scale = p.scale(m);
    let Planner {
        kinds,
        index,
        fixed,
        ..
    } = p;
    let layout = Layout {
        kinds,
        index,
        scale,
    };
    if layout.len() == 0 {
        return Err(CalibrationError::NothingToEstimate(if fixed.is_empty() {
            "no parameter requested".into()
        } else {
            fixed
                .iter()
                .map(|f| format!("{}: {}", f.name, f.reason))
                .collect::<Vec<_>>()
                .join("; ")
        }));
    }
    Ok((layout, fixed))
}

/// [`plan`]'s state: the parameters chosen so far (with each cable's slots) and those fixed.
struct Planner<'a> {
    kinds: Vec<(ParameterKind, Option<usize>)>,
    index: Vec<[Option<usize>; 9]>,
    fixed: Vec<FixedParameter>,
    planar: bool,
    opts: &'a CalibrationOptions,
    /// Whether cable `i` has readings of measurement `k` (0 length, 1 θ, 2 φ).
    has_data: &'a dyn Fn(usize, usize) -> bool,
}

impl Planner<'_> {
    fn add(&mut self, kind: ParameterKind, cable: usize) {
        if let Some(slot) = kind.slot() {
            self.index[cable][slot] = Some(self.kinds.len());
        }
        self.kinds.push((kind, Some(cable)));
    }

    fn fix(&mut self, name: String, reason: &str) {
        self.fixed.push(FixedParameter {
            name,
            reason: reason.into(),
        });
    }

    /// Cable `i`'s sensor offsets: estimated where the log has its readings.
    fn offsets(&mut self, desc: &RobotDescription, i: usize) {
        let sensors = desc.cable_sensors(i);
        let opts = self.opts;
        let offsets = [
            (
                ParameterKind::LengthOffset,
                0,
                opts.length_offsets,
                "length_offset",
            ),
            (
                ParameterKind::ThetaOffset,
                1,
                opts.angle_offsets && !self.planar,
                "theta_offset",
            ),
            (
                ParameterKind::PhiOffset,
                2,
                opts.angle_offsets,
                "phi_offset",
            ),
        ];
        for (kind, k, wanted, name) in offsets {
            if !wanted {
                continue;
            }
            if (self.has_data)(i, k) {
                self.add(kind, i);
            } else if sensors.sigma(Measurement::ALL[k]).is_some() {
                self.fix(
                    format!("cable[{i}].{name}"),
                    "no reading of this sensor in the log",
                );
            }
        }
    }

    /// Cable `i`'s anchor position; anchor 0 fixes the gauge.
    fn anchor(&mut self, i: usize) {
        if !self.opts.anchors {
            return;
        }
        let dims: &[u8] = if self.planar { &[0, 1] } else { &[0, 1, 2] };
        for &a in dims {
            if i == 0 {
                self.fix(
                    format!("cable[0].anchor.{}", AXES[a as usize]),
                    "gauge: a common translation of all anchors and poses changes no measurement; anchor 0 is the reference",
                );
            } else {
                self.add(ParameterKind::Anchor(a), i);
            }
        }
    }

    /// Cable `i`'s anchor-frame rotation, where an angle reading sees it.
    fn frame(&mut self, i: usize) {
        let opts = self.opts;
        if !opts.anchor_frames {
            return;
        }
        let rot_dims: &[u8] = if self.planar { &[2] } else { &[0, 1, 2] };
        for &a in rot_dims {
            let name = format!("cable[{i}].frame_rotation.{}", AXES[a as usize]);
            if !((self.has_data)(i, 1) || (self.has_data)(i, 2)) {
                self.fix(
                    name,
                    "this cable has no angle reading: its frame does not enter any measurement",
                );
            } else if self.planar && opts.angle_offsets {
                self.fix(
                    name,
                    "planar robot: a frame rotation about z is exactly the phi offset, which is estimated",
                );
            } else if i == 0 && opts.anchors {
                self.fix(
                    name,
                    "gauge: a common rotation of anchors, anchor frames and poses changes no measurement; frame 0 is the reference",
                );
            } else {
                self.add(ParameterKind::FrameRotation(a), i);
            }
        }
    }

    /// The common length scale (of `m` cables), unless free anchors absorb it; its index.
    fn scale(&mut self, m: usize) -> Option<usize> {
        if !self.opts.length_scale {
            return None;
        }
        if !(0..m).any(|i| (self.has_data)(i, 0)) {
            self.fix("length_scale".into(), "no length reading in the log");
            None
        } else if self.opts.anchors {
            self.fix(
                "length_scale".into(),
                "gauge: with free anchors a common scaling of the geometry is absorbed by the length scale",
            );
            None
        } else {
            self.kinds.push((ParameterKind::LengthScale, None));
            Some(self.kinds.len() - 1)
        }
    }
}

/// The robot file's geometry, offsets and scale: the calibration's start and its nominal
/// values.
fn nominal(robot: &DynRobot) -> Params {
    let desc = robot.description();
    let geo = robot.geometry();
    Params {
        anchors: geo.anchors,
        frames: geo.frames,
        attachments: geo.attachments,
        offsets: desc.cables.iter().map(CableDescription::offsets).collect(),
        scale: desc.length_scale.unwrap_or(1.0),
        rotations: vec![nalgebra::Vector3::zeros(); desc.cables.len()],
    }
}

/// What the readings are taken from.
struct Inputs<'a> {
    desc: &'a RobotDescription,
    model: PoseModel,
    /// Lengths, θ (none for planar robots), φ: `samples × cables`.
    arrays: [Option<&'a [f64]>; 3],
    sensors: &'a [CableSensors<f64>],
}

/// The readings of the usable samples, grouped by sample.
struct Readings {
    readings: Vec<Reading>,
    starts: Vec<usize>,
    sample_of: Vec<usize>,
}

/// The readings of each sample whose start pose is finite and that has at least `N` of
/// them, with those start poses; too few readings for the unknowns is an error.
fn readings<const N: usize>(
    inputs: &Inputs,
    starts: &[f64],
    samples: usize,
    parameters: usize,
) -> Result<(Readings, Vec<Pose<f64>>), CalibrationError> {
    let m = inputs.sensors.len();
    let mut out = Readings {
        readings: Vec::new(),
        starts: vec![0],
        sample_of: Vec::new(),
    };
    let mut poses = Vec::new();
    for k in 0..samples {
        let xk = &starts[k * N..(k + 1) * N];
        if xk.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let coordinates = SVector::<f64, N>::from_column_slice(xk);
        let Ok(pose) = Pose::from_coordinates(inputs.model, &coordinates) else {
            continue;
        };
        let before = out.readings.len();
        for i in 0..m {
            for kind in 0..3 {
                let Some(sigma) = inputs.sensors[i].sigma(Measurement::ALL[kind]) else {
                    continue;
                };
                let Some(z) = inputs.arrays[kind].map(|a| a[k * m + i]) else {
                    continue;
                };
                if !z.is_finite() {
                    continue;
                }
                let alpha = if kind == 0 {
                    inputs.desc.alpha_length
                } else {
                    inputs.desc.alpha_angle
                };
                out.readings.push(Reading {
                    cable: i as u16,
                    kind: kind as u8,
                    w: 1.0 / (alpha * sigma),
                    z,
                });
            }
        }
        if out.readings.len() - before < N {
            out.readings.truncate(before);
            continue;
        }
        out.starts.push(out.readings.len());
        out.sample_of.push(k);
        poses.push(pose);
    }
    let unknowns = poses.len() * N + parameters;
    if out.readings.len() <= unknowns {
        return Err(CalibrationError::TooFewReadings {
            residuals: out.readings.len(),
            samples: poses.len(),
            unknowns,
        });
    }
    Ok((out, poses))
}

/// Where the iterations ended.
struct Fit {
    par: Params,
    poses: Vec<Pose<f64>>,
    /// The robust loss's thresholds per measurement kind.
    thr: [f64; 3],
    cost: f64,
    initial_cost: f64,
    history: Vec<f64>,
    converged: bool,
    iterations: usize,
}

/// Damped Gauss–Newton on the Schur complement of the pose blocks, from `par` and `poses`,
/// re-estimating the robust loss's scale as it goes.
fn iterate<const N: usize>(
    prob: &Problem,
    par: Params,
    poses: Vec<Pose<f64>>,
) -> Result<Fit, CalibrationError> {
    let opts = prob.opts;
    let thr = prob.thresholds::<N>(&par, &poses);
    let cost = prob.cost(&par, &poses, &thr);
    if !cost.is_finite() {
        return Err(CalibrationError::Numerical(
            "the start poses put a cable on its anchor or in an angle sensor's blind plane".into(),
        ));
    }
    let mut fit = Fit {
        par,
        poses,
        thr,
        cost,
        initial_cost: cost,
        history: Vec::new(),
        converged: false,
        iterations: 0,
    };
    let mut lambda = 1e-4;
    for it in 0..opts.max_iterations {
        fit.iterations = it + 1;
        let Some(step) = damped_step::<N>(prob, &fit, &mut lambda, it == 0)? else {
            // No step lowers the cost: at a minimum to working precision.
            fit.converged = true;
            break;
        };
        let decrease = fit.cost - step.cost;
        fit.history.push(step.cost);
        fit.par = step.par;
        fit.poses = step.poses;
        let small = decrease <= opts.cost_tolerance * step.cost.max(f64::MIN_POSITIVE)
            || decrease <= 1e-15 * fit.initial_cost
            || step.size <= 1e-3;
        fit.cost = step.cost;
        // Re-estimate the robust scale at the new point; adopt it when it moved by > 1 %
        // (the loss, hence the cost, changes with it).
        let new_thr = prob.thresholds::<N>(&fit.par, &fit.poses);
        let moved = new_thr
            .iter()
            .zip(&fit.thr)
            .any(|(a, b)| a.is_finite() && (a - b).abs() > 0.01 * b.abs());
        if moved {
            fit.thr = new_thr;
            fit.cost = prob.cost(&fit.par, &fit.poses, &fit.thr);
        }
        if small && !moved {
            fit.converged = true;
            break;
        }
    }
    Ok(fit)
}

/// The normal blocks at `fit`'s point, their Schur complement (undamped) and its analysis.
fn linearise<const N: usize>(
    prob: &Problem,
    fit: &Fit,
) -> Result<(Blocks<N>, Reduced<N>, Analysis), CalibrationError> {
    let blocks = prob
        .blocks::<N>(&fit.par, &fit.poses, &fit.thr)
        .ok_or_else(|| CalibrationError::Numerical("degenerate geometry at a pose".into()))?;
    let reduced = prob
        .schur::<N>(&blocks, 0.0)
        .ok_or_else(|| CalibrationError::Numerical("singular pose block".into()))?;
    let an = analyse(&reduced.0, prob.layout.len(), prob.opts.rank_tolerance)?;
    Ok((blocks, reduced, an))
}

/// An accepted step: the new point, its cost, and its size in units of each parameter's
/// own information (≈ its σ).
struct Step {
    par: Params,
    poses: Vec<Pose<f64>>,
    cost: f64,
    size: f64,
}

/// The Gauss–Newton step, else the Levenberg–Marquardt step of the smallest damping (from
/// `lambda`, tenfold up to 12 times) that lowers the cost; `None` when none does. On the
/// first iteration, an unobservable parameter is an error if the options say so.
fn damped_step<const N: usize>(
    prob: &Problem,
    fit: &Fit,
    lambda: &mut f64,
    first: bool,
) -> Result<Option<Step>, CalibrationError> {
    let p = prob.layout.len();
    let (blocks, (s0, g0, y0, u0), an) = linearise::<N>(prob, fit)?;
    if first && prob.opts.on_unobservable == OnUnobservable::Error && an.rank < p {
        return Err(CalibrationError::Unobservable(
            an.directions(&prob.layout)
                .into_iter()
                .map(|d| d.description)
                .collect(),
        ));
    }
    let mut trial = 0.0;
    for _ in 0..12 {
        let schur = if trial == 0.0 {
            Some((s0.clone(), g0.clone(), y0.clone(), u0.clone()))
        } else {
            prob.schur::<N>(&blocks, trial)
        };
        let Some((s_mat, g, ys, ux)) = schur else {
            break;
        };
        if let Some(dp) = an.solve(&s_mat, &g, p) {
            let par = fit.par.retract(&prob.layout, &dp);
            let poses: Vec<Pose<f64>> = fit
                .poses
                .iter()
                .enumerate()
                .map(|(s, pose)| {
                    let y = &ys[s * N * p..(s + 1) * N * p];
                    let dx = SVector::<f64, N>::from_fn(|n, _| {
                        ux[s][n] - (0..p).map(|j| y[n * p + j] * dp[j]).sum::<f64>()
                    });
                    // N is the model's: calibrate_n is dispatched on model.dof().
                    pose.retract_model(prob.model, &dx)
                        .expect("N = model.dof()")
                })
                .collect();
            let cost = prob.cost(&par, &poses, &fit.thr);
            if cost <= fit.cost {
                let size = dp
                    .iter()
                    .enumerate()
                    .map(|(j, v)| v.abs() * s0[j * p + j].max(0.0).sqrt())
                    .fold(0.0, f64::max);
                if trial > 0.0 {
                    *lambda = (trial / 10.0).max(1e-8);
                }
                return Ok(Some(Step {
                    par,
                    poses,
                    cost,
                    size,
                }));
            }
        }
        trial = if trial == 0.0 { *lambda } else { trial * 10.0 };
    }
    Ok(None)
}

/// The report at the solution: each parameter with its standard deviation (from the
/// Schur complement, scaled by the residuals' σ), the unobservable directions, the poses.
fn report<const N: usize>(
    prob: &Problem,
    par0: &Params,
    fit: Fit,
    fixed: Vec<FixedParameter>,
    samples: usize,
) -> Result<CalibrationReport, CalibrationError> {
    let p = prob.layout.len();
    let (blocks, _, an) = linearise::<N>(prob, &fit)?;
    let used = fit.poses.len();
    let dof = prob
        .readings
        .len()
        .saturating_sub(used * N + an.rank)
        .max(1);
    let sigma2 = fit.cost / dof as f64;
    let var = an.variances(p);
    let parameters: Vec<ParameterEstimate> = (0..p)
        .map(|j| {
            let (kind, cable) = prob.layout.kinds[j];
            let observable = an.null_share(j, p) < 0.5;
            ParameterEstimate {
                name: prob.layout.name(j),
                kind,
                cable,
                nominal: par0.value(kind, cable),
                estimate: fit.par.value(kind, cable),
                std_dev: if observable {
                    (var[j] * sigma2).sqrt()
                } else {
                    f64::NAN
                },
                observable,
            }
        })
        .collect();
    let lmax = an.values.first().copied().unwrap_or(0.0);
    let condition_number = if an.rank > 0 {
        lmax / an.values[an.rank - 1]
    } else {
        f64::INFINITY
    };
    let mut out_poses = vec![f64::NAN; samples * N];
    for (s, pose) in fit.poses.iter().enumerate() {
        let k = prob.sample_of[s];
        out_poses[k * N..(k + 1) * N].copy_from_slice(
            pose.coordinates::<N>(prob.model)
                .expect("N = model.dof()")
                .as_slice(),
        );
    }
    Ok(CalibrationReport {
        converged: fit.converged,
        iterations: fit.iterations,
        initial_cost: fit.initial_cost,
        final_cost: fit.cost,
        cost_history: fit.history,
        residual_sigma: sigma2.sqrt(),
        unobservable: an.directions(&prob.layout),
        singular_values: an.values.clone(),
        condition_number,
        rank: an.rank,
        residuals: prob.readings.len(),
        samples_used: used,
        samples_dropped: samples - used,
        downweighted: blocks.downweighted,
        poses: out_poses,
        parameters,
        fixed,
    })
}
