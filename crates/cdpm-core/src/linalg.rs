//! Cholesky factorisation, solve and inverse of the small `N × N` normal matrix.
//!
//! nalgebra's `Cholesky` is written for any dimension; these are loops over a constant `N`
//! (2, 3 or 6), and the factorisation is straight-line code for the rigid body's `N = 6`
//! (the compiler leaves its triangular loops rolled there), which matters on the solver's
//! hot path. `tests/normal.rs` checks the steps and covariances they give against
//! nalgebra's inverse; the tests below compare the factor and the solve with nalgebra's
//! `Cholesky`.

use nalgebra::{RealField, SMatrix, SVector};

/// Writes into `l` the lower-triangular `L` with `L Lᵀ = a` for a symmetric
/// positive-definite `a` (only its lower triangle is read), and returns false when a pivot
/// is not positive (or is NaN): the matrix is singular or indefinite to working precision.
/// Only the lower triangle of `l` is written, and only it is read by [`solve`] and
/// [`inverse`]: the factor goes into a buffer the solver keeps, so that no iteration
/// zeroes or moves a matrix.
#[inline]
pub(crate) fn cholesky<T: RealField + Copy, const N: usize>(
    a: &SMatrix<T, N, N>,
    l: &mut SMatrix<T, N, N>,
) -> bool {
    if let (Ok(a6), Ok(l6)) = (
        <&[T; 36]>::try_from(a.as_slice()),
        <&mut [T; 36]>::try_from(l.as_mut_slice()),
    ) {
        return cholesky6(a6, l6);
    }
    cholesky_loops(a, l)
}

/// [`cholesky`] as loops, for any `N`.
#[inline]
fn cholesky_loops<T: RealField + Copy, const N: usize>(
    a: &SMatrix<T, N, N>,
    l: &mut SMatrix<T, N, N>,
) -> bool {
    for j in 0..N {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !d.is_finite() || d <= T::zero() {
            return false;
        }
        let ljj = d.sqrt();
        l[(j, j)] = ljj;
        let inv = ljj.recip();
        for i in j + 1..N {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s * inv;
        }
    }
    true
}

/// [`cholesky`] of a 6 × 6 matrix (column-major), written out: the same operations in the
/// same order as [`cholesky_loops`], so the same factor to the last bit, and the same
/// matrices refused — a pivot that is not positive (or NaN) at once, an infinite one by
/// the diagonal's sum at the end, one test instead of six. The rolled loops and their
/// per-pivot `is_finite` cost the four-cable fused warm solve (two factorisations) about
/// 600 more instructions (`docs/performance.md`, Four cables). Written out, the solve and
/// the inverse were no cheaper than their loops.
// `!(d > 0)` on purpose: a NaN pivot must fail the test too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
#[inline(always)]
fn cholesky6<T: RealField + Copy>(a: &[T; 36], l: &mut [T; 36]) -> bool {
    let zero = T::zero();
    let d = a[0];
    if !(d > zero) {
        return false;
    }
    let l00 = d.sqrt();
    let inv = l00.recip();
    let l10 = a[1] * inv;
    let l20 = a[2] * inv;
    let l30 = a[3] * inv;
    let l40 = a[4] * inv;
    let l50 = a[5] * inv;
    let mut d = a[7];
    d -= l10 * l10;
    if !(d > zero) {
        return false;
    }
    let l11 = d.sqrt();
    let inv = l11.recip();
    let mut s = a[8];
    s -= l20 * l10;
    let l21 = s * inv;
    let mut s = a[9];
    s -= l30 * l10;
    let l31 = s * inv;
    let mut s = a[10];
    s -= l40 * l10;
    let l41 = s * inv;
    let mut s = a[11];
    s -= l50 * l10;
    let l51 = s * inv;
    let mut d = a[14];
    d -= l20 * l20;
    d -= l21 * l21;
    if !(d > zero) {
        return false;
    }
    let l22 = d.sqrt();
    let inv = l22.recip();
    let mut s = a[15];
    s -= l30 * l20;
    s -= l31 * l21;
    let l32 = s * inv;
    let mut s = a[16];
    s -= l40 * l20;
    s -= l41 * l21;
    let l42 = s * inv;
    let mut s = a[17];
    s -= l50 * l20;
    s -= l51 * l21;
    let l52 = s * inv;
    let mut d = a[21];
    d -= l30 * l30;
    d -= l31 * l31;
    d -= l32 * l32;
    if !(d > zero) {
        return false;
    }
    let l33 = d.sqrt();
    let inv = l33.recip();
    let mut s = a[22];
    s -= l40 * l30;
    s -= l41 * l31;
    s -= l42 * l32;
    let l43 = s * inv;
    let mut s = a[23];
    s -= l50 * l30;
    s -= l51 * l31;
    s -= l52 * l32;
    let l53 = s * inv;
    let mut d = a[28];
    d -= l40 * l40;
    d -= l41 * l41;
    d -= l42 * l42;
    d -= l43 * l43;
    if !(d > zero) {
        return false;
    }
    let l44 = d.sqrt();
    let inv = l44.recip();
    let mut s = a[29];
    s -= l50 * l40;
    s -= l51 * l41;
    s -= l52 * l42;
    s -= l53 * l43;
    let l54 = s * inv;
    let mut d = a[35];
    d -= l50 * l50;
    d -= l51 * l51;
    d -= l52 * l52;
    d -= l53 * l53;
    d -= l54 * l54;
    if !(d > zero) {
        return false;
    }
    let l55 = d.sqrt();
    // A pivot of +∞ (only from an infinite diagonal entry) leaves an infinite diagonal in
    // the factor; finite pivots are at most √(f64::MAX) each, so the sum stays finite.
    if !(l00 + l11 + l22 + l33 + l44 + l55).is_finite() {
        return false;
    }
    l[0] = l00;
    l[1] = l10;
    l[2] = l20;
    l[3] = l30;
    l[4] = l40;
    l[5] = l50;
    l[7] = l11;
    l[8] = l21;
    l[9] = l31;
    l[10] = l41;
    l[11] = l51;
    l[14] = l22;
    l[15] = l32;
    l[16] = l42;
    l[17] = l52;
    l[21] = l33;
    l[22] = l43;
    l[23] = l53;
    l[28] = l44;
    l[29] = l54;
    l[35] = l55;
    true
}

