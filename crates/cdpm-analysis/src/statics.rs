//! Static feasibility and tension distribution of a core robot at a pose.
//!
//! # Model
//! Cable `i` pulls its attachment toward its anchor: with `u_i = p + Q r_i − a_i` (eq. 8) the
//! unit-tension force is `f_i = −u_i/ρ_i` and its moment about the platform origin `P` is
//! `(Q r_i) × f_i`. The columns `[f_i; (Q r_i) × f_i]`, restricted to the wrench components the
//! pose model owns (planar point: `fx, fy`; planar rigid: `fx, fy, mz`; spatial point: `f`;
//! spatial rigid: `f, m`), form the structure matrix `W` (n × m).
//!
//! The applied wrench is gravity on the platform mass at its centre of mass, plus an external
//! wrench: `w = [m g; (Q c) × m g] + w_ext` with `g` along −Y for planar models and −Z for
//! spatial ones (conventions: Pose models), `c` the centre of mass in the platform frame, `w_ext`
//! `[force; moment about P]` in F. Point models carry no moment equation (every cable meets
//! at the point), so `c` and the external moment do not enter them.
//!
//! Static equilibrium with tensions `t`: `W t + w = 0`, `t_min,i ≤ t_i ≤ t_max,i`, each cable
//! with its own limits (real winches differ; [`StaticsParams::cable_t_min`]) or the common
//! pair.
//! [`is_feasible`] decides it by an LP; [`tensions`] returns the minimum-2-norm feasible `t`
//! by a QP (clarabel). An infeasible pose is a [`StaticsError::Infeasible`] with its
//! [`Infeasibility`] reason.

use cdpm_core::{CoreError, Degeneracy, Pose, PoseModel, Robot};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};
use nalgebra::{DMatrix, DVector, Vector3, Vector6};
use rayon::prelude::*;

/// Standard gravity [m/s²].
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Why no admissible tensions exist.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Infeasibility {
    /// No tensions at all (of any sign) balance the wrench: it is outside the span of the
    /// cable wrenches (e.g. too few cables, or cables aligned). `residual` is the norm of the
    /// least-squares residual of `W t = −w`.
    WrenchNotInSpan { residual: f64 },
    /// Balancing tensions exist, but each has some cable below `t_min` (typically a cable
    /// would have to push): the pose is outside the wrench-feasible workspace.
    BelowMinimum,
    /// Balancing tensions ≥ `t_min` exist, but each has some cable above `t_max`.
    AboveMaximum,
}

impl std::fmt::Display for Infeasibility {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Infeasibility::WrenchNotInSpan { residual } => write!(
                f,
                "no cable tensions of any sign balance the applied wrench (least-squares residual {residual:.3e})"
            ),
            Infeasibility::BelowMinimum => f.write_str(
                "every balancing tension distribution has a cable below t_min (a cable would have to push)",
            ),
            Infeasibility::AboveMaximum => f.write_str(
                "balancing tensions above t_min exist but every one exceeds t_max on some cable",
            ),
        }
    }
}

/// Everything that can go wrong in a statics computation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StaticsError {
    /// The pose is not statically feasible.
    #[error("the pose is not statically feasible: {0}")]
    Infeasible(Infeasibility),
    /// A parameter is out of range.
    #[error("invalid statics parameter: {0}")]
    InvalidParameter(String),
    /// The LP/QP solver stopped without an answer.
    #[error("the LP/QP solver (clarabel) failed: {0}")]
    Solver(String),
    /// The core kinematics failed at this pose.
    #[error("kinematics at this pose: {0}")]
    Core(#[from] CoreError),
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, StaticsError>;

/// The load and the cable limits.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticsParams {
    /// Platform mass \[kg\], ≥ 0.
    pub mass: f64,
    /// Centre of mass in the platform frame \[m\] (rigid models only).
    pub com: Vector3<f64>,
    /// Magnitude of gravity [m/s²], ≥ 0; direction −Y (planar) or −Z (spatial).
    pub gravity: f64,
    /// External wrench `[force; moment about P]` in F [N, N·m], added to gravity.
    pub external: Vector6<f64>,
    /// Lowest admissible tension \[N\], finite.
    pub t_min: f64,
    /// Highest admissible tension \[N\], ≥ `t_min`; may be `f64::INFINITY`.
    pub t_max: f64,
    /// Per-cable lowest tensions \[N\], in cable order: empty (every cable has `t_min`) or
    /// one entry per cable, `None` for a cable with `t_min`.
    pub cable_t_min: Vec<Option<f64>>,
    /// Per-cable highest tensions \[N\], as `cable_t_min` (`None`: `t_max`).
    pub cable_t_max: Vec<Option<f64>>,
}

