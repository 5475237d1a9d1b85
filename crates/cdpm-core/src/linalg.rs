//! `LDLᵀ` factorisation, solve and inverse of the small `N × N` normal matrix.
//!
//! nalgebra's `Cholesky` is written for any dimension; these are loops over a constant `N`
//! (2, 3 or 6), and the factorisation is straight-line code for the rigid body's `N = 6`
//! (the compiler leaves its triangular loops rolled there), which matters on the solver's
//! hot path. The factor is `a = L₁ D L₁ᵀ` (`L₁` unit lower triangular, `D` diagonal; the
//! Cholesky factor is `L₁ D^½`) rather than Cholesky's: no square roots, each pivot waits
//! for one division, and the substitutions' chains hold no division either
//! (`docs/performance.md`, Four cables). `tests/normal.rs` checks the steps and covariances
//! they give against nalgebra's inverse; the tests below compare the factor (as `L₁ D^½`),
//! the solve and the inverse with nalgebra's `Cholesky`.

use nalgebra::{RealField, SMatrix, SVector};

/// Writes into `l` the factor `a = L₁ D L₁ᵀ` of a symmetric positive-definite `a` (only
/// its lower triangle is read): `L₁` below the diagonal (its unit diagonal implied) and
/// `D⁻¹` on it. Returns false when a pivot is not positive (or is NaN), infinite, or so
/// small that its reciprocal overflows: the matrix is singular or indefinite to working
/// precision, or not finite. Only the lower
/// triangle of `l` is written, and only it is read by [`solve`] and [`inverse`]: the factor
/// goes into a buffer the solver keeps, so that no iteration zeroes or moves a matrix.
#[inline]
pub(crate) fn ldl<T: RealField + Copy, const N: usize>(
    a: &SMatrix<T, N, N>,
    l: &mut SMatrix<T, N, N>,
) -> bool {
    if let (Ok(a6), Ok(l6)) = (
        <&[T; 36]>::try_from(a.as_slice()),
        <&mut [T; 36]>::try_from(l.as_mut_slice()),
    ) {
        return ldl6(a6, l6);
    }
    ldl_loops(a, l)
}

/// [`ldl`] as loops, for any `N`: column `j` is `s_ij = a_ij − Σ_k u_ik s_jk` with
/// `u_ik = s_ik / d_k` (`L₁`'s entries) and the pivot `d_j = s_jj`.
#[inline]
fn ldl_loops<T: RealField + Copy, const N: usize>(
    a: &SMatrix<T, N, N>,
    l: &mut SMatrix<T, N, N>,
) -> bool {
    // `s` holds the columns before their division by the pivot; `l` gets `u` and `1/d`.
    let mut s = SMatrix::<T, N, N>::zeros();
    let mut sum = T::zero();
    for j in 0..N {
        for i in j..N {
            let mut v = a[(i, j)];
            for k in 0..j {
                v -= l[(i, k)] * s[(j, k)];
            }
            s[(i, j)] = v;
        }
        let d = s[(j, j)];
        if !d.is_finite() || d <= T::zero() {
            return false;
        }
        let r = d.recip();
        sum += r;
        l[(j, j)] = r;
        for i in j + 1..N {
            l[(i, j)] = s[(i, j)] * r;
        }
    }
    sum.is_finite()
}

