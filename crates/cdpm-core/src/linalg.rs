//! Cholesky factorisation, solve and inverse of the small `N × N` normal matrix.
//!
//! nalgebra's `Cholesky` is written for any dimension; these loops over a constant `N`
//! (2, 3 or 6) unroll completely, which matters on the solver's hot path.
//! `tests/normal.rs` checks the steps and covariances they give against nalgebra's inverse.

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
