//! The robot description: anchors `a_i`, anchor frames `Q_Ai`, attachments `r_i`, the
//! pose model, and the sensors of every cable (conventions: Symbols and frames).

use nalgebra::{Matrix3, RealField, SVector, Vector3, convert};

use crate::error::{CoreError, Degeneracy, Measurement, PlatformSensor, Result};
use crate::model::{Pose, PoseModel};
use crate::platform_sensors::{AttitudeSensor, TiltSensor};
use crate::sensors::CableSensors;

/// A cable robot with `M` cables whose pose has `N` degrees of freedom.
///
/// Construct it with [`Robot::planar_point`], [`Robot::planar_rigid`],
/// [`Robot::spatial_point`], [`Robot::spatial_rigid`] or [`Robot::new`]; every
/// constructor validates the geometry, so a `Robot` in hand is always usable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot<T: RealField + Copy, const M: usize, const N: usize> {
    model: PoseModel,
    anchors: [Vector3<T>; M],
    frames: [Matrix3<T>; M],
    attachments: [Vector3<T>; M],
    sensors: [CableSensors<T>; M],
    alpha_length: T,
    alpha_angle: T,
    /// `1/(ασ)` per cable and measurement (eq. 20), 0 where the sensor is absent: the hot
    /// loop reads it instead of dividing.
    weights: [[T; 3]; M],
    /// Squared length below which a cable direction is undefined, from the robot's size.
    tiny_sq: T,
    /// Distance from the origin beyond which a pose or length is out of the robot's reach:
    /// `REACH` times the size of the anchor layout.
    reach: T,
    /// The geometry again, one array per coordinate, for the solver's vectorised loops.
    lanes: Lanes<T, M>,
    /// Swivel-pulley radius of every cable, 0 for a point anchor (conventions: Swivel
    /// pulleys).
    pulleys: [T; M],
    /// Whether any radius is non-zero: the solver's point-anchor path otherwise.
    any_pulley: bool,
    /// The platform's attitude sensor and inclinometer, if it has them.
    attitude: Option<AttitudeSensor<T>>,
    tilt: Option<TiltSensor<T>>,
}

/// Anchors, attachments and anchor frames as structure-of-arrays: `a[k][i]` is coordinate
/// `k` of anchor `i`, `q[3 c + r][i]` entry `(r, c)` of `Q_Ai`. The solver's per-cable
/// loops then run over contiguous arrays, which the compiler turns into SIMD.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Lanes<T, const M: usize> {
    pub a: [[T; M]; 3],
    pub r: [[T; M]; 3],
    pub q: [[T; M]; 9],
}

impl<T: RealField + Copy, const M: usize> Lanes<T, M> {
    fn new(
        anchors: &[Vector3<T>; M],
        attachments: &[Vector3<T>; M],
        frames: &[Matrix3<T>; M],
    ) -> Self {
        let mut l = Lanes {
            a: [[T::zero(); M]; 3],
            r: [[T::zero(); M]; 3],
            q: [[T::zero(); M]; 9],
        };
        for i in 0..M {
            for k in 0..3 {
                l.a[k][i] = anchors[i][k];
                l.r[k][i] = attachments[i][k];
            }
            for c in 0..3 {
                for r in 0..3 {
                    l.q[3 * c + r][i] = frames[i][(r, c)];
                }
            }
        }
        l
    }
}

/// The range a σ (metres or radians) and an α weight must lie in. Below 1e-9 the weights
/// `1/σ²` of eq. (20) leave the range in which f32 costs stay finite for any measurement
/// the robot can produce; above 1e6 a sensor carries no information.
pub const SIGMA_RANGE: (f64, f64) = (1e-9, 1e6);

/// Poses and lengths farther than this many times the size of the anchor layout (its
/// largest coordinate, at least 1 m) are beyond the robot's reach: a solve that ends there
/// has diverged, a length that long is impossible.
pub const REACH: f64 = 1e6;

