//! The bounding box of a region by linear programs (clarabel): the path of
//! [`super::error_box`] for n ≠ 2 and of [`super::error_box_lp`] always.
//!
//! Coordinate `j` of the box is `[min Δx_j, max Δx_j]` over `{lo ≤ A Δx ≤ hi}`: `2n` LPs
//! that share their constraints, so one clarabel set-up serves all of them (only the
//! objective changes). Clarabel is an interior-point method: its answer is a point near the
//! optimal face, accurate to its tolerances, not a vertex. Each answer is therefore
//! *polished*: the `n` tightest linearly independent bounding hyperplanes are solved as
//! equalities, and the vertex is kept when it carries a KKT certificate — it is feasible and
//! the multipliers of its hyperplanes have the signs of an optimum — which makes it the exact
//! optimum up to rounding, whatever tolerance the interior-point method stopped at.
//!
//! That is what lets the LPs run at loose settings ([`fast_settings`], measured in
//! `benches/regions.rs`): a loose answer only has to be close enough to the optimal vertex
//! to tell which hyperplanes meet there. When it is not (no certificate from either
//! ordering of the hyperplanes), or clarabel stops without a solution, the LP is solved
//! again at clarabel's default settings, which is also what decides every error.
//! A centrally symmetric region (symmetric bounds, the paper's case) needs only `n` LPs:
//! see [`lp_box`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus,
};
use nalgebra::{DMatrix, DVector};

use super::{FEAS_TOL, RANK_TOL, RegionError, Result, is_feasible_point, next_combination};

/// Clarabel's defaults, except presolve, which would forbid updating the objective between
/// the `2n` LPs.
fn builder() -> DefaultSettingsBuilder<f64> {
    let mut b = DefaultSettingsBuilder::default();
    b.verbose(false).presolve_enable(false).max_iter(200);
    b
}

/// The settings of the first attempt. Measured on 693 row sets — random rows with n = 2, 3, 6
/// and the rows of the paper's robot, a 4-cable spatial point robot and CoGiRo over their
/// workspaces — by instruction counts under valgrind (so that the shared machine's load
/// does not blur them), against clarabel's defaults: gap and feasibility tolerances 1e-6
/// instead of 1e-8 (7.5 → 6.5 iterations per LP; at 1e-5 and looser the certificate starts
/// failing and the re-solves cost more than the saved iterations), step fraction 0.999
/// instead of 0.99 (→ 6.1 iterations), no iterative refinement of the KKT solves (a third
/// fewer instructions per iteration; the polished vertex does not need the refined
/// iterate). Together 43 % fewer instructions. Equilibration made no measurable difference
/// and stays on for badly scaled rows.
fn fast_settings() -> Result<DefaultSettings<f64>> {
    let mut b = builder();
    b.tol_gap_abs(1e-6)
        .tol_gap_rel(1e-6)
        .tol_feas(1e-6)
        .max_step_fraction(0.999)
        .iterative_refinement_enable(false);
    build(b)
}

/// The settings of the re-solve, and of every error decision.
fn strict_settings() -> Result<DefaultSettings<f64>> {
    build(builder())
}

fn build(b: DefaultSettingsBuilder<f64>) -> Result<DefaultSettings<f64>> {
    b.build()
        .map_err(|e| RegionError::Solver(format!("settings: {e}")))
}

/// The `2n` LPs over one constraint set `[A; −A] Δx + s = [hi; −lo]`, `s ≥ 0`.
struct BoxLp<'a> {
    a: &'a DMatrix<f64>,
    lo: &'a [f64],
    hi: &'a [f64],
    q: Vec<f64>,
    solver: DefaultSolver<f64>,
}

