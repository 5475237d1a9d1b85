//! Self-calibration from a log: sensor offsets, optionally anchors, anchor-frame
//! rotations and a length scale, estimated together with every pose of the log.
//!
//! ## Sensor model (the robot file's fields)
//! - lengths: `raw ρ_i = length_scale · ρ_i(x) + length_offset_i`;
//! - angles: `raw θ_i = θ_i(x) + theta_offset_i`, `raw φ_i = φ_i(x) + phi_offset_i`;
//! - anchor frames: `Q_Ai ← exp([δ_i]×) Q_Ai`, `δ_i` a small rotation in F (only its z
//!   component for planar robots).
//!
//! ## The problem
//! Unknowns: the poses `x_k` of the `S` samples (`N` twist coordinates each) and `P` shared
//! parameters `p`. Residuals: the weighted residuals of eqs. (19)–(20),
//! `W (z_k − ĥ(x_k, p))`, angles wrapped, with robust (Huber or Cauchy) IRLS weights.
//! Gauss–Newton on the stacked problem uses its block-arrow structure: every pose block
//! `U_k` (`N × N`) is eliminated (Schur complement), the reduced `P × P` system is analysed
//! and solved with faer (self-adjoint eigendecomposition of the Jacobi-scaled reduced
//! normal matrix: rank, conditioning, null directions), then the poses are back-substituted.
//! A step that does not lower the cost is retried with Levenberg–Marquardt damping.
//!
//! ## Gauge and observability
//! Exact symmetries are fixed before solving, with the reason in the report:
//! - free anchors: a common translation of anchors and poses changes no measurement, so
//!   anchor 0 is held at its nominal position;
//! - free anchors and free frames: a common rotation of anchors, frames and poses changes
//!   no measurement, so the frame of cable 0 is held;
//! - free anchors and a free length scale: a common scaling of the geometry is absorbed by
//!   the scale, so the scale is held;
//! - planar robots: a frame rotation about z is the φ offset, so frame rotations are held
//!   when φ offsets are estimated;
//! - sensors without a single reading are held.
//!
//! Whatever else the log cannot determine is found numerically (eigenvalues of the scaled
//! reduced normal matrix below `rank_tolerance · λ_max`), named, and either fixed
//! (minimum-norm step: the parameters keep their nominal values along those directions)
//! or returned as [`CalibrationError::Unobservable`], as [`CalibrationOptions`] asks.
//!
//! Standard deviations come from the pseudo-inverse of the reduced normal matrix scaled by
//! the residual variance `σ̂² = cost / (residuals − unknowns)`.

mod fit;
pub mod reference;

use faer::{Mat, Side};
use nalgebra::{Matrix3, RowSVector, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};

use cdpm_core::{Pose, PoseModel, wrap_angle};

use crate::dynamic::{DynRobot, ShapeError};
use crate::robot_file::{RobotDescription, RobotFileError};

/// What to estimate and how.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOptions {
    /// Zero offset of every length sensor.
    pub length_offsets: bool,
    /// Zero offset of every angle encoder (θ and φ).
    pub angle_offsets: bool,
    /// One common scale of the length sensors.
    pub length_scale: bool,
    /// Anchor positions `a_i`.
    pub anchors: bool,
    /// Small rotations of the anchor frames `Q_Ai`.
    pub anchor_frames: bool,
    /// Robust loss against outlier samples.
    pub loss: Loss,
    /// Outer Gauss–Newton iterations.
    pub max_iterations: usize,
    /// Converged when an iteration lowers the cost by less than `cost_tolerance · cost`, or
    /// moves no parameter by more than 10⁻³ of its (information-scaled) standard deviation.
    pub cost_tolerance: f64,
    /// An eigenvalue of the Jacobi-scaled reduced normal matrix below
    /// `rank_tolerance · λ_max` is an unobservable direction.
    pub rank_tolerance: f64,
    /// What to do with unobservable directions found numerically.
    pub on_unobservable: OnUnobservable,
    /// Start of the first sample's pose (`N` coordinates); default: below the anchors'
    /// centroid by a quarter of their span.
    pub x0: Option<Vec<f64>>,
}

impl Default for CalibrationOptions {
    /// Offsets of every sensor, Huber loss (k = 3), 50 iterations, cost tolerance 1e-10,
    /// rank tolerance 1e-5 (a nearly static log, relative eigenvalues ~1e-6, is flagged;
    /// offsets + anchors + frames on a rich 6-DOF log, ~4e-5, are not),
    /// unobservable directions fixed and reported.
    fn default() -> Self {
        CalibrationOptions {
            length_offsets: true,
            angle_offsets: true,
            length_scale: false,
            anchors: false,
            anchor_frames: false,
            loss: Loss::Huber(3.0),
            max_iterations: 50,
            cost_tolerance: 1e-10,
            rank_tolerance: 1e-5,
            on_unobservable: OnUnobservable::Fix,
            x0: None,
        }
    }
}