impl StaticsParams {
    /// Mass and tension limits; centre of mass at `P`, standard gravity, no external wrench.
    pub fn new(mass: f64, t_min: f64, t_max: f64) -> Self {
        StaticsParams {
            mass,
            com: Vector3::zeros(),
            gravity: STANDARD_GRAVITY,
            external: Vector6::zeros(),
            t_min,
            t_max,
            cable_t_min: Vec::new(),
            cable_t_max: Vec::new(),
        }
    }

    /// The limits of each of `m` cables, `(lo, hi)`: its own where given, else the common
    /// pair. Checked: one entry per cable (or none), each `lo` finite, `hi ≥ lo` (`hi` may
    /// be infinite).
    pub fn cable_limits(&self, m: usize) -> Result<(Vec<f64>, Vec<f64>)> {
        let bad = |s: String| Err(StaticsError::InvalidParameter(s));
        for (name, v) in [("t_min", &self.cable_t_min), ("t_max", &self.cable_t_max)] {
            if !v.is_empty() && v.len() != m {
                return bad(format!(
                    "{} per-cable {name} values given for {m} cables",
                    v.len()
                ));
            }
        }
        let pick = |v: &[Option<f64>], i: usize, common: f64| {
            v.get(i).copied().flatten().unwrap_or(common)
        };
        let lo: Vec<f64> = (0..m)
            .map(|i| pick(&self.cable_t_min, i, self.t_min))
            .collect();
        let hi: Vec<f64> = (0..m)
            .map(|i| pick(&self.cable_t_max, i, self.t_max))
            .collect();
        for (i, (l, h)) in lo.iter().zip(&hi).enumerate() {
            if !l.is_finite() || h.is_nan() || h < l {
                return bad(format!(
                    "tension limits [{l}, {h}] of cable {}: t_min must be finite and t_max >= t_min",
                    i + 1
                ));
            }
        }
        Ok((lo, hi))
    }

    fn check(&self) -> Result<()> {
        let bad = |s: String| Err(StaticsError::InvalidParameter(s));
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            return bad(format!("mass {} must be finite and >= 0", self.mass));
        }
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return bad(format!("gravity {} must be finite and >= 0", self.gravity));
        }
        if !self.com.iter().all(|v| v.is_finite()) {
            return bad("centre of mass must be finite".into());
        }
        if !self.external.iter().all(|v| v.is_finite()) {
            return bad("external wrench must be finite".into());
        }
        if !self.t_min.is_finite() || self.t_max.is_nan() || self.t_max < self.t_min {
            return bad(format!(
                "tension limits [{}, {}]: t_min must be finite and t_max >= t_min",
                self.t_min, self.t_max
            ));
        }
        Ok(())
    }
}

/// The structure matrix `W` (n × m): column `i` is the model's part of the wrench of a unit
/// tension in cable `i`, `[−u_i/ρ_i; (Q r_i) × (−u_i/ρ_i)]`.
pub fn structure_matrix<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
) -> Result<DMatrix<f64>> {
    if !pose.is_finite() {
        return Err(CoreError::NonFinitePose.into());
    }
    let model = robot.model();
    let idx = model.twist_indices();
    let scale = robot
        .anchors()
        .iter()
        .map(|a| a.abs().max())
        .fold(1.0, f64::max);
    let mut w = DMatrix::zeros(N, M);
    for i in 0..M {
        let g = robot.cable(i, pose)?;
        if !g.pulley_defined() {
            return Err(CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::PulleyUndefined,
            }
            .into());
        }
        if g.rho.is_nan() || g.rho <= 1e-12 * scale {
            return Err(CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::ZeroLengthCable,
            }
            .into());
        }
        // The tension pulls along the straight part (toward the pulley's tangent point
        // for a swivel pulley: docs/conventions.md §Swivel pulleys).
        let Some(d) = g.direction(&robot.anchor_frames()[i]) else {
            return Err(CoreError::DegenerateGeometry {
                cable: i,
                kind: Degeneracy::ZeroLengthCable,
            }
            .into());
        };
        let f = -d;
        let m = g.s.cross(&f);
        let full = [f.x, f.y, f.z, m.x, m.y, m.z];
        for k in 0..N {
            w[(k, i)] = full[idx[k]];
        }
    }
    Ok(w)
}

