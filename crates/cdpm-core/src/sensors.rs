//! Which measurements a robot has, which a sample carries, and the estimator that picks
//! among them (conventions: Measurements, Estimation).

use nalgebra::RealField;

use crate::error::{CoreError, Measurement, Result};

/// `row` and `row_mut` of a per-cable layout `$ty` (its type parameter, if any, in brackets) (fields `length`, `theta`, `phi`, each `[X; M]`):
/// the one place where a [`Measurement`] picks its array, for the mask, the measurements,
/// the residuals and the weights.
macro_rules! cable_rows {
    ($ty:ident [$($t:ident)?], $x:ty) => {
        impl<$($t,)? const M: usize> $ty<$($t,)? M> {
            #[inline]
            pub(crate) fn row(&self, m: Measurement) -> &[$x; M] {
                match m {
                    Measurement::Length => &self.length,
                    Measurement::Theta => &self.theta,
                    Measurement::Phi => &self.phi,
                }
            }

            #[inline]
            pub(crate) fn row_mut(&mut self, m: Measurement) -> &mut [$x; M] {
                match m {
                    Measurement::Length => &mut self.length,
                    Measurement::Theta => &mut self.theta,
                    Measurement::Phi => &mut self.phi,
                }
            }
        }
    };
}
pub(crate) use cable_rows;

cable_rows!(Mask [], bool);

/// The cable measurements of `values` in use by `mask`, cable by cable, whose value `better`
/// prefers to every one before it (ties: the first).
pub(crate) fn best_in_use<T: Copy, const M: usize>(
    mask: &Mask<M>,
    values: impl Fn(Measurement) -> [T; M],
    better: impl Fn(T, T) -> bool,
) -> Option<(usize, Measurement, T)> {
    let rows = Measurement::ALL.map(&values);
    let mut best: Option<(usize, Measurement, T)> = None;
    for i in 0..M {
        for (m, row) in Measurement::ALL.into_iter().zip(&rows) {
            if mask.get(i, m) && best.is_none_or(|(_, _, b)| better(row[i], b)) {
                best = Some((i, m, row[i]));
            }
        }
    }
    best
}

fn check_cable<const M: usize>(cable: usize) -> Result<()> {
    if cable < M {
        Ok(())
    } else {
        Err(CoreError::CableIndex { cable, cables: M })
    }
}

/// The sensors of one cable: each measurement present with its σ (standard deviation or
/// error bound, eq. 20), or absent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableSensors<T> {
    /// σ of the length ρ, in metres.
    pub length: Option<T>,
    /// σ of the angle θ, in radians. Planar robots have no θ.
    pub theta: Option<T>,
    /// σ of the angle φ, in radians.
    pub phi: Option<T>,
}

impl<T: Copy> CableSensors<T> {
    /// The σ of one measurement, if the cable has that sensor.
    pub fn sigma(&self, m: Measurement) -> Option<T> {
        match m {
            Measurement::Length => self.length,
            Measurement::Theta => self.theta,
            Measurement::Phi => self.phi,
        }
    }
}

/// The three estimators of the paper's experiment: one solver, three sensor masks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Cable lengths only (the conventional forward kinematics).
    Lengths,
    /// Cable angles only.
    Angles,
    /// Both, weighted by eq. (20).
    Fusion,
}

impl Method {
    /// Whether the estimator uses this kind of measurement.
    pub const fn uses(self, m: Measurement) -> bool {
        match self {
            Method::Lengths => matches!(m, Measurement::Length),
            Method::Angles => !matches!(m, Measurement::Length),
            Method::Fusion => true,
        }
    }

    /// Lower-case name (`lengths`, `angles`, `fusion`).
    pub const fn name(self) -> &'static str {
        match self {
            Method::Lengths => "lengths",
            Method::Angles => "angles",
            Method::Fusion => "fusion",
        }
    }

    /// All three, in the paper's order.
    pub const ALL: [Method; 3] = [Method::Lengths, Method::Angles, Method::Fusion];
}

/// Which measurements one sample carries (`false` = missing, e.g. a dropped message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mask<const M: usize> {
    pub length: [bool; M],
    pub theta: [bool; M],
    pub phi: [bool; M],
    /// The platform's attitude reading (conventions: Attitude and tilt).
    pub attitude: bool,
    /// The platform's inclinometer reading.
    pub tilt: bool,
}

impl<const M: usize> Mask<M> {
    /// Every measurement present.
    pub const ALL: Self = Mask {
        length: [true; M],
        theta: [true; M],
        phi: [true; M],
        attitude: true,
        tilt: true,
    };
    /// Nothing present.
    pub const NONE: Self = Mask {
        length: [false; M],
        theta: [false; M],
        phi: [false; M],
        attitude: false,
        tilt: false,
    };

    /// Whether measurement `m` of cable `i` is present (`false` for a cable `i ≥ M`).
    pub fn get(&self, i: usize, m: Measurement) -> bool {
        i < M && self.row(m)[i]
    }

    /// Mark measurement `m` of cable `i` present or missing; an error for a cable `i ≥ M`.
    pub fn set(&mut self, i: usize, m: Measurement, present: bool) -> Result<()> {
        check_cable::<M>(i)?;
        self.set_unchecked(i, m, present);
        Ok(())
    }

