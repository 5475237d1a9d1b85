//! `atan2` for the hot loop.
//!
//! Every angle of eq. (6) and every angle residual of eq. (19) is an `atan2`; on the 8-cable
//! robot a solve takes about fifty of them, and the C library's (or `libm`'s) `atan2` costs
//! 20–30 ns each on the project machine. This one reduces to `|t| ≤ tan(π/8)` with a single
//! division and evaluates a near-minimax polynomial (Chebyshev fit computed with mpmath at
//! 50 digits, truncation error 5e-18 relative in f64, 3e-9 in f32), so it is within a couple
//! of ulps of the correctly rounded value — checked against the standard library in
//! `tests/trig.rs`.

use nalgebra::{RealField, convert};

/// Coefficients of `P` in `atan(t) = t + t·t²·P(t²)` on `|t| ≤ tan(π/8)`, highest degree
/// first: f64 precision (degree 10 in t²).
const P64: [f64; 11] = [
    -0.019_176_887_119_062_26,
    0.039_231_658_295_587_19,
    -0.050_854_497_379_402_6,
    0.058_581_489_128_022_1,
    -0.066_645_114_473_819_48,
    0.076_921_831_908_260_87,
    -0.090_909_045_781_239_02,
    0.111_111_110_152_563_62,
    -0.142_857_142_846_665_43,
    0.199_999_999_999_955_2,
    -0.333_333_333_333_333_3,
];

/// The same for f32 precision (degree 4 in t²).
const P32: [f64; 5] = [
    -0.064_519_282_081_217_49,
    0.107_437_314_907_910_83,
    -0.142_639_555_979_846_4,
    0.199_995_404_836_489_63,
    -0.333_333_317_611_685_2,
];

/// `c[0] zⁿ + … + c[n]` by Estrin's scheme: pairs `c[k] z + c[k+1]` combined with `z²`,
/// `z⁴`, `z⁸`, so that the chain of dependent multiplications and additions is about 6
/// deep for the degree-10 polynomial instead of Horner's 20 (`docs/performance.md`, Four
/// cables). The coefficients are the same; the rounding differs by an ulp or so of `P`,
/// far below the result's ulp (`P` enters multiplied by `t³ ≤ 0.071`).
#[inline(always)]
fn estrin<T: RealField + Copy, const L: usize>(c: &[f64; L], z: T) -> T {
    let k = |i: usize| convert::<f64, T>(c[L - 1 - i]);
    // a_i = k(i), the coefficient of zⁱ; n = L − 1 is the degree.
    let z2 = z * z;
    let z4 = z2 * z2;
    match L {
        11 => {
            let z8 = z4 * z4;
            let q0 = k(0) + k(1) * z;
            let q1 = k(2) + k(3) * z;
            let q2 = k(4) + k(5) * z;
            let q3 = k(6) + k(7) * z;
            let q4 = k(8) + k(9) * z;
            let r0 = q0 + q1 * z2;
            let r1 = q2 + q3 * z2;
            let r2 = q4 + k(10) * z2;
            (r0 + r1 * z4) + r2 * z8
        }
        5 => {
            let q0 = k(0) + k(1) * z;
            let q1 = k(2) + k(3) * z;
            (q0 + q1 * z2) + k(4) * z4
        }
        _ => {
            let mut p = convert::<f64, T>(c[0]);
            for &a in &c[1..] {
                p = p * z + convert::<f64, T>(a);
            }
            p
        }
    }
}

/// The four-quadrant arctangent of `y/x`, in `[−π, π]`, with the sign conventions of C's
/// `atan2` for finite input (signed zeros included; `atan2(0, 0) = 0`). Infinite input gives
/// NaN (the solver never passes it: non-finite poses and measurements are rejected first).
///
/// Accurate to about 1e-16 relative in f64 and 1e-7 in f32; a scalar type more precise
/// than f64 gets f64 accuracy.
#[inline]
pub fn atan2<T: RealField + Copy>(y: T, x: T) -> T {
    let ax = x.abs();
    let ay = y.abs();
    // t = min/max ∈ [0, 1]; above tan(π/8), atan t = π/4 + atan((t − 1)/(t + 1)), whose
    // argument is (min − max)/(min + max): still one division, and min − max is exact
    // there (Sterbenz: max/2 ≤ min ≤ max).
    let swap = ay > ax;
    let (lo, hi) = if swap { (ax, ay) } else { (ay, ax) };
    let big = lo > convert::<f64, T>(core::f64::consts::SQRT_2 - 1.0) * hi;
    let (n, d) = if big { (lo - hi, lo + hi) } else { (lo, hi) };
    let t = if d == T::zero() { T::zero() } else { n / d };
    let z = t * t;
    let p = if T::default_epsilon() > convert::<f64, T>(1e-10) {
        estrin(&P32, z)
    } else {
        estrin(&P64, z)
    };
    let mut r = t + t * z * p;
    if big {
        r += T::frac_pi_4();
    }
    if swap {
        r = T::frac_pi_2() - r;
    }
    if x.is_sign_negative() {
        r = T::pi() - r;
    }
    if y.is_sign_negative() { -r } else { r }
}
