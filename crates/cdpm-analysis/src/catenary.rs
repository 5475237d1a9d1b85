//! Heavy, elastic cables: Irvine's elastic catenary.
//!
//! The pose estimators of `cdpm` assume straight, massless, inextensible cables (the paper's
//! Section VI checks this assumption). This module computes the shape of a real cable — with a
//! weight per unit length `w = ρ_lin·g` and an axial stiffness `EA` — hanging between an
//! *anchor* (the cable's exit point on the frame) and an *attachment* point on the platform,
//! so that the error of the straight-cable model can be quantified.
//!
//! # Model
//!
//! The cable lies in the vertical plane through its two end points. In that plane, local
//! coordinates are `x` (horizontal, from the anchor toward the attachment, `x ≥ 0`) and `z`
//! (vertical, up, against gravity), with the anchor at the origin and the attachment at
//! `(l, h)`: `l` is the horizontal distance, `h` the rise of the attachment above the anchor
//! (negative for a platform hanging below its anchors).
//!
//! `s ∈ [0, L0]` is the *unstretched* arc length measured from the anchor. Let `(Fx, Fz)` be
//! the force the platform exerts **on the cable** at the attachment end (for a suspended
//! platform `Fz < 0`: the platform pulls the cable down). The tension vector in the cable at
//! `s` is `(Fx, Tz(s))` with `Tz(s) = Fz − w (L0 − s)`; `Fx` is constant along the cable.
//! Irvine's elastic catenary then gives
//!
//! ```text
//! x(s) = Fx s / EA + (Fx / w) [asinh(Tz(s)/Fx) − asinh(Tz(0)/Fx)]
//! z(s) = (s / EA) (Tz(s) + Tz(0)) / 2 + (1 / w) [√(Fx² + Tz(s)²) − √(Fx² + Tz(0)²)]
//! ```
//!
//! and the end point `(l, h) = (x(L0), z(L0))`. All formulas are evaluated in forms free of
//! cancellation, so the limit `w → 0` (a straight elastic bar) is accurate.
//! `EA = f64::INFINITY` is accepted and means an inextensible cable.
//!
//! # Inverse problems (Newton's method, 2 × 2)
//!
//! * [`solve_with_unstretched_length`]: given the end points and the unstretched length `L0`
//!   (what a winch encoder measures), find `(Fx, Fz)`.
//! * [`solve_with_tension`]: given the end points and the tension magnitude at the attachment
//!   end (e.g. from the statics of the platform), find `L0` and the direction of the end force.
//!
//! # What the straight-cable model gets wrong
//!
//! [`CatenarySolution::angle_error`] is the departure angle of the cable tangent at the anchor
//! minus the elevation of the straight chord (what an angle sensor at the exit point would see,
//! minus what the straight-cable model predicts). Two length errors are given:
//! [`CatenarySolution::length_error_unstretched`] (`L0 − chord`; a winch encoder measures
//! paid-out, **unstretched** cable, so this is the error of the straight-cable model fed with
//! encoder lengths) and [`CatenarySolution::length_error_stretched`] (stretched arc length −
//! chord, the geometric excess length).

use nalgebra::{Unit, Vector3};
use thiserror::Error;

/// Errors of the catenary computations. No function of this module panics on bad input.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CatenaryError {
    /// An input is NaN or infinite.
    #[error("{name} must be finite, got {value}")]
    NonFinite {
        /// Which input.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An input that must be strictly positive is not.
    #[error("{name} must be strictly positive, got {value}")]
    NonPositive {
        /// Which input.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// Anchor and attachment coincide: there is no span to hang a cable over.
    #[error("anchor and attachment coincide (distance {distance} m)")]
    CoincidentPoints {
        /// Distance between the two points.
        distance: f64,
    },
    /// An inextensible cable cannot reach across a chord longer than (or equal to) itself.
    #[error(
        "unstretched length {unstretched} m is not longer than the chord {chord} m: \
         an inextensible cable cannot span it"
    )]
    TooShortForInextensible {
        /// Unstretched length asked for.
        unstretched: f64,
        /// Chord length of the span.
        chord: f64,
    },
    /// A vertical span whose cable would fold on itself (slack): the elastic catenary with
    /// both ends on one vertical line has no taut solution.
    #[error(
        "vertical span: a cable of unstretched length {unstretched} m is slack between points \
         {chord} m apart on one vertical line"
    )]
    SlackVerticalCable {
        /// Unstretched length.
        unstretched: f64,
        /// Chord length.
        chord: f64,
    },
    /// Newton's method did not converge.
    #[error(
        "Newton's method did not converge after {iterations} iterations \
         (end-point residual {residual:e} m){hint}"
    )]
    NoConvergence {
        /// Iterations performed.
        iterations: usize,
        /// Remaining end-point residual, in metres.
        residual: f64,
        /// Extra explanation (may be empty).
        hint: &'static str,
    },
}

/// Physical properties of a cable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableProperties {
    /// Linear density `ρ_lin`, in kg/m (of the unstretched cable).
    pub mass_per_length: f64,
    /// Axial stiffness `EA`, in N (Young's modulus × cross-section). A cable of unstretched
    /// length `L0` then has the spring stiffness `k = EA / L0` in N/m; use
    /// [`CableProperties::from_spring_stiffness`] to build it from `k`. `f64::INFINITY`
    /// means an inextensible cable.
    pub axial_stiffness: f64,
    /// Gravitational acceleration, in m/s² (positive; the direction is given by the span).
    pub gravity: f64,
}

impl CableProperties {
    /// Standard gravity, m/s².
    pub const STANDARD_GRAVITY: f64 = 9.81;

    /// Validated constructor.
    pub fn new(
        mass_per_length: f64,
        axial_stiffness: f64,
        gravity: f64,
    ) -> Result<Self, CatenaryError> {
        let p = Self {
            mass_per_length,
            axial_stiffness,
            gravity,
        };
        p.validate()?;
        Ok(p)
    }

    /// An inextensible cable (`EA = ∞`).
    pub fn inextensible(mass_per_length: f64, gravity: f64) -> Result<Self, CatenaryError> {
        Self::new(mass_per_length, f64::INFINITY, gravity)
    }

