//! The core's polynomial `atan2` against the standard library's, in f64 and f32: every
//! quadrant, both reduction branches, signed zeros, and the extremes of magnitude.

use cdpm_core::atan2;
use proptest::prelude::*;

/// Error in units of the result's ulp (with a floor for results near zero).
fn ulps64(got: f64, want: f64) -> f64 {
    (got - want).abs() / (want.abs().max(f64::MIN_POSITIVE) * f64::EPSILON)
}

fn ulps32(got: f32, want: f64) -> f64 {
    (got as f64 - want).abs() / (want.abs().max(f32::MIN_POSITIVE as f64) * f32::EPSILON as f64)
}

#[test]
fn special_values_follow_c() {
    for (y, x) in [
        (0.0, 1.0),
        (-0.0, 1.0),
        (0.0, -1.0),
        (-0.0, -1.0),
        (0.0, 0.0),
        (-0.0, 0.0),
        (0.0, -0.0),
        (-0.0, -0.0),
        (1.0, 0.0),
        (-1.0, 0.0),
        (1.0, 1.0),
        (-1.0, -1.0),
        (1e-300, 1.0),
        (1.0, 1e-300),
        (1e300, -1e300),
    ] {
        let (got, want) = (atan2(y, x), f64::atan2(y, x));
        assert!(
            ulps64(got, want) <= 2.0,
            "atan2({y}, {x}) = {got}, std {want}"
        );
        assert_eq!(
            got.is_sign_negative(),
            want.is_sign_negative(),
            "sign of atan2({y}, {x})"
        );
    }
    assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]

    #[test]
    fn f64_within_two_ulps(y in -1e3..1e3f64, x in -1e3..1e3f64, scale in -30i32..30) {
        let s = 10f64.powi(scale);
        let (y, x) = (y * s, x);
        prop_assert!(ulps64(atan2(y, x), y.atan2(x)) <= 2.0, "atan2({}, {})", y, x);
    }

    #[test]
    fn f32_within_two_ulps(y in -1e3..1e3f32, x in -1e3..1e3f32) {
        let want = (y as f64).atan2(x as f64);
        prop_assert!(ulps32(atan2(y, x), want) <= 2.0, "atan2({}, {})", y, x);
    }

    #[test]
    fn near_the_reduction_boundary(t in 0.40..0.43f64, x in 0.1..10.0f64) {
        // Around tan(π/8), where the branch switches.
        let y = t * x;
        prop_assert!(ulps64(atan2(y, x), y.atan2(x)) <= 2.0);
    }
}