/// [`ldl`] of a 6 × 6 matrix (column-major), written out: the same operations in the
/// same order as [`ldl_loops`], so the same factor to the last bit, and the same
/// matrices refused — a pivot that is not positive (or NaN) at once, an infinite one by
/// the smallest reciprocal at the end and an overflowing reciprocal by their sum, two
/// tests instead of twelve. The rolled loops and their
/// per-pivot `is_finite` cost the four-cable fused warm solve (two factorisations) about
/// 600 more instructions (`docs/performance.md`, Four cables).
// `!(d > 0)` on purpose: a NaN pivot must fail the test too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
#[inline(always)]
fn ldl6<T: RealField + Copy>(a: &[T; 36], l: &mut [T; 36]) -> bool {
    let zero = T::zero();
    let d0 = a[0];
    let s10 = a[1];
    let s20 = a[2];
    let s30 = a[3];
    let s40 = a[4];
    let s50 = a[5];
    if !(d0 > zero) {
        return false;
    }
    let r0 = d0.recip();
    let u10 = s10 * r0;
    let u20 = s20 * r0;
    let u30 = s30 * r0;
    let u40 = s40 * r0;
    let u50 = s50 * r0;
    let mut d1 = a[7];
    d1 -= u10 * s10;
    let mut s21 = a[8];
    s21 -= u20 * s10;
    let mut s31 = a[9];
    s31 -= u30 * s10;
    let mut s41 = a[10];
    s41 -= u40 * s10;
    let mut s51 = a[11];
    s51 -= u50 * s10;
    if !(d1 > zero) {
        return false;
    }
    let r1 = d1.recip();
    let u21 = s21 * r1;
    let u31 = s31 * r1;
    let u41 = s41 * r1;
    let u51 = s51 * r1;
    let mut d2 = a[14];
    d2 -= u20 * s20;
    d2 -= u21 * s21;
    let mut s32 = a[15];
    s32 -= u30 * s20;
    s32 -= u31 * s21;
    let mut s42 = a[16];
    s42 -= u40 * s20;
    s42 -= u41 * s21;
    let mut s52 = a[17];
    s52 -= u50 * s20;
    s52 -= u51 * s21;
    if !(d2 > zero) {
        return false;
    }
    let r2 = d2.recip();
    let u32 = s32 * r2;
    let u42 = s42 * r2;
    let u52 = s52 * r2;
    let mut d3 = a[21];
    d3 -= u30 * s30;
    d3 -= u31 * s31;
    d3 -= u32 * s32;
    let mut s43 = a[22];
    s43 -= u40 * s30;
    s43 -= u41 * s31;
    s43 -= u42 * s32;
    let mut s53 = a[23];
    s53 -= u50 * s30;
    s53 -= u51 * s31;
    s53 -= u52 * s32;
    if !(d3 > zero) {
        return false;
    }
    let r3 = d3.recip();
    let u43 = s43 * r3;
    let u53 = s53 * r3;
    let mut d4 = a[28];
    d4 -= u40 * s40;
    d4 -= u41 * s41;
    d4 -= u42 * s42;
    d4 -= u43 * s43;
    let mut s54 = a[29];
    s54 -= u50 * s40;
    s54 -= u51 * s41;
    s54 -= u52 * s42;
    s54 -= u53 * s43;
    if !(d4 > zero) {
        return false;
    }
    let r4 = d4.recip();
    let u54 = s54 * r4;
    let mut d5 = a[35];
    d5 -= u50 * s50;
    d5 -= u51 * s51;
    d5 -= u52 * s52;
    d5 -= u53 * s53;
    d5 -= u54 * s54;
    if !(d5 > zero) {
        return false;
    }
    let r5 = d5.recip();
    // A pivot of +∞ (only from an infinite diagonal entry) has the reciprocal 0; one
    // whose reciprocal overflows (subnormal) is singular to working precision.
    if !(r0.min(r1).min(r2).min(r3).min(r4).min(r5) > zero)
        || !(r0 + r1 + r2 + r3 + r4 + r5).is_finite()
    {
        return false;
    }
    l[0] = r0;
    l[1] = u10;
    l[2] = u20;
    l[3] = u30;
    l[4] = u40;
    l[5] = u50;
    l[7] = r1;
    l[8] = u21;
    l[9] = u31;
    l[10] = u41;
    l[11] = u51;
    l[14] = r2;
    l[15] = u32;
    l[16] = u42;
    l[17] = u52;
    l[21] = r3;
    l[22] = u43;
    l[23] = u53;
    l[28] = r4;
    l[29] = u54;
    l[35] = r5;
    true
}

