//! The four pose models of `docs/conventions.md` and the pose type they share.
//!
//! Every model is a subspace of the rigid-body twist `t = [ṗ; ω]`: a model with `N`
//! degrees of freedom selects `N` of the six twist components (conventions: Pose models).
//! Kinematics is therefore written once, for the full spatial rigid body, and a model
//! only gathers the columns it owns.

use nalgebra::{RealField, SVector, UnitQuaternion, Vector3, convert};

use crate::error::{CoreError, Result};

/// How the platform may move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PoseModel {
    /// The paper's robot: one point in the plane z = 0, pose `(x, y)`, N = 2.
    PlanarPoint,
    /// A rigid body in the plane z = 0, pose `(x, y, yaw)` (yaw about +Z), N = 3.
    PlanarRigid,
    /// One point in space, pose `(x, y, z)`, N = 3.
    SpatialPoint,
    /// A rigid body in space, pose `(x, y, z, rx, ry, rz)` with the rotation vector of `Q`,
    /// N = 6.
    SpatialRigid,
}

impl PoseModel {
    /// Degrees of freedom `N` of the model.
    pub const fn dof(self) -> usize {
        match self {
            PoseModel::PlanarPoint => 2,
            PoseModel::PlanarRigid | PoseModel::SpatialPoint => 3,
            PoseModel::SpatialRigid => 6,
        }
    }

    /// True for the models that live in the plane z = 0 (gravity along −Y).
    pub const fn is_planar(self) -> bool {
        matches!(self, PoseModel::PlanarPoint | PoseModel::PlanarRigid)
    }

    /// True for the models whose cables all meet at one point (attachments `r_i = 0`).
    pub const fn is_point(self) -> bool {
        matches!(self, PoseModel::PlanarPoint | PoseModel::SpatialPoint)
    }

    /// Lower-case name, as used in robot files.
    pub const fn name(self) -> &'static str {
        match self {
            PoseModel::PlanarPoint => "planar_point",
            PoseModel::PlanarRigid => "planar_rigid",
            PoseModel::SpatialPoint => "spatial_point",
            PoseModel::SpatialRigid => "spatial_rigid",
        }
    }

    /// The twist components (0–2: ṗ, 3–5: ω) that the model's `N` coordinates own, in order.
    /// Only the first `dof()` entries are meaningful.
    pub const fn twist_indices(self) -> [usize; 6] {
        match self {
            PoseModel::PlanarPoint => [0, 1, 0, 0, 0, 0],
            PoseModel::PlanarRigid => [0, 1, 5, 0, 0, 0],
            PoseModel::SpatialPoint => [0, 1, 2, 0, 0, 0],
            PoseModel::SpatialRigid => [0, 1, 2, 3, 4, 5],
        }
    }
}

/// A platform pose: position `p` of the platform frame's origin in F and orientation `Q`
/// (platform → F). Point models keep `Q = 1`; planar models keep `p_z = 0` and rotate
/// about +Z only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose<T: RealField + Copy> {
    pub position: Vector3<T>,
    pub orientation: UnitQuaternion<T>,
}

impl<T: RealField + Copy> Pose<T> {
    /// A pose from its position and orientation (platform → F).
    pub fn new(position: Vector3<T>, orientation: UnitQuaternion<T>) -> Self {
        Pose {
            position,
            orientation,
        }
    }