/// The applied wrench `w` (gravity at the centre of mass plus the external wrench),
/// restricted to the model's components; equilibrium is `W t = −w`.
pub fn applied_wrench<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    params: &StaticsParams,
) -> Result<DVector<f64>> {
    params.check()?;
    let model = robot.model();
    let g = if model.is_planar() {
        Vector3::new(0.0, -params.gravity, 0.0)
    } else {
        Vector3::new(0.0, 0.0, -params.gravity)
    };
    let force = g * params.mass;
    let moment = (pose.orientation * params.com).cross(&force);
    let e = params.external;
    let full = [
        force.x + e[0],
        force.y + e[1],
        force.z + e[2],
        moment.x + e[3],
        moment.y + e[4],
        moment.z + e[5],
    ];
    let idx = model.twist_indices();
    Ok(DVector::from_fn(N, |k, _| full[idx[k]]))
}

/// Solve `min ½ tᵀ P t` (P = I for the QP, 0 for the LP) s.t. `W t = b`, `lo ≤ t ≤ hi`
/// per cable (an infinite `hi_j` has no upper row). `Ok(None)` when infeasible.
fn tension_program(
    w: &DMatrix<f64>,
    b: &DVector<f64>,
    lo: &[f64],
    hi: &[f64],
    quadratic: bool,
) -> Result<Option<Vec<f64>>> {
    let (n, m) = w.shape();
    // The row of each finite upper limit, after the n equalities and m lower limits.
    let mut upper = vec![None; m];
    let mut rows = n + m;
    for (u, h) in upper.iter_mut().zip(hi) {
        if h.is_finite() {
            *u = Some(rows);
            rows += 1;
        }
    }
    // Constraint matrix, column by column: [W; −I; I (finite upper limits only)].
    let mut colptr = Vec::with_capacity(m + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for (j, u) in upper.iter().enumerate() {
        colptr.push(rowval.len());
        for i in 0..n {
            rowval.push(i);
            nzval.push(w[(i, j)]);
        }
        rowval.push(n + j);
        nzval.push(-1.0);
        if let Some(r) = u {
            rowval.push(*r);
            nzval.push(1.0);
        }
    }
    colptr.push(rowval.len());
    let a = CscMatrix::new(rows, m, colptr, rowval, nzval);
    let mut rhs: Vec<f64> = b.iter().copied().collect();
    rhs.extend(lo.iter().map(|l| -l));
    rhs.extend(hi.iter().copied().filter(|h| h.is_finite()));
    let p = if quadratic {
        CscMatrix::identity(m)
    } else {
        CscMatrix::zeros((m, m))
    };
    let q = vec![0.0; m];
    let cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(n), NonnegativeConeT(rows - n)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .map_err(|e| StaticsError::Solver(format!("settings: {e}")))?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &rhs, &cones, settings)
        .map_err(|e| StaticsError::Solver(format!("set-up: {e}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(Some(solver.solution.x.clone())),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(None),
        s => Err(StaticsError::Solver(format!("status {s:?}"))),
    }
}

/// Why `W t = b`, `lo ≤ t ≤ hi` is infeasible.
fn diagnose(w: &DMatrix<f64>, b: &DVector<f64>, lo: &[f64]) -> Result<Infeasibility> {
    let svd = w.clone().svd(true, true);
    let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let residual = match svd.solve(b, 1e-12 * smax.max(f64::MIN_POSITIVE)) {
        Ok(t) => (w * t - b).norm(),
        Err(_) => b.norm(),
    };
    if residual > 1e-9 * b.norm().max(1e-12) {
        return Ok(Infeasibility::WrenchNotInSpan { residual });
    }
    let open = vec![f64::INFINITY; lo.len()];
    Ok(match tension_program(w, b, lo, &open, false)? {
        None => Infeasibility::BelowMinimum,
        Some(_) => Infeasibility::AboveMaximum,
    })
}

/// Whether tensions within each cable's `[t_min, t_max]` hold the platform at `pose` (an LP).
pub fn is_feasible<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    params: &StaticsParams,
) -> Result<bool> {
    let (lo, hi) = params.cable_limits(M)?;
    let w = structure_matrix(robot, pose)?;
    let b = -applied_wrench(robot, pose, params)?;
    Ok(tension_program(&w, &b, &lo, &hi, false)?.is_some())
}

/// The minimum-2-norm admissible tensions at `pose` (a QP), one per cable \[N\].
/// An infeasible pose is `Err(StaticsError::Infeasible(reason))`.
pub fn tensions<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    params: &StaticsParams,
) -> Result<Vec<f64>> {
    let (lo, hi) = params.cable_limits(M)?;
    let w = structure_matrix(robot, pose)?;
    let b = -applied_wrench(robot, pose, params)?;
    match tension_program(&w, &b, &lo, &hi, true)? {
        Some(t) => Ok(polish(&w, &b, t, &lo, &hi)),
        None => Err(StaticsError::Infeasible(diagnose(&w, &b, &lo)?)),
    }
}