/// `x` with `L Lᵀ x = b`.
#[inline]
pub(crate) fn solve<T: RealField + Copy, const N: usize>(
    l: &SMatrix<T, N, N>,
    b: &SVector<T, N>,
) -> SVector<T, N> {
    let mut y = *b;
    for i in 0..N {
        let mut s = y[i];
        for k in 0..i {
            s -= l[(i, k)] * y[k];
        }
        y[i] = s / l[(i, i)];
    }
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s -= l[(k, i)] * y[k];
        }
        y[i] = s / l[(i, i)];
    }
    y
}

/// `(L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹`.
#[inline(always)]
pub(crate) fn inverse<T: RealField + Copy, const N: usize>(
    l: &SMatrix<T, N, N>,
) -> SMatrix<T, N, N> {
    // L⁻¹, lower triangular, column by column.
    let mut li = SMatrix::<T, N, N>::zeros();
    for j in 0..N {
        li[(j, j)] = l[(j, j)].recip();
        for i in j + 1..N {
            let mut s = T::zero();
            for k in j..i {
                s -= l[(i, k)] * li[(k, j)];
            }
            li[(i, j)] = s / l[(i, i)];
        }
    }
    // (L⁻¹)ᵀ L⁻¹, symmetric.
    let mut out = SMatrix::<T, N, N>::zeros();
    for c in 0..N {
        for r in c..N {
            let mut s = T::zero();
            for k in r..N {
                s += li[(k, r)] * li[(k, c)];
            }
            out[(r, c)] = s;
            out[(c, r)] = s;
        }
    }
    out
}

#[cfg(test)]
#[path = "../tests/support/rng.rs"]
mod test_rng;

#[cfg(test)]
mod tests {
    use nalgebra::{Cholesky, SMatrix, SVector};

    use super::{cholesky, cholesky_loops, inverse, solve};

    // Deterministic random matrices.
    use super::test_rng::Xorshift as Noise;