    /// From a spring stiffness `k` (N/m) measured on a cable of length `reference_length`
    /// (m): `EA = k · reference_length`.
    pub fn from_spring_stiffness(
        mass_per_length: f64,
        stiffness: f64,
        reference_length: f64,
        gravity: f64,
    ) -> Result<Self, CatenaryError> {
        check_positive("spring stiffness", stiffness)?;
        check_positive("reference length", reference_length)?;
        Self::new(mass_per_length, stiffness * reference_length, gravity)
    }

    /// Weight per unit length `w = ρ_lin · g`, in N/m.
    pub fn weight_per_length(&self) -> f64 {
        self.mass_per_length * self.gravity
    }

    /// Spring stiffness `EA / L0` of a cable of unstretched length `l0`, in N/m.
    pub fn spring_stiffness(&self, l0: f64) -> f64 {
        self.axial_stiffness / l0
    }

    /// Checks that the properties are usable: finite positive mass and gravity, and a
    /// positive stiffness (possibly `+∞`).
    pub fn validate(&self) -> Result<(), CatenaryError> {
        check_positive("mass per length", self.mass_per_length)?;
        check_positive("gravity", self.gravity)?;
        if self.axial_stiffness.is_nan() {
            return Err(CatenaryError::NonFinite {
                name: "axial stiffness",
                value: self.axial_stiffness,
            });
        }
        if self.axial_stiffness <= 0.0 {
            return Err(CatenaryError::NonPositive {
                name: "axial stiffness",
                value: self.axial_stiffness,
            });
        }
        if self.weight_per_length() <= 0.0 || !self.weight_per_length().is_finite() {
            return Err(CatenaryError::NonPositive {
                name: "weight per length",
                value: self.weight_per_length(),
            });
        }
        Ok(())
    }

    /// `1 / EA` (zero for an inextensible cable).
    fn compliance(&self) -> f64 {
        1.0 / self.axial_stiffness
    }
}

fn check_finite(name: &'static str, value: f64) -> Result<(), CatenaryError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(CatenaryError::NonFinite { name, value })
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), CatenaryError> {
    check_finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(CatenaryError::NonPositive { name, value })
    }
}

/// The two end points of a cable and the vertical direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    anchor: Vector3<f64>,
    attachment: Vector3<f64>,
    up: Unit<Vector3<f64>>,
    /// Horizontal unit vector from the anchor toward the attachment (an arbitrary horizontal
    /// vector for a vertical span).
    horizontal: Unit<Vector3<f64>>,
    l: f64,
    h: f64,
}

impl Span {
    /// A span from `anchor` (the cable exit point) to `attachment` (on the platform), both in
    /// the fixed frame, with `up` the direction against gravity (need not be unit length).
    pub fn new(
        anchor: Vector3<f64>,
        attachment: Vector3<f64>,
        up: Vector3<f64>,
    ) -> Result<Self, CatenaryError> {
        for (name, v) in [("anchor", anchor), ("attachment", attachment), ("up", up)] {
            for c in v.iter() {
                check_finite(name, *c)?;
            }
        }
        let up_norm = up.norm();
        if up_norm <= 0.0 || !up_norm.is_finite() {
            return Err(CatenaryError::NonPositive {
                name: "length of the up vector",
                value: up_norm,
            });
        }
        let up = Unit::new_unchecked(up / up_norm);
        let d = attachment - anchor;
        let distance = d.norm();
        if !distance.is_finite() {
            return Err(CatenaryError::NonFinite {
                name: "anchor–attachment distance",
                value: distance,
            });
        }
        let scale = anchor.norm().max(attachment.norm()).max(1.0);
        if distance <= 1e-12 * scale {
            return Err(CatenaryError::CoincidentPoints { distance });
        }
        let h = d.dot(&up);
        let dh = d - up.into_inner() * h;
        let l = dh.norm();
        let horizontal = if l > 1e-12 * distance {
            Unit::new_unchecked(dh / l)
        } else {
            // Vertical span: any horizontal direction will do.
            let trial = if up.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let v = trial - up.into_inner() * trial.dot(&up);
            Unit::new_normalize(v)
        };
        let l = if l > 1e-12 * distance { l } else { 0.0 };
        Ok(Self {
            anchor,
            attachment,
            up,
            horizontal,
            l,
            h,
        })
    }

    /// A span of a planar robot: points `[x, y]` in the plane `z = 0`, gravity along `−Y`
    /// (the convention of `docs/conventions.md`).
    pub fn planar(anchor: [f64; 2], attachment: [f64; 2]) -> Result<Self, CatenaryError> {
        Self::new(
            Vector3::new(anchor[0], anchor[1], 0.0),
            Vector3::new(attachment[0], attachment[1], 0.0),
            Vector3::y(),
        )
    }

    /// The anchor (exit) point.
    pub fn anchor(&self) -> Vector3<f64> {
        self.anchor
    }
    /// The attachment point.
    pub fn attachment(&self) -> Vector3<f64> {
        self.attachment
    }
    /// Unit vector against gravity.
    pub fn up(&self) -> Unit<Vector3<f64>> {
        self.up
    }
    /// Horizontal unit vector from the anchor toward the attachment.
    pub fn horizontal(&self) -> Unit<Vector3<f64>> {
        self.horizontal
    }
    /// Horizontal distance `l ≥ 0` between anchor and attachment, m.
    pub fn horizontal_distance(&self) -> f64 {
        self.l
    }
    /// Rise `h` of the attachment above the anchor, m (negative when it hangs below).
    pub fn rise(&self) -> f64 {
        self.h
    }
    /// Length of the straight chord, m.
    pub fn chord_length(&self) -> f64 {
        self.l.hypot(self.h)
    }
    /// Elevation of the chord seen from the anchor, rad, in `[−π/2, π/2]`.
    pub fn chord_angle(&self) -> f64 {
        self.h.atan2(self.l)
    }
    /// Unit vector of the chord, from anchor to attachment.
    pub fn chord_direction(&self) -> Unit<Vector3<f64>> {
        Unit::new_normalize(self.attachment - self.anchor)
    }
    /// Maps local in-plane coordinates `(x, z)` to the fixed frame.
    pub fn to_fixed(&self, x: f64, z: f64) -> Vector3<f64> {
        self.anchor + self.horizontal.into_inner() * x + self.up.into_inner() * z
    }
    fn is_vertical(&self) -> bool {
        self.l == 0.0
    }
}