impl<'a> BoxLp<'a> {
    fn new(
        a: &'a DMatrix<f64>,
        lo: &'a [f64],
        hi: &'a [f64],
        settings: DefaultSettings<f64>,
    ) -> Result<Self> {
        let (k, n) = a.shape();
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(2 * k * n);
        let mut nzval = Vec::with_capacity(2 * k * n);
        for j in 0..n {
            colptr.push(rowval.len());
            for i in 0..k {
                rowval.push(i);
                nzval.push(a[(i, j)]);
            }
            for i in 0..k {
                rowval.push(k + i);
                nzval.push(-a[(i, j)]);
            }
        }
        colptr.push(rowval.len());
        let amat = CscMatrix::new(2 * k, n, colptr, rowval, nzval);
        let b: Vec<f64> = hi.iter().copied().chain(lo.iter().map(|v| -v)).collect();
        let p = CscMatrix::<f64>::zeros((n, n));
        let mut q = vec![0.0; n];
        q[0] = 1.0;
        let cones = [NonnegativeConeT(2 * k)];
        let solver = DefaultSolver::new(&p, &q, &amat, &b, &cones, settings)
            .map_err(|e| RegionError::Solver(format!("set-up: {e}")))?;
        Ok(BoxLp {
            a,
            lo,
            hi,
            q,
            solver,
        })
    }

    /// `min sign·Δx_j`: clarabel's answer `x` and the duals `z` of the `2k` half-spaces (the
    /// first `k` are the upper bounds, the last `k` the lower bounds), or why there is none.
    fn solve(&mut self, j: usize, sign: f64) -> Result<(DVector<f64>, Vec<f64>)> {
        let (k, n) = self.a.shape();
        self.q.iter_mut().for_each(|v| *v = 0.0);
        self.q[j] = sign;
        self.solver
            .update_q(&self.q)
            .map_err(|e| RegionError::Solver(format!("objective update: {e}")))?;
        self.solver.solve();
        let sol = &self.solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                Ok((DVector::from_column_slice(&sol.x), sol.z.clone()))
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(RegionError::Infeasible)
            }
            // Cannot happen after the rank check of `validate`, kept for robustness.
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                Err(RegionError::Unbounded {
                    rows: k,
                    rank: n - 1,
                    dof: n,
                })
            }
            s => Err(RegionError::Solver(format!("status {s:?}"))),
        }
    }
}

/// The box by LPs. `a`, `lo`, `hi` must have passed `validate`.
///
/// A centrally symmetric region (symmetric bounds, the paper's case) has the maximum of
/// `Δx_j` at the mirror image of the minimum's vertex: the same hyperplanes at their
/// opposite bounds. That vertex is tried first (one n × n solve) and used only with its own
/// certificate, so the result stays exact for any region while an LP is saved whenever the
/// mirror holds (measured on the mix of [`fast_settings`]: 30 % fewer instructions).
pub(super) fn lp_box(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<Vec<[f64; 2]>> {
    let n = a.ncols();
    let mut lps = Lps {
        fast: BoxLp::new(a, lo, hi, fast_settings()?)?,
        strict: None,
    };
    let mut out = vec![[0.0; 2]; n];
    for (j, o) in out.iter_mut().enumerate() {
        let lower = lps.optimum(j, 1.0)?;
        let mirrored = lower.planes.as_deref().and_then(|p| {
            let flipped: Vec<Plane> = p.iter().map(|q| Plane::at(q.row, !q.upper)).collect();
            let v = vertex(a, lo, hi, &flipped)?;
            certify(a, lo, hi, &v, &flipped, j, -1.0).map(|_| v[j])
        });
        let upper = match mirrored {
            Some(v) => v,
            None => lps.optimum(j, -1.0)?.value,
        };
        *o = [lower.value, upper];
    }
    Ok(out)
}

/// One optimum of the box: its value and, when certified, the hyperplanes that certify it.
struct Optimum {
    value: f64,
    planes: Option<Vec<Plane>>,
}

/// The LPs at loose tolerances, and at clarabel's default ones when needed.
struct Lps<'a> {
    fast: BoxLp<'a>,
    strict: Option<BoxLp<'a>>,
}