/// Robust loss on the weighted residual `e` (in units of its σ), with threshold `k` times a
/// robust scale (1.4826 · median |e| of that kind of measurement, re-estimated every
/// iteration): the core's [`cdpm_core::Loss`], which the fusion applies in units of σ.
pub type Loss = cdpm_core::Loss<f64>;

/// What [`calibrate`] does with directions of the parameters that the log cannot determine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnUnobservable {
    /// Hold the parameters at their nominal values along those directions (minimum-norm
    /// step) and list them in the report.
    Fix,
    /// Return [`CalibrationError::Unobservable`].
    Error,
}

/// A log: raw readings, row-major `S × M`, NaN = missing.
#[derive(Debug, Clone, Copy)]
pub struct LogData<'a> {
    pub samples: usize,
    pub lengths: Option<&'a [f64]>,
    pub theta: Option<&'a [f64]>,
    pub phi: Option<&'a [f64]>,
}

/// The kind of a shared parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParameterKind {
    LengthOffset,
    ThetaOffset,
    PhiOffset,
    LengthScale,
    /// Anchor coordinate 0, 1, 2 (x, y, z) in F \[m\].
    Anchor(u8),
    /// Anchor-frame small rotation about F's axis 0, 1, 2 \[rad\].
    FrameRotation(u8),
}

impl ParameterKind {
    fn slot(self) -> Option<usize> {
        match self {
            ParameterKind::LengthOffset => Some(0),
            ParameterKind::ThetaOffset => Some(1),
            ParameterKind::PhiOffset => Some(2),
            ParameterKind::Anchor(c) => Some(3 + c as usize),
            ParameterKind::FrameRotation(c) => Some(6 + c as usize),
            ParameterKind::LengthScale => None,
        }
    }
}

/// One shared parameter of the calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterEstimate {
    /// `cable[i].length_offset`, `cable[i].anchor.x`, `cable[i].frame_rotation.z`,
    /// `length_scale`, … (0-based cables, as in robot-file messages).
    pub name: String,
    pub kind: ParameterKind,
    pub cable: Option<usize>,
    /// Value before calibration (the robot file's, 0 for rotations).
    pub nominal: f64,
    /// Value after calibration.
    pub estimate: f64,
    /// Standard deviation; NaN when not observable.
    pub std_dev: f64,
    /// False when the log does not determine it (it lies in a fixed direction).
    pub observable: bool,
}

/// A parameter held at its nominal value before solving, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedParameter {
    pub name: String,
    pub reason: String,
}

/// A combination of parameters that the log does not determine.
#[derive(Debug, Clone, PartialEq)]
pub struct UnobservableDirection {
    /// Eigenvalue relative to the largest one.
    pub relative_eigenvalue: f64,
    /// The parameters involved and their weights in the (scaled, unit) direction.
    pub components: Vec<(String, f64)>,
    /// A sentence for people.
    pub description: String,
}

/// What [`calibrate`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationReport {
    pub converged: bool,
    pub iterations: usize,
    /// Robust cost `Σ 2ρ(e)` at the start (nominal robot, per-sample fused poses) and end.
    pub initial_cost: f64,
    pub final_cost: f64,
    /// Cost after every accepted iteration.
    pub cost_history: Vec<f64>,
    /// `√(cost / (residuals − unknowns))`: 1 when the robot's σ match the noise.
    pub residual_sigma: f64,
    /// The shared parameters estimated (fixed ones included, with `observable = false`).
    pub parameters: Vec<ParameterEstimate>,
    /// Parameters held before solving, with the reason.
    pub fixed: Vec<FixedParameter>,
    /// Directions found unobservable on this log (held at nominal).
    pub unobservable: Vec<UnobservableDirection>,
    /// Eigenvalues of the Jacobi-scaled reduced normal matrix, descending (its singular
    /// values: it is symmetric positive semi-definite).
    pub singular_values: Vec<f64>,
    /// `λ_max / λ_min` over the observable directions.
    pub condition_number: f64,
    /// Number of observable directions.
    pub rank: usize,
    pub residuals: usize,
    pub samples_used: usize,
    /// Samples without a usable start pose or with too few readings.
    pub samples_dropped: usize,
    /// Residuals beyond the robust threshold at the end (down-weighted).
    pub downweighted: usize,
    /// Calibrated poses, `S × N` (NaN for dropped samples).
    pub poses: Vec<f64>,
}

impl CalibrationReport {
    /// The estimate of a parameter by name.
    pub fn parameter(&self, name: &str) -> Option<&ParameterEstimate> {
        self.parameters.iter().find(|p| p.name == name)
    }
}

/// The calibrated robot and the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub robot: RobotDescription,
    pub report: CalibrationReport,
}