/// The shape of a cable hanging over a span.
///
/// Forces are in N, in the local vertical plane of the span: "horizontal" components point
/// from the anchor toward the attachment, "vertical" components point up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CatenarySolution {
    /// The span.
    pub span: Span,
    /// The cable.
    pub properties: CableProperties,
    /// Horizontal tension component `Fx` (constant along the cable), N, `≥ 0`.
    pub horizontal_force: f64,
    /// Vertical component `Fz` of the force the platform exerts on the cable at the
    /// attachment, N (negative when the platform pulls the cable down).
    pub attachment_vertical_force: f64,
    /// Vertical component of the cable tension at the anchor, pointing from the anchor into
    /// the cable: `Fz − w L0`, N. (The anchor exerts `(−Fx, w L0 − Fz)` on the cable.)
    pub anchor_vertical_force: f64,
    /// Tension magnitude at the attachment, N.
    pub attachment_tension: f64,
    /// Tension magnitude at the anchor, N.
    pub anchor_tension: f64,
    /// Unstretched length `L0` (what a winch encoder measures), m.
    pub unstretched_length: f64,
    /// Stretched arc length, m.
    pub stretched_length: f64,
    /// Chord length, m.
    pub chord_length: f64,
    /// Elevation of the cable tangent at the anchor (pointing into the cable), rad.
    pub departure_angle: f64,
    /// Elevation of the chord at the anchor, rad.
    pub chord_angle: f64,
    /// Largest vertical distance of the cable below its chord, m (`≥ 0`).
    pub sag: f64,
    /// Newton iterations used (0 for closed forms).
    pub iterations: usize,
}

impl CatenarySolution {
    /// Error of the straight-cable angle: departure angle minus chord angle, rad. Negative
    /// when the cable leaves the anchor below the chord (a sagging cable).
    pub fn angle_error(&self) -> f64 {
        self.departure_angle - self.chord_angle
    }

    /// `L0 − chord`, m: the error of the straight-cable model when fed with encoder lengths
    /// (encoders measure paid-out, unstretched cable). Positive when sag dominates, negative
    /// when stretch dominates.
    pub fn length_error_unstretched(&self) -> f64 {
        self.unstretched_length - self.chord_length
    }

    /// Stretched arc length − chord, m (`≥ 0`): the geometric excess length due to sag.
    pub fn length_error_stretched(&self) -> f64 {
        self.stretched_length - self.chord_length
    }

    /// Elongation of the cable, stretched − unstretched length, m.
    pub fn elongation(&self) -> f64 {
        self.stretched_length - self.unstretched_length
    }

    /// Local in-plane coordinates `(x, z)` of the point at unstretched arc length `s` from the
    /// anchor (`s` is clamped to `[0, L0]`).
    pub fn local_point_at(&self, s: f64) -> (f64, f64) {
        let s = if s.is_nan() {
            0.0
        } else {
            s.clamp(0.0, self.unstretched_length)
        };
        point_local(
            self.horizontal_force,
            self.anchor_vertical_force,
            s,
            self.properties.weight_per_length(),
            self.properties.compliance(),
        )
    }

    /// Point at unstretched arc length `s` from the anchor, in the fixed frame.
    pub fn point_at(&self, s: f64) -> Vector3<f64> {
        let (x, z) = self.local_point_at(s);
        self.span.to_fixed(x, z)
    }

    /// `n ≥ 2` points of the cable, evenly spaced in unstretched arc length, from the anchor
    /// to the attachment (fewer than 2 is treated as 2).
    pub fn sample(&self, n: usize) -> Vec<Vector3<f64>> {
        let n = n.max(2);
        (0..n)
            .map(|i| self.point_at(self.unstretched_length * i as f64 / (n - 1) as f64))
            .collect()
    }

    /// Unit tangent of the cable at the anchor, pointing into the cable, in the fixed frame.
    pub fn departure_direction(&self) -> Unit<Vector3<f64>> {
        let (c, s) = (self.departure_angle.cos(), self.departure_angle.sin());
        Unit::new_normalize(self.span.horizontal.into_inner() * c + self.span.up.into_inner() * s)
    }

    /// Force the cable exerts on the platform at the attachment, in the fixed frame, N.
    pub fn force_on_platform(&self) -> Vector3<f64> {
        -(self.span.horizontal.into_inner() * self.horizontal_force
            + self.span.up.into_inner() * self.attachment_vertical_force)
    }

    /// Force the cable exerts on the anchor, in the fixed frame, N.
    pub fn force_on_anchor(&self) -> Vector3<f64> {
        self.span.horizontal.into_inner() * self.horizontal_force
            + self.span.up.into_inner() * self.anchor_vertical_force
    }
}

/// `asinh(a) − asinh(b)`, given `delta = a − b` computed accurately by the caller.
fn asinh_diff(a: f64, b: f64, delta: f64) -> f64 {
    if a * b > 0.0 {
        // sinh(A − B) = a√(1+b²) − b√(1+a²) = (a − b)(a + b) / (a√(1+b²) + b√(1+a²)).
        let den = a * 1f64.hypot(b) + b * 1f64.hypot(a);
        (delta * (a + b) / den).asinh()
    } else {
        a.asinh() - b.asinh()
    }
}

/// `(u/√(fx²+u²) − v/√(fx²+v²)) / w` with `u − v = w·l0`.
fn unit_z_diff_over_w(fx: f64, u: f64, v: f64, tu: f64, tv: f64, w: f64, l0: f64) -> f64 {
    if u * v > 0.0 {
        fx * fx * l0 * (u + v) / ((u * tv + v * tu) * tu * tv)
    } else {
        (u / tu - v / tv) / w
    }
}

/// Point at unstretched arc length `s` given `Fx` and the anchor-end vertical tension
/// `tz0 = Fz − w L0`.
fn point_local(fx: f64, tz0: f64, s: f64, w: f64, c: f64) -> (f64, f64) {
    let tzs = tz0 + w * s;
    let t0 = fx.hypot(tz0);
    let ts = fx.hypot(tzs);
    let x = if fx > 0.0 {
        fx * s * c + fx * asinh_diff(tzs / fx, tz0 / fx, w * s / fx) / w
    } else {
        0.0
    };
    let tsum = ts + t0;
    let z_geom = if tsum > 0.0 {
        s * (tzs + tz0) / tsum
    } else {
        0.0
    };
    let z = 0.5 * s * c * (tzs + tz0) + z_geom;
    (x, z)
}