/// Remove the interior-point solver's equality residual by the least-norm correction
/// `t ← t + W⁺ (b − W t)` when the corrected tensions still respect the limits.
fn polish(w: &DMatrix<f64>, b: &DVector<f64>, t: Vec<f64>, lo: &[f64], hi: &[f64]) -> Vec<f64> {
    let tv = DVector::from_vec(t.clone());
    let r = b - w * &tv;
    let svd = w.clone().svd(true, true);
    let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let Ok(dt) = svd.solve(&r, 1e-12 * smax.max(f64::MIN_POSITIVE)) else {
        return t;
    };
    let c = tv + dt;
    let slack = |l: f64, h: f64| {
        1e-12
            * l.abs()
                .max(if h.is_finite() { h.abs() } else { 0.0 })
                .max(1.0)
    };
    let within = c
        .iter()
        .zip(lo.iter().zip(hi))
        .all(|(v, (&l, &h))| v.is_finite() && *v >= l - slack(l, h) && *v <= h + slack(l, h));
    if within {
        c.iter()
            .zip(lo.iter().zip(hi))
            .map(|(v, (&l, &h))| v.clamp(l, h))
            .collect()
    } else {
        t
    }
}

/// [`tensions`] at every pose, in parallel (rayon), in the order of `poses`.
pub fn tensions_sweep<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    poses: &[Pose<f64>],
    params: &StaticsParams,
) -> Vec<Result<Vec<f64>>> {
    poses
        .par_iter()
        .map(|p| tensions(robot, p, params))
        .collect()
}

/// [`is_feasible`] at every pose, in parallel (rayon), in the order of `poses`.
pub fn feasibility_sweep<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    poses: &[Pose<f64>],
    params: &StaticsParams,
) -> Vec<Result<bool>> {
    poses
        .par_iter()
        .map(|p| is_feasible(robot, p, params))
        .collect()
}

/// The model's wrench components, as names (for reports): e.g. `["fx", "fy", "mz"]`.
pub fn wrench_components(model: PoseModel) -> Vec<&'static str> {
    const NAMES: [&str; 6] = ["fx", "fy", "fz", "mx", "my", "mz"];
    let idx = model.twist_indices();
    (0..model.dof()).map(|k| NAMES[idx[k]]).collect()
}

/// Closed-form straight-cable tensions \[N\] of a planar point platform of weight `weight`
/// \[N\] (gravity along −Y) held at `p` by two cables from `anchors` (the paper's robot):
/// the 2 × 2 system `W t + w = 0` solved directly. `None` where a cable would have to push
/// or the two cables are parallel (on the anchor line, or at an anchor).
pub fn two_cable_tensions(anchors: [[f64; 2]; 2], p: [f64; 2], weight: f64) -> Option<(f64, f64)> {
    let mut e = [[0.0; 2]; 2];
    for (ei, a) in e.iter_mut().zip(anchors) {
        let d = [a[0] - p[0], a[1] - p[1]];
        let n = d[0].hypot(d[1]);
        if n <= 0.0 {
            return None;
        }
        *ei = [d[0] / n, d[1] / n];
    }
    let det = e[0][0] * e[1][1] - e[1][0] * e[0][1];
    if det.abs() < 1e-12 {
        return None;
    }
    let t1 = -e[1][0] * weight / det;
    let t2 = e[0][0] * weight / det;
    (t1 > 0.0 && t2 > 0.0).then_some((t1, t2))
}
