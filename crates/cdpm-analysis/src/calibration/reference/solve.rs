//! The samples in use and their split, the parameters to estimate, and the damped
//! Gauss–Newton iterations on the dense normal equations.

use cdpm_core::Measurement;

use super::model::{RefPose, RowKind, SampleReadings, Slot, State, Track, sample_rows};
use super::{CalibrationError, KINDS, OnUnobservable, ReferenceLog, ReferenceOptions};
use crate::calibration::{Analysis, analyse};
use crate::dynamic::{DynRobot, ShapeError};

/// The problem: robot, data, which samples are fitted and held out, what is estimated.
pub(super) struct Context<'a> {
    pub robot: &'a DynRobot,
    pub log: &'a ReferenceLog<'a>,
    pub track: &'a Track,
    pub opts: &'a ReferenceOptions,
    /// The attitude readings in use (the robot has an attitude sensor) and their σ.
    pub attitude: Option<&'a [f64]>,
    pub attitude_sigma: Option<[f64; 3]>,
    pub slots: Vec<Slot>,
    /// Fitted and held-out samples, by time.
    pub fit: Vec<usize>,
    pub held_out: Vec<usize>,
    pub outside: usize,
    pub unusable: usize,
}

impl<'a> Context<'a> {
    pub fn new(
        robot: &'a DynRobot,
        log: &'a ReferenceLog<'a>,
        track: &'a Track,
        opts: &'a ReferenceOptions,
    ) -> Result<Self, CalibrationError> {
        let s = log.times.len();
        robot.check_cable_arrays(s, [log.lengths, log.theta, log.phi])?;
        if log.attitude.is_some_and(|a| a.len() != 3 * s) {
            return Err(ShapeError {
                argument: "attitude",
                message: format!("expected {s} samples × 3 values"),
            }
            .into());
        }
        if log.attitude.is_some() && !robot.has_attitude() {
            return Err(CalibrationError::InvalidOption {
                option: "attitude",
                message: "attitude readings given, but the robot file has no [attitude] sensor"
                    .into(),
            });
        }
        let attitude_sigma = robot
            .description()
            .attitude
            .as_ref()
            .and_then(|a| a.sigmas::<3>(crate::robot_file::DEFAULT_SIGMA_ATTITUDE));
        let mut ctx = Context {
            robot,
            log,
            track,
            opts,
            attitude: log.attitude,
            attitude_sigma: log.attitude.and(attitude_sigma),
            slots: Vec::new(),
            fit: Vec::new(),
            held_out: Vec::new(),
            outside: 0,
            unusable: 0,
        };
        ctx.split()?;
        ctx.slots = ctx.plan()?;
        Ok(ctx)
    }

    /// Whether `[t − τ_max, t + τ_max]` lies in the reference without a long gap.
    fn covered(&self, t: f64) -> bool {
        let (tau, gap) = (self.opts.max_clock_offset, self.opts.max_reference_gap);
        let tr = &self.track.times;
        let (Some(a), Some(b)) = (
            self.track.segment(t - tau, gap),
            self.track.segment(t + tau, gap),
        ) else {
            return false;
        };
        (a..=b).all(|k| tr[k + 1] - tr[k] <= gap)
    }

    fn has_readings(&self, k: usize) -> bool {
        let m = self.robot.cables();
        let cables = [self.log.lengths, self.log.theta, self.log.phi];
        cables
            .iter()
            .flatten()
            .any(|a| a[k * m..(k + 1) * m].iter().any(|v| v.is_finite()))
            || self.attitude_reading(k).is_some()
    }

    fn split(&mut self) -> Result<(), CalibrationError> {
        let mut usable: Vec<(f64, usize)> = Vec::new();
        for (k, &t) in self.log.times.iter().enumerate() {
            if !t.is_finite() {
                self.unusable += 1;
            } else if !self.covered(t) {
                self.outside += 1;
            } else if !self.has_readings(k) {
                self.unusable += 1;
            } else {
                usable.push((t, k));
            }
        }
        if usable.is_empty() {
            let tr = &self.track.times;
            let span = |v: &[f64]| {
                let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
                (
                    f.iter().copied().fold(f64::INFINITY, f64::min),
                    f.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                )
            };
            let (a, b) = span(self.log.times);
            return Err(CalibrationError::Reference(format!(
                "no sample overlaps the reference in time: samples span [{a}, {b}] s, the reference [{}, {}] s (each sample needs ±{} s of reference without gaps over {} s)",
                tr[0],
                tr[tr.len() - 1],
                self.opts.max_clock_offset,
                self.opts.max_reference_gap
            )));
        }
        usable.sort_by(|a, b| a.0.total_cmp(&b.0));
        let n_fit =
            ((usable.len() as f64 * self.opts.fit_fraction).ceil() as usize).clamp(1, usable.len());
        self.fit = usable[..n_fit].iter().map(|u| u.1).collect();
        self.held_out = usable[n_fit..].iter().map(|u| u.1).collect();
        Ok(())
    }

