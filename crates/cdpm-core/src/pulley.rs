//! Swivel-pulley cables (conventions: Swivel pulleys): the cable runs along `+x_A` into a
//! pulley of radius `r` that swivels about the anchor frame's x axis through the anchor,
//! wraps it from the anchor point to the tangent point `E` and runs straight to the
//! attachment `B`.
//!
//! Everything is computed in the anchor frame from `v = Q_Aᵀ (B − A)`. The pulley's plane
//! holds `x_A` and `e = (0, v_y, v_z)/w`, `w = √(v_y² + v_z²)`; in that plane `B` is at
//! `(x, w) = (v_x, w)` and the centre at `(0, r)`. With `β` the wrap angle, the straight
//! part leaves `E = (r sin β, r − r cos β)` along `(cos β, sin β)`, so
//! `B − C = (r sin β + L cos β, L sin β − r cos β)`: `β = atan2(w − r, x) + atan2(r, L)`
//! with `L = √(|B − C|² − r²)` the straight length. The gradients in `(x, w)` follow from
//! the tangent line turning about `E`: `∂β = (−sin β, cos β)/L`, and the length
//! `ρ = r β + L` has `∂ρ = (cos β, sin β)` (the unit direction of the straight part).

use nalgebra::{RealField, Vector3};

use crate::trig::atan2;

/// The wrap of one pulley cable: wrap angle, straight part and the derivatives the
/// measurements are made of, all in the anchor frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PulleyWrap<T> {
    /// Wrap angle β ∈ [0, 2π): 0 when the cable leaves straight along `+x_A`.
    pub wrap: T,
    /// Length `L = |B − E|` of the straight part.
    pub free: T,
    /// `cos β`, `sin β`.
    pub cos: T,
    pub sin: T,
    /// Distance `w` of the attachment from the swivel axis, and the swivel direction
    /// `e = (0, e_y, e_z)` (the unit part of `v` perpendicular to `x_A`).
    pub w: T,
    pub ey: T,
    pub ez: T,
}

impl<T: RealField + Copy> PulleyWrap<T> {
    /// The wrap of a pulley of radius `r > 0` for the attachment at `v` in the anchor
    /// frame. `None` where it is undefined: the attachment on the swivel axis (`w² ≤ tiny`)
    /// or on or inside the pulley's circle.
    ///
    /// One `atan2` and no `sin_cos`: `β = atan2(h, x) + atan2(r, L)` (`h = w − r`) is the
    /// argument of `(x + i h)(L + i r)`, whose modulus is `x² + h² = L² + r²`, so
    /// `cos β = (x L − h r)/(x² + h²)` and `sin β = (x r + h L)/(x² + h²)`. That cut the
    /// four-cable fused warm solve's instructions (`docs/performance.md`, Four cables);
    /// `tests/pulley.rs` compares it with the sum of the two angles.
    #[inline]
    pub fn new(v: &Vector3<T>, r: T, tiny: T) -> Option<Self> {
        let w2 = v.y * v.y + v.z * v.z;
        if w2 <= tiny {
            return None;
        }
        let w = w2.sqrt();
        let h = w - r;
        let d2 = v.x * v.x + h * h;
        let l2 = d2 - r * r;
        if l2 <= tiny {
            return None;
        }
        let free = l2.sqrt();
        let (c, s) = (v.x * free - h * r, v.x * r + h * free);
        // The product's argument lies in (−π, π]; behind the anchor (x < 0) the wrap
        // exceeds π/2, and past the pulley's bottom it exceeds π: there a negative argument
        // is the wrap less 2π, which keeps β continuous in [0, 2π). Ahead of the anchor
        // (x ≥ 0) β < π and a negative argument is rounding about 0.
        let wrap = atan2(s, c);
        let wrap = if v.x < T::zero() && wrap < T::zero() {
            wrap + T::two_pi()
        } else {
            wrap
        };
        let (inv_d2, inv_w) = (T::one() / d2, T::one() / w);
        Some(PulleyWrap {
            wrap,
            free,
            cos: c * inv_d2,
            sin: s * inv_d2,
            w,
            ey: v.y * inv_w,
            ez: v.z * inv_w,
        })
    }

    /// `ρ = r β + L`, without the length offset.
    #[inline]
    pub fn length(&self, r: T) -> T {
        r * self.wrap + self.free
    }

    /// Unit direction of the straight part, E to B, in the anchor frame.
    #[inline]
    pub fn direction(&self) -> Vector3<T> {
        Vector3::new(self.cos, self.sin * self.ey, self.sin * self.ez)
    }

    /// `∇_v ρ`: the direction of the straight part.
    #[inline]
    pub fn length_gradient(&self) -> Vector3<T> {
        self.direction()
    }

    /// `∇_v β`.
    #[inline]
    pub fn wrap_gradient(&self) -> Vector3<T> {
        let k = self.cos / self.free;
        Vector3::new(-self.sin / self.free, k * self.ey, k * self.ez)
    }

    /// φ of the straight part, `atan2(d_x, d_z)` with `d` its direction, and the squared
    /// norm `d_x² + d_z²` below which it is undefined.
    #[inline]
    pub fn phi(&self) -> (T, T) {
        let (a, b) = (self.cos, self.sin * self.ez);
        (atan2(a, b), a * a + b * b)
    }

    /// `∇_v φ`: with `φ = atan2(cos β, sin β e_z)`,
    /// `∇φ = −(e_z ∇β + cos β sin β ∇e_z)/(cos² β + sin² β e_z²)` and
    /// `∇e_z = (0, −e_y e_z, e_y²)/w`.
    #[inline]
    pub fn phi_gradient(&self) -> Vector3<T> {
        self.phi_and_gradient().2
    }

    /// φ, its squared norm `d_x² + d_z²` ([`PulleyWrap::phi`]) and `∇_v φ`
    /// ([`PulleyWrap::phi_gradient`]), sharing the norm.
    #[inline]
    pub fn phi_and_gradient(&self) -> (T, T, Vector3<T>) {
        let (phi, den) = self.phi();
        (phi, den, self.phi_gradient_over(den))
    }

    #[inline(always)]
    fn phi_gradient_over(&self, den: T) -> Vector3<T> {
        let gb = self.wrap_gradient();
        let k = self.cos * self.sin / self.w;
        let gez = Vector3::new(T::zero(), -self.ey * self.ez * k, self.ey * self.ey * k);
        -(gb * self.ez + gez) / den
    }

    /// `∇_v θ` of the swivel angle `θ = atan2(v_y, v_z)`: `(0, e_z, −e_y)/w`.
    #[inline]
    pub fn theta_gradient(&self) -> Vector3<T> {
        Vector3::new(T::zero(), self.ez / self.w, -self.ey / self.w)
    }
}