impl Lps<'_> {
    /// `min sign·Δx_j`, polished and certified.
    fn optimum(&mut self, j: usize, sign: f64) -> Result<Optimum> {
        let (a, lo, hi) = (self.fast.a, self.fast.lo, self.fast.hi);
        if let Ok((x, z)) = self.fast.solve(j, sign) {
            for order in [by_slack(a, lo, hi, &x), by_dual(a, &z)] {
                if let Some(o) = certified_vertex(a, lo, hi, &order, j, sign) {
                    return Ok(o);
                }
            }
        }
        // Rare: the loose answer was too far from the optimum to identify its vertex, or
        // there was none (then the default settings decide the error). Again at clarabel's
        // default settings (a second set-up, built once).
        let strict = match &mut self.strict {
            Some(s) => s,
            None => self
                .strict
                .insert(BoxLp::new(a, lo, hi, strict_settings()?)?),
        };
        let (x, _) = strict.solve(j, sign)?;
        let order = by_slack(a, lo, hi, &x);
        if let Some(o) = certified_vertex(a, lo, hi, &order, j, sign) {
            return Ok(o);
        }
        // No certificate (an ill-conditioned vertex): the vertex if it is not worse than the
        // LP's point up to the LP's accuracy, else the LP's point.
        let v = select(a, &order).and_then(|p| vertex(a, lo, hi, &p));
        let value = match v {
            Some(v)
                if sign * v[j]
                    <= sign * x[j] + 1e-6 * x.norm().max(v.norm()).max(f64::MIN_POSITIVE) =>
            {
                v[j]
            }
            _ => x[j],
        };
        Ok(Optimum {
            value,
            planes: None,
        })
    }
}

/// The vertex of the first `n` independent hyperplanes of `order`, if feasible and
/// certified optimal for `min sign·Δx_j`.
fn certified_vertex(
    a: &DMatrix<f64>,
    lo: &[f64],
    hi: &[f64],
    order: &[Plane],
    j: usize,
    sign: f64,
) -> Option<Optimum> {
    let planes = select(a, order)?;
    let v = vertex(a, lo, hi, &planes)?;
    let planes = certify(a, lo, hi, &v, &planes, j, sign)?;
    Some(Optimum {
        value: v[j],
        planes: Some(planes),
    })
}

/// One bounding hyperplane of the region: row `row` of `A` at its upper (`upper`) or lower
/// bound.
#[derive(Debug, Clone, Copy)]
struct Plane {
    row: usize,
    upper: bool,
}

impl Plane {
    const fn at(row: usize, upper: bool) -> Self {
        Plane { row, upper }
    }
}

/// Hyperplanes ordered by the distance of `x` to them (tightest first).
fn by_slack(a: &DMatrix<f64>, lo: &[f64], hi: &[f64], x: &DVector<f64>) -> Vec<Plane> {
    let mut cand: Vec<(f64, Plane)> = Vec::with_capacity(2 * a.nrows());
    for r in 0..a.nrows() {
        let nr = a.row(r).norm();
        if nr == 0.0 {
            continue;
        }
        let v = a.row(r).dot(&x.transpose());
        cand.push(((v - lo[r]).abs() / nr, Plane::at(r, false)));
        cand.push(((hi[r] - v).abs() / nr, Plane::at(r, true)));
    }
    cand.sort_by(|p, q| p.0.total_cmp(&q.0));
    cand.into_iter().map(|(_, p)| p).collect()
}

/// Hyperplanes ordered by their interior-point dual, largest first (scaled by the row norm,
/// so that scaling a row does not change its rank).
fn by_dual(a: &DMatrix<f64>, z: &[f64]) -> Vec<Plane> {
    let k = a.nrows();
    let mut cand: Vec<(f64, Plane)> = Vec::with_capacity(2 * k);
    for r in 0..k {
        let nr = a.row(r).norm();
        if nr == 0.0 {
            continue;
        }
        cand.push((z[r] * nr, Plane::at(r, true)));
        cand.push((z[k + r] * nr, Plane::at(r, false)));
    }
    cand.sort_by(|p, q| q.0.total_cmp(&p.0));
    cand.into_iter().map(|(_, p)| p).collect()
}

