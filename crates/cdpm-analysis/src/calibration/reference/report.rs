//! The report at the solution: each parameter with its σ, the residuals of the fitted and
//! held-out samples, and the calibrated robot file.

use nalgebra::UnitQuaternion;

use cdpm_core::Measurement;

use super::model::{RowKind, Slot, State};
use super::solve::{Context, Fit, unobservable_error};
use super::{
    CalibrationError, OnUnobservable, ReferenceCalibration, ReferenceParameter, ReferenceReport,
    ResidualRms,
};
use crate::calibration::analyse;
use crate::dynamic::DynRobot;

/// A parameter's value: offsets and translations as they are, rotations as the
/// component of their rotation vector.
fn value(state: &State, slot: Slot) -> f64 {
    let rv = |q: &UnitQuaternion<f64>, a: u8| q.scaled_axis()[a as usize];
    match slot {
        Slot::Offset(i, m) => state.offsets[i][m as usize],
        Slot::Mount(a) => rv(&state.mount, a),
        Slot::FrameRotation(a) => rv(&state.frame_rotation, a),
        Slot::FrameTranslation(a) => state.frame_translation[a as usize],
        Slot::MarkerRotation(a) => rv(&state.marker_rotation, a),
        Slot::MarkerPosition(a) => state.marker_position[a as usize],
        Slot::ClockOffset => state.tau,
    }
}

/// Residual rms per sensor kind of `rows`.
fn rms(rows: &[(RowKind, f64, f64)], samples: usize) -> ResidualRms {
    let of = |f: &dyn Fn(RowKind) -> bool, weighted: bool| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| f(r.0))
            .map(|r| if weighted { r.1 } else { r.2 })
            .collect();
        if v.is_empty() {
            f64::NAN
        } else {
            (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
        }
    };
    let cable = |m| move |k| k == RowKind::Cable(m);
    ResidualRms {
        samples,
        length: of(&cable(Measurement::Length), false),
        theta: of(&cable(Measurement::Theta), false),
        phi: of(&cable(Measurement::Phi), false),
        attitude: of(&|k| k == RowKind::Attitude, false),
        normalised: of(&|_| true, true),
    }
}

/// The report at the solution, and the calibrated robot.
pub(super) fn report(
    ctx: &Context,
    state0: &State,
    fit: Fit,
) -> Result<ReferenceCalibration, CalibrationError> {
    let p = ctx.slots.len();
    let st = &fit.state;
    if !fit.converged {
        return Err(CalibrationError::Numerical(format!(
            "did not converge in {} iterations (cost {:.6e}, from {:.6e}); raise max_iterations",
            fit.iterations, fit.eval.cost, fit.initial_cost
        )));
    }
    if ctx.slots.contains(&Slot::ClockOffset) && st.tau.abs() >= 0.99 * ctx.opts.max_clock_offset {
        return Err(CalibrationError::Reference(format!(
            "the clock offset reached its bound ({:.4} s of ±{} s): the clocks differ by more, or the reference does not match the log",
            st.tau, ctx.opts.max_clock_offset
        )));
    }
    let an = analyse(&fit.eval.h, p, ctx.opts.rank_tolerance)?;
    if an.rank < p && ctx.opts.on_unobservable == OnUnobservable::Error {
        return Err(unobservable_error(ctx, &an));
    }
    let dof = fit.eval.rows.len().saturating_sub(an.rank).max(1);
    let sigma2 = fit.eval.cost / dof as f64;
    let mut cov = vec![0.0; p * p];
    for a in 0..p {
        for b in 0..p {
            let s: f64 = (0..an.rank)
                .map(|k| an.vectors[(a, k)] * an.vectors[(b, k)] / an.values[k])
                .sum();
            cov[a * p + b] = s * an.d[a] * an.d[b] * sigma2;
        }
    }
    let parameters = ctx
        .slots
        .iter()
        .enumerate()
        .map(|(j, &slot)| ReferenceParameter {
            name: slot.name(),
            slot,
            initial: value(state0, slot),
            estimate: value(st, slot),
            std_dev: if an.null_share(j, p) < 0.5 {
                cov[j * p + j].sqrt()
            } else {
                f64::NAN
            },
        })
        .collect();
    let held = ctx
        .evaluate(st, &ctx.held_out, false)
        .expect("non-strict evaluation always returns");
    let robot = write_back(ctx, st);
    DynRobot::new(robot.clone())?;
    let lmax = an.values.first().copied().unwrap_or(0.0);
    let q = |q: &UnitQuaternion<f64>| [q.i, q.j, q.k, q.w];
    let report = ReferenceReport {
        converged: fit.converged,
        iterations: fit.iterations,
        initial_cost: fit.initial_cost,
        final_cost: fit.eval.cost,
        residual_sigma: sigma2.sqrt(),
        parameters,
        covariance: cov,
        unobservable: an.directions_named(p, &|a| ctx.slots[a].name()),
        singular_values: an.values.clone(),
        condition_number: if an.rank > 0 {
            lmax / an.values[an.rank - 1]
        } else {
            f64::INFINITY
        },
        rank: an.rank,
        fit: rms(&fit.eval.rows, fit.eval.samples),
        held_out: rms(&held.rows, held.samples),
        samples_outside_reference: ctx.outside,
        samples_unusable: ctx.unusable + held.failed,
        frame_rotation: q(&st.frame_rotation),
        frame_translation: st.frame_translation.into(),
        marker_rotation: q(&st.marker_rotation),
        marker_position: st.marker_position.into(),
        clock_offset: st.tau,
    };
    Ok(ReferenceCalibration { robot, report })
}

/// The robot file with the estimated offsets and mount.
fn write_back(ctx: &Context, st: &State) -> crate::RobotDescription {
    let mut d = ctx.robot.description().clone();
    for slot in &ctx.slots {
        match *slot {
            Slot::Offset(i, m) => {
                let v = Some(st.offsets[i][m as usize]);
                let c = &mut d.cables[i];
                match m {
                    Measurement::Length => c.length_offset = v,
                    Measurement::Theta => c.theta_offset = v,
                    Measurement::Phi => c.phi_offset = v,
                }
            }
            Slot::Mount(_) => {
                if let Some(a) = d.attitude.as_mut() {
                    a.mount = Some(st.mount.scaled_axis().into());
                }
            }
            _ => {}
        }
    }
    d
}