/// Why a calibration could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error(transparent)]
    Robot(#[from] RobotFileError),
    #[error(transparent)]
    Shape(#[from] ShapeError),
    #[error("calibration: invalid option {option}: {message}")]
    InvalidOption {
        option: &'static str,
        message: String,
    },
    #[error("calibration: nothing to estimate ({0})")]
    NothingToEstimate(String),
    #[error(
        "calibration: {residuals} usable readings in {samples} samples cannot determine {unknowns} unknowns"
    )]
    TooFewReadings {
        residuals: usize,
        samples: usize,
        unknowns: usize,
    },
    #[error("calibration: not observable on this log: {}", .0.join("; "))]
    Unobservable(Vec<String>),
    #[error("calibration: numerical failure: {0}")]
    Numerical(String),
    /// The reference poses or their times cannot be used (reference calibration).
    #[error("calibration: reference: {0}")]
    Reference(String),
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Shared parameter layout.
#[derive(Debug, Clone)]
struct Layout {
    kinds: Vec<(ParameterKind, Option<usize>)>,
    /// `index[i][slot]`: parameter of cable `i` in slot 0..9 (see `ParameterKind::slot`).
    index: Vec<[Option<usize>; 9]>,
    scale: Option<usize>,
}

impl Layout {
    fn name(&self, j: usize) -> String {
        let (k, c) = self.kinds[j];
        let c = c.unwrap_or(0);
        match k {
            ParameterKind::LengthOffset => format!("cable[{c}].length_offset"),
            ParameterKind::ThetaOffset => format!("cable[{c}].theta_offset"),
            ParameterKind::PhiOffset => format!("cable[{c}].phi_offset"),
            ParameterKind::LengthScale => "length_scale".into(),
            ParameterKind::Anchor(a) => format!("cable[{c}].anchor.{}", AXES[a as usize]),
            ParameterKind::FrameRotation(a) => {
                format!("cable[{c}].frame_rotation.{}", AXES[a as usize])
            }
        }
    }
    fn len(&self) -> usize {
        self.kinds.len()
    }
}

/// Current values of the model's shared quantities.
#[derive(Debug, Clone)]
struct Params {
    anchors: Vec<Vector3<f64>>,
    frames: Vec<Matrix3<f64>>,
    attachments: Vec<Vector3<f64>>,
    /// `[length, θ, φ]` offsets per cable.
    offsets: Vec<[f64; 3]>,
    scale: f64,
    /// Accumulated frame rotations (for the report).
    rotations: Vec<Vector3<f64>>,
}

impl Params {
    fn value(&self, kind: ParameterKind, cable: Option<usize>) -> f64 {
        let i = cable.unwrap_or(0);
        match kind {
            ParameterKind::LengthOffset => self.offsets[i][0],
            ParameterKind::ThetaOffset => self.offsets[i][1],
            ParameterKind::PhiOffset => self.offsets[i][2],
            ParameterKind::LengthScale => self.scale,
            ParameterKind::Anchor(a) => self.anchors[i][a as usize],
            ParameterKind::FrameRotation(a) => self.rotations[i][a as usize],
        }
    }

    fn retract(&self, layout: &Layout, dp: &[f64]) -> Params {
        let mut out = self.clone();
        let mut rot = vec![Vector3::zeros(); self.frames.len()];
        for (j, &(k, c)) in layout.kinds.iter().enumerate() {
            let i = c.unwrap_or(0);
            let d = dp[j];
            match k {
                ParameterKind::LengthOffset => out.offsets[i][0] += d,
                ParameterKind::ThetaOffset => out.offsets[i][1] += d,
                ParameterKind::PhiOffset => out.offsets[i][2] += d,
                ParameterKind::LengthScale => out.scale += d,
                ParameterKind::Anchor(a) => out.anchors[i][a as usize] += d,
                ParameterKind::FrameRotation(a) => rot[i][a as usize] += d,
            }
        }
        for (i, r) in rot.iter().enumerate() {
            if *r != Vector3::zeros() {
                let q = UnitQuaternion::from_scaled_axis(*r);
                out.frames[i] = q.to_rotation_matrix().into_inner() * self.frames[i];
                // Re-orthonormalise (thousands of small updates would otherwise drift).
                let uq = UnitQuaternion::from_matrix(&out.frames[i]);
                out.frames[i] = uq.to_rotation_matrix().into_inner();
                out.rotations[i] += r;
            }
        }
        out
    }
}

/// One reading in use: sample, cable, measurement, raw value, weight `1/(ασ)`.
#[derive(Debug, Clone, Copy)]
struct Reading {
    cable: u16,
    kind: u8,
    w: f64,
    z: f64,
}

/// A predicted reading, its twist row w.r.t. the pose and its sparse row w.r.t. `p`.
struct Row {
    pred: f64,
    twist: Vector6<f64>,
    jp: [(usize, f64); 8],
    njp: usize,
}