/// The first `n` hyperplanes of `order` on distinct, linearly independent rows.
fn select(a: &DMatrix<f64>, order: &[Plane]) -> Option<Vec<Plane>> {
    let n = a.ncols();
    let mut basis = Basis::new(n);
    let mut chosen: Vec<Plane> = Vec::with_capacity(n);
    for &p in order {
        if chosen.len() == n {
            return Some(chosen);
        }
        if !chosen.iter().any(|c| c.row == p.row) && basis.push(a, p.row) {
            chosen.push(p);
        }
    }
    (chosen.len() == n).then_some(chosen)
}

/// The intersection of `n` independent hyperplanes, if it is a (finite) point of the region.
fn vertex(a: &DMatrix<f64>, lo: &[f64], hi: &[f64], planes: &[Plane]) -> Option<DVector<f64>> {
    let n = a.ncols();
    let sel = DMatrix::from_fn(n, n, |t, c| a[(planes[t].row, c)]);
    let rhs = DVector::from_fn(n, |t, _| {
        let p = planes[t];
        if p.upper { hi[p.row] } else { lo[p.row] }
    });
    let v = sel.lu().solve(&rhs)?;
    (v.iter().all(|c| c.is_finite()) && is_feasible_point(a, lo, hi, &v)).then_some(v)
}

/// Most subsets of the active hyperplanes [`certify`] tries at a degenerate vertex.
const DEGENERATE_SUBSETS: usize = 5_000;

/// Whether the feasible vertex `v` (of the independent hyperplanes `chosen`) minimises
/// `sign·Δx_j`: the KKT conditions `c + Σ μ_t a_t = 0`, `c = sign·e_j`, over hyperplanes active
/// at `v`, with `μ_t ≥ 0` at an upper bound, `μ_t ≤ 0` at a lower bound, any sign for lo = hi.
/// At a degenerate vertex (more than n hyperplanes active) the multipliers of `chosen` may
/// have wrong signs although `v` is optimal; by Carathéodory some n independent active
/// hyperplanes then carry a certificate, so every n-subset of the active rows is tried.
/// Returns the certifying hyperplanes.
fn certify(
    a: &DMatrix<f64>,
    lo: &[f64],
    hi: &[f64],
    v: &DVector<f64>,
    chosen: &[Plane],
    j: usize,
    sign: f64,
) -> Option<Vec<Plane>> {
    let n = a.ncols();
    if multipliers_ok(a, lo, hi, chosen, j, sign) {
        return Some(chosen.to_vec());
    }
    let vn = v.norm();
    let active: Vec<Plane> = (0..a.nrows())
        .filter_map(|r| {
            let val = a.row(r).dot(&v.transpose());
            let tol = super::row_tol(a, r, lo[r], hi[r], vn);
            if (hi[r] - val).abs() <= tol {
                Some(Plane::at(r, true))
            } else if (val - lo[r]).abs() <= tol {
                Some(Plane::at(r, false))
            } else {
                None
            }
        })
        .collect();
    let m = active.len();
    if m <= n {
        return None;
    }
    let mut idx: Vec<usize> = (0..n).collect();
    let mut subset = Vec::with_capacity(n);
    for _ in 0..DEGENERATE_SUBSETS {
        subset.clear();
        subset.extend(idx.iter().map(|&i| active[i]));
        if multipliers_ok(a, lo, hi, &subset, j, sign) {
            return Some(subset);
        }
        if !next_combination(&mut idx, m) {
            return None;
        }
    }
    None
}