/// End point, Jacobian w.r.t. `(Fx, Fz)` and derivative w.r.t. `L0`.
struct EndEval {
    l: f64,
    h: f64,
    /// `[[∂l/∂Fx, ∂l/∂Fz], [∂h/∂Fx, ∂h/∂Fz]]`
    j: [[f64; 2]; 2],
    /// `[∂l/∂L0, ∂h/∂L0]`
    dl0: [f64; 2],
}

fn end_eval(fx: f64, fz: f64, l0: f64, w: f64, c: f64) -> EndEval {
    let fb = fz - w * l0;
    let tb = fx.hypot(fz);
    let ta = fx.hypot(fb);
    let g = asinh_diff(fz / fx, fb / fx, w * l0 / fx) / w;
    let f1 = unit_z_diff_over_w(fx, fz, fb, tb, ta, w, l0);
    let f2 = -fx * l0 * (fz + fb) / (ta * tb * (ta + tb));
    let l = fx * (l0 * c + g);
    let h = 0.5 * c * l0 * (fz + fb) + l0 * (fz + fb) / (tb + ta);
    EndEval {
        l,
        h,
        j: [[l0 * c + g - f1, f2], [f2, l0 * c + f1]],
        dl0: [fx * c + fx / ta, fb * c + fb / ta],
    }
}

/// Stretched arc length.
fn stretched_length(fx: f64, fz: f64, l0: f64, w: f64, c: f64) -> f64 {
    if c == 0.0 {
        return l0;
    }
    let fb = fz - w * l0;
    let tb = fx.hypot(fz);
    let ta = fx.hypot(fb);
    // ∫ T ds = (1/2w)[u T(u) + Fx² asinh(u/Fx)] from Fb to Fz.
    let first = if fz * fb > 0.0 {
        l0 * (fz + fb) * (fx * fx + fz * fz + fb * fb) / (fz * tb + fb * ta)
    } else {
        (fz * tb - fb * ta) / w
    };
    let second = if fx > 0.0 {
        fx * fx * asinh_diff(fz / fx, fb / fx, w * l0 / fx) / w
    } else {
        0.0
    };
    l0 + c * 0.5 * (first + second)
}

fn build_solution(
    span: Span,
    props: CableProperties,
    fx: f64,
    fz: f64,
    l0: f64,
    iterations: usize,
) -> CatenarySolution {
    let w = props.weight_per_length();
    let c = props.compliance();
    let fb = fz - w * l0;
    let (l, h) = (span.l, span.h);
    // Sag: the tangent is parallel to the chord where Tz = Fx h / l.
    let sag = if l > 0.0 && fx > 0.0 {
        let s_star = (fx * h / l - fb) / w;
        if s_star > 0.0 && s_star < l0 {
            let (x, z) = point_local(fx, fb, s_star, w, c);
            (h / l * x - z).max(0.0)
        } else {
            0.0
        }
    } else {
        0.0
    };
    CatenarySolution {
        span,
        properties: props,
        horizontal_force: fx,
        attachment_vertical_force: fz,
        anchor_vertical_force: fb,
        attachment_tension: fx.hypot(fz),
        anchor_tension: fx.hypot(fb),
        unstretched_length: l0,
        stretched_length: stretched_length(fx, fz, l0, w, c),
        chord_length: span.chord_length(),
        departure_angle: fb.atan2(fx),
        chord_angle: span.chord_angle(),
        sag,
        iterations,
    }
}

const MAX_ITERATIONS: usize = 200;

fn tolerance(span: &Span) -> f64 {
    1e-12 * (1.0 + span.chord_length())
}

/// Solves the 2 × 2 system `F(u) = 0` by damped Newton. `eval` returns the residual and the
/// Jacobian (or `None` outside the domain).
fn damped_newton(
    mut u: [f64; 2],
    tol: f64,
    eval: impl Fn([f64; 2]) -> Option<([f64; 2], [[f64; 2]; 2])>,
) -> Result<([f64; 2], usize), (usize, f64)> {
    let norm = |r: [f64; 2]| r[0].hypot(r[1]);
    let Some((mut r, mut j)) = eval(u) else {
        return Err((0, f64::INFINITY));
    };
    for it in 0..MAX_ITERATIONS {
        let rn = norm(r);
        if rn <= tol {
            return Ok((u, it));
        }
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !det.is_finite() || det == 0.0 {
            return Err((it, rn));
        }
        let d = [
            -(j[1][1] * r[0] - j[0][1] * r[1]) / det,
            -(-j[1][0] * r[0] + j[0][0] * r[1]) / det,
        ];
        let mut alpha = 1.0;
        let mut accepted = false;
        for _ in 0..40 {
            let trial = [u[0] + alpha * d[0], u[1] + alpha * d[1]];
            if let Some((rt, jt)) = eval(trial) {
                let rtn = norm(rt);
                if rtn.is_finite() && (rtn < (1.0 - 1e-4 * alpha) * rn || rtn <= tol) {
                    u = trial;
                    r = rt;
                    j = jt;
                    accepted = true;
                    break;
                }
            }
            alpha *= 0.5;
        }
        if !accepted {
            return Err((it, rn));
        }
    }
    let rn = norm(r);
    if rn <= tol {
        Ok((u, MAX_ITERATIONS))
    } else {
        Err((MAX_ITERATIONS, rn))
    }
}