    pub(crate) fn set_unchecked(&mut self, i: usize, m: Measurement, present: bool) {
        self.row_mut(m)[i] = present;
    }

    /// Mark every measurement of cable `i` present or missing (a slack or broken cable);
    /// an error for a cable `i ≥ M`.
    pub fn set_cable(&mut self, i: usize, present: bool) -> Result<()> {
        check_cable::<M>(i)?;
        for m in Measurement::ALL {
            self.set_unchecked(i, m, present);
        }
        Ok(())
    }
}

/// Declares a struct with one value per measurement of a sample, in the layout of
/// [`Measurements`]: `length`, `theta` and `phi` (one entry per cable), `attitude` (the
/// attitude sensor's three, about the platform's x, y, z axes except in `Measurements`),
/// `tilt` (the inclinometer's roll and pitch) and `mask`, then any further fields; with
/// [`cable_rows!`]'s `row` and `row_mut`. A new measurement kind is a field here, so that
/// measurements, residuals and weights keep one layout.
macro_rules! per_measurement {
    (
        $(#[$meta:meta])*
        pub struct $name:ident { mask: $mask_doc:literal $(, $(#[$fm:meta])* $field:ident: $fty:ty)* $(,)? }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $name<T, const M: usize> {
            /// Per cable: its length ρ_i.
            pub length: [T; M],
            /// Per cable: its angle θ_i.
            pub theta: [T; M],
            /// Per cable: its angle φ_i.
            pub phi: [T; M],
            /// The attitude sensor's three (conventions: Attitude and tilt).
            pub attitude: [T; 3],
            /// The inclinometer's roll and pitch.
            pub tilt: [T; 2],
            #[doc = $mask_doc]
            pub mask: Mask<M>,
            $($(#[$fm])* pub $field: $fty,)*
        }

        $crate::sensors::cable_rows!($name[T], T);
    };
}
pub(crate) use per_measurement;

per_measurement! {
    /// One sample of measurements: `z` of eq. (19), lengths in metres, angles in radians;
    /// `attitude` is the rotation vector of the attitude sensor's orientation in F, radians
    /// (conventions: Attitude and tilt). Values whose mask bit is false are ignored (they may
    /// hold anything, NaN included).
    pub struct Measurements { mask: "Which values are present." }
}

impl<T: RealField + Copy, const M: usize> Measurements<T, M> {
    /// A sample with no measurement present (all values zero).
    pub fn empty() -> Self {
        Measurements {
            length: [T::zero(); M],
            theta: [T::zero(); M],
            phi: [T::zero(); M],
            attitude: [T::zero(); 3],
            tilt: [T::zero(); 2],
            mask: Mask::NONE,
        }
    }

    /// The value of measurement `m` of cable `i` (whether present or not); `None` for a
    /// cable `i ≥ M`.
    pub fn value(&self, i: usize, m: Measurement) -> Option<T> {
        (i < M).then(|| self.value_unchecked(i, m))
    }

    pub(crate) fn value_unchecked(&self, i: usize, m: Measurement) -> T {
        self.row(m)[i]
    }

    /// Set measurement `m` of cable `i` and mark it present; an error for a cable `i ≥ M`.
    pub fn set(&mut self, i: usize, m: Measurement, value: T) -> Result<()> {
        check_cable::<M>(i)?;
        self.set_unchecked(i, m, value);
        Ok(())
    }

    pub(crate) fn set_unchecked(&mut self, i: usize, m: Measurement, value: T) {
        self.row_mut(m)[i] = value;
        self.mask.set_unchecked(i, m, true);
    }

    /// The same sample in another scalar type (e.g. `f32` for a microcontroller).
    pub fn cast<U: RealField + Copy>(&self) -> Measurements<U, M> {
        let c = |a: &[T; M]| a.map(crate::model::cast_scalar::<T, U>);
        Measurements {
            length: c(&self.length),
            theta: c(&self.theta),
            phi: c(&self.phi),
            attitude: self.attitude.map(crate::model::cast_scalar::<T, U>),
            tilt: self.tilt.map(crate::model::cast_scalar::<T, U>),
            mask: self.mask,
        }
    }

    /// Mark every non-finite value missing, so that NaN can stand for "no reading"
    /// (the convention of the Python and CLI front ends).
    pub fn mask_non_finite(&mut self) {
        for i in 0..M {
            for m in Measurement::ALL {
                if !self.value_unchecked(i, m).is_finite() {
                    self.mask.set_unchecked(i, m, false);
                }
            }
        }
        if self.attitude.iter().any(|v| !v.is_finite()) {
            self.mask.attitude = false;
        }
        if self.tilt.iter().any(|v| !v.is_finite()) {
            self.mask.tilt = false;
        }
    }

    /// Set the attitude reading (a rotation vector) and mark it present.
    pub fn set_attitude(&mut self, reading: [T; 3]) {
        self.attitude = reading;
        self.mask.attitude = true;
    }

    /// Set the inclinometer reading (roll, pitch) and mark it present.
    pub fn set_tilt(&mut self, reading: [T; 2]) {
        self.tilt = reading;
        self.mask.tilt = true;
    }
}

impl Measurement {
    /// The three measurements of a cable, in storage order.
    pub const ALL: [Measurement; 3] = [Measurement::Length, Measurement::Theta, Measurement::Phi];
}