/// `ĥ` of one reading and its derivatives (the heart of the model; checked against finite
/// differences in the tests).
fn predict(layout: &Layout, par: &Params, pose: &Pose<f64>, cable: usize, kind: u8) -> Option<Row> {
    let i = cable;
    let s = pose.orientation * par.attachments[i];
    let u = pose.position + s - par.anchors[i];
    let idx = &layout.index[i];
    let mut row = Row {
        pred: 0.0,
        twist: Vector6::zeros(),
        jp: [(0, 0.0); 8],
        njp: 0,
    };
    let push = |row: &mut Row, j: Option<usize>, v: f64| {
        if let Some(j) = j {
            row.jp[row.njp] = (j, v);
            row.njp += 1;
        }
    };
    let twist = |d: &Vector3<f64>| {
        let w = s.cross(d);
        Vector6::new(d.x, d.y, d.z, w.x, w.y, w.z)
    };
    if kind == 0 {
        let rho = u.norm();
        if rho.is_nan() || rho <= 1e-12 {
            return None;
        }
        let d = u * (par.scale / rho);
        row.pred = par.scale * rho + par.offsets[i][0];
        row.twist = twist(&d);
        push(&mut row, idx[0], 1.0);
        push(&mut row, layout.scale, rho);
        for a in 0..3 {
            push(&mut row, idx[3 + a], -d[a]);
        }
    } else {
        let q = &par.frames[i];
        let v = q.tr_mul(&u);
        let (num, den2, g) = if kind == 1 {
            let den2 = v.y * v.y + v.z * v.z;
            (v.y, den2, Vector3::new(0.0, v.z / den2, -v.y / den2))
        } else {
            let den2 = v.x * v.x + v.z * v.z;
            (v.x, den2, Vector3::new(v.z / den2, 0.0, -v.x / den2))
        };
        if den2.is_nan() || den2 <= 1e-18 {
            return None;
        }
        let d = q * g;
        row.pred = num.atan2(v.z) + par.offsets[i][kind as usize];
        row.twist = twist(&d);
        push(&mut row, idx[kind as usize], 1.0);
        for a in 0..3 {
            push(&mut row, idx[3 + a], -d[a]);
        }
        // v = Q_Aᵀ exp(−[δ]×) u  ⇒  ∂ψ/∂δ = (d × u)ᵀ.
        let r = d.cross(&u);
        for a in 0..3 {
            push(&mut row, idx[6 + a], r[a]);
        }
    }
    Some(row)
}

fn project<const N: usize>(model: PoseModel, t: &Vector6<f64>) -> RowSVector<f64, N> {
    let idx = model.twist_indices();
    RowSVector::<f64, N>::from_fn(|_, k| t[idx[k]])
}

fn residual(kind: u8, z: f64, pred: f64) -> f64 {
    if kind == 0 {
        z - pred
    } else {
        wrap_angle(z - pred)
    }
}

/// Robust loss: `(2ρ(e), IRLS weight)`, `c` the threshold in units of σ (the core's
/// definitions, docs/conventions.md §Robust loss).
fn loss(l: Loss, e: f64, c: f64) -> (f64, f64) {
    let l = match l {
        Loss::Squared => Loss::Squared,
        Loss::Huber(_) => Loss::Huber(c),
        Loss::Cauchy(_) => Loss::Cauchy(c),
    };
    (l.cost(e), l.weight(e))
}

/// Everything the iterations need.
struct Problem<'a> {
    model: PoseModel,
    layout: Layout,
    /// Readings of sample k: `readings[starts[k]..starts[k+1]]`.
    readings: Vec<Reading>,
    starts: Vec<usize>,
    /// Which original sample each used sample is.
    sample_of: Vec<usize>,
    opts: &'a CalibrationOptions,
}

/// Per-sample normal blocks: `U_k`, `W_k = J_xᵀ J_p` (N × P, row-major), `b_x`.
struct Blocks<const N: usize> {
    u: Vec<SMatrix<f64, N, N>>,
    w: Vec<f64>,
    bx: Vec<SVector<f64, N>>,
    v: Vec<f64>,
    bp: Vec<f64>,
    downweighted: usize,
}