/// Shape of a cable of unstretched length `l0` (m) hanging over `span`.
///
/// Errors: invalid properties or length; [`CatenaryError::TooShortForInextensible`] if
/// `EA = ∞` and `l0 ≤ chord`; [`CatenaryError::SlackVerticalCable`] for a vertical span with
/// a slack cable; [`CatenaryError::NoConvergence`] if Newton's method fails.
pub fn solve_with_unstretched_length(
    span: Span,
    props: CableProperties,
    l0: f64,
) -> Result<CatenarySolution, CatenaryError> {
    props.validate()?;
    check_positive("unstretched length", l0)?;
    let chord = span.chord_length();
    let w = props.weight_per_length();
    let c = props.compliance();
    if c == 0.0 && l0 <= chord {
        return Err(CatenaryError::TooShortForInextensible {
            unstretched: l0,
            chord,
        });
    }
    let (l, h) = (span.l, span.h);
    if span.is_vertical() {
        // Fx = 0, the cable is straight along the vertical; Tz must keep one sign.
        let ea = props.axial_stiffness;
        let fz = if h < 0.0 {
            // Hanging: Tz < 0 everywhere; h = Fz L0/EA − w L0²/(2EA) − L0.
            if c == 0.0 {
                f64::NAN
            } else {
                (h + l0) * ea / l0 + 0.5 * w * l0
            }
        } else if c == 0.0 {
            f64::NAN
        } else {
            (h - l0) * ea / l0 + 0.5 * w * l0
        };
        let ok = if h < 0.0 {
            fz <= 0.0
        } else {
            fz - w * l0 >= 0.0
        };
        if !fz.is_finite() || !ok {
            return Err(CatenaryError::SlackVerticalCable {
                unstretched: l0,
                chord,
            });
        }
        return Ok(build_solution(span, props, 0.0, fz, l0, 0));
    }

    let tol = tolerance(&span);
    // Unknowns: (ln Fx, Fz).
    let eval = |u: [f64; 2]| {
        let fx = u[0].exp();
        if !fx.is_finite() || fx <= 0.0 || !u[1].is_finite() {
            return None;
        }
        let e = end_eval(fx, u[1], l0, w, c);
        let r = [e.l - l, e.h - h];
        if !(r[0].is_finite() && r[1].is_finite()) {
            return None;
        }
        Some((
            r,
            [[e.j[0][0] * fx, e.j[0][1]], [e.j[1][0] * fx, e.j[1][1]]],
        ))
    };

    let mut guesses: Vec<[f64; 2]> = Vec::with_capacity(2);
    // Elastic (taut) guess: straight cable stretched to the chord, plus half its weight.
    if c > 0.0 && l0 < chord {
        let t = (chord - l0) / (l0 * c);
        let fx = t * l / chord;
        guesses.push([fx.ln(), t * h / chord + 0.5 * w * l0]);
    }
    // Inextensible catenary guess (Peyrot & Goulois).
    let lambda = if l0 * l0 > l * l + h * h {
        (3.0 * ((l0 * l0 - h * h) / (l * l) - 1.0)).sqrt().max(1e-6)
    } else {
        0.2
    };
    let fx = w * l / (2.0 * lambda);
    guesses.push([fx.ln(), 0.5 * w * (h / lambda.tanh() + l0)]);
    if c > 0.0 && l0 >= chord {
        // Also a moderately taut elastic guess.
        let t = (w * l0).max(1e-3 / c);
        guesses.push([(t * l / chord).ln(), t * h / chord + 0.5 * w * l0]);
    }

    let mut worst = (0, f64::INFINITY);
    for g in guesses {
        match damped_newton(g, tol, eval) {
            Ok((u, it)) => return Ok(build_solution(span, props, u[0].exp(), u[1], l0, it)),
            Err((it, res)) => worst = (worst.0 + it, worst.1.min(res)),
        }
    }
    Err(CatenaryError::NoConvergence {
        iterations: worst.0,
        residual: worst.1,
        hint: "",
    })
}

/// Shape of a cable over `span` whose tension magnitude at the attachment (platform) end is
/// `tension` (N): finds the unstretched length and the direction of the end force.
///
/// When two catenaries have the same end tension (a taut one and a deeply sagging one), the
/// taut one (shorter `L0`) is returned. If the tension is too low for any catenary to span
/// the gap, [`CatenaryError::NoConvergence`] is returned.
pub fn solve_with_tension(
    span: Span,
    props: CableProperties,
    tension: f64,
) -> Result<CatenarySolution, CatenaryError> {
    props.validate()?;
    check_positive("tension", tension)?;
    let chord = span.chord_length();
    let w = props.weight_per_length();
    let c = props.compliance();
    let (l, h) = (span.l, span.h);
    if span.is_vertical() {
        // Hanging below: Fz = −T, (w c/2) L0² + (1 + T c) L0 + h = 0.
        // Above: Fz = +T, (w c/2) L0² − (1 + T c) L0 + h = 0, smaller root, Fb ≥ 0.
        let (fz, l0) = if h < 0.0 {
            let b = 1.0 + tension * c;
            (-tension, -2.0 * h / (b + (b * b - 2.0 * w * c * h).sqrt()))
        } else {
            let b = 1.0 + tension * c;
            let disc = b * b - 2.0 * w * c * h;
            if disc < 0.0 {
                return Err(CatenaryError::NoConvergence {
                    iterations: 0,
                    residual: h,
                    hint: ": the tension cannot hold a vertical cable this long",
                });
            }
            (tension, 2.0 * h / (b + disc.sqrt()))
        };
        if h >= 0.0 && fz - w * l0 < 0.0 {
            return Err(CatenaryError::NoConvergence {
                iterations: 0,
                residual: h,
                hint: ": the tension cannot hold a vertical cable this long",
            });
        }
        return Ok(build_solution(span, props, 0.0, fz, l0, 0));
    }

    let tol = tolerance(&span);
    // Unknowns (ln L0, ψ), F_B = T (cos ψ, sin ψ), ψ ∈ (−π/2, π/2).
    let half_pi = std::f64::consts::FRAC_PI_2;
    let eval = |u: [f64; 2]| {
        let l0 = u[0].exp();
        let psi = u[1];
        if !l0.is_finite() || l0 <= 0.0 || psi.is_nan() || psi.abs() >= half_pi {
            return None;
        }
        let (fx, fz) = (tension * psi.cos(), tension * psi.sin());
        if fx <= 0.0 {
            return None;
        }
        let e = end_eval(fx, fz, l0, w, c);
        let r = [e.l - l, e.h - h];
        if !(r[0].is_finite() && r[1].is_finite()) {
            return None;
        }
        let jac = [
            [e.dl0[0] * l0, e.j[0][0] * (-fz) + e.j[0][1] * fx],
            [e.dl0[1] * l0, e.j[1][0] * (-fz) + e.j[1][1] * fx],
        ];
        Some((r, jac))
    };
    let chi = span.chord_angle();
    let l0_straight = chord / (1.0 + tension * c);
    let mut guesses = Vec::with_capacity(3);
    // The attachment carries about half the cable weight on top of the straight tension.
    let psi0 = (tension * chi.sin() + 0.5 * w * l0_straight)
        .atan2(tension * chi.cos())
        .clamp(-half_pi + 1e-9, half_pi - 1e-9);
    guesses.push([l0_straight.ln(), psi0]);
    guesses.push([l0_straight.ln(), chi.clamp(-half_pi + 1e-9, half_pi - 1e-9)]);
    let mut worst = (0, f64::INFINITY);
    for g in guesses {
        match damped_newton(g, tol, eval) {
            Ok((u, it)) => {
                let l0 = u[0].exp();
                let (fx, fz) = (tension * u[1].cos(), tension * u[1].sin());
                return Ok(build_solution(span, props, fx, fz, l0, it));
            }
            Err((it, res)) => worst = (worst.0 + it, worst.1.min(res)),
        }
    }
    Err(CatenaryError::NoConvergence {
        iterations: worst.0,
        residual: worst.1,
        hint: ": the tension may be too low for any catenary to span these points",
    })
}

