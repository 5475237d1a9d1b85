//! A constant time offset between the length stream and the angle stream of a log
//! (docs/conventions.md §Time offset between streams).
//!
//! Lengths and angles often come from different devices (winch encoders on one bus, angle
//! sensors on another) whose stamps disagree by a constant τ: an angle stamped `t` was read
//! at length time `t − τ`. For a trial τ the angles are interpolated (linearly) at each
//! length sample's time `t_k + τ` and every sample is fused (eq. 19).
//!
//! τ is the minimum of the fused cost summed over the samples, `C(τ)`: a scan over
//! `[−max, max]` brackets it, then Gauss–Newton on τ with the poses projected out (variable
//! projection) refines it. An offset error `δτ` moves sample k's angle readings by
//! `ȧ_k δτ`, `ȧ_k` their rate along the trajectory (from a local linear fit of the fused
//! poses over ±[`RATE_WINDOW`] samples, through the model); the pose absorbs the part of
//! `W ȧ_k` in the span of the weighted Jacobian `W A_k`, so what tells τ is the rest,
//! `g_k = (I − P_k) W ȧ_k`. The step is `δτ = −Σ g_kᵀ r_k / Σ ‖g_k‖²` (`r_k` the weighted
//! residuals) and the standard deviation `σ_τ = (Σ ‖g_k‖²)^(−1/2)`, which holds when the σ
//! of the robot's sensors are right. The curvature of `C(τ)` itself would not do: linear
//! interpolation of noisy samples makes the profile a chain of parabolas one sample period
//! wide whose curvature is the noise's.
//!
//! Only length samples whose interpolation times stay inside the angle stream for every
//! trial τ are used, so that every `C(τ)` sums the same samples. A platform at rest does not
//! determine τ: an offset whose 4σ interval is wider than the range is an error, as is a
//! minimum at its edge.

use crate::Readings;
use cdpm_core::Method;

use crate::dynamic::slot;
use crate::{AnyError, BatchInput, DynRobot, ShapeError};

/// The streams of a log: length samples and angle samples, each with its own times.
#[derive(Debug, Clone, Copy)]
pub struct TimeOffsetInput<'a> {
    /// Times of the length samples \[s\], increasing.
    pub length_times: &'a [f64],
    /// `S_L × M` lengths (NaN = missing).
    pub lengths: &'a [f64],
    /// Times of the angle samples \[s\], increasing.
    pub angle_times: &'a [f64],
    /// `S_A × M` angles θ, or none (planar robots).
    pub theta: Option<&'a [f64]>,
    /// `S_A × M` angles φ, or none.
    pub phi: Option<&'a [f64]>,
    /// The largest offset searched \[s\], > 0.
    pub max_offset: f64,
}

/// The estimated offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeOffset {
    /// τ \[s\]: an angle stamped `t` was read at length time `t − τ`.
    pub offset: f64,
    /// Its standard deviation \[s\].
    pub sigma: f64,
    /// The fused cost summed over the samples at τ.
    pub cost: f64,
    /// Length samples used.
    pub samples: usize,
    /// Trial offsets evaluated (each fuses every sample once).
    pub evaluations: usize,
}

/// Why no offset could be estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeOffsetError {
    /// Shapes or values of the input.
    #[error("{0}")]
    Input(String),
    /// Fewer than 10 length samples lie inside the angle stream for every trial offset.
    #[error(
        "only {0} length samples lie within the angle stream ± max_offset (at least 10 needed)"
    )]
    TooFewSamples(usize),
    /// The profile has no interior minimum.
    #[error(
        "the offset is at the edge of the range searched (|τ| ≤ {max} s): widen max_offset, \
         or the streams are not offset by a constant"
    )]
    AtTheEdge { max: f64 },
    /// The cost does not change with τ: the platform did not move enough.
    #[error(
        "the log does not determine the offset: the fused cost is flat in τ (the platform must move)"
    )]
    Flat,
    /// The fusion failed on a sample for a trial offset.
    #[error("fusion: {0}")]
    Solve(String),
}

impl From<AnyError> for TimeOffsetError {
    fn from(e: AnyError) -> Self {
        TimeOffsetError::Input(e.to_string())
    }
}

impl From<ShapeError> for TimeOffsetError {
    fn from(e: ShapeError) -> Self {
        TimeOffsetError::Input(e.to_string())
    }
}

/// Scan points of the profile before the refinement.
const SCAN: usize = 21;
/// Most Gauss–Newton steps on τ after the scan (it converges in 2–4).
const GAUSS_NEWTON: usize = 10;
/// Half-width of the local fit of the fused poses that gives the motion's rate, in samples.
pub const RATE_WINDOW: usize = 10;
/// Time step \[s\] of the central difference of the model along that fit.
const RATE_STEP: f64 = 1e-3;

impl DynRobot {
    /// The constant time offset between the length and the angle stream (see the module).
    pub fn time_offset(&self, input: &TimeOffsetInput) -> Result<TimeOffset, TimeOffsetError> {
        let profile = Profile::new(self, input)?;
        profile.estimate()
    }
}