impl Problem<'_> {
    /// Threshold of the robust loss per measurement kind: `k · 1.4826 · median |e|`.
    fn thresholds<const N: usize>(&self, par: &Params, poses: &[Pose<f64>]) -> [f64; 3] {
        let k = match self.opts.loss {
            Loss::Squared => return [f64::INFINITY; 3],
            Loss::Huber(k) | Loss::Cauchy(k) => k,
        };
        let mut abs: [Vec<f64>; 3] = Default::default();
        for (s, pose) in poses.iter().enumerate() {
            for r in &self.readings[self.starts[s]..self.starts[s + 1]] {
                if let Some(row) = predict(&self.layout, par, pose, r.cable as usize, r.kind) {
                    abs[r.kind as usize].push((r.w * residual(r.kind, r.z, row.pred)).abs());
                }
            }
        }
        let mut out = [f64::INFINITY; 3];
        for (o, a) in out.iter_mut().zip(abs.iter_mut()) {
            if a.is_empty() {
                continue;
            }
            let mid = a.len() / 2;
            let (_, m, _) = a.select_nth_unstable_by(mid, f64::total_cmp);
            // Floor: never below 1e-3 σ, so noise-free data do not make everything an outlier.
            *o = k * (1.4826 * *m).max(1e-3);
        }
        out
    }

    fn cost(&self, par: &Params, poses: &[Pose<f64>], c: &[f64; 3]) -> f64 {
        let mut cost = 0.0;
        for (s, pose) in poses.iter().enumerate() {
            for r in &self.readings[self.starts[s]..self.starts[s + 1]] {
                let e = match predict(&self.layout, par, pose, r.cable as usize, r.kind) {
                    Some(row) => r.w * residual(r.kind, r.z, row.pred),
                    None => return f64::INFINITY,
                };
                cost += loss(self.opts.loss, e, c[r.kind as usize]).0;
            }
        }
        cost
    }

    fn blocks<const N: usize>(
        &self,
        par: &Params,
        poses: &[Pose<f64>],
        c: &[f64; 3],
    ) -> Option<Blocks<N>> {
        let p = self.layout.len();
        let s_count = poses.len();
        let mut b = Blocks::<N> {
            u: Vec::with_capacity(s_count),
            w: vec![0.0; s_count * N * p],
            bx: Vec::with_capacity(s_count),
            v: vec![0.0; p * p],
            bp: vec![0.0; p],
            downweighted: 0,
        };
        for (s, pose) in poses.iter().enumerate() {
            let mut u = SMatrix::<f64, N, N>::zeros();
            let mut bx = SVector::<f64, N>::zeros();
            let w = &mut b.w[s * N * p..(s + 1) * N * p];
            for r in &self.readings[self.starts[s]..self.starts[s + 1]] {
                let row = predict(&self.layout, par, pose, r.cable as usize, r.kind)?;
                let e = r.w * residual(r.kind, r.z, row.pred);
                let (_, omega) = loss(self.opts.loss, e, c[r.kind as usize]);
                if omega < 1.0 {
                    b.downweighted += 1;
                }
                let sw = omega.sqrt();
                let jx = project::<N>(self.model, &row.twist) * (r.w * sw);
                let e = e * sw;
                u += jx.transpose() * jx;
                bx += jx.transpose() * e;
                let jp = &row.jp[..row.njp];
                for &(ja, va) in jp {
                    let va = va * r.w * sw;
                    b.bp[ja] += va * e;
                    for n in 0..N {
                        w[n * p + ja] += jx[n] * va;
                    }
                    for &(jb, vb) in jp {
                        b.v[ja * p + jb] += va * vb * r.w * sw;
                    }
                }
            }
            b.u.push(u);
            b.bx.push(bx);
        }
        Some(b)
    }

    /// Reduced system `S δp = g` with pose blocks damped by `(1 + λ)` on their diagonal;
    /// also returns, per sample, `Y = U⁻¹ W` and `U⁻¹ b_x` for back-substitution.
    fn schur<const N: usize>(&self, b: &Blocks<N>, lambda: f64) -> Option<Reduced<N>> {
        let p = self.layout.len();
        let mut s_mat = b.v.clone();
        let mut g = b.bp.clone();
        for j in 0..p {
            s_mat[j * p + j] *= 1.0 + lambda;
        }
        let mut ys = vec![0.0; b.u.len() * N * p];
        let mut ux = Vec::with_capacity(b.u.len());
        for (s, u) in b.u.iter().enumerate() {
            let mut u = *u;
            let mut dmax: f64 = 0.0;
            for n in 0..N {
                dmax = dmax.max(u[(n, n)]);
            }
            for n in 0..N {
                u[(n, n)] = u[(n, n)] * (1.0 + lambda) + 1e-12 * dmax;
            }
            let ch = u.cholesky()?;
            let w = &b.w[s * N * p..(s + 1) * N * p];
            let y = &mut ys[s * N * p..(s + 1) * N * p];
            // Y = U⁻¹ W, column by column.
            for j in 0..p {
                let col = SVector::<f64, N>::from_fn(|n, _| w[n * p + j]);
                if col.iter().all(|&x| x == 0.0) {
                    continue;
                }
                let yc = ch.solve(&col);
                for n in 0..N {
                    y[n * p + j] = yc[n];
                }
            }
            let ub = ch.solve(&b.bx[s]);
            // S −= Wᵀ Y (lower triangle), g −= Wᵀ U⁻¹ b_x.
            for n in 0..N {
                let wr = &w[n * p..(n + 1) * p];
                let yr = &y[n * p..(n + 1) * p];
                for a in 0..p {
                    let wa = wr[a];
                    if wa == 0.0 {
                        continue;
                    }
                    g[a] -= wa * ub[n];
                    let srow = &mut s_mat[a * p..a * p + a + 1];
                    for (sv, yv) in srow.iter_mut().zip(yr) {
                        *sv -= wa * yv;
                    }
                }
            }
            ux.push(ub);
        }
        for a in 0..p {
            for bb in a + 1..p {
                s_mat[a * p + bb] = s_mat[bb * p + a];
            }
        }
        Some((s_mat, g, ys, ux))
    }
}

/// `(S, g, Y, U⁻¹ b_x)` of [`Problem::schur`].
type Reduced<const N: usize> = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<SVector<f64, N>>);