fn in_sigma_range<T: RealField + Copy>(s: T) -> bool {
    s.is_finite() && s >= convert::<f64, T>(SIGMA_RANGE.0) && s <= convert::<f64, T>(SIGMA_RANGE.1)
}

/// Default σ of a length: the paper's ±2 cm bound (Sec. V).
pub const DEFAULT_SIGMA_LENGTH: f64 = 0.02;
/// Default σ of an angle: the paper's ±1.8° bound (Sec. V), in radians.
pub const DEFAULT_SIGMA_ANGLE: f64 = 1.8 * core::f64::consts::PI / 180.0;

fn finite3<T: RealField + Copy>(v: &Vector3<T>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Default anchor frames (conventions: Measurements): z axis down (−Y for planar robots, −Z
/// for spatial ones), x axis horizontal toward the centroid of the anchors, y = z × x.
/// An anchor straight above the centroid gets x = +X. For the paper's robot this is
/// exactly eq. (24): x = +X at anchor 1 and −X at anchor 2.
pub fn default_anchor_frames<T: RealField + Copy, const M: usize>(
    anchors: &[Vector3<T>; M],
    planar: bool,
) -> [Matrix3<T>; M] {
    let down = if planar { -Vector3::y() } else { -Vector3::z() };
    let mut centroid = Vector3::zeros();
    for a in anchors {
        centroid += a;
    }
    centroid /= convert::<f64, T>(M as f64);
    // Scale for "is this horizontal offset zero?": the size of the anchor layout.
    let mut scale = T::zero();
    for a in anchors {
        scale = scale.max((a - centroid).norm());
    }
    let tiny = scale * convert::<f64, T>(1e-9);
    let mut frames = [Matrix3::identity(); M];
    for (frame, a) in frames.iter_mut().zip(anchors) {
        let to_c = centroid - a;
        let horizontal = to_c - down * down.dot(&to_c);
        let n = horizontal.norm();
        let x = if n > tiny {
            horizontal / n
        } else {
            Vector3::x()
        };
        let y = down.cross(&x);
        *frame = Matrix3::from_columns(&[x, y, down]);
    }
    frames
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// A robot of any pose model from 3-D points. `frames = None` takes the default anchor
    /// frames. Sensors default to what the model can measure: length and φ for planar
    /// robots, length, θ and φ for spatial ones, with the paper's σ.
    ///
    /// A robot without cables (`M = 0`) does not compile.
    pub fn new(
        model: PoseModel,
        anchors: [Vector3<T>; M],
        attachments: [Vector3<T>; M],
        frames: Option<[Matrix3<T>; M]>,
    ) -> Result<Self> {
        const { assert!(M > 0, "a robot needs at least one cable") };
        if model.dof() != N {
            return Err(CoreError::ModelMismatch {
                dof: model.dof(),
                n: N,
            });
        }
        for i in 0..M {
            if !finite3(&anchors[i]) || !finite3(&attachments[i]) {
                return Err(CoreError::DegenerateGeometry {
                    cable: i,
                    kind: Degeneracy::NonFiniteGeometry,
                });
            }
            let zero = T::zero();
            let out_of_plane =
                model.is_planar() && (anchors[i].z != zero || attachments[i].z != zero);
            let point_attached = model.is_point() && attachments[i] != Vector3::zeros();
            if out_of_plane || point_attached {
                return Err(CoreError::DegenerateGeometry {
                    cable: i,
                    kind: Degeneracy::OutOfModel,
                });
            }
        }
        // Two anchors with the same exit point and the same attachment are one cable twice:
        // their rows are identical and the pose loses a direction.
        for i in 0..M {
            for j in i + 1..M {
                if anchors[i] == anchors[j] && attachments[i] == attachments[j] {
                    return Err(CoreError::DegenerateGeometry {
                        cable: j,
                        kind: Degeneracy::CoincidentAnchors,
                    });
                }
            }
        }
        let frames = match frames {
            Some(f) => {
                for (i, q) in f.iter().enumerate() {
                    check_rotation(q)
                        .map_err(|kind| CoreError::DegenerateGeometry { cable: i, kind })?;
                }
                f
            }
            None => default_anchor_frames(&anchors, model.is_planar()),
        };
        let sl = convert::<f64, T>(DEFAULT_SIGMA_LENGTH);
        let sa = convert::<f64, T>(DEFAULT_SIGMA_ANGLE);
        let sensors = CableSensors {
            length: Some(sl),
            theta: if model.is_planar() { None } else { Some(sa) },
            phi: Some(sa),
        };
        let mut scale = T::one();
        for a in &anchors {
            scale = scale.max(a.abs().max());
        }
        let lanes = Lanes::new(&anchors, &attachments, &frames);
        let mut robot = Robot {
            model,
            lanes,
            anchors,
            frames,
            attachments,
            sensors: [sensors; M],
            alpha_length: T::one(),
            alpha_angle: T::one(),
            weights: [[T::zero(); 3]; M],
            pulleys: [T::zero(); M],
            any_pulley: false,
            attitude: None,
            tilt: None,
            // Any ρ² below (1e-6 · eps · size²) cannot carry a direction in floating point.
            tiny_sq: scale * scale * T::default_epsilon() * convert::<f64, T>(1e-6),
            reach: scale * convert::<f64, T>(REACH),
        };
        robot.update_weights();
        Ok(robot)
    }

    /// Replace the sensors of every cable. σ must be finite and in [`SIGMA_RANGE`]; planar
    /// robots cannot have θ (it is identically zero in the plane).
    pub fn with_sensors(mut self, sensors: [CableSensors<T>; M]) -> Result<Self> {
        for (i, s) in sensors.iter().enumerate() {
            for m in Measurement::ALL {
                if let Some(sigma) = s.sigma(m) {
                    if !in_sigma_range(sigma) {
                        return Err(CoreError::InvalidSigma {
                            cable: i,
                            measurement: m,
                        });
                    }
                    if m == Measurement::Theta && self.model.is_planar() {
                        return Err(CoreError::DegenerateGeometry {
                            cable: i,
                            kind: Degeneracy::OutOfModel,
                        });
                    }
                }
            }
        }
        self.sensors = sensors;
        self.update_weights();
        Ok(self)
    }

    fn update_weights(&mut self) {
        for i in 0..M {
            for (k, m) in Measurement::ALL.into_iter().enumerate() {
                self.weights[i][k] = self.weight(i, m).unwrap_or(T::zero());
            }
        }
    }

    /// The precomputed weight of measurement `k` (0 length, 1 θ, 2 φ) of cable `i`, 0 if absent.
    #[inline]
    pub(crate) fn weight_fast(&self, i: usize, k: usize) -> T {
        self.weights[i][k]
    }

    /// Replace the sensors of one cable (see [`Robot::with_sensors`]); the others keep theirs.
    pub fn with_cable_sensors(self, cable: usize, sensors: CableSensors<T>) -> Result<Self> {
        if cable >= M {
            return Err(CoreError::CableIndex { cable, cables: M });
        }
        let mut s = self.sensors;
        s[cable] = sensors;
        self.with_sensors(s)
    }

    /// Set the σ of one measurement of one cable, which must have that sensor (see
    /// [`Robot::with_sensors`]); `None` removes the sensor.
    pub fn with_sigma(self, cable: usize, m: Measurement, sigma: Option<T>) -> Result<Self> {
        if cable >= M {
            return Err(CoreError::CableIndex { cable, cables: M });
        }
        let mut s = self.sensors[cable];
        match m {
            Measurement::Length => s.length = sigma,
            Measurement::Theta => s.theta = sigma,
            Measurement::Phi => s.phi = sigma,
        }
        self.with_cable_sensors(cable, s)
    }

    /// Distance from the origin beyond which poses and lengths are out of reach ([`REACH`]).
    #[inline]
    pub fn reach(&self) -> T {
        self.reach
    }

    /// Squared cable length below which directions are undefined.
    #[inline]
    pub(crate) fn tiny_sq(&self) -> T {
        self.tiny_sq
    }

    /// The geometry as structure-of-arrays.
    #[inline]
    pub(crate) fn lanes(&self) -> &Lanes<T, M> {
        &self.lanes
    }

    /// Give cables swivel pulleys: `radii[i]` is the pulley radius of cable `i` in metres,
    /// 0 for a point anchor (conventions: Swivel pulleys). The pulley swivels about the
    /// anchor frame's x axis through the anchor, and the cable arrives travelling along
    /// `+x_A`: the anchor frames must be set up that way.
    pub fn with_pulleys(mut self, radii: [T; M]) -> Result<Self> {
        for (i, r) in radii.iter().enumerate() {
            if !(r.is_finite() && *r >= T::zero()) {
                return Err(CoreError::DegenerateGeometry {
                    cable: i,
                    kind: Degeneracy::InvalidPulleyRadius,
                });
            }
        }
        self.pulleys = radii;
        self.any_pulley = radii.iter().any(|r| *r > T::zero());
        Ok(self)
    }

    /// Give the platform an attitude sensor (AHRS/IMU orientation; conventions: Attitude
    /// and tilt), or remove it with `None`. Spatial rigid bodies only.
    pub fn with_attitude(mut self, sensor: Option<AttitudeSensor<T>>) -> Result<Self> {
        if let Some(a) = sensor
            && !platform_ok(self.model, &a.sigma, &a.mount)
        {
            return Err(CoreError::InvalidPlatformSensor {
                sensor: PlatformSensor::Attitude,
            });
        }
        self.attitude = sensor;
        Ok(self)
    }

    /// Give the platform a two-axis inclinometer (roll and pitch; conventions: Attitude
    /// and tilt), or remove it with `None`. Spatial rigid bodies only.
    pub fn with_tilt(mut self, sensor: Option<TiltSensor<T>>) -> Result<Self> {
        if let Some(t) = sensor
            && !platform_ok(self.model, &t.sigma, &t.mount)
        {
            return Err(CoreError::InvalidPlatformSensor {
                sensor: PlatformSensor::Tilt,
            });
        }
        self.tilt = sensor;
        Ok(self)
    }

    /// The platform's attitude sensor, if it has one.
    pub fn attitude_sensor(&self) -> Option<&AttitudeSensor<T>> {
        self.attitude.as_ref()
    }

    /// The platform's inclinometer, if it has one.
    pub fn tilt_sensor(&self) -> Option<&TiltSensor<T>> {
        self.tilt.as_ref()
    }

    /// The swivel-pulley radius of every cable (0: a point anchor).
    pub fn pulley_radii(&self) -> &[T; M] {
        &self.pulleys
    }

    /// True when some cable has a swivel pulley.
    #[inline]
    pub fn has_pulleys(&self) -> bool {
        self.any_pulley
    }

    /// Set the same σ on every length and every angle sensor the robot has.
    pub fn with_sigmas(self, sigma_length: T, sigma_angle: T) -> Result<Self> {
        let mut s = self.sensors;
        for c in s.iter_mut() {
            c.length = c.length.map(|_| sigma_length);
            c.theta = c.theta.map(|_| sigma_angle);
            c.phi = c.phi.map(|_| sigma_angle);
        }
        self.with_sensors(s)
    }

    /// Set the unit-normalising weights α_ρ and α_ψ of eq. (20) (default 1).
    pub fn with_alpha(mut self, alpha_length: T, alpha_angle: T) -> Result<Self> {
        let ok = in_sigma_range::<T>;
        if !ok(alpha_length) {
            return Err(CoreError::InvalidAlpha {
                measurement: Measurement::Length,
            });
        }
        if !ok(alpha_angle) {
            return Err(CoreError::InvalidAlpha {
                measurement: Measurement::Phi,
            });
        }
        self.alpha_length = alpha_length;
        self.alpha_angle = alpha_angle;
        self.update_weights();
        Ok(self)
    }

    /// The model's `N` coordinates of a pose ([`Pose::coordinates`], conventions: Pose models).
    pub fn coordinates(&self, pose: &Pose<T>) -> SVector<T, N> {
        pose.coordinates_unchecked(self.model)
    }

    /// A pose moved by an increment in the model's `N` twist coordinates
    /// ([`Pose::retract_model`]).
    pub fn retract(&self, pose: &Pose<T>, delta: &SVector<T, N>) -> Pose<T> {
        pose.retract_model_unchecked(self.model, delta)
    }

    /// The increment in the model's `N` twist coordinates from `pose` to `other`, the
    /// inverse of [`Robot::retract`] ([`Pose::local_model`]).
    pub fn local(&self, pose: &Pose<T>, other: &Pose<T>) -> SVector<T, N> {
        pose.local_model_unchecked(self.model, other)
    }

    /// The same robot in another scalar type (e.g. `f32` for a microcontroller), checked
    /// again: geometry or σ that the narrower type cannot represent are an error. Pulleys
    /// and platform sensors are cast with the rest.
    pub fn cast<U: RealField + Copy>(&self) -> Result<Robot<U, M, N>> {
        let c = crate::model::cast_scalar::<T, U>;
        let v = |x: &[Vector3<T>; M]| x.map(|p| p.map(c));
        let frames = self.frames.map(|q| q.map(c));
        let o = |s: Option<T>| s.map(c);
        let sensors = self.sensors.map(|s| CableSensors {
            length: o(s.length),
            theta: o(s.theta),
            phi: o(s.phi),
        });
        Robot::new(
            self.model,
            v(&self.anchors),
            v(&self.attachments),
            Some(frames),
        )?
        .with_sensors(sensors)?
        .with_alpha(
            crate::model::cast_scalar(self.alpha_length),
            crate::model::cast_scalar(self.alpha_angle),
        )?
        .with_pulleys(self.pulleys.map(c))?
        .with_attitude(self.attitude.map(|a| AttitudeSensor {
            sigma: a.sigma.map(c),
            mount: cast_rotation(&a.mount),
        }))?
        .with_tilt(self.tilt.map(|t| TiltSensor {
            sigma: t.sigma.map(c),
            mount: cast_rotation(&t.mount),
        }))
    }

    /// The pose model.
    pub fn model(&self) -> PoseModel {
        self.model
    }
    /// Anchor points `a_i` in F.
    pub fn anchors(&self) -> &[Vector3<T>; M] {
        &self.anchors
    }
    /// Anchor-frame orientations `Q_Ai` (columns: the frame's axes in F).
    pub fn anchor_frames(&self) -> &[Matrix3<T>; M] {
        &self.frames
    }
    /// Attachment points `r_i` in the platform frame.
    pub fn attachments(&self) -> &[Vector3<T>; M] {
        &self.attachments
    }
    /// The sensors of every cable.
    pub fn sensors(&self) -> &[CableSensors<T>; M] {
        &self.sensors
    }
    /// α_ρ and α_ψ of eq. (20).
    pub fn alpha(&self) -> (T, T) {
        (self.alpha_length, self.alpha_angle)
    }

    /// The weight `1 / (α σ)` of measurement `m` of cable `i` (eq. 20), if that sensor
    /// exists; `None` also for a cable index `i ≥ M`.
    #[inline]
    pub fn weight(&self, i: usize, m: Measurement) -> Option<T> {
        if i >= M {
            return None;
        }
        let alpha = if m == Measurement::Length {
            self.alpha_length
        } else {
            self.alpha_angle
        };
        self.sensors[i].sigma(m).map(|s| T::one() / (alpha * s))
    }
}

/// A platform sensor is valid: σ in [`SIGMA_RANGE`] (as a cable's: outside it the weights
/// overflow or carry nothing), a finite mount, a spatial rigid body.
fn platform_ok<T: RealField + Copy>(
    model: PoseModel,
    sigma: &[T],
    mount: &nalgebra::UnitQuaternion<T>,
) -> bool {
    model == PoseModel::SpatialRigid
        && sigma.iter().all(|s| in_sigma_range(*s))
        && mount.coords.iter().all(|v| v.is_finite())
}

/// Orthonormal with det +1, to a tolerance fit for user-typed matrices.
fn check_rotation<T: RealField + Copy>(q: &Matrix3<T>) -> core::result::Result<(), Degeneracy> {
    if q.iter().any(|v| !v.is_finite()) {
        return Err(Degeneracy::NonFiniteGeometry);
    }
    let tol = convert::<f64, T>(1e-5);
    let e = q.transpose() * q - Matrix3::identity();
    if e.iter().any(|v| v.abs() > tol) || (q.determinant() - T::one()).abs() > tol {
        return Err(Degeneracy::NotARotation);
    }
    Ok(())
}

fn lift2<T: RealField + Copy, const M: usize>(p: &[[T; 2]; M]) -> [Vector3<T>; M] {
    let mut out = [Vector3::zeros(); M];
    for (o, q) in out.iter_mut().zip(p) {
        *o = Vector3::new(q[0], q[1], T::zero());
    }
    out
}

fn lift3<T: RealField + Copy, const M: usize>(p: &[[T; 3]; M]) -> [Vector3<T>; M] {
    let mut out = [Vector3::zeros(); M];
    for (o, q) in out.iter_mut().zip(p) {
        *o = Vector3::new(q[0], q[1], q[2]);
    }
    out
}

impl<T: RealField + Copy, const M: usize> Robot<T, M, 2> {
    /// The paper's robot shape: all cables meet at one point in the plane z = 0.
    /// `Robot::planar_point([[0.0, 0.0], [1.0, 0.0]])` is the robot of Fig. 4.
    pub fn planar_point(anchors: [[T; 2]; M]) -> Result<Self> {
        Self::new(
            PoseModel::PlanarPoint,
            lift2(&anchors),
            [Vector3::zeros(); M],
            None,
        )
    }
}

impl<T: RealField + Copy, const M: usize> Robot<T, M, 3> {
    /// A rigid body in the plane z = 0, pose `(x, y, yaw)`.
    pub fn planar_rigid(anchors: [[T; 2]; M], attachments: [[T; 2]; M]) -> Result<Self> {
        Self::new(
            PoseModel::PlanarRigid,
            lift2(&anchors),
            lift2(&attachments),
            None,
        )
    }

    /// One point in space, pose `(x, y, z)`.
    pub fn spatial_point(anchors: [[T; 3]; M]) -> Result<Self> {
        Self::new(
            PoseModel::SpatialPoint,
            lift3(&anchors),
            [Vector3::zeros(); M],
            None,
        )
    }
}

impl<T: RealField + Copy, const M: usize> Robot<T, M, 6> {
    /// A rigid body in space, pose `(p, Q)`.
    pub fn spatial_rigid(anchors: [[T; 3]; M], attachments: [[T; 3]; M]) -> Result<Self> {
        Self::new(
            PoseModel::SpatialRigid,
            lift3(&anchors),
            lift3(&attachments),
            None,
        )
    }
}

/// A unit quaternion in another scalar type, normalised again in it.
fn cast_rotation<T: RealField + Copy, U: RealField + Copy>(
    q: &nalgebra::UnitQuaternion<T>,
) -> nalgebra::UnitQuaternion<U> {
    let coords = q.coords.map(crate::model::cast_scalar::<T, U>);
    nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::from(coords))
}
