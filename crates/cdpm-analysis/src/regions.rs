//! Error regions of the linearised pose estimate (conventions: Error regions, paper eqs. 21–23,
//! Figs. 5–6), their Gaussian counterpart, and kinematic-sensitivity indices.
//!
//! # The region
//! Given the rows `A` (k × n) of the measurements in use (eq. 22: `∂h/∂x` at the pose, in the
//! model's `n` coordinates, orientation in twist coordinates) and per-row bounds
//! `lo_k ≤ (measured − true)_k ≤ hi_k` (eq. 23), the linearised pose error lies in the
//! convex polytope
//!
//! ```text
//!     R = { Δx : lo ≤ A Δx ≤ hi }                                   (eq. 21)
//! ```
//!
//! **Sign convention.** With `e = measured − true` and an estimate `x̂` that reproduces the
//! measurements, `h(x̂) = h(x) + e`, so to first order `A (x̂ − x) = e`: `Δx = x̂ − x` is the
//! *estimate minus the truth*. Equivalently, the true pose lies in `x̂ − R`. For symmetric
//! bounds (`lo = −hi`, the paper's case) `R = −R` and the distinction disappears.
//!
//! **Fusion = intersection.** The fused region is the intersection of the lengths-only and
//! angles-only regions (conventions: Error regions), which is simply the polytope of the stacked rows
//! `[A_ρ; A_ψ]` with the stacked bounds: see [`RowSet::intersect`]. The robot helpers build
//! it directly with [`Method::Fusion`].
//!
//! # What is computed
//! - [`error_box`]: the axis-aligned bounding box. For n = 2 from the exact polygon
//!   ([`error_box_exact_2d`], about a microsecond); otherwise, and for any n with
//!   [`error_box_lp`] / [`BoxMethod::Lp`], by `2n` linear programs (clarabel), one solver
//!   set-up reused for all `2n` objectives, each optimum polished to the exact vertex and
//!   certified optimal. Both paths give the same numbers and the same errors.
//! - [`error_polygon`] (n = 2): the exact polygon, counter-clockwise, by half-plane clipping;
//!   [`polygon_area`].
//! - [`error_vertices`]: every vertex of the polytope by brute-force enumeration (any n,
//!   intended for n ≤ 3; refuses beyond [`VERTEX_COMBINATION_LIMIT`] candidate vertices).
//! - [`gaussian`]: the covariance `(AᵀW²A)⁻¹` and the semi-axes of its 1-σ ellipsoid.
//! - [`sensitivity`]: kinematic-sensitivity indices after Cardou, Bouchard and Gosselin (2010),
//!   position and rotation kept apart (never mixing metres and radians); see [`Sensitivity`].
//! - Robot helpers ([`robot_rows`], [`robot_error_box`], [`robot_error_polygon`],
//!   [`robot_gaussian`], [`robot_sensitivity`]) and the parallel [`workspace_map`] of Fig. 5.
//!
//! No function panics on any input: bad input is a [`RegionError`].

use cdpm_core::{CoreError, Mask, Measurement, Method, Pose, PoseModel, Robot};
use nalgebra::{DMatrix, DVector};