    /// The parameters to estimate, in the documented order.
    fn plan(&self) -> Result<Vec<Slot>, CalibrationError> {
        let (o, m) = (self.opts, self.robot.cables());
        let desc = self.robot.description();
        let arrays = [self.log.lengths, self.log.theta, self.log.phi];
        let mut slots = Vec::new();
        for i in 0..m {
            let sensors = desc.cable_sensors(i);
            for (kind, arr) in KINDS.into_iter().zip(arrays) {
                let wanted = match kind {
                    Measurement::Length => o.length_offsets,
                    _ => o.angle_offsets,
                };
                let seen = arr.is_some_and(|a| self.fit.iter().any(|&k| a[k * m + i].is_finite()));
                if wanted && sensors.sigma(kind).is_some() && seen {
                    slots.push(Slot::Offset(i, kind));
                }
            }
        }
        if o.attitude_mount && self.attitude_sigma.is_some() {
            slots.extend((0..3).map(Slot::Mount));
        }
        slots.extend((0..3).map(Slot::FrameRotation));
        slots.extend((0..3).map(Slot::FrameTranslation));
        if o.marker_orientation {
            slots.extend((0..3).map(Slot::MarkerRotation));
        }
        if o.marker_position {
            slots.extend((0..3).map(Slot::MarkerPosition));
        }
        if o.clock_offset {
            slots.push(Slot::ClockOffset);
        }
        Ok(slots)
    }

    fn attitude_reading(&self, k: usize) -> Option<[f64; 3]> {
        let a = self.attitude?;
        let v = [a[3 * k], a[3 * k + 1], a[3 * k + 2]];
        v.iter().all(|x| x.is_finite()).then_some(v)
    }

    /// The reference at robot sample `k`'s time plus `tau` (on the segment holding it;
    /// [`Context::covered`] keeps it inside the span).
    pub fn reference_at(&self, k: usize, tau: f64) -> RefPose {
        let t = self.log.times[k] + tau;
        let tr = &self.track.times;
        let seg = tr.partition_point(|&x| x <= t).clamp(1, tr.len() - 1) - 1;
        self.track.at(seg, t)
    }

    fn readings(&self, k: usize) -> SampleReadings<'a> {
        let m = self.robot.cables();
        let row = |a: Option<&'a [f64]>| a.map(|a| &a[k * m..(k + 1) * m]);
        SampleReadings {
            cables: [
                row(self.log.lengths),
                row(self.log.theta),
                row(self.log.phi),
            ],
            attitude: self.attitude_reading(k),
        }
    }

    /// Cost, normal matrix `JᵀJ`, gradient `Jᵀr` and the rows over `samples`; `None` when
    /// a sample's pose is degenerate and `strict` (else that sample is skipped and counted).
    pub fn evaluate(&self, state: &State, samples: &[usize], strict: bool) -> Option<Eval> {
        let p = self.slots.len();
        let mut ev = Eval {
            cost: 0.0,
            h: vec![0.0; p * p],
            g: vec![0.0; p],
            rows: Vec::new(),
            samples: 0,
            failed: 0,
        };
        let (mut rows, mut jac) = (Vec::new(), Vec::new());
        for &k in samples {
            rows.clear();
            jac.clear();
            let r = self.reference_at(k, state.tau);
            let z = self.readings(k);
            let ok = sample_rows(
                self.robot,
                self.attitude_sigma,
                state,
                &self.slots,
                &r,
                &z,
                &mut rows,
                &mut jac,
            );
            if ok.is_none() || rows.iter().any(|r| !r.1.is_finite()) {
                if strict {
                    return None;
                }
                ev.failed += 1;
                continue;
            }
            ev.samples += 1;
            for (n, row) in rows.iter().enumerate() {
                let j = &jac[n * p..(n + 1) * p];
                ev.cost += row.1 * row.1;
                for a in 0..p {
                    ev.g[a] += j[a] * row.1;
                    for b in 0..=a {
                        ev.h[a * p + b] += j[a] * j[b];
                    }
                }
            }
            ev.rows.extend_from_slice(&rows);
        }
        for a in 0..p {
            for b in a + 1..p {
                ev.h[a * p + b] = ev.h[b * p + a];
            }
        }
        Some(ev)
    }
}