    /// `B Bᵀ + ε 1` with entries of `B` spread over several orders of magnitude: symmetric
    /// positive definite, condition up to about 1e8.
    fn spd<const N: usize>(noise: &mut Noise) -> SMatrix<f64, N, N> {
        let b = SMatrix::<f64, N, N>::from_fn(|i, _| {
            noise.signed() * 10f64.powf(2.0 * (i as f64 / N as f64) - 1.0)
        });
        b * b.transpose() + SMatrix::identity() * 1e-6
    }

    /// The factor, the solve and the inverse against nalgebra's `Cholesky`, to ~1e-12
    /// relative (scaled by the condition number), and the written-out 6 × 6 factor equal to
    /// the loops' to the last bit.
    fn check<const N: usize>(seed: u64) {
        let mut noise = Noise(seed);
        for _ in 0..500 {
            let a = spd::<N>(&mut noise);
            let b = SVector::<f64, N>::from_fn(|_, _| noise.signed());
            let mut l = SMatrix::zeros();
            assert!(cholesky(&a, &mut l));
            let mut loops = SMatrix::zeros();
            assert!(cholesky_loops(&a, &mut loops));
            assert_eq!(l.lower_triangle(), loops.lower_triangle());
            let reference = Cholesky::new(a).expect("positive definite");
            let lr = reference.l();
            assert!((l.lower_triangle() - lr).norm() <= 1e-12 * lr.norm());
            let ainv = reference.inverse();
            let cond = a.norm() * ainv.norm();
            let tolerance = 1e-14 * cond;
            let x = solve(&l, &b);
            let xr = reference.solve(&b);
            assert!(
                (x - xr).norm() <= tolerance * xr.norm(),
                "solve, cond {cond:e}"
            );
            assert!((inverse(&l) - ainv).norm() <= tolerance * ainv.norm());
        }
    }

    #[test]
    fn six_by_six_matches_nalgebra() {
        check::<6>(0x9E37_79B9_7F4A_7C15);
    }

    #[test]
    fn three_by_three_matches_nalgebra() {
        check::<3>(0x2545_F491_4F6C_DD1D);
    }

    /// Matrices that are not positive definite are refused, as nalgebra refuses them:
    /// indefinite, singular, with a negative or NaN pivot at every position.
    #[test]
    fn not_positive_definite_is_refused_like_nalgebra() {
        let mut noise = Noise(0xD1B5_4A32_D192_ED03);
        for k in 0..6 {
            for bad in [-1.0, 0.0, f64::NAN, f64::INFINITY] {
                let mut a = spd::<6>(&mut noise);
                if bad == 0.0 {
                    // Singular: row and column k copies of row and column 0 (k > 0), or
                    // zero (k = 0).
                    for j in 0..6 {
                        a[(k, j)] = if k > 0 { a[(0, j)] } else { 0.0 };
                        a[(j, k)] = a[(k, j)];
                    }
                    a[(k, k)] = if k > 0 { a[(0, 0)] } else { 0.0 };
                } else {
                    // A negative, NaN or infinite diagonal entry at k.
                    a[(k, k)] = bad * a.fixed_view::<1, 6>(k, 0).norm();
                }
                let mut l = SMatrix::zeros();
                let mut loops = SMatrix::zeros();
                let ours = cholesky(&a, &mut l);
                assert_eq!(ours, cholesky_loops(&a, &mut loops), "pivot {k}, {bad}");
                assert!(!ours, "pivot {k}, {bad}: accepted {a}");
                let finite = a.iter().all(|x| x.is_finite());
                if finite {
                    assert!(
                        Cholesky::new(a).is_none(),
                        "pivot {k}, {bad}: nalgebra accepts"
                    );
                }
            }
        }
    }

    /// A NaN or infinite entry off the diagonal is refused too (it reaches a later pivot).
    #[test]
    fn non_finite_off_diagonal_is_refused() {
        let mut noise = Noise(0x94D0_49BB_1331_11EB);
        for (r, c) in [(1, 0), (5, 0), (5, 4), (3, 2)] {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut a = spd::<6>(&mut noise);
                a[(r, c)] = bad;
                a[(c, r)] = bad;
                let (mut l, mut loops) = (SMatrix::zeros(), SMatrix::zeros());
                assert!(!cholesky(&a, &mut l), "({r}, {c}) = {bad}");
                assert!(!cholesky_loops(&a, &mut loops), "({r}, {c}) = {bad}");
            }
        }
    }
}