/// Everything that can go wrong when computing an error region.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegionError {
    /// The shapes of `A`, `lo`, `hi` (or of two row sets) do not agree.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A matrix entry or a bound is NaN or infinite.
    #[error("row {row}: a matrix entry or a bound is NaN or infinite (bounds must be finite)")]
    NonFinite { row: usize },
    /// A row's lower bound exceeds its upper bound: the region is empty.
    #[error("the error region is empty: row {row} has lower bound {lo} > upper bound {hi}")]
    EmptyBounds { row: usize, lo: f64, hi: f64 },
    /// Every row's bounds are ordered but the rows contradict each other: the region is empty.
    #[error("the error region is empty: the bounds of the rows are mutually inconsistent")]
    Infeasible,
    /// `A` has rank below `n`: the region contains a line and has no bounding box.
    #[error(
        "the error region is unbounded: {rows} rows of rank {rank} cannot bound {dof} pose \
         coordinates (too few or linearly dependent measurements at this pose)"
    )]
    Unbounded {
        rows: usize,
        rank: usize,
        dof: usize,
    },
    /// The function is only defined for some pose dimensions.
    #[error("{function} needs {expected} pose coordinates, got {got}")]
    WrongDof {
        function: &'static str,
        expected: &'static str,
        got: usize,
    },
    /// A bound given to a robot helper is not usable.
    #[error("invalid {what} bound [{lo}, {hi}]: bounds must be finite with lo <= hi")]
    InvalidBound {
        what: &'static str,
        lo: f64,
        hi: f64,
    },
    /// Brute-force vertex enumeration would examine too many candidates.
    #[error("vertex enumeration needs {combinations} candidate vertices (limit {limit})")]
    TooLarge { combinations: u128, limit: u128 },
    /// Weights of the Gaussian view must be finite and > 0.
    #[error("weight {index} is {value}: weights must be finite and > 0")]
    InvalidWeight { index: usize, value: f64 },
    /// Some rows' bounds are so much narrower than others' that one LP cannot resolve both,
    /// and the narrow rows do not bound the region on their own.
    #[error(
        "the bounds differ in scale by {ratio:e} (limit {limit:e}): the LPs cannot resolve the \
         narrow rows beside the wide ones; give bounds of comparable scale"
    )]
    BoundScales { ratio: f64, limit: f64 },
    /// The LP solver stopped without an answer.
    #[error("the LP solver (clarabel) failed: {0}")]
    Solver(String),
    /// The core kinematics failed at this pose (e.g. a zero-length cable, an undefined angle).
    #[error("kinematics at this pose: {0}")]
    Core(#[from] CoreError),
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, RegionError>;

/// Most candidate vertices [`error_vertices`] will try (`C(2k, n)` roughly).
pub const VERTEX_COMBINATION_LIMIT: u128 = 2_000_000;

/// Relative rank tolerance: singular values below `RANK_TOL · σ_max` count as zero.
const RANK_TOL: f64 = 1e-10;
/// Relative feasibility tolerance of vertex checks and clipping.
const FEAS_TOL: f64 = 1e-9;

// ---------------------------------------------------------------------------------------
// Row sets and validation
// ---------------------------------------------------------------------------------------

/// The constraint rows of a region: `lo ≤ a Δx ≤ hi`.
#[derive(Debug, Clone, PartialEq)]
pub struct RowSet {
    /// k × n: one row per measurement in use.
    pub a: DMatrix<f64>,
    /// k lower bounds.
    pub lo: Vec<f64>,
    /// k upper bounds.
    pub hi: Vec<f64>,
}

impl RowSet {
    /// A row set, checked for consistent shapes.
    pub fn new(a: DMatrix<f64>, lo: Vec<f64>, hi: Vec<f64>) -> Result<Self> {
        check_shapes(&a, &lo, &hi)?;
        Ok(RowSet { a, lo, hi })
    }

    /// Number of pose coordinates `n`.
    pub fn dof(&self) -> usize {
        self.a.ncols()
    }

    /// Number of rows `k`.
    pub fn rows(&self) -> usize {
        self.a.nrows()
    }

    /// The intersection of two regions over the same pose coordinates: the rows stacked.
    /// This is how the fused region of eq. (21) is formed from the lengths-only and the
    /// angles-only rows.
    pub fn intersect(&self, other: &RowSet) -> Result<RowSet> {
        if self.dof() != other.dof() {
            return Err(RegionError::Dimension(format!(
                "cannot intersect regions over {} and {} pose coordinates",
                self.dof(),
                other.dof()
            )));
        }
        let (k1, k2, n) = (self.rows(), other.rows(), self.dof());
        let mut a = DMatrix::zeros(k1 + k2, n);
        a.view_mut((0, 0), (k1, n)).copy_from(&self.a);
        a.view_mut((k1, 0), (k2, n)).copy_from(&other.a);
        let lo = self.lo.iter().chain(&other.lo).copied().collect();
        let hi = self.hi.iter().chain(&other.hi).copied().collect();
        Ok(RowSet { a, lo, hi })
    }

    /// [`error_box`] of this row set (the exact polygon for n = 2, LPs otherwise).
    pub fn error_box(&self) -> Result<Vec<[f64; 2]>> {
        error_box(&self.a, &self.lo, &self.hi)
    }

    /// [`error_box_lp`] of this row set (LPs for every n).
    pub fn error_box_lp(&self) -> Result<Vec<[f64; 2]>> {
        error_box_lp(&self.a, &self.lo, &self.hi)
    }

    /// [`error_box_with`] of this row set.
    pub fn error_box_with(&self, method: BoxMethod) -> Result<Vec<[f64; 2]>> {
        error_box_with(&self.a, &self.lo, &self.hi, method)
    }

    /// [`error_polygon`] of this row set (n = 2).
    pub fn error_polygon(&self) -> Result<Vec<[f64; 2]>> {
        error_polygon(&self.a, &self.lo, &self.hi)
    }
}

/// Free-function form of [`RowSet::intersect`] on raw matrices.
pub fn intersect(
    a1: &DMatrix<f64>,
    lo1: &[f64],
    hi1: &[f64],
    a2: &DMatrix<f64>,
    lo2: &[f64],
    hi2: &[f64],
) -> Result<RowSet> {
    let r1 = RowSet::new(a1.clone(), lo1.to_vec(), hi1.to_vec())?;
    let r2 = RowSet::new(a2.clone(), lo2.to_vec(), hi2.to_vec())?;
    r1.intersect(&r2)
}

fn check_shapes(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<()> {
    if lo.len() != a.nrows() || hi.len() != a.nrows() {
        return Err(RegionError::Dimension(format!(
            "A has {} rows but lo has {} and hi has {} entries",
            a.nrows(),
            lo.len(),
            hi.len()
        )));
    }
    Ok(())
}

/// Shapes, finiteness, ordered bounds and full column rank: everything short of the
/// (LP-detected) mutual inconsistency of rows.
fn validate(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<()> {
    check_shapes(a, lo, hi)?;
    let (k, n) = a.shape();
    if n == 0 {
        return Err(RegionError::Dimension(
            "A has no columns (zero pose coordinates)".into(),
        ));
    }
    for r in 0..k {
        if !(lo[r].is_finite() && hi[r].is_finite() && a.row(r).iter().all(|v| v.is_finite())) {
            return Err(RegionError::NonFinite { row: r });
        }
    }
    for r in 0..k {
        if lo[r] > hi[r] {
            return Err(RegionError::EmptyBounds {
                row: r,
                lo: lo[r],
                hi: hi[r],
            });
        }
    }
    let rank = rank(a);
    if rank < n {
        return Err(RegionError::Unbounded {
            rows: k,
            rank,
            dof: n,
        });
    }
    Ok(())
}

/// Numerical rank with a relative tolerance.
fn rank(a: &DMatrix<f64>) -> usize {
    if a.nrows() == 0 || a.ncols() == 0 {
        return 0;
    }
    let sv = a.clone().svd(false, false).singular_values;
    let smax = sv.iter().copied().fold(0.0, f64::max);
    if smax <= 0.0 || !smax.is_finite() {
        return 0;
    }
    sv.iter().filter(|&&s| s > RANK_TOL * smax).count()
}

/// Tolerance for "a_r·x is within [lo_r, hi_r]" at a point of norm `xn`.
#[inline]
fn row_tol(a: &DMatrix<f64>, r: usize, lo: f64, hi: f64, xn: f64) -> f64 {
    let scale = (hi - lo)
        .abs()
        .max(lo.abs())
        .max(hi.abs())
        .max(a.row(r).norm() * xn);
    FEAS_TOL * scale.max(f64::MIN_POSITIVE)
}

fn is_feasible_point(a: &DMatrix<f64>, lo: &[f64], hi: &[f64], x: &DVector<f64>) -> bool {
    let xn = x.norm();
    (0..a.nrows()).all(|r| {
        let v = a.row(r).dot(&x.transpose());
        let t = row_tol(a, r, lo[r], hi[r], xn);
        v >= lo[r] - t && v <= hi[r] + t
    })
}

// ---------------------------------------------------------------------------------------
// The bounding box
// ---------------------------------------------------------------------------------------

mod lp;
mod scales;

/// How a bounding box is computed ([`error_box_with`], [`workspace_map`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BoxMethod {
    /// The exact polygon for n = 2 ([`error_box_exact_2d`], microseconds), the LPs otherwise.
    #[default]
    Auto,
    /// Always the LPs of [`error_box_lp`] (the only method for n ≠ 2).
    Lp,
}

/// The bounding box of `{Δx : lo ≤ a Δx ≤ hi}`: for each coordinate `j`, `[min Δx_j, max Δx_j]`.
/// For n = 2 from the exact polygon ([`error_box_exact_2d`]), otherwise by the LPs of
/// [`error_box_lp`]; both are exact to rounding and fail the same way.
///
/// Errors: [`RegionError::Unbounded`] when `a` has rank < n (too few or dependent rows),
/// [`RegionError::EmptyBounds`] / [`RegionError::Infeasible`] when the region is empty,
/// [`RegionError::NonFinite`], [`RegionError::Dimension`].
pub fn error_box(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<Vec<[f64; 2]>> {
    error_box_with(a, lo, hi, BoxMethod::Auto)
}

/// [`error_box`] with the method chosen: [`BoxMethod::Lp`] forces the LPs for n = 2 too.
pub fn error_box_with(
    a: &DMatrix<f64>,
    lo: &[f64],
    hi: &[f64],
    method: BoxMethod,
) -> Result<Vec<[f64; 2]>> {
    if method == BoxMethod::Auto && a.ncols() == 2 {
        error_box_exact_2d(a, lo, hi)
    } else {
        error_box_lp(a, lo, hi)
    }
}

/// The bounding box by `2n` linear programs solved with clarabel, for any n (one solver
/// set-up for all `2n` objectives). Each LP optimum is polished to the exact vertex and kept
/// with a KKT optimality certificate, so the result is exact to rounding (see the `lp`
/// module for how). The errors are those of [`error_box`].
pub fn error_box_lp(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<Vec<[f64; 2]>> {
    validate(a, lo, hi)?;
    scales::lp_box(a, lo, hi)
}

/// Volume of a box `[[lo, hi]; n]` (the area for n = 2).
pub fn box_volume(b: &[[f64; 2]]) -> f64 {
    b.iter().map(|[l, h]| h - l).product()
}

/// Half-widths `(hi − lo)/2` of a box.
pub fn box_half_widths(b: &[[f64; 2]]) -> Vec<f64> {
    b.iter().map(|[l, h]| 0.5 * (h - l)).collect()
}

// ---------------------------------------------------------------------------------------
// Exact 2-D polygon
// ---------------------------------------------------------------------------------------

/// The exact region for n = 2: its vertices in counter-clockwise order (no repeated first
/// vertex), by clipping the parallelogram of the two most independent rows with every other
/// row's two half-planes. A region with zero width (some `lo = hi`) may come back as a
/// segment or a point (area 0).
pub fn error_polygon(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<Vec<[f64; 2]>> {
    if a.ncols() != 2 {
        return Err(RegionError::WrongDof {
            function: "error_polygon",
            expected: "2",
            got: a.ncols(),
        });
    }
    validate(a, lo, hi)?;
    let k = a.nrows();
    let norms: Vec<f64> = (0..k).map(|r| a.row(r).norm()).collect();
    // The pair with the largest |sin| of the angle between the rows.
    let mut best = (0.0, 0, 0);
    for i in 0..k {
        for j in i + 1..k {
            let den = norms[i] * norms[j];
            if den == 0.0 {
                continue;
            }
            let s = (a[(i, 0)] * a[(j, 1)] - a[(i, 1)] * a[(j, 0)]).abs() / den;
            if s > best.0 {
                best = (s, i, j);
            }
        }
    }
    let (_, i, j) = best;
    let det = a[(i, 0)] * a[(j, 1)] - a[(i, 1)] * a[(j, 0)];
    if det == 0.0 {
        return Err(RegionError::Unbounded {
            rows: k,
            rank: 1,
            dof: 2,
        });
    }
    let solve = |si: f64, sj: f64| -> [f64; 2] {
        [
            (si * a[(j, 1)] - sj * a[(i, 1)]) / det,
            (a[(i, 0)] * sj - a[(j, 0)] * si) / det,
        ]
    };
    let mut poly = vec![
        solve(lo[i], lo[j]),
        solve(hi[i], lo[j]),
        solve(hi[i], hi[j]),
        solve(lo[i], hi[j]),
    ];
    if signed_area(&poly) < 0.0 {
        poly.reverse();
    }
    let scale = poly
        .iter()
        .map(|p| p[0].hypot(p[1]))
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    for r in 0..k {
        if r == i || r == j {
            continue;
        }
        let ar = [a[(r, 0)], a[(r, 1)]];
        let tol = FEAS_TOL
            * (hi[r] - lo[r])
                .abs()
                .max(lo[r].abs())
                .max(hi[r].abs())
                .max(norms[r] * scale);
        poly = clip(&poly, ar, hi[r], tol);
        poly = clip(&poly, [-ar[0], -ar[1]], -lo[r], tol);
        if poly.is_empty() {
            return Err(RegionError::Infeasible);
        }
    }
    dedupe(&mut poly, FEAS_TOL * scale);
    if poly.is_empty() {
        return Err(RegionError::Infeasible);
    }
    Ok(poly)
}

/// Keep the part of a convex polygon with `n·p ≤ c` (Sutherland–Hodgman, one edge).
fn clip(poly: &[[f64; 2]], n: [f64; 2], c: f64, tol: f64) -> Vec<[f64; 2]> {
    let f = |p: &[f64; 2]| n[0] * p[0] + n[1] * p[1] - c;
    let m = poly.len();
    let mut out = Vec::with_capacity(m + 1);
    for idx in 0..m {
        let p = poly[idx];
        let q = poly[(idx + 1) % m];
        let (fp, fq) = (f(&p), f(&q));
        let p_in = fp <= tol;
        let q_in = fq <= tol;
        if p_in {
            out.push(p);
        }
        if p_in != q_in && (fp - fq).abs() > 0.0 {
            // Strictly crossing edge: the intersection point.
            let t = fp / (fp - fq);
            if (0.0..=1.0).contains(&t) {
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
    }
    out
}

/// Drop consecutive (cyclically) near-duplicate vertices.
fn dedupe(poly: &mut Vec<[f64; 2]>, tol: f64) {
    let close =
        |p: &[f64; 2], q: &[f64; 2]| (p[0] - q[0]).abs() <= tol && (p[1] - q[1]).abs() <= tol;
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(poly.len());
    for p in poly.iter() {
        if out.last().is_none_or(|q| !close(p, q)) {
            out.push(*p);
        }
    }
    while out.len() > 1 && close(&out[0], &out[out.len() - 1]) {
        out.pop();
    }
    *poly = out;
}

fn signed_area(poly: &[[f64; 2]]) -> f64 {
    let m = poly.len();
    let mut s = 0.0;
    for i in 0..m {
        let p = poly[i];
        let q = poly[(i + 1) % m];
        s += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * s
}

/// Area of a simple polygon (shoelace formula; positive for either orientation).
pub fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    signed_area(poly).abs()
}

/// The bounding box of a vertex list.
pub fn vertices_box(vertices: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut b = vec![[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for v in vertices {
        for d in 0..2 {
            b[d][0] = b[d][0].min(v[d]);
            b[d][1] = b[d][1].max(v[d]);
        }
    }
    b
}

/// The bounding box for n = 2 from the exact polygon (no LP): the same numbers as
/// [`error_box_lp`], two orders of magnitude faster; what [`error_box`] uses for n = 2.
/// [`RegionError::WrongDof`] for n ≠ 2.
pub fn error_box_exact_2d(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<Vec<[f64; 2]>> {
    Ok(vertices_box(&error_polygon(a, lo, hi)?))
}

// ---------------------------------------------------------------------------------------
// Brute-force vertices (n ≤ 3 in practice)
// ---------------------------------------------------------------------------------------

fn binomial(n: u128, k: u128) -> u128 {
    if k > n {
        return 0;
    }
    let k = k.min(n - k);
    let mut r: u128 = 1;
    for i in 0..k {
        r = r.saturating_mul(n - i) / (i + 1);
    }
    r
}

/// Every vertex of `{Δx : lo ≤ a Δx ≤ hi}` (unordered, duplicates merged), by solving every
/// choice of `n` bounding hyperplanes from distinct rows and keeping the feasible solutions.
/// Meant for n ≤ 3 (planar rigid body, spatial point); refuses with
/// [`RegionError::TooLarge`] when more than [`VERTEX_COMBINATION_LIMIT`] candidates.
pub fn error_vertices(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<Vec<DVector<f64>>> {
    validate(a, lo, hi)?;
    let (k, n) = a.shape();
    let combos = binomial(k as u128, n as u128).saturating_mul(1u128 << n.min(100));
    if combos > VERTEX_COMBINATION_LIMIT {
        return Err(RegionError::TooLarge {
            combinations: combos,
            limit: VERTEX_COMBINATION_LIMIT,
        });
    }
    let mut out: Vec<DVector<f64>> = Vec::new();
    let mut rows: Vec<usize> = (0..n).collect();
    let mut m = DMatrix::<f64>::zeros(n, n);
    loop {
        for (t, &r) in rows.iter().enumerate() {
            m.set_row(t, &a.row(r));
        }
        if let Some(lu) = Some(m.clone().lu()).filter(|lu| lu.is_invertible()) {
            for mask in 0..(1usize << n) {
                let rhs = DVector::from_iterator(
                    n,
                    rows.iter()
                        .enumerate()
                        .map(|(t, &r)| if mask >> t & 1 == 1 { hi[r] } else { lo[r] }),
                );
                let Some(v) = lu.solve(&rhs) else { continue };
                if !v.iter().all(|c| c.is_finite()) || !is_feasible_point(a, lo, hi, &v) {
                    continue;
                }
                let tol = 1e-9 * v.norm().max(f64::MIN_POSITIVE);
                if !out.iter().any(|w| (w - &v).norm() <= tol) {
                    out.push(v);
                }
            }
        }
        if !next_combination(&mut rows, k) {
            if out.is_empty() {
                return Err(RegionError::Infeasible);
            }
            return Ok(out);
        }
    }
}

/// Advance `idx` (strictly increasing indices into `0..m`) to the next combination in
/// lexicographic order; false when it was the last one.
pub(crate) fn next_combination(idx: &mut [usize], m: usize) -> bool {
    let n = idx.len();
    for t in (0..n).rev() {
        if idx[t] < m - n + t {
            idx[t] += 1;
            for u in t + 1..n {
                idx[u] = idx[u - 1] + 1;
            }
            return true;
        }
    }
    false
}

// ---------------------------------------------------------------------------------------
// Gaussian view
// ---------------------------------------------------------------------------------------

/// The Gaussian view of the estimate: covariance `Σ = (AᵀW²A)⁻¹` (conventions: Estimation) and its
/// 1-σ ellipse/ellipsoid `{Δx : Δxᵀ Σ⁻¹ Δx ≤ 1}`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gaussian {
    /// n × n covariance `(AᵀW²A)⁻¹`.
    pub covariance: DMatrix<f64>,
    /// Semi-axis lengths `√λ_i` of the 1-σ ellipsoid, largest first.
    pub semi_axes: Vec<f64>,
    /// Unit axis directions, column `i` for `semi_axes[i]`.
    pub axes: DMatrix<f64>,
}

/// Covariance and 1-σ ellipsoid axes for rows `a` with weights `w_k = 1/σ_k` (eq. 20).
pub fn gaussian(a: &DMatrix<f64>, weights: &[f64]) -> Result<Gaussian> {
    let (k, n) = a.shape();
    if weights.len() != k {
        return Err(RegionError::Dimension(format!(
            "A has {k} rows but {} weights were given",
            weights.len()
        )));
    }
    for (i, &w) in weights.iter().enumerate() {
        if !(w.is_finite() && w > 0.0) {
            return Err(RegionError::InvalidWeight { index: i, value: w });
        }
    }
    for r in 0..k {
        if !a.row(r).iter().all(|v| v.is_finite()) {
            return Err(RegionError::NonFinite { row: r });
        }
    }
    let mut wa = a.clone();
    for (r, &w) in weights.iter().enumerate() {
        wa.row_mut(r).iter_mut().for_each(|v| *v *= w);
    }
    let rk = rank(&wa);
    if n == 0 || rk < n {
        return Err(RegionError::Unbounded {
            rows: k,
            rank: rk,
            dof: n,
        });
    }
    let normal = wa.transpose() * &wa;
    let cov = normal
        .cholesky()
        .ok_or(RegionError::Unbounded {
            rows: k,
            rank: rk,
            dof: n,
        })?
        .inverse();
    let cov = 0.5 * (&cov + cov.transpose());
    let eig = cov.clone().symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let semi_axes = order
        .iter()
        .map(|&i| eig.eigenvalues[i].max(0.0).sqrt())
        .collect();
    let mut axes = DMatrix::zeros(n, n);
    for (c, &i) in order.iter().enumerate() {
        axes.set_column(c, &eig.eigenvectors.column(i));
    }
    Ok(Gaussian {
        covariance: cov,
        semi_axes,
        axes,
    })
}

// ---------------------------------------------------------------------------------------
// Kinematic sensitivity
// ---------------------------------------------------------------------------------------

/// Kinematic-sensitivity indices of rows `A` (Cardou, Bouchard, Gosselin, IEEE T-RO 2010,
/// the paper's ref. \[12\]): the largest pose error caused by a unit measurement error, with
/// the position and the rotation coordinates measured separately so that metres and radians
/// are never mixed. `Δτ` is in the units of the rows (metres for lengths, radians for angles;
/// rows of mixed units should be weighted first, see [`robot_sensitivity`]).
///
/// - `*_inf`: `max ‖Δτ‖∞≤1` of the largest coordinate `|Δx_j|` of the part — the largest
///   half-width of the box of `{−1 ≤ A Δx ≤ 1}` (exact, by LP/polygon).
/// - `*_inf_euclidean`: `max ‖Δτ‖∞≤1` of the Euclidean norm of the part — the largest vertex
///   norm, exact by vertex enumeration for n ≤ 3; `None` for 6 DOF.
/// - `*_2`: `max ‖Δτ‖₂≤1` of the Euclidean norm of the part — the ellipsoid `‖A Δx‖₂ ≤ 1`,
///   `√λ_max` of the part's block of `(AᵀA)⁻¹`; the other coordinates are free.
///
/// Rotation fields are `None` for point models; for the planar rigid body the rotation is
/// the yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensitivity {
    pub position_inf: f64,
    pub position_inf_euclidean: Option<f64>,
    pub position_2: f64,
    pub rotation_inf: Option<f64>,
    pub rotation_inf_euclidean: Option<f64>,
    pub rotation_2: Option<f64>,
}

/// Which of a model's coordinates are positions (the rest are rotations).
fn position_columns(model: PoseModel) -> (Vec<usize>, Vec<usize>) {
    match model {
        PoseModel::PlanarPoint => (vec![0, 1], vec![]),
        PoseModel::PlanarRigid => (vec![0, 1], vec![2]),
        PoseModel::SpatialPoint => (vec![0, 1, 2], vec![]),
        PoseModel::SpatialRigid => (vec![0, 1, 2], vec![3, 4, 5]),
    }
}

/// [`Sensitivity`] of rows `a` whose columns are the coordinates of `model`.
pub fn sensitivity(a: &DMatrix<f64>, model: PoseModel) -> Result<Sensitivity> {
    let n = model.dof();
    if a.ncols() != n {
        return Err(RegionError::Dimension(format!(
            "A has {} columns but the {} model has {n} coordinates",
            a.ncols(),
            model.name()
        )));
    }
    let k = a.nrows();
    let lo = vec![-1.0; k];
    let hi = vec![1.0; k];
    let bx = error_box(a, &lo, &hi)?;
    let (pos, rot) = position_columns(model);
    let part_inf = |cols: &[usize]| {
        cols.iter()
            .map(|&c| bx[c][0].abs().max(bx[c][1].abs()))
            .fold(0.0, f64::max)
    };
    let verts = if n <= 3 {
        Some(error_vertices(a, &lo, &hi)?)
    } else {
        None
    };
    let part_euclid = |cols: &[usize]| {
        verts.as_ref().map(|vs| {
            vs.iter()
                .map(|v| cols.iter().map(|&c| v[c] * v[c]).sum::<f64>().sqrt())
                .fold(0.0, f64::max)
        })
    };
    let ones = vec![1.0; k];
    let g = gaussian(a, &ones)?;
    let part_2 = |cols: &[usize]| {
        let m = cols.len();
        let block = DMatrix::from_fn(m, m, |r, c| g.covariance[(cols[r], cols[c])]);
        block
            .symmetric_eigen()
            .eigenvalues
            .iter()
            .copied()
            .fold(0.0, f64::max)
            .max(0.0)
            .sqrt()
    };
    let has_rot = !rot.is_empty();
    Ok(Sensitivity {
        position_inf: part_inf(&pos),
        position_inf_euclidean: part_euclid(&pos),
        position_2: part_2(&pos),
        rotation_inf: has_rot.then(|| part_inf(&rot)),
        rotation_inf_euclidean: if has_rot { part_euclid(&rot) } else { None },
        rotation_2: has_rot.then(|| part_2(&rot)),
    })
}

// ---------------------------------------------------------------------------------------
// Robot helpers
// ---------------------------------------------------------------------------------------

/// Per-measurement error bounds `lo ≤ measured − true ≤ hi`: one pair for every length \[m\],
/// one for every angle θ, φ \[rad\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorBounds {
    pub length: [f64; 2],
    pub angle: [f64; 2],
}

impl ErrorBounds {
    /// `±length` on lengths, `±angle` on angles.
    pub fn symmetric(length: f64, angle: f64) -> Self {
        ErrorBounds {
            length: [-length, length],
            angle: [-angle, angle],
        }
    }

    /// The paper's Sec. V bounds: ±0.02 m, ±1.8°.
    pub fn paper() -> Self {
        Self::symmetric(0.02, 1.8f64.to_radians())
    }

    fn check(&self) -> Result<()> {
        for (what, [lo, hi]) in [("length", self.length), ("angle", self.angle)] {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(RegionError::InvalidBound { what, lo, hi });
            }
        }
        Ok(())
    }

    fn of(&self, m: Measurement) -> [f64; 2] {
        if m == Measurement::Length {
            self.length
        } else {
            self.angle
        }
    }
}

/// The rows `A` (eq. 22) of the sensors `method` uses at `pose` — those the robot has, in the
/// core's order (cable by cable; length, θ, φ) — with their bounds, and the weights `1/(ασ)`.
fn assemble<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    method: Method,
    bounds: &ErrorBounds,
) -> Result<(RowSet, Vec<f64>)> {
    bounds.check()?;
    if !pose.is_finite() {
        return Err(CoreError::NonFinitePose.into());
    }
    let mut data: Vec<f64> = Vec::with_capacity(3 * M * N);
    let (mut lo, mut hi, mut w) = (Vec::new(), Vec::new(), Vec::new());
    let rows = robot.for_each_row(pose, method, &Mask::ALL, |_, m, _, wt, row| {
        data.extend(row.iter().copied());
        let [l, h] = bounds.of(m);
        lo.push(l);
        hi.push(h);
        w.push(wt);
    })?;
    let a = DMatrix::from_row_slice(rows, N, &data);
    Ok((RowSet { a, lo, hi }, w))
}

/// The row set of eq. (21) for a core robot: rows of the sensors `method` uses at `pose`,
/// bounds from `bounds`. `Method::Fusion` gives the intersection of the two single-sensor
/// regions (all rows stacked).
pub fn robot_rows<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    method: Method,
    bounds: &ErrorBounds,
) -> Result<RowSet> {
    Ok(assemble(robot, pose, method, bounds)?.0)
}

/// [`error_box`] of a core robot at `pose` (coordinates in the model's order): the exact
/// polygon's box for 2-DOF robots, LPs otherwise. For the LPs in 2-D too, use
/// [`robot_rows`] and [`RowSet::error_box_lp`].
pub fn robot_error_box<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    method: Method,
    bounds: &ErrorBounds,
) -> Result<Vec<[f64; 2]>> {
    robot_rows(robot, pose, method, bounds)?.error_box()
}

/// [`error_polygon`] of a 2-DOF robot (the paper's planar point robot) at `pose`.
pub fn robot_error_polygon<const M: usize>(
    robot: &Robot<f64, M, 2>,
    pose: &Pose<f64>,
    method: Method,
    bounds: &ErrorBounds,
) -> Result<Vec<[f64; 2]>> {
    robot_rows(robot, pose, method, bounds)?.error_polygon()
}

/// [`gaussian`] of a core robot at `pose`, weighted with the robot's own `1/(ασ)` (eq. 20).
pub fn robot_gaussian<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    method: Method,
) -> Result<Gaussian> {
    let (rs, w) = assemble(robot, pose, method, &ErrorBounds::symmetric(1.0, 1.0))?;
    gaussian(&rs.a, &w)
}

/// [`sensitivity`] of a core robot at `pose`. For `Lengths` and `Angles` the rows are used
/// as they are (Δτ in metres, resp. radians). For `Fusion` the rows mix units, so each row is
/// first scaled by its weight `1/(ασ)` (Δτ in units of σ).
pub fn robot_sensitivity<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
    method: Method,
) -> Result<Sensitivity> {
    let (mut rs, w) = assemble(robot, pose, method, &ErrorBounds::symmetric(1.0, 1.0))?;
    if method == Method::Fusion {
        for (r, wt) in w.iter().enumerate() {
            rs.a.row_mut(r).iter_mut().for_each(|v| *v *= wt);
        }
    }
    sensitivity(&rs.a, robot.model())
}

mod map;
pub use map::{
    GainSummary, MapEntry, MapOptions, RegionSummary, gain_summary, planar_grid, workspace_map,
};
