//! The rule that flags a measurement as an outlier: one home for `fuse`'s diagnostics
//! (`outlier`, the per-cable flags) and the 3-D scene's cable colours, which turn red where
//! the flag is raised.

/// A sample's measurement is flagged (`outlier` in the diagnostics) when its normalised
/// residual `w (z − h(x))` exceeds this in magnitude: with σ the real noise, a 5σ residual
/// happens about once in 1.7 million measurements.
pub const OUTLIER_THRESHOLD: f64 = 5.0;

/// Whether a normalised residual is flagged.
pub fn is_outlier(normalised_residual: f64) -> bool {
    normalised_residual.abs() > OUTLIER_THRESHOLD
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_beyond_the_threshold_in_either_sign() {
        assert!(!is_outlier(OUTLIER_THRESHOLD));
        assert!(is_outlier(-5.01) && is_outlier(5.01));
        assert!(!is_outlier(f64::NAN));
    }
}
