//! Quantiles of the χ² distribution, for telling a minimum that fits the measurements to
//! their σ from one that does not (conventions: Estimation).

use nalgebra::{RealField, convert};

/// The standard normal quantile `Φ⁻¹(p)` for `p` in (0, 1), by Acklam's rational
/// approximation (relative error below 1.2e-9); ±∞ at 0 and 1, NaN outside.
pub fn normal_quantile<T: RealField + Copy>(p: T) -> T {
    let c = |x: f64| convert::<f64, T>(x);
    if !(p >= T::zero() && p <= T::one()) {
        return T::zero() / T::zero();
    }
    if p == T::zero() {
        return -T::one() / T::zero();
    }
    if p == T::one() {
        return T::one() / T::zero();
    }
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let low = c(0.024_25);
    let tail = |q: T| {
        (((((c(C[0]) * q + c(C[1])) * q + c(C[2])) * q + c(C[3])) * q + c(C[4])) * q + c(C[5]))
            / ((((c(D[0]) * q + c(D[1])) * q + c(D[2])) * q + c(D[3])) * q + T::one())
    };
    if p < low {
        tail((-(p.ln() + p.ln())).sqrt())
    } else if p > T::one() - low {
        -tail((-((T::one() - p).ln() * c(2.0))).sqrt())
    } else {
        let q = p - c(0.5);
        let r = q * q;
        (((((c(A[0]) * r + c(A[1])) * r + c(A[2])) * r + c(A[3])) * r + c(A[4])) * r + c(A[5])) * q
            / (((((c(B[0]) * r + c(B[1])) * r + c(B[2])) * r + c(B[3])) * r + c(B[4])) * r
                + T::one())
    }
}

/// The `p`-quantile of χ² with `dof` degrees of freedom: the value a χ²(dof) variable stays
/// below with probability `p`. Exact for 2 degrees of freedom and to 3e-9 for 1; from 3 on the
/// Wilson–Hilferty cube-root approximation, which for `p` ∈ [0.9, 0.9999] is within 3.5 %
/// of the exact quantile at 3 degrees of freedom, 1.2 % from 10 and 0.4 % from 30
/// (checked against SciPy). 0 for 0 degrees of freedom.
pub fn chi2_quantile<T: RealField + Copy>(dof: usize, p: T) -> T {
    let two = convert::<f64, T>(2.0);
    match dof {
        0 => T::zero(),
        // χ²(1) is the square of a standard normal.
        1 => {
            let z = normal_quantile((T::one() + p) / two);
            z * z
        }
        // χ²(2) is exponential with mean 2.
        2 => -two * (T::one() - p).ln(),
        k => {
            let k = convert::<f64, T>(k as f64);
            let a = two / (convert::<f64, T>(9.0) * k);
            let t = T::one() - a + normal_quantile(p) * a.sqrt();
            k * t * t * t
        }
    }
}
