//! Closed forms for the planar point robot (conventions: Estimation): two circles from two
//! lengths, two lines from two angles.

use nalgebra::{RealField, Vector2, Vector3, convert};

use crate::error::{CoreError, Degeneracy, Result};
use crate::model::Pose;
use crate::robot::Robot;

impl<T: RealField + Copy, const M: usize> Robot<T, M, 2> {
    fn check_pair(&self, i: usize, j: usize) -> Result<()> {
        for c in [i, j] {
            if c >= M {
                return Err(CoreError::CableIndex {
                    cable: c,
                    cables: M,
                });
            }
        }
        let (a, b) = (self.anchors()[i], self.anchors()[j]);
        if i == j || (b - a).norm() <= T::default_epsilon() * (T::one() + a.norm()) {
            return Err(CoreError::DegenerateGeometry {
                cable: j,
                kind: Degeneracy::CoincidentAnchors,
            });
        }
        Ok(())
    }

    /// The platform from the lengths `li`, `lj` of cables `i` and `j`: the intersection of
    /// two circles. Of the two solutions, the one closer to `prior` when given, else the
    /// one below the anchors (lower y: gravity is −Y). Circles that miss each other by
    /// noise (|li − lj| ≤ d ≤ li + lj violated) are an error, never a guess.
    pub fn circle_intersection(
        &self,
        i: usize,
        j: usize,
        li: T,
        lj: T,
        prior: Option<&Pose<T>>,
    ) -> Result<Pose<T>> {
        self.check_pair(i, j)?;
        if !(li.is_finite() && lj.is_finite() && li >= T::zero() && lj >= T::zero()) {
            return Err(CoreError::NonFiniteMeasurement {
                cable: if li.is_finite() { j } else { i },
                measurement: crate::Measurement::Length,
            });
        }
        let a = self.anchors()[i].xy();
        let b = self.anchors()[j].xy();
        let ab = b - a;
        let d = ab.norm();
        // Distance from a, along ab, of the chord through both intersections.
        let along = (d * d + li * li - lj * lj) / (convert::<f64, T>(2.0) * d);
        let h2 = li * li - along * along;
        if h2 < T::zero() {
            return Err(CoreError::NoClosedFormSolution);
        }
        let h = h2.sqrt();
        let e = ab / d;
        let n = Vector2::new(-e.y, e.x);
        let base = a + e * along;
        let (p1, p2) = (base + n * h, base - n * h);
        let pick = match prior {
            Some(q) => {
                let q = q.position.xy();
                if (p1 - q).norm_squared() <= (p2 - q).norm_squared() {
                    p1
                } else {
                    p2
                }
            }
            None => {
                if p1.y <= p2.y {
                    p1
                } else {
                    p2
                }
            }
        };
        Ok(Pose::from_position(Vector3::new(pick.x, pick.y, T::zero())))
    }

    /// The platform from the in-plane angles `phi_i`, `phi_j` of cables `i` and `j`: the
    /// intersection of the two cable lines. Each cable leaves its anchor along
    /// `Q_A (sin φ, 0, cos φ)` (eq. 6 inverted in the plane). Parallel lines, or an
    /// intersection behind an anchor, are an error.
    pub fn line_intersection(&self, i: usize, j: usize, phi_i: T, phi_j: T) -> Result<Pose<T>> {
        self.check_pair(i, j)?;
        for (c, phi) in [(i, phi_i), (j, phi_j)] {
            if !phi.is_finite() {
                return Err(CoreError::NonFiniteMeasurement {
                    cable: c,
                    measurement: crate::Measurement::Phi,
                });
            }
        }
        let dir = |c: usize, phi: T| {
            let (s, co) = phi.sin_cos();
            (self.anchor_frames()[c] * Vector3::new(s, T::zero(), co)).xy()
        };
        let (a, b) = (self.anchors()[i].xy(), self.anchors()[j].xy());
        let (di, dj) = (dir(i, phi_i), dir(j, phi_j));
        // a + s di = b + t dj  →  [di, −dj] [s; t] = b − a.
        let det = -di.x * dj.y + dj.x * di.y;
        let scale = (b - a).norm();
        if det.abs() <= convert::<f64, T>(1e-12) {
            return Err(CoreError::NoClosedFormSolution);
        }
        let r = b - a;
        let s = (-r.x * dj.y + dj.x * r.y) / det;
        let t = (di.x * r.y - di.y * r.x) / det;
        if s < -scale * T::default_epsilon() || t < -scale * T::default_epsilon() {
            return Err(CoreError::NoClosedFormSolution);
        }
        let p = a + di * s;
        Ok(Pose::from_position(Vector3::new(p.x, p.y, T::zero())))
    }
}