struct Profile<'a> {
    robot: &'a DynRobot,
    input: &'a TimeOffsetInput<'a>,
    /// The length samples used.
    used: Vec<usize>,
    lengths: Vec<f64>,
}

impl<'a> Profile<'a> {
    fn new(robot: &'a DynRobot, input: &'a TimeOffsetInput<'a>) -> Result<Self, TimeOffsetError> {
        let m = robot.cables();
        let (sl, sa) = (input.length_times.len(), input.angle_times.len());
        let bad = |s: String| Err(TimeOffsetError::Input(s));
        if input.lengths.len() != sl * m {
            return bad(format!(
                "lengths: expected {sl} × {m} values, got {}",
                input.lengths.len()
            ));
        }
        for (name, a) in [("theta", input.theta), ("phi", input.phi)] {
            if let Some(a) = a
                && a.len() != sa * m
            {
                return bad(format!(
                    "{name}: expected {sa} × {m} values, got {}",
                    a.len()
                ));
            }
        }
        if input.theta.is_none() && input.phi.is_none() {
            return bad("no angles: the offset is between lengths and angles".into());
        }
        if !(input.max_offset.is_finite() && input.max_offset > 0.0) {
            return bad(format!("max_offset must be > 0, got {}", input.max_offset));
        }
        for (name, t) in [
            ("length_times", input.length_times),
            ("angle_times", input.angle_times),
        ] {
            if t.iter().any(|v| !v.is_finite()) || t.windows(2).any(|w| w[1] <= w[0]) {
                return bad(format!("{name} must be finite and increasing"));
            }
        }
        let (Some(&first), Some(&last)) = (input.angle_times.first(), input.angle_times.last())
        else {
            return Err(TimeOffsetError::TooFewSamples(0));
        };
        let max = input.max_offset;
        let used: Vec<usize> = (0..sl)
            .filter(|&k| {
                let t = input.length_times[k];
                t - max >= first && t + max <= last
            })
            .collect();
        if used.len() < 10 {
            return Err(TimeOffsetError::TooFewSamples(used.len()));
        }
        let lengths = used
            .iter()
            .flat_map(|&k| input.lengths[k * m..(k + 1) * m].iter().copied())
            .collect();
        Ok(Profile {
            robot,
            input,
            used,
            lengths,
        })
    }

    /// An angle stream interpolated at the used samples' times plus `tau`.
    fn interpolated(&self, stream: &[f64], tau: f64) -> Vec<f64> {
        let (m, times) = (self.robot.cables(), self.input.angle_times);
        let mut out = Vec::with_capacity(self.used.len() * m);
        for &k in &self.used {
            let t = self.input.length_times[k] + tau;
            // The angle interval [j, j + 1] containing t (inside by the choice of samples).
            let j = times.partition_point(|&a| a <= t).clamp(1, times.len() - 1) - 1;
            let w = (t - times[j]) / (times[j + 1] - times[j]);
            for i in 0..m {
                let (a, b) = (stream[j * m + i], stream[(j + 1) * m + i]);
                out.push(a + w * (b - a));
            }
        }
        out
    }

    /// Every used sample fused with the angles interpolated at `τ`.
    fn fused(&self, tau: f64) -> Result<crate::BatchOutput, TimeOffsetError> {
        let theta = self.input.theta.map(|a| self.interpolated(a, tau));
        let phi = self.input.phi.map(|a| self.interpolated(a, tau));
        let readings = Readings {
            samples: self.used.len(),
            lengths: Some(&self.lengths),
            theta: theta.as_deref(),
            phi: phi.as_deref(),
            ..Readings::default()
        };
        let out = self.robot.estimate(&BatchInput::fusion(readings, &[]))?;
        if let Some((k, e)) = out
            .errors
            .iter()
            .enumerate()
            .find_map(|(k, e)| e.map(|e| (k, e)))
        {
            return Err(TimeOffsetError::Solve(format!(
                "sample {}: {e}",
                self.used[k]
            )));
        }
        Ok(out)
    }

    fn estimate(&self) -> Result<TimeOffset, TimeOffsetError> {
        let max = self.input.max_offset;
        let grid: Vec<f64> = (0..SCAN)
            .map(|i| -max + 2.0 * max * i as f64 / (SCAN - 1) as f64)
            .collect();
        let costs = grid
            .iter()
            .map(|&t| self.fused(t).map(|f| f.cost.iter().sum::<f64>()))
            .collect::<Result<Vec<f64>, _>>()?;
        let best = (0..SCAN)
            .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
            .unwrap_or(0);
        let mut tau = grid[best];
        let mut evaluations = SCAN;
        let mut step = (f64::INFINITY, f64::INFINITY);
        for _ in 0..GAUSS_NEWTON {
            let fused = self.fused(tau)?;
            evaluations += 1;
            step = self.step(&fused)?;
            tau += step.0;
            if tau.is_nan() || tau.abs() > max {
                return Err(TimeOffsetError::AtTheEdge { max });
            }
            if step.0.abs() <= 1e-3 * step.1 {
                break;
            }
        }
        let (_, sigma) = step;
        // A 4σ interval wider than the range: the log does not tell τ (at rest, the fitted
        // rates are the poses' noise and τ's σ only says so).
        if !(sigma.is_finite() && 4.0 * sigma < max) {
            return Err(TimeOffsetError::Flat);
        }
        let cost = self.fused(tau)?.cost.iter().sum();
        Ok(TimeOffset {
            offset: tau,
            sigma,
            cost,
            samples: self.used.len(),
            evaluations: evaluations + 1,
        })
    }