/// End point `(l, h)` (local horizontal distance and rise) reached by a cable of unstretched
/// length `l0` whose attachment end is loaded by `(fx, fz)` (force on the cable, N, `fx > 0`):
/// the forward elastic-catenary formula.
pub fn end_offset(
    props: CableProperties,
    l0: f64,
    fx: f64,
    fz: f64,
) -> Result<(f64, f64), CatenaryError> {
    props.validate()?;
    check_positive("unstretched length", l0)?;
    check_positive("horizontal force", fx)?;
    check_finite("vertical force", fz)?;
    let e = end_eval(fx, fz, l0, props.weight_per_length(), props.compliance());
    Ok((e.l, e.h))
}

/// The errors of the straight, massless, inextensible cable model for one cable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StraightCableErrors {
    /// Departure angle at the anchor minus chord angle, rad (see
    /// [`CatenarySolution::angle_error`]).
    pub angle: f64,
    /// Unstretched length − chord, m: the error of encoder-measured lengths (see
    /// [`CatenarySolution::length_error_unstretched`]).
    pub length: f64,
    /// Stretched arc length − chord, m.
    pub stretched_length: f64,
    /// Elongation (stretched − unstretched length), m.
    pub elongation: f64,
}

/// The paper's check (Section VI): for a cable with tension `tension` (N) at the attachment,
/// how far are the true departure angle and the encoder length from the straight-cable model?
pub fn straight_cable_errors(
    span: Span,
    props: CableProperties,
    tension: f64,
) -> Result<StraightCableErrors, CatenaryError> {
    let s = solve_with_tension(span, props, tension)?;
    Ok(StraightCableErrors {
        angle: s.angle_error(),
        length: s.length_error_unstretched(),
        stretched_length: s.length_error_stretched(),
        elongation: s.elongation(),
    })
}