/// The multipliers `μ` of `planes` (n of them) solving `c + Σ μ_t a_t = 0` exist and have the
/// signs of an optimum (see [`certify`]).
fn multipliers_ok(
    a: &DMatrix<f64>,
    lo: &[f64],
    hi: &[f64],
    planes: &[Plane],
    j: usize,
    sign: f64,
) -> bool {
    let n = a.ncols();
    let mut basis = Basis::new(n);
    if !planes.iter().all(|p| basis.push(a, p.row)) {
        return false;
    }
    let at = DMatrix::from_fn(n, n, |c, t| a[(planes[t].row, c)]);
    let rhs = DVector::from_fn(n, |i, _| if i == j { -sign } else { 0.0 });
    at.lu().solve(&rhs).is_some_and(|mu| {
        let tol = FEAS_TOL * mu.amax().max(f64::MIN_POSITIVE);
        mu.iter().all(|m| m.is_finite())
            && planes
                .iter()
                .zip(mu.iter())
                .all(|(p, &m)| lo[p.row] == hi[p.row] || if p.upper { m >= -tol } else { m <= tol })
    })
}

/// An orthonormal basis of rows of `A` grown by Gram–Schmidt, to pick linearly independent
/// rows with the rank tolerance of `validate`.
struct Basis(Vec<DVector<f64>>);

impl Basis {
    fn new(n: usize) -> Self {
        Basis(Vec::with_capacity(n))
    }

    /// Add row `r` if it is independent of the rows already in; whether it was.
    fn push(&mut self, a: &DMatrix<f64>, r: usize) -> bool {
        let row = a.row(r).transpose();
        let mut res = row.clone();
        // Twice, for orthogonality to rounding even when the row is nearly dependent.
        for _ in 0..2 {
            for b in &self.0 {
                let d = b.dot(&res);
                res.axpy(-d, b, 1.0);
            }
        }
        let rn = res.norm();
        if rn > RANK_TOL * row.norm() {
            self.0.push(res / rn);
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The square |x| ≤ 1, |y| ≤ 1 cut by −2 ≤ x + y ≤ 2, which touches the corners (1, 1)
    /// and (−1, −1): three planes meet there.
    fn square() -> (DMatrix<f64>, Vec<f64>, Vec<f64>) {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        (a, vec![-1.0, -1.0, -2.0], vec![1.0, 1.0, 2.0])
    }

    const X_LO: Plane = Plane::at(0, false);
    const X_HI: Plane = Plane::at(0, true);
    const Y_LO: Plane = Plane::at(1, false);
    const D_LO: Plane = Plane::at(2, false);

    #[test]
    fn certificate_rejects_a_feasible_vertex_that_is_not_optimal() {
        let (a, lo, hi) = square();
        // (1, −1) is a vertex but the maximum, not the minimum, of x.
        let v = vertex(&a, &lo, &hi, &[X_HI, Y_LO]).unwrap();
        assert_eq!((v[0], v[1]), (1.0, -1.0));
        assert!(certify(&a, &lo, &hi, &v, &[X_HI, Y_LO], 0, 1.0).is_none());
        assert!(certify(&a, &lo, &hi, &v, &[X_HI, Y_LO], 0, -1.0).is_some());
    }

    #[test]
    fn certificate_found_among_the_active_planes_of_a_degenerate_vertex() {
        let (a, lo, hi) = square();
        // min x at (−1, −1): {y ≥ −1, x + y ≥ −2} give multipliers of the wrong sign, the
        // third active plane x ≥ −1 gives a certificate.
        let planes = [Y_LO, D_LO];
        assert!(!multipliers_ok(&a, &lo, &hi, &planes, 0, 1.0));
        let v = vertex(&a, &lo, &hi, &planes).unwrap();
        let cert = certify(&a, &lo, &hi, &v, &planes, 0, 1.0).unwrap();
        assert!(cert.iter().any(|p| p.row == X_LO.row && !p.upper));
        assert_eq!(
            lp_box(&a, &lo, &hi).unwrap(),
            vec![[-1.0, 1.0], [-1.0, 1.0]]
        );
    }

    #[test]
    fn dependent_planes_are_not_selected() {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 1.0, 2.0, 2.0, 1.0, -1.0]);
        let order = [Plane::at(0, true), Plane::at(1, true), Plane::at(2, false)];
        let chosen = select(&a, &order).unwrap();
        assert_eq!(chosen.iter().map(|p| p.row).collect::<Vec<_>>(), vec![0, 2]);
        assert!(select(&a, &order[..2]).is_none());
    }
}