    /// The Gauss–Newton step on τ at the fused estimates `f` and the σ of τ (see the module).
    fn step(&self, f: &crate::BatchOutput) -> Result<(f64, f64), TimeOffsetError> {
        let (m, n, s) = (self.robot.cables(), self.robot.dof(), self.used.len());
        let times: Vec<f64> = self
            .used
            .iter()
            .map(|&k| self.input.length_times[k])
            .collect();
        let (mut info, mut score) = (0.0, 0.0);
        for k in 0..s {
            let pose = &f.poses[k * n..(k + 1) * n];
            let r = &f.residuals[k * 3 * m..(k + 1) * 3 * m];
            let rate = self.angle_rates(&f.poses, &times, k)?;
            let rows = self.robot.jacobian(pose, Method::Fusion)?;
            // The rows in use at this sample (finite residual), weighted.
            let used: Vec<usize> = (0..rows.labels.len())
                .filter(|&q| r[slot(rows.labels[q].0, rows.labels[q].1)].is_finite())
                .collect();
            if used.len() <= n {
                continue;
            }
            let a = nalgebra::DMatrix::from_fn(used.len(), n, |q, c| {
                rows.weights[used[q]] * rows.a[(used[q], c)]
            });
            let g = nalgebra::DVector::from_fn(used.len(), |q, _| {
                let (i, meas) = rows.labels[used[q]];
                if meas == cdpm_core::Measurement::Length {
                    0.0
                } else {
                    rows.weights[used[q]] * rate[slot(i, meas)]
                }
            });
            let res = nalgebra::DVector::from_fn(used.len(), |q, _| {
                r[slot(rows.labels[used[q]].0, rows.labels[used[q]].1)]
            });
            // g − P g with P the projection on the span of the weighted Jacobian.
            let Some(coef) = (a.transpose() * &a)
                .cholesky()
                .map(|c| c.solve(&(a.transpose() * &g)))
            else {
                continue;
            };
            let perp = &g - &a * coef;
            info += perp.norm_squared();
            score += perp.dot(&res);
        }
        if info.is_nan() || info <= 0.0 {
            return Err(TimeOffsetError::Flat);
        }
        // r ≈ (τ − τ₀) g⊥ + noise, so τ₀ ≈ τ − score / info.
        Ok((-score / info, info.sqrt().recip()))
    }

    /// `ȧ` at sample `k`: the rate of the model's `[length, θ, φ]` per cable along the
    /// fused trajectory, from a linear fit of the pose coordinates over ±`RATE_WINDOW`
    /// samples (rotation vectors fitted as coordinates: smooth, slow rotations).
    fn angle_rates(
        &self,
        poses: &[f64],
        times: &[f64],
        k: usize,
    ) -> Result<Vec<f64>, TimeOffsetError> {
        let n = self.robot.dof();
        let lo = k.saturating_sub(RATE_WINDOW);
        let hi = (k + RATE_WINDOW + 1).min(times.len());
        let finite = |j: usize| poses[j * n..(j + 1) * n].iter().all(|v| v.is_finite());
        let js: Vec<usize> = (lo..hi).filter(|&j| finite(j)).collect();
        if js.len() < 3 {
            return Err(TimeOffsetError::Solve(format!(
                "sample {}: too few fused poses around it to tell its motion",
                self.used[k]
            )));
        }
        let tm = js.iter().map(|&j| times[j]).sum::<f64>() / js.len() as f64;
        let stt: f64 = js.iter().map(|&j| (times[j] - tm).powi(2)).sum();
        let (mut mean, mut slope) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..n {
            let xm = js.iter().map(|&j| poses[j * n + c]).sum::<f64>() / js.len() as f64;
            let sxt: f64 = js
                .iter()
                .map(|&j| (poses[j * n + c] - xm) * (times[j] - tm))
                .sum();
            mean[c] = xm;
            slope[c] = sxt / stt;
        }
        let at = |t: f64| -> Vec<f64> { (0..n).map(|c| mean[c] + slope[c] * (t - tm)).collect() };
        let d = RATE_STEP;
        let t = times[k];
        let (plus, minus) = (
            self.robot.measure(&at(t + d))?,
            self.robot.measure(&at(t - d))?,
        );
        Ok(plus
            .iter()
            .zip(&minus)
            .map(|(p, q)| (p - q) / (2.0 * d))
            .collect())
    }
}