/// Eigen-analysis of the Jacobi-scaled reduced matrix.
struct Analysis {
    /// Scaling `D = diag(S)^{-1/2}` (0 for untouched parameters).
    d: Vec<f64>,
    /// Eigenvalues (descending) and eigenvectors (columns, same order), scaled coordinates.
    values: Vec<f64>,
    vectors: Mat<f64>,
    rank: usize,
}

fn analyse(s_mat: &[f64], p: usize, tol: f64) -> Result<Analysis, CalibrationError> {
    let d: Vec<f64> = (0..p)
        .map(|j| {
            let v = s_mat[j * p + j];
            if v > 0.0 && v.is_finite() {
                1.0 / v.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let m = Mat::<f64>::from_fn(p, p, |a, b| d[a] * s_mat[a * p + b] * d[b]);
    if m.col_iter()
        .flat_map(|c| c.iter().copied())
        .any(|x| !x.is_finite())
    {
        return Err(CalibrationError::Numerical(
            "non-finite reduced normal matrix".into(),
        ));
    }
    let eig = m
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| CalibrationError::Numerical(format!("eigendecomposition: {e:?}")))?;
    let vals = eig.S().column_vector();
    let u = eig.U();
    // faer sorts ascending: reverse.
    let values: Vec<f64> = (0..p).rev().map(|k| vals[k].max(0.0)).collect();
    let vectors = Mat::<f64>::from_fn(p, p, |a, k| u[(a, p - 1 - k)]);
    let lmax = values.first().copied().unwrap_or(0.0);
    let rank = values
        .iter()
        .filter(|&&v| v > tol * lmax && v > 0.0)
        .count();
    Ok(Analysis {
        d,
        values,
        vectors,
        rank,
    })
}

impl Analysis {
    /// Minimum-norm (in scaled coordinates) solution of the damped system restricted to
    /// the observable directions.
    fn solve(&self, s_mat: &[f64], g: &[f64], p: usize) -> Option<Vec<f64>> {
        let r = self.rank;
        if r == 0 {
            return Some(vec![0.0; p]);
        }
        let b = self.vectors.subcols(0, r);
        let ms = Mat::<f64>::from_fn(p, p, |a, c| self.d[a] * s_mat[a * p + c] * self.d[c]);
        let gs = Mat::<f64>::from_fn(p, 1, |a, _| self.d[a] * g[a]);
        let red = b.transpose() * &ms * b;
        let rhs = b.transpose() * &gs;
        let llt = red.llt(Side::Lower).ok()?;
        let y = faer::linalg::solvers::Solve::solve(&llt, &rhs);
        let x = b * &y;
        let out: Vec<f64> = (0..p).map(|a| self.d[a] * x[(a, 0)]).collect();
        out.iter().all(|v| v.is_finite()).then_some(out)
    }

    /// Diagonal of the pseudo-inverse (unscaled).
    fn variances(&self, p: usize) -> Vec<f64> {
        (0..p)
            .map(|a| {
                let mut s = 0.0;
                for k in 0..self.rank {
                    let v = self.vectors[(a, k)];
                    s += v * v / self.values[k];
                }
                s * self.d[a] * self.d[a]
            })
            .collect()
    }

    /// Share of parameter `a`'s unit vector in the unobservable subspace.
    fn null_share(&self, a: usize, p: usize) -> f64 {
        if self.d[a] == 0.0 {
            return 1.0;
        }
        (self.rank..p).map(|k| self.vectors[(a, k)].powi(2)).sum()
    }

    fn directions(&self, layout: &Layout) -> Vec<UnobservableDirection> {
        self.directions_named(layout.len(), &|a| layout.name(a))
    }

    /// The unobservable directions of `p` parameters named by `name`.
    fn directions_named(
        &self,
        p: usize,
        name: &dyn Fn(usize) -> String,
    ) -> Vec<UnobservableDirection> {
        let lmax = self.values.first().copied().unwrap_or(0.0);
        (self.rank..p)
            .map(|k| {
                let col: Vec<f64> = (0..p).map(|a| self.vectors[(a, k)]).collect();
                let big = col.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let mut comps: Vec<(String, f64)> = col
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.abs() >= 0.2 * big)
                    .map(|(a, &v)| (name(a), v))
                    .collect();
                comps.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
                let terms: Vec<String> = comps
                    .iter()
                    .map(|(n, v)| format!("{v:+.2}·{n}"))
                    .collect();
                let rel = if lmax > 0.0 {
                    self.values[k] / lmax
                } else {
                    0.0
                };
                let description = if comps.len() == 1 {
                    format!(
                        "{} is not determined by this log (relative eigenvalue {rel:.1e}): held at its nominal value",
                        comps[0].0
                    )
                } else {
                    format!(
                        "{} are not separable on this log (combination {}, relative eigenvalue {rel:.1e}): held at nominal along it",
                        comps
                            .iter()
                            .map(|c| c.0.as_str())
                            .collect::<Vec<_>>()
                            .join(" and "),
                        terms.join(" "),
                    )
                };
                UnobservableDirection {
                    relative_eigenvalue: rel,
                    components: comps,
                    description,
                }
            })
            .collect()
    }
}

/// Calibrate `robot` from a log. See the module documentation for the model, the gauge
/// and the report.
pub fn calibrate(
    robot: &RobotDescription,
    data: &LogData,
    opts: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    let dyn_robot = DynRobot::new(robot.clone())?;
    match dyn_robot.dof() {
        2 => fit::calibrate_n::<2>(&dyn_robot, data, opts),
        3 => fit::calibrate_n::<3>(&dyn_robot, data, opts),
        _ => fit::calibrate_n::<6>(&dyn_robot, data, opts),
    }
}

fn check_options(opts: &CalibrationOptions, n: usize) -> Result<(), CalibrationError> {
    let bad = |option, message: String| Err(CalibrationError::InvalidOption { option, message });
    match opts.loss {
        Loss::Huber(k) | Loss::Cauchy(k) if !(k.is_finite() && k > 0.0) => {
            return bad(
                "loss",
                format!("the threshold must be finite and > 0, got {k}"),
            );
        }
        _ => {}
    }
    if opts.max_iterations == 0 {
        return bad("max_iterations", "must be at least 1".into());
    }
    if !(opts.cost_tolerance.is_finite() && opts.cost_tolerance >= 0.0) {
        return bad(
            "cost_tolerance",
            format!("must be finite and ≥ 0, got {}", opts.cost_tolerance),
        );
    }
    if !(opts.rank_tolerance.is_finite() && opts.rank_tolerance > 0.0 && opts.rank_tolerance < 1.0)
    {
        return bad(
            "rank_tolerance",
            format!("must be in (0, 1), got {}", opts.rank_tolerance),
        );
    }
    if let Some(x0) = &opts.x0
        && (x0.len() != n || x0.iter().any(|v| !v.is_finite()))
    {
        {
            return bad(
                "x0",
                format!("expected {n} finite coordinates, got {:?}", x0),
            );
        }
    }
    Ok(())
}

/// Below the anchors' centroid by a quarter of their span.
fn default_start(model: PoseModel, anchors: &[Vector3<f64>]) -> Vec<f64> {
    let n = anchors.len() as f64;
    let c = anchors.iter().sum::<Vector3<f64>>() / n;
    let span = anchors.iter().map(|a| (a - c).norm()).fold(0.0, f64::max);
    let down = if model.is_planar() {
        -Vector3::y()
    } else {
        -Vector3::z()
    };
    let p = c + down * (0.25 * span.max(1e-3));
    let mut x = vec![0.0; model.dof()];
    let dims = if model.is_planar() { 2 } else { 3 };
    x[..dims].copy_from_slice(&p.as_slice()[..dims]);
    x
}

/// The calibrated robot description.
fn write_back(
    desc: &RobotDescription,
    layout: &Layout,
    par: &Params,
    opts: &CalibrationOptions,
) -> RobotDescription {
    let mut d = desc.clone();
    let planar = PoseModel::from(desc.model).is_planar();
    for (i, c) in d.cables.iter_mut().enumerate() {
        let idx = &layout.index[i];
        if idx[0].is_some() {
            c.length_offset = Some(par.offsets[i][0]);
        }
        if idx[1].is_some() {
            c.theta_offset = Some(par.offsets[i][1]);
        }
        if idx[2].is_some() {
            c.phi_offset = Some(par.offsets[i][2]);
        }
        if opts.anchors {
            let a = par.anchors[i];
            c.anchor = if planar {
                vec![a.x, a.y]
            } else {
                vec![a.x, a.y, a.z]
            };
        }
        if opts.anchors || opts.anchor_frames {
            // Explicit frames: default frames depend on the anchors, which may have moved.
            let q = par.frames[i];
            c.frame = Some([0, 1, 2].map(|r| [0, 1, 2].map(|col| q[(r, col)])));
        }
    }
    if layout.scale.is_some() {
        d.length_scale = Some(par.scale);
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[allow(clippy::needless_range_loop)]
    fn layout_all(m: usize, planar: bool) -> Layout {
        let mut kinds = Vec::new();
        let mut index = vec![[None; 9]; m];
        for (i, idx) in index.iter_mut().enumerate() {
            for slot in 0..9 {
                let kind = match slot {
                    0 => ParameterKind::LengthOffset,
                    1 => ParameterKind::ThetaOffset,
                    2 => ParameterKind::PhiOffset,
                    3..=5 => ParameterKind::Anchor((slot - 3) as u8),
                    _ => ParameterKind::FrameRotation((slot - 6) as u8),
                };
                if planar && (slot == 1 || slot == 5 || slot == 6 || slot == 7) {
                    continue;
                }
                idx[slot] = Some(kinds.len());
                kinds.push((kind, Some(i)));
            }
        }
        let scale = Some(kinds.len());
        kinds.push((ParameterKind::LengthScale, None));
        Layout {
            kinds,
            index,
            scale,
        }
    }

    fn params(planar: bool) -> Params {
        let anchors = if planar {
            vec![Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.1, 0.0)]
        } else {
            vec![Vector3::new(-2.0, -1.5, 3.0), Vector3::new(2.0, -1.0, 2.5)]
        };
        let frames = cdpm_core::default_anchor_frames(&[anchors[0], anchors[1]], planar).to_vec();
        let attachments = if planar {
            vec![Vector3::new(0.1, 0.05, 0.0), Vector3::new(-0.1, 0.02, 0.0)]
        } else {
            vec![Vector3::new(0.3, -0.2, 0.4), Vector3::new(-0.3, 0.25, -0.1)]
        };
        Params {
            anchors,
            frames,
            attachments,
            offsets: vec![[0.01, 0.02, -0.03], [-0.02, 0.01, 0.04]],
            scale: 1.02,
            rotations: vec![Vector3::zeros(); 2],
        }
    }

    /// Every analytic derivative of `predict` against central finite differences: pose
    /// (twist retraction) and every shared parameter kind.
    fn check_fd<const N: usize>(model: PoseModel, x: [f64; N]) {
        let planar = model.is_planar();
        let layout = layout_all(2, planar);
        let par = params(planar);
        let pose = Pose::from_coordinates(model, &SVector::<f64, N>::from(x)).unwrap();
        let h = 1e-6;
        let kinds: &[u8] = if planar { &[0, 2] } else { &[0, 1, 2] };
        for cable in 0..2 {
            for &kind in kinds {
                let row = predict(&layout, &par, &pose, cable, kind).unwrap();
                let f = |par: &Params, pose: &Pose<f64>| {
                    predict(&layout, par, pose, cable, kind).unwrap().pred
                };
                // Pose.
                let jx = project::<N>(model, &row.twist);
                for n in 0..N {
                    let mut d = SVector::<f64, N>::zeros();
                    d[n] = h;
                    let fp = f(&par, &pose.retract_model(model, &d).unwrap());
                    let fm = f(&par, &pose.retract_model(model, &(-d)).unwrap());
                    let fd = (fp - fm) / (2.0 * h);
                    assert!(
                        (fd - jx[n]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "{model:?} cable {cable} kind {kind} pose {n}: fd {fd} vs {}",
                        jx[n]
                    );
                }
                // Shared parameters.
                let mut analytic = vec![0.0; layout.len()];
                for &(j, v) in &row.jp[..row.njp] {
                    analytic[j] += v;
                }
                for j in 0..layout.len() {
                    let mut dp = vec![0.0; layout.len()];
                    dp[j] = h;
                    let fp = f(&par.retract(&layout, &dp), &pose);
                    dp[j] = -h;
                    let fm = f(&par.retract(&layout, &dp), &pose);
                    let fd = (fp - fm) / (2.0 * h);
                    assert!(
                        (fd - analytic[j]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "{model:?} cable {cable} kind {kind} {}: fd {fd} vs {}",
                        layout.name(j),
                        analytic[j]
                    );
                }
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        check_fd::<2>(PoseModel::PlanarPoint, [0.4, -0.6]);
        check_fd::<3>(PoseModel::PlanarRigid, [0.4, -0.6, 0.3]);
        check_fd::<3>(PoseModel::SpatialPoint, [0.3, 0.2, -0.5]);
        check_fd::<6>(PoseModel::SpatialRigid, [0.3, 0.2, -0.5, 0.1, -0.2, 0.3]);
    }

    #[test]
    fn prediction_matches_core_measure() {
        // With zero offsets and unit scale, ĥ is the core's h(x). (Two cables cannot see
        // the rotation about the line through their attachments: the AHRS makes it a robot.)
        let desc = RobotDescription::from_toml_str(
            r#"
model = "spatial_rigid"
attitude = {}
[[cable]]
anchor = [-2.0, -1.5, 3.0]
attachment = [0.3, -0.2, 0.4]
[[cable]]
anchor = [2.0, -1.0, 2.5]
attachment = [-0.3, 0.25, -0.1]
"#,
            "t",
        )
        .unwrap();
        let robot = DynRobot::new(desc).unwrap();
        let geo = robot.geometry();
        let par = Params {
            anchors: geo.anchors,
            frames: geo.frames,
            attachments: geo.attachments,
            offsets: vec![[0.0; 3]; 2],
            scale: 1.0,
            rotations: vec![Vector3::zeros(); 2],
        };
        let x = [0.3, 0.2, -0.5, 0.1, -0.2, 0.3];
        let h = robot.measure(&x).unwrap();
        let pose = Pose::from_coordinates(
            PoseModel::SpatialRigid,
            &SVector::<f64, 6>::from_column_slice(&x),
        )
        .unwrap();
        let layout = layout_all(2, false);
        for i in 0..2 {
            for k in 0..3u8 {
                let p = predict(&layout, &par, &pose, i, k).unwrap().pred;
                assert!((p - h[3 * i + k as usize]).abs() < 1e-12);
            }
        }
    }
}
