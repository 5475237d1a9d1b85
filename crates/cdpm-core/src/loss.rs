//! Robust losses on a normalised residual `e = w (z − h(x))` (conventions: Robust loss):
//! one definition for the fusion's iteratively reweighted solve and the calibration.

use nalgebra::{RealField, convert};

/// Huber's default threshold, in units of the residual's scale: 95 % efficiency at
/// Gaussian noise.
pub const DEFAULT_HUBER: f64 = 1.345;

/// Cauchy's default threshold, in units of the residual's scale: 95 % efficiency at
/// Gaussian noise.
pub const DEFAULT_CAUCHY: f64 = 2.385;

/// A measurement is flagged by a robust solve when its final weight is below the weight of
/// a residual of this many σ (conventions: Robust loss); the same level as the fusion's
/// outlier diagnostics, where a 5σ residual of real Gaussian noise happens about once in
/// 1.7 million measurements.
pub const FLAG_RESIDUAL: f64 = 5.0;

/// The loss `ρ` applied to each normalised residual `e` (in units of its σ for the fusion;
/// the calibration first divides by a robust scale). The cost is `Σ 2ρ(e)`, which is
/// eq. (19)'s `Σ e²` for [`Loss::Squared`]; iteratively reweighted least squares gives
/// each measurement the weight `ψ(e)/e` (`ψ = ρ′`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Loss<T> {
    /// `2ρ(e) = e²`: plain least squares, eq. (19). Every weight is 1.
    #[default]
    Squared,
    /// Quadratic up to `k`, linear beyond: `2ρ(e) = e²` for `|e| ≤ k`, else
    /// `2k|e| − k²`; weight `min(1, k/|e|)`. An outlier keeps a bounded pull.
    Huber(T),
    /// `2ρ(e) = c² ln(1 + (e/c)²)`; weight `1/(1 + (e/c)²)`. Redescending: a gross outlier's
    /// pull goes to zero, but the cost is not convex (start from the least-squares pose).
    Cauchy(T),
}

impl<T: RealField + Copy> Loss<T> {
    /// Huber's loss with [`DEFAULT_HUBER`].
    pub fn huber() -> Self {
        Loss::Huber(convert(DEFAULT_HUBER))
    }

    /// Cauchy's loss with [`DEFAULT_CAUCHY`].
    pub fn cauchy() -> Self {
        Loss::Cauchy(convert(DEFAULT_CAUCHY))
    }

    /// The threshold, `None` for [`Loss::Squared`].
    pub fn threshold(&self) -> Option<T> {
        match *self {
            Loss::Squared => None,
            Loss::Huber(k) | Loss::Cauchy(k) => Some(k),
        }
    }

    /// Whether the threshold is finite and > 0 (always true for [`Loss::Squared`]).
    pub fn is_valid(&self) -> bool {
        self.threshold()
            .is_none_or(|k| k.is_finite() && k > T::zero())
    }

    /// `2ρ(e)`: the share of a residual `e` in the cost. `e²` below the threshold.
    pub fn cost(&self, e: T) -> T {
        match *self {
            Loss::Squared => e * e,
            Loss::Huber(k) => {
                let a = e.abs();
                if a <= k { e * e } else { (k + k) * a - k * k }
            }
            Loss::Cauchy(c) => {
                let t = e / c;
                c * c * (t * t).ln_1p()
            }
        }
    }

    /// The IRLS weight `ψ(e)/e` in (0, 1]: 1 below the threshold (Huber) or at `e = 0`.
    pub fn weight(&self, e: T) -> T {
        match *self {
            Loss::Squared => T::one(),
            Loss::Huber(k) => {
                let a = e.abs();
                if a <= k { T::one() } else { k / a }
            }
            Loss::Cauchy(c) => {
                let t = e / c;
                T::one() / (T::one() + t * t)
            }
        }
    }

    /// `ρ″(e)`, the curvature of the loss: 1 below the threshold; 0 in Huber's linear tail;
    /// `(1 − t²)/(1 + t²)²` with `t = e/c` for Cauchy, negative beyond `c`.
    pub fn curvature(&self, e: T) -> T {
        match *self {
            Loss::Squared => T::one(),
            Loss::Huber(k) => {
                if e.abs() <= k {
                    T::one()
                } else {
                    T::zero()
                }
            }
            Loss::Cauchy(c) => {
                let t2 = (e / c) * (e / c);
                let d = T::one() + t2;
                (T::one() - t2) / (d * d)
            }
        }
    }

    /// Whether a final weight `w` flags its measurement: below the weight of a residual
    /// of [`FLAG_RESIDUAL`] σ. Never for [`Loss::Squared`] (every weight is 1).
    pub fn flags(&self, w: T) -> bool {
        w < self.weight(convert(FLAG_RESIDUAL))
    }
}