/// The least-squares quantities at one state.
pub(super) struct Eval {
    pub cost: f64,
    pub h: Vec<f64>,
    pub g: Vec<f64>,
    /// `(kind, weighted residual, residual)` of every row.
    pub rows: Vec<(RowKind, f64, f64)>,
    pub samples: usize,
    pub failed: usize,
}

/// Where the iterations ended.
pub(super) struct Fit {
    pub state: State,
    pub eval: Eval,
    pub initial_cost: f64,
    pub converged: bool,
    pub iterations: usize,
}

/// The parameters the samples do not determine by themselves, then every unobservable
/// combination.
pub(super) fn unobservable_error(ctx: &Context, an: &Analysis) -> CalibrationError {
    let p = ctx.slots.len();
    let alone: Vec<String> = (0..p)
        .filter(|&a| an.null_share(a, p) >= 0.5)
        .map(|a| ctx.slots[a].name())
        .collect();
    let mut out = Vec::new();
    if !alone.is_empty() {
        out.push(format!(
            "not determined by these samples: {}",
            alone.join(", ")
        ));
    }
    out.extend(
        an.directions_named(p, &|a| ctx.slots[a].name())
            .into_iter()
            .map(|d| d.description),
    );
    CalibrationError::Unobservable(out)
}

/// Damped Gauss–Newton from `state`: the Gauss–Newton step restricted to the observable
/// directions, else Levenberg–Marquardt with the smallest damping that lowers the cost.
pub(super) fn iterate(ctx: &Context, mut state: State) -> Result<Fit, CalibrationError> {
    let p = ctx.slots.len();
    let mut ev = ctx.evaluate(&state, &ctx.fit, true).ok_or_else(|| {
        CalibrationError::Numerical(
            "the initial alignment puts a cable on its anchor or in an angle sensor's blind plane"
                .into(),
        )
    })?;
    let rows = ev.rows.len();
    if rows <= p {
        return Err(CalibrationError::TooFewReadings {
            residuals: rows,
            samples: ev.samples,
            unknowns: p,
        });
    }
    if !ev.cost.is_finite() {
        return Err(CalibrationError::Numerical(
            "non-finite initial cost".into(),
        ));
    }
    let initial_cost = ev.cost;
    let (mut converged, mut iterations, mut lambda) = (false, 0, 1e-4);
    for it in 0..ctx.opts.max_iterations {
        iterations = it + 1;
        let an = analyse(&ev.h, p, ctx.opts.rank_tolerance)?;
        if an.rank < p && ctx.opts.on_unobservable == OnUnobservable::Error {
            return Err(unobservable_error(ctx, &an));
        }
        let neg_g: Vec<f64> = ev.g.iter().map(|v| -v).collect();
        let mut trial = 0.0;
        let mut accepted = None;
        for _ in 0..12 {
            let mut s = ev.h.clone();
            for j in 0..p {
                s[j * p + j] *= 1.0 + trial;
            }
            if let Some(dp) = an.solve(&s, &neg_g, p) {
                let cand = state.retract(&ctx.slots, &dp);
                if cand.tau.abs() <= ctx.opts.max_clock_offset
                    && let Some(e) = ctx.evaluate(&cand, &ctx.fit, true)
                    && e.cost <= ev.cost
                {
                    if trial > 0.0 {
                        lambda = (trial / 10.0).max(1e-8);
                    }
                    let size = (0..p)
                        .map(|j| dp[j].abs() * ev.h[j * p + j].sqrt())
                        .fold(0.0, f64::max);
                    accepted = Some((cand, e, size));
                    break;
                }
            }
            trial = if trial == 0.0 { lambda } else { trial * 10.0 };
        }
        let Some((cand, e, size)) = accepted else {
            // No step lowers the cost: a minimum to working precision.
            converged = true;
            break;
        };
        let decrease = ev.cost - e.cost;
        state = cand;
        ev = e;
        if decrease <= ctx.opts.cost_tolerance * ev.cost || size <= 1e-4 {
            converged = true;
            break;
        }
    }
    Ok(Fit {
        state,
        eval: ev,
        initial_cost,
        converged,
        iterations,
    })
}