pub mod scan;

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;

    /// The paper's cable: 1.5 g/m, stiffness 50 N/mm taken on a 1 m cable (EA = 50 kN).
    fn paper_cable() -> CableProperties {
        CableProperties::from_spring_stiffness(0.0015, 50e3, 1.0, G).unwrap()
    }

    /// Tensions of the two cables of the paper's planar point robot holding `mass` at `p`
    /// (anchors [0, 0] and [1, 0], straight-cable statics). `None` if a cable would push.
    fn two_cable_tensions(p: [f64; 2], mass: f64) -> Option<(f64, f64)> {
        let e: Vec<[f64; 2]> = [[0.0, 0.0], [1.0, 0.0]]
            .iter()
            .map(|ai: &[f64; 2]| {
                let d = [ai[0] - p[0], ai[1] - p[1]];
                let n = d[0].hypot(d[1]);
                [d[0] / n, d[1] / n]
            })
            .collect();
        // T1 e1 + T2 e2 = (0, m g)
        let det = e[0][0] * e[1][1] - e[1][0] * e[0][1];
        let by = mass * G;
        let t1 = -e[1][0] * by / det;
        let t2 = e[0][0] * by / det;
        (t1 > 0.0 && t2 > 0.0).then_some((t1, t2))
    }

    /// Largest |angle error| (deg) over the grid x ∈ [0.05, 0.95], y ∈ [−0.95, −0.05]
    /// (step 0.01 m) among poses where both straight-cable tensions are ≥ `t_min`; returns
    /// (deg, pose, tension of the worst cable, largest elongation [m]).
    fn paper_scan(t_min: f64) -> (f64, [f64; 2], f64, f64) {
        let props = paper_cable();
        let mut worst = (0.0, [0.0, 0.0], 0.0, 0.0);
        for i in 0..=90 {
            for j in 0..=90 {
                let p = [0.05 + 0.01 * i as f64, -0.95 + 0.01 * j as f64];
                let Some((t1, t2)) = two_cable_tensions(p, 0.115) else {
                    continue;
                };
                if t1.min(t2) < t_min {
                    continue;
                }
                for (a, t) in [([0.0, 0.0], t1), ([1.0, 0.0], t2)] {
                    let e = straight_cable_errors(Span::planar(a, p).unwrap(), props, t).unwrap();
                    let deg = e.angle.abs().to_degrees();
                    if deg > worst.0 {
                        worst = (deg, p, t, worst.3);
                    }
                    worst.3 = f64::max(worst.3, e.elongation);
                }
            }
        }
        worst
    }

    /// Paper, Section VI: the worst angle error (end effector near an anchor, low tension in
    /// the far cable) is ≈ 0.21°, and the stretch at 10 N is < 0.5 mm.
    #[test]
    fn paper_worst_case_angle_and_stretch() {
        // Near anchor 1 the far cable (≈ 0.9 m, nearly horizontal) carries ≈ 2 N.
        let p = [0.1, -0.05];
        let (t1, t2) = two_cable_tensions(p, 0.115).unwrap();
        let e1 =
            straight_cable_errors(Span::planar([0.0, 0.0], p).unwrap(), paper_cable(), t1).unwrap();
        let e2 =
            straight_cable_errors(Span::planar([1.0, 0.0], p).unwrap(), paper_cable(), t2).unwrap();
        println!(
            "pose {p:?}: T1 = {t1:.3} N, angle error {:.4}°; T2 = {t2:.3} N, angle error {:.4}°",
            e1.angle.to_degrees(),
            e2.angle.to_degrees()
        );
        assert!((t2 - 2.03).abs() < 0.01);
        assert!(
            (e2.angle.to_degrees() + 0.1865).abs() < 1e-3,
            "{}",
            e2.angle.to_degrees()
        );
        assert!(e1.angle.abs() < e2.angle.abs());
        // Small-sag estimate: w ρ cos(χ) / (2T).
        let span = Span::planar([1.0, 0.0], p).unwrap();
        let est = paper_cable().weight_per_length() * span.horizontal_distance() / (2.0 * t2);
        assert!((e2.angle.abs() / est - 1.0).abs() < 0.02);

        // Whole-workspace scans with a floor on the cable tensions.
        for (t_min, lo, hi) in [(1.5, 0.22, 0.28), (2.0, 0.16, 0.21)] {
            let (deg, pose, t, elong) = paper_scan(t_min);
            println!(
                "tension ≥ {t_min} N: max angle error {deg:.4}° at {pose:?} (T = {t:.3} N), max elongation {elong:.2e} m"
            );
            assert!(deg > lo && deg < hi, "{deg}");
        }
        // Without a floor the far cable goes slack under an anchor: the error is unbounded.
        let p = [0.1, -0.9];
        let (_, t2) = two_cable_tensions(p, 0.115).unwrap();
        let e2 =
            straight_cable_errors(Span::planar([1.0, 0.0], p).unwrap(), paper_cable(), t2).unwrap();
        assert!(e2.angle.abs().to_degrees() > 2.0);

        // Stretch at the maximal 10 N over the longest cable of the workspace.
        let span = Span::planar([0.0, 0.0], [0.95, -0.95]).unwrap();
        let s = solve_with_tension(span, paper_cable(), 10.0).unwrap();
        println!(
            "10 N over {:.3} m: elongation {:.3} mm, L0 − chord {:.3} mm",
            s.chord_length,
            s.elongation() * 1e3,
            s.length_error_unstretched() * 1e3
        );
        assert!(s.elongation() < 0.5e-3 && s.elongation() > 0.2e-3);
        assert!(s.length_error_unstretched().abs() < 0.5e-3);
    }

    /// CoGiRo-sized cables: 0.064 kg/m over ≈ 15 m; EA = 1 MN assumed (4 mm steel rope class).
    #[test]
    fn large_robot_straight_cable_breaks_down() {
        let props = CableProperties::new(0.064, 1.0e6, G).unwrap();
        // From a top corner anchor to a platform low in the middle of a 15 m × 11 m frame.
        let span = Span::new(
            Vector3::new(-7.5, -5.5, 5.5),
            Vector3::new(3.0, 2.0, 0.5),
            Vector3::z(),
        )
        .unwrap();
        let mut rows = Vec::new();
        for t in [100.0, 300.0, 1000.0, 3000.0] {
            let s = solve_with_tension(span, props, t).unwrap();
            rows.push((
                t,
                s.angle_error().to_degrees(),
                s.length_error_unstretched(),
                s.sag,
            ));
            println!(
                "T = {t:6.0} N over {:.2} m: angle error {:.3}°, L0 − chord {:.2} mm, sag {:.1} mm, elongation {:.2} mm",
                s.chord_length,
                s.angle_error().to_degrees(),
                s.length_error_unstretched() * 1e3,
                s.sag * 1e3,
                s.elongation() * 1e3
            );
        }
        // At realistic tensions (a few hundred N) the angle error is several tenths of a
        // degree or more and the length error is millimetres: the straight model fails.
        assert!(rows[1].1.abs() > 0.5);
        assert!(rows[2].1.abs() > 0.2);
        assert!(rows[0].2.abs() > 1e-3 && rows[1].2.abs() > 1e-3);
    }

    fn props(mass: f64, ea: f64) -> CableProperties {
        CableProperties::new(mass, ea, G).unwrap()
    }

    #[test]
    fn closure_and_round_trip() {
        let cases = [
            (
                Span::planar([0.0, 0.0], [0.7, -0.4]).unwrap(),
                props(0.0015, 5e4),
            ),
            (
                Span::planar([0.0, 0.0], [3.0, 1.0]).unwrap(),
                props(0.1, 1e5),
            ),
            (
                Span::new(
                    Vector3::new(1.0, 2.0, 6.0),
                    Vector3::new(-8.0, 4.0, 1.0),
                    Vector3::z(),
                )
                .unwrap(),
                props(0.064, 1e6),
            ),
        ];
        for (span, p) in cases {
            let c = span.chord_length();
            for l0 in [0.999 * c, c * 1.0001, c * 1.01, c * 1.2] {
                let s = solve_with_unstretched_length(span, p, l0).unwrap();
                let end = s.point_at(l0);
                assert!(
                    (end - span.attachment()).norm() < 1e-9,
                    "{:e}",
                    (end - span.attachment()).norm()
                );
                assert!((s.point_at(0.0) - span.anchor()).norm() < 1e-12);
                let (l, h) =
                    end_offset(p, l0, s.horizontal_force, s.attachment_vertical_force).unwrap();
                assert!((l - span.horizontal_distance()).abs() < 1e-9);
                assert!((h - span.rise()).abs() < 1e-9);
                // Back through the tension problem.
                let t = solve_with_tension(span, p, s.attachment_tension).unwrap();
                assert!(
                    (t.unstretched_length - l0).abs() < 1e-8 * c,
                    "{} {}",
                    t.unstretched_length,
                    l0
                );
                assert!(
                    (t.horizontal_force - s.horizontal_force).abs() < 1e-6 * s.attachment_tension
                );
                // Force balance: cable weight = sum of the end reactions.
                let total = s.force_on_platform() + s.force_on_anchor();
                let weight = -span.up().into_inner() * p.weight_per_length() * l0;
                assert!((total - weight).norm() < 1e-9 * s.attachment_tension.max(1.0));
                assert!(s.sag >= 0.0 && s.stretched_length >= s.chord_length - 1e-12);
            }
        }
    }

    /// Many small straight elastic segments, each carrying the tension at its midpoint.
    #[test]
    fn matches_numerical_integration() {
        let p = props(0.5, 2e3);
        let span = Span::planar([0.0, 0.0], [2.0, -1.0]).unwrap();
        let s = solve_with_unstretched_length(span, p, 2.4).unwrap();
        let n = 200_000;
        let ds = s.unstretched_length / n as f64;
        let w = p.weight_per_length();
        let (mut x, mut z, mut arc) = (0.0, 0.0, 0.0);
        for k in 0..n {
            let sm = (k as f64 + 0.5) * ds;
            let (tx, tz) = (s.horizontal_force, s.anchor_vertical_force + w * sm);
            let t = tx.hypot(tz);
            let stretch = ds * (1.0 + t / p.axial_stiffness);
            x += stretch * tx / t;
            z += stretch * tz / t;
            arc += stretch;
            if k == n / 3 - 1 {
                let (xa, za) = s.local_point_at((k + 1) as f64 * ds);
                assert!((xa - x).abs() < 1e-9 && (za - z).abs() < 1e-9);
            }
        }
        assert!((x - 2.0).abs() < 1e-9 && (z + 1.0).abs() < 1e-9, "{x} {z}");
        assert!((arc - s.stretched_length).abs() < 1e-9);
        assert!(s.elongation() > 1e-3, "visible stretch");
    }

    #[test]
    fn weightless_limit_is_a_straight_spring() {
        let p = props(1e-12, 1e4);
        let span = Span::planar([0.0, 0.0], [0.6, -0.8]).unwrap();
        let s = solve_with_tension(span, p, 50.0).unwrap();
        assert!((s.unstretched_length * (1.0 + 50.0 / 1e4) - 1.0).abs() < 1e-9);
        assert!((s.elongation() - 50.0 * s.unstretched_length / 1e4).abs() < 1e-9);
        assert!(s.angle_error().abs() < 1e-9);
        let s = solve_with_unstretched_length(span, p, 0.99).unwrap();
        assert!((s.attachment_tension - 1e4 * 0.01 / 0.99).abs() < 1e-6);
    }

    #[test]
    fn inextensible_limit_is_the_cosh_catenary() {
        let w_mass = 0.2;
        let w = w_mass * G;
        // Level span: L0 = 2a sinh(l/2a), sag = a (cosh(l/2a) − 1), H = w a.
        let (l, l0) = (10.0, 10.5);
        let span = Span::planar([0.0, 0.0], [l, 0.0]).unwrap();
        let s = solve_with_unstretched_length(
            span,
            CableProperties::inextensible(w_mass, G).unwrap(),
            l0,
        )
        .unwrap();
        let a = s.horizontal_force / w;
        assert!((2.0 * a * (l / (2.0 * a)).sinh() - l0).abs() < 1e-9);
        assert!((s.sag - a * ((l / (2.0 * a)).cosh() - 1.0)).abs() < 1e-9);
        assert!((s.stretched_length - l0).abs() < 1e-12);
        // Very stiff elastic cable converges to it.
        let e = solve_with_unstretched_length(span, props(w_mass, 1e12), l0).unwrap();
        assert!((e.horizontal_force - s.horizontal_force).abs() < 1e-6 * s.horizontal_force);
        // Inclined span: every sampled point lies on z = a cosh((x − x0)/a) + C.
        let span = Span::planar([0.0, 0.0], [4.0, -3.0]).unwrap();
        let s = solve_with_unstretched_length(
            span,
            CableProperties::inextensible(w_mass, G).unwrap(),
            5.3,
        )
        .unwrap();
        let a = s.horizontal_force / w;
        let x0 = -a * (s.anchor_vertical_force / s.horizontal_force).asinh();
        let c0 = -a * (x0 / a).cosh();
        for q in s.sample(50) {
            assert!((a * ((q.x - x0) / a).cosh() + c0 - q.y).abs() < 1e-9);
        }
    }

    #[test]
    fn vertical_spans() {
        let p = props(0.1, 1e4);
        let span = Span::planar([0.0, 0.0], [0.0, -2.0]).unwrap();
        let s = solve_with_tension(span, p, 20.0).unwrap();
        assert!((s.point_at(s.unstretched_length) - span.attachment()).norm() < 1e-12);
        let s2 = solve_with_unstretched_length(span, p, s.unstretched_length).unwrap();
        assert!((s2.attachment_tension - 20.0).abs() < 1e-9);
        assert!(
            (s.anchor_tension - 20.0 - p.weight_per_length() * s.unstretched_length).abs() < 1e-9
        );
        assert!(matches!(
            solve_with_unstretched_length(span, p, 2.5),
            Err(CatenaryError::SlackVerticalCable { .. })
        ));
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let span = Span::planar([0.0, 0.0], [1.0, -1.0]).unwrap();
        assert!(matches!(
            CableProperties::new(f64::NAN, 1.0, G),
            Err(CatenaryError::NonFinite { .. })
        ));
        assert!(matches!(
            CableProperties::new(-1.0, 1.0, G),
            Err(CatenaryError::NonPositive { .. })
        ));
        assert!(matches!(
            CableProperties::new(1.0, 0.0, G),
            Err(CatenaryError::NonPositive { .. })
        ));
        assert!(matches!(
            CableProperties::new(1.0, f64::NAN, G),
            Err(CatenaryError::NonFinite { .. })
        ));
        assert!(matches!(
            CableProperties::new(1.0, 1.0, 0.0),
            Err(CatenaryError::NonPositive { .. })
        ));
        assert!(matches!(
            Span::planar([0.0, 0.0], [0.0, 0.0]),
            Err(CatenaryError::CoincidentPoints { .. })
        ));
        assert!(matches!(
            Span::planar([0.0, f64::INFINITY], [0.0, 0.0]),
            Err(CatenaryError::NonFinite { .. })
        ));
        assert!(Span::new(Vector3::zeros(), Vector3::x(), Vector3::zeros()).is_err());
        let bad = CableProperties {
            mass_per_length: 0.0,
            axial_stiffness: 1.0,
            gravity: G,
        };
        assert!(solve_with_unstretched_length(span, bad, 2.0).is_err());
        let inext = CableProperties::inextensible(0.01, G).unwrap();
        let e = solve_with_unstretched_length(span, inext, 1.0).unwrap_err();
        assert!(matches!(e, CatenaryError::TooShortForInextensible { .. }));
        assert!(e.to_string().contains("cannot span"));
        assert!(solve_with_unstretched_length(span, inext, f64::NAN).is_err());
        assert!(solve_with_unstretched_length(span, inext, -1.0).is_err());
        assert!(solve_with_tension(span, inext, 0.0).is_err());
        assert!(solve_with_tension(span, inext, f64::INFINITY).is_err());
        // A tension far too small to lift the cable's own weight: no catenary.
        let heavy = props(1.0, 1e6);
        let e = solve_with_tension(Span::planar([0.0, 0.0], [10.0, 0.0]).unwrap(), heavy, 0.1)
            .unwrap_err();
        assert!(matches!(e, CatenaryError::NoConvergence { .. }), "{e}");
        assert!(e.to_string().contains("too low"));
        // Very long and very short cables still solve.
        assert!(solve_with_unstretched_length(span, heavy, 50.0).is_ok());
        assert!(solve_with_unstretched_length(span, heavy, 1.0).is_ok());
    }
}