    /// The same pose in another scalar type (e.g. `f32` for a microcontroller).
    pub fn cast<U: RealField + Copy>(&self) -> Pose<U> {
        let q = self.orientation;
        let c = cast_scalar::<T, U>;
        Pose {
            position: self.position.map(c),
            orientation: UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
                c(q.w),
                c(q.i),
                c(q.j),
                c(q.k),
            )),
        }
    }

    /// A pose with identity orientation.
    pub fn from_position(position: Vector3<T>) -> Self {
        Pose {
            position,
            orientation: UnitQuaternion::identity(),
        }
    }

    /// The pose of a model from its `N` coordinates (conventions: Pose models: position, then
    /// yaw for the planar rigid body, the rotation vector for the spatial one).
    pub fn from_coordinates<const N: usize>(model: PoseModel, x: &SVector<T, N>) -> Result<Self> {
        if N != model.dof() {
            return Err(CoreError::ModelMismatch {
                dof: model.dof(),
                n: N,
            });
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(CoreError::NonFinitePose);
        }
        let z = T::zero();
        Ok(match model {
            PoseModel::PlanarPoint => Pose::from_position(Vector3::new(x[0], x[1], z)),
            PoseModel::SpatialPoint => Pose::from_position(Vector3::new(x[0], x[1], x[2])),
            PoseModel::PlanarRigid => Pose {
                position: Vector3::new(x[0], x[1], z),
                orientation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), x[2]),
            },
            PoseModel::SpatialRigid => Pose {
                position: Vector3::new(x[0], x[1], x[2]),
                orientation: UnitQuaternion::from_scaled_axis(Vector3::new(x[3], x[4], x[5])),
            },
        })
    }

    /// The model's `N` coordinates of this pose. Yaw is wrapped to (−π, π]; the rotation
    /// vector has angle in [0, π]. `N` must be the model's degrees of freedom
    /// ([`CoreError::ModelMismatch`] otherwise); [`Robot::coordinates`](crate::Robot::coordinates)
    /// has `N` right by construction.
    pub fn coordinates<const N: usize>(&self, model: PoseModel) -> Result<SVector<T, N>> {
        if N != model.dof() {
            return Err(CoreError::ModelMismatch {
                dof: model.dof(),
                n: N,
            });
        }
        Ok(self.coordinates_unchecked(model))
    }

    /// [`Pose::coordinates`] for an `N` known to be the model's.
    pub(crate) fn coordinates_unchecked<const N: usize>(&self, model: PoseModel) -> SVector<T, N> {
        let mut out = SVector::<T, N>::zeros();
        let p = self.position;
        match model {
            PoseModel::PlanarPoint => {
                out[0] = p.x;
                out[1] = p.y;
            }
            PoseModel::SpatialPoint => {
                out[0] = p.x;
                out[1] = p.y;
                out[2] = p.z;
            }
            PoseModel::PlanarRigid => {
                out[0] = p.x;
                out[1] = p.y;
                let v = self.orientation.scaled_axis();
                // A rotation about ±Z: its signed angle is the z component.
                out[2] = v.z;
            }
            PoseModel::SpatialRigid => {
                let v = self.orientation.scaled_axis();
                for k in 0..3 {
                    out[k] = p[k];
                    out[k + 3] = v[k];
                }
            }
        }
        out
    }

    /// Apply a twist increment `δ = [δp; δω]` (δω in F): `p ← p + δp`,
    /// `Q ← exp([δω]×) Q` (conventions: First-order kinematics; the solver updates on the manifold).
    pub fn retract(&self, dp: &Vector3<T>, dw: &Vector3<T>) -> Self {
        let q = exp_rotation(dw) * self.orientation;
        // Renormalise so that thousands of warm-started updates do not drift off the unit
        // sphere. The product of two unit quaternions is off by rounding only, where one
        // Newton step for 1/|q|, (3 − |q|²)/2, is exact to rounding (its error is of order
        // (|q|² − 1)²) and spares the square root and division on the solver's chain from
        // one step to the next evaluation (`docs/performance.md`, Four cables).
        let q = q.into_inner();
        let n2 = q.norm_squared();
        let half = convert::<f64, T>(0.5);
        let orientation = if (n2 - T::one()).abs() <= convert(1e-8) {
            UnitQuaternion::new_unchecked(q * (half + half + half - half * n2))
        } else {
            UnitQuaternion::new_normalize(q)
        };
        Pose {
            position: self.position + dp,
            orientation,
        }
    }

    /// Apply an increment in the model's `N` coordinates of the twist. `N` must be the
    /// model's degrees of freedom ([`CoreError::ModelMismatch`] otherwise);
    /// [`Robot::retract`](crate::Robot::retract) has `N` right by construction.
    pub fn retract_model<const N: usize>(
        &self,
        model: PoseModel,
        delta: &SVector<T, N>,
    ) -> Result<Self> {
        if N != model.dof() {
            return Err(CoreError::ModelMismatch {
                dof: model.dof(),
                n: N,
            });
        }
        Ok(self.retract_model_unchecked(model, delta))
    }

    /// [`Pose::retract_model`] for an `N` known to be the model's.
    pub(crate) fn retract_model_unchecked<const N: usize>(
        &self,
        model: PoseModel,
        delta: &SVector<T, N>,
    ) -> Self {
        if model.is_point() {
            // No orientation to update: skip the exponential map on the hot path.
            let mut p = self.position;
            for k in 0..N {
                p[k] += delta[k];
            }
            return Pose {
                position: p,
                orientation: self.orientation,
            };
        }
        let mut t = [T::zero(); 6];
        let idx = model.twist_indices();
        for k in 0..N {
            t[idx[k]] = delta[k];
        }
        self.retract(
            &Vector3::new(t[0], t[1], t[2]),
            &Vector3::new(t[3], t[4], t[5]),
        )
    }

    /// The increment `δ` in the model's `N` twist coordinates that carries this pose to
    /// `other` (`self.retract_model(δ) ≈ other`): the position difference and, for rigid
    /// bodies, the rotation vector of `Q_other Q_selfᵀ` (the inverse of
    /// [`Pose::retract_model`]). [`CoreError::ModelMismatch`] when `N` is not the model's.
    pub fn local_model<const N: usize>(
        &self,
        model: PoseModel,
        other: &Pose<T>,
    ) -> Result<SVector<T, N>> {
        if N != model.dof() {
            return Err(CoreError::ModelMismatch {
                dof: model.dof(),
                n: N,
            });
        }
        Ok(self.local_model_unchecked(model, other))
    }

    /// [`Pose::local_model`] for an `N` known to be the model's.
    pub(crate) fn local_model_unchecked<const N: usize>(
        &self,
        model: PoseModel,
        other: &Pose<T>,
    ) -> SVector<T, N> {
        let dp = other.position - self.position;
        let dw = if model.is_point() {
            Vector3::zeros()
        } else {
            (other.orientation * self.orientation.inverse()).scaled_axis()
        };
        let t = [dp.x, dp.y, dp.z, dw.x, dw.y, dw.z];
        let idx = model.twist_indices();
        SVector::<T, N>::from_fn(|k, _| t[idx[k]])
    }

    /// True when every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.position.iter().all(|v| v.is_finite())
            && self.orientation.coords.iter().all(|v| v.is_finite())
    }
}

