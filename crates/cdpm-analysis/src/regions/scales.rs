//! Bounds of any scale for the LPs of [`super::error_box_lp`].
//!
//! Clarabel's tolerances are absolute (1e-6 to 1e-8), so LPs whose bounds are all far below
//! them (a length bound of 1e-20 m) return round-off instead of a box. The region scales with
//! its bounds, `{lo ≤ A Δx ≤ hi} = s · {lo/s ≤ A Δx ≤ hi/s}`, so the LPs are solved with the
//! bounds divided by the largest one and the box is multiplied back: exact for any common
//! scale.
//!
//! Rows whose slabs are narrower than [`SCALE_RATIO`] times the widest cannot be resolved in
//! the same LP. When those rows alone bound the region and every other row contains their
//! box, the others are redundant and the box is that of the narrow rows (computed the same
//! way, so narrow rows of several scales are handled in turn). Otherwise the bounds are
//! refused with [`RegionError::BoundScales`] rather than answered with round-off.

use nalgebra::DMatrix;

use super::{FEAS_TOL, RegionError, Result, lp, rank};

/// Slabs narrower than this fraction of the widest one are not resolved in the same LP
/// (clarabel's default tolerances are 1e-8 relative to the widest).
pub(super) const SCALE_RATIO: f64 = 1e-9;

/// The bounding box by the LPs, for rows whose bounds may differ in scale (see the module).
pub(super) fn lp_box(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<Vec<[f64; 2]>> {
    let k = a.nrows();
    // The half-width scale of each row's slab in pose coordinates; rows of zeros bound nothing.
    let width: Vec<f64> = (0..k)
        .map(|r| {
            let norm = a.row(r).norm();
            if norm == 0.0 {
                f64::INFINITY
            } else {
                lo[r].abs().max(hi[r].abs()) / norm
            }
        })
        .collect();
    let widest = width
        .iter()
        .copied()
        .filter(|w| w.is_finite())
        .fold(0.0, f64::max);
    let narrow: Vec<usize> = (0..k)
        .filter(|&r| width[r] < SCALE_RATIO * widest)
        .collect();
    let sub = DMatrix::from_fn(narrow.len(), a.ncols(), |i, c| a[(narrow[i], c)]);
    let sub_rank = if narrow.is_empty() { 0 } else { rank(&sub) };
    // Exact equalities (zero bounds) beside wider rows are fine for the LPs as they are.
    let only_zeros = narrow.iter().all(|&r| width[r] == 0.0);
    if narrow.is_empty() || (only_zeros && sub_rank < a.ncols()) {
        return scaled(a, lo, hi);
    }
    let refuse = || {
        let smallest = narrow
            .iter()
            .map(|&r| width[r])
            .fold(f64::INFINITY, f64::min);
        RegionError::BoundScales {
            ratio: smallest / widest,
            limit: SCALE_RATIO,
        }
    };
    if sub_rank < a.ncols() {
        return Err(refuse());
    }
    let pick = |v: &[f64]| narrow.iter().map(|&r| v[r]).collect::<Vec<f64>>();
    let bx = lp_box(&sub, &pick(lo), &pick(hi))?;
    let redundant = (0..k)
        .filter(|r| !narrow.contains(r))
        .all(|r| contains(a, lo[r], hi[r], r, &bx));
    if redundant { Ok(bx) } else { Err(refuse()) }
}

/// The LPs with the bounds divided by their largest magnitude, and the box multiplied back.
fn scaled(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Result<Vec<[f64; 2]>> {
    let s = lo.iter().chain(hi).fold(0.0_f64, |m, v| m.max(v.abs()));
    if s == 0.0 || s == 1.0 {
        return lp::lp_box(a, lo, hi);
    }
    let div = |v: &[f64]| v.iter().map(|x| x / s).collect::<Vec<f64>>();
    let bx = lp::lp_box(a, &div(lo), &div(hi))?;
    Ok(bx.into_iter().map(|[l, h]| [l * s, h * s]).collect())
}

/// Whether row `r`'s slab `[lo, hi]` contains `a_r · Δx` for every `Δx` of the box.
fn contains(a: &DMatrix<f64>, lo: f64, hi: f64, r: usize, bx: &[[f64; 2]]) -> bool {
    let (mut min, mut max) = (0.0, 0.0);
    for (c, [l, h]) in bx.iter().enumerate() {
        let v = a[(r, c)];
        min += (v * l).min(v * h);
        max += (v * l).max(v * h);
    }
    let tol = FEAS_TOL * lo.abs().max(hi.abs());
    min >= lo - tol && max <= hi + tol
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square's rows with bound `b`, plus a diagonal row with bound `d`.
    fn rows(b: f64, d: f64) -> (DMatrix<f64>, Vec<f64>, Vec<f64>) {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        (a, vec![-b, -b, -d], vec![b, b, d])
    }

    #[test]
    fn a_common_tiny_scale_is_exact() {
        for b in [1e-178, 1e-30, 1e-12, 1.0, 1e40] {
            let (a, lo, hi) = rows(b, 1.5 * b);
            let bx = lp_box(&a, &lo, &hi).unwrap();
            for [l, h] in bx {
                assert!(
                    (l + b).abs() <= 1e-9 * b && (h - b).abs() <= 1e-9 * b,
                    "{b}: {l} {h}"
                );
            }
        }
    }

    #[test]
    fn wide_rows_around_a_narrow_box_are_dropped() {
        let (a, lo, hi) = rows(1e-178, 0.01);
        let bx = lp_box(&a, &lo, &hi).unwrap();
        assert_eq!(bx, vec![[-1e-178, 1e-178]; 2]);
    }

    #[test]
    fn narrow_rows_that_do_not_bound_the_region_are_refused() {
        // Narrow in x only: y is bounded by the wide rows, which the LP cannot resolve with it.
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let (lo, hi) = (vec![-1e-178, -1.0, -1.0], vec![1e-178, 1.0, 1.0]);
        let e = lp_box(&a, &lo, &hi).unwrap_err();
        assert!(matches!(e, RegionError::BoundScales { .. }), "{e}");
    }

    #[test]
    fn a_narrow_box_cut_by_a_wide_row_is_refused() {
        // The wide row's slab [0.5, 1] misses the narrow box around 0: not redundant.
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let (lo, hi) = (vec![-1e-178, -1e-178, 0.5], vec![1e-178, 1e-178, 1.0]);
        assert!(matches!(
            lp_box(&a, &lo, &hi),
            Err(RegionError::BoundScales { .. })
        ));
    }

    #[test]
    fn exact_equalities_beside_wide_rows_go_to_the_lps() {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let (lo, hi) = (vec![0.0, -1.0, -1.5], vec![0.0, 1.0, 1.5]);
        let bx = lp_box(&a, &lo, &hi).unwrap();
        assert!(bx[0][0].abs() < 1e-9 && bx[0][1].abs() < 1e-9, "{bx:?}");
        assert!(
            (bx[1][0] + 1.0).abs() < 1e-9 && (bx[1][1] - 1.0).abs() < 1e-9,
            "{bx:?}"
        );
    }
}