/// `x` with `L₁ D L₁ᵀ x = b`: `L₁ z = b`, then `L₁ᵀ x = D⁻¹ z`. With the unit diagonal the
/// substitutions' chains hold a multiplication and a subtraction per row.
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
        y[i] = s;
    }
    for i in 0..N {
        y[i] *= l[(i, i)];
    }
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s -= l[(k, i)] * y[k];
        }
        y[i] = s;
    }
    y
}

/// `(L₁ D L₁ᵀ)⁻¹ = L₁⁻ᵀ D⁻¹ L₁⁻¹`.
#[inline(always)]
pub(crate) fn inverse<T: RealField + Copy, const N: usize>(
    l: &SMatrix<T, N, N>,
) -> SMatrix<T, N, N> {
    // L₁⁻¹, unit lower triangular, column by column.
    let mut li = SMatrix::<T, N, N>::identity();
    for j in 0..N {
        for i in j + 1..N {
            let mut s = -l[(i, j)];
            for k in j + 1..i {
                s -= l[(i, k)] * li[(k, j)];
            }
            li[(i, j)] = s;
        }
    }
    // (L₁⁻¹)ᵀ D⁻¹ L₁⁻¹, symmetric.
    let mut out = SMatrix::<T, N, N>::zeros();
    for c in 0..N {
        for r in c..N {
            let mut s = T::zero();
            for k in r..N {
                s += li[(k, r)] * l[(k, k)] * li[(k, c)];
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

    use super::{inverse, ldl, ldl_loops, solve};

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

    /// The factor (as the Cholesky factor `L₁ D^½`), the solve and the inverse against
    /// nalgebra's `Cholesky`, to ~1e-12 relative (scaled by the condition number), and the
    /// written-out 6 × 6 factor equal to the loops' to the last bit.
    fn check<const N: usize>(seed: u64) {
        let mut noise = Noise(seed);
        for _ in 0..500 {
            let a = spd::<N>(&mut noise);
            let b = SVector::<f64, N>::from_fn(|_, _| noise.signed());
            let mut l = SMatrix::zeros();
            assert!(ldl(&a, &mut l));
            let mut loops = SMatrix::zeros();
            assert!(ldl_loops(&a, &mut loops));
            assert_eq!(l.lower_triangle(), loops.lower_triangle());
            let reference = Cholesky::new(a).expect("positive definite");
            let lr = reference.l();
            // The Cholesky factor L₁ D^½ from ours.
            let chol = SMatrix::<f64, N, N>::from_fn(|i, j| match i.cmp(&j) {
                core::cmp::Ordering::Less => 0.0,
                core::cmp::Ordering::Equal => l[(j, j)].recip().sqrt(),
                core::cmp::Ordering::Greater => l[(i, j)] * l[(j, j)].recip().sqrt(),
            });
            assert!((chol - lr).norm() <= 1e-12 * lr.norm());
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
                let ours = ldl(&a, &mut l);
                assert_eq!(ours, ldl_loops(&a, &mut loops), "pivot {k}, {bad}");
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

    /// A pivot so small that its reciprocal overflows is refused, at every position (the
    /// matrix is singular to working precision; nalgebra's factor would hold a pivot of
    /// 1e-155).
    #[test]
    fn subnormal_pivot_is_refused() {
        for k in 0..6 {
            let mut a = SMatrix::<f64, 6, 6>::identity();
            a[(k, k)] = 1e-310;
            let (mut l, mut loops) = (SMatrix::zeros(), SMatrix::zeros());
            assert!(!ldl(&a, &mut l), "pivot {k}");
            assert!(!ldl_loops(&a, &mut loops), "pivot {k}");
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
                assert!(!ldl(&a, &mut l), "({r}, {c}) = {bad}");
                assert!(!ldl_loops(&a, &mut loops), "({r}, {c}) = {bad}");
            }
        }
    }
}