/// `exp([δω]×)` as a unit quaternion. Solver steps near convergence turn by microradians:
/// below 0.01 rad of half-angle the series of cos a and sin a / a to a⁶ are exact to
/// rounding (the next terms are below 3e-21), which spares the sine and cosine.
fn exp_rotation<T: RealField + Copy>(dw: &Vector3<T>) -> UnitQuaternion<T> {
    let a2 = dw.norm_squared() * convert::<f64, T>(0.25);
    if a2 >= convert::<f64, T>(1e-4) {
        return UnitQuaternion::from_scaled_axis(*dw);
    }
    let c = T::one()
        - a2 * (convert::<f64, T>(0.5)
            - a2 * (convert::<f64, T>(1.0 / 24.0) - a2 * convert::<f64, T>(1.0 / 720.0)));
    // sin(a)/a · (dw/2): the quaternion's vector part.
    let s = convert::<f64, T>(0.5)
        * (T::one()
            - a2 * (convert::<f64, T>(1.0 / 6.0)
                - a2 * (convert::<f64, T>(1.0 / 120.0) - a2 * convert::<f64, T>(1.0 / 5040.0))));
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(c, dw.x * s, dw.y * s, dw.z * s))
}

/// One scalar in another scalar type, through f64 (every `RealField` converts to and from
/// it); NaN if it does not.
pub(crate) fn cast_scalar<T: RealField + Copy, U: RealField + Copy>(x: T) -> U {
    convert::<f64, U>(nalgebra::try_convert::<T, f64>(x).unwrap_or(f64::NAN))
}

#[cfg(test)]
mod tests {
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};

    use super::{Pose, exp_rotation};

    /// The renormalisation of `retract` by one Newton step against nalgebra's
    /// `new_normalize` of the same product, for turns from a microradian to several
    /// radians about varied axes, and from a start off the unit sphere (which takes the
    /// full normalisation).
    #[test]
    fn retract_normalises_like_nalgebra() {
        let start = Pose {
            position: Vector3::new(0.1, -0.2, 0.8),
            orientation: UnitQuaternion::from_euler_angles(0.3, -1.2, 2.0),
        };
        for k in 0..400 {
            let t = k as f64;
            let axis = Vector3::new(t.sin(), (1.7 * t).cos(), (0.3 * t).sin() + 0.1).normalize();
            let dw = axis * 10f64.powf(-6.0 + 6.7 * t / 400.0);
            let got = start.retract(&Vector3::zeros(), &dw).orientation;
            let product = exp_rotation(&dw).into_inner() * start.orientation.into_inner();
            let want = UnitQuaternion::new_normalize(product);
            assert!(
                (got.coords - want.coords).norm() <= 4.0 * f64::EPSILON,
                "{dw}: {got} against {want}"
            );
            assert!((got.coords.norm() - 1.0).abs() <= 2.0 * f64::EPSILON);
        }
        let off = Pose {
            orientation: UnitQuaternion::new_unchecked(Quaternion::new(1.1, 0.0, 0.2, 0.0)),
            ..start
        };
        let got = off.retract(&Vector3::zeros(), &Vector3::new(1e-3, 0.0, 0.0));
        assert!((got.orientation.coords.norm() - 1.0).abs() <= 2.0 * f64::EPSILON);
    }
}
