//! The one error type of the core: small, `Copy`, and allocation-free.

use core::fmt;

/// Which of a cable's three measurements an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Measurement {
    /// The cable length ρ (eq. 1).
    Length,
    /// The angle θ = atan2(u_y, u_z) (eq. 6).
    Theta,
    /// The angle φ = atan2(u_x, u_z) (eq. 6); the one angle of planar robots.
    Phi,
}

impl Measurement {
    /// Lower-case name, as used in file formats and messages.
    pub const fn name(self) -> &'static str {
        match self {
            Measurement::Length => "length",
            Measurement::Theta => "theta",
            Measurement::Phi => "phi",
        }
    }
}

impl fmt::Display for Measurement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A sensor on the platform rather than on a cable (conventions: Attitude and tilt).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlatformSensor {
    /// An attitude sensor (AHRS/IMU orientation), 3 rows.
    Attitude,
    /// A two-axis inclinometer (roll, pitch), 2 rows.
    Tilt,
}

impl PlatformSensor {
    /// Lower-case name, as used in file formats and messages.
    pub const fn name(self) -> &'static str {
        match self {
            PlatformSensor::Attitude => "attitude",
            PlatformSensor::Tilt => "tilt",
        }
    }
}

/// What is degenerate about a robot geometry or pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Degeneracy {
    /// The attachment point coincides with the anchor: the cable has zero length and
    /// its direction (hence every Jacobian row of this cable) is undefined.
    ZeroLengthCable,
    /// The cable direction lies in the anchor frame's x–y plane for θ (u_y = u_z = 0) or
    /// along its y axis for φ (u_x = u_z = 0), where the angle of eq. (6) is undefined.
    AngleUndefined,
    /// Two anchors that must differ coincide (e.g. for the two-circle closed form).
    CoincidentAnchors,
    /// An anchor-frame matrix is not a rotation (not orthonormal, or det ≠ +1).
    NotARotation,
    /// A coordinate of the robot description is NaN or infinite.
    NonFiniteGeometry,
    /// A planar robot has a point outside the plane z = 0, or a point robot has a
    /// non-zero attachment.
    OutOfModel,
    /// A swivel-pulley cable whose attachment lies on the swivel axis (the pulley's plane
    /// is undefined) or on or inside the pulley's circle (no tangent point).
    PulleyUndefined,
    /// A pulley radius is negative or not finite.
    InvalidPulleyRadius,
}

/// Every way a core call can fail. Non-convergence is *not* an error: it is reported by
/// [`crate::SolveReport`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoreError {
    /// A measurement in use is NaN or infinite. Mask it out to mark it missing.
    NonFiniteMeasurement {
        cable: usize,
        measurement: Measurement,
    },
    /// A σ is not finite or outside [`SIGMA_RANGE`](crate::SIGMA_RANGE) (1e-9 to 1e6, in
    /// metres or radians): below, the weights `1/σ²` reach the limits of floating point;
    /// above, the sensor carries no information.
    InvalidSigma {
        cable: usize,
        measurement: Measurement,
    },
    /// An α unit weight of eq. (20) is not finite or outside
    /// [`SIGMA_RANGE`](crate::SIGMA_RANGE).
    InvalidAlpha { measurement: Measurement },
    /// Fewer measurements in use than the pose has degrees of freedom.
    TooFewMeasurements { available: usize, required: usize },
    /// The measurements in use do not determine the pose here: `AᵀW²A` is singular
    /// (fewer *independent* measurements than degrees of freedom).
    SingularNormalMatrix,
    /// The geometry or the pose is degenerate; `cable` is `usize::MAX` when it is not
    /// tied to one cable.
    DegenerateGeometry { cable: usize, kind: Degeneracy },
    /// The initial pose (or a pose given to a kinematics call) has a NaN or infinite
    /// coordinate.
    NonFinitePose,
    /// A solver option is out of range (tolerance ≤ 0, zero iterations …).
    InvalidOptions,
    /// The threshold of a robust loss (Huber's `k`, Cauchy's `c`) is not finite and > 0.
    InvalidLoss,
    /// The closed form has no solution for these measurements (circles that do not
    /// meet, parallel cable lines, an intersection behind an anchor).
    NoClosedFormSolution,
    /// A cable index is out of range.
    CableIndex { cable: usize, cables: usize },
    /// A platform sensor's σ is not finite or outside [`SIGMA_RANGE`](crate::SIGMA_RANGE),
    /// its mounting rotation is not finite, or the pose model is not the spatial rigid body
    /// (the only one with an attitude).
    InvalidPlatformSensor { sensor: PlatformSensor },
    /// A platform sensor's reading in use is NaN or infinite (clear its mask bit if it
    /// is missing), or the inclinometer's roll is undefined at the pose (its x axis
    /// vertical).
    PlatformMeasurement { sensor: PlatformSensor },
    /// The pose model has `dof` degrees of freedom but the robot or coordinate vector
    /// has `n` (e.g. a spatial rigid body, 6, asked for in `Robot<_, _, 5>`).
    ModelMismatch { dof: usize, n: usize },
    /// A measurement in use is finite but impossible: a negative length, or a length
    /// beyond the robot's reach (a million times the size of its anchor layout), where
    /// its squared residual would overflow.
    MeasurementOutOfRange {
        cable: usize,
        measurement: Measurement,
    },
    /// The pose is beyond the robot's reach (a million times the size of its anchor
    /// layout): its cable lengths are not representable or meaningless.
    PoseOutOfRange,
    /// A sample time given to the tracking filter is not finite, or is earlier than the
    /// previous sample's.
    InvalidTime,
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            CoreError::NonFiniteMeasurement { cable, measurement } => write!(
                f,
                "{measurement} of cable {cable} is not finite (mask it out if it is missing)"
            ),
            CoreError::InvalidSigma { cable, measurement } => write!(
                f,
                "sigma of the {measurement} of cable {cable} must be finite and in [1e-9, 1e6]"
            ),
            CoreError::InvalidAlpha { measurement } => {
                write!(f, "alpha of the {measurement} measurements must be finite and in [1e-9, 1e6]")
            }
            CoreError::TooFewMeasurements {
                available,
                required,
            } => write!(
                f,
                "{available} measurements in use but the pose has {required} degrees of freedom"
            ),
            CoreError::SingularNormalMatrix => f.write_str(
                "the measurements in use do not determine the pose (singular normal matrix A^T W^2 A)",
            ),
            CoreError::DegenerateGeometry { cable, kind } => {
                let what = match kind {
                    Degeneracy::ZeroLengthCable => "zero-length cable (attachment at the anchor)",
                    Degeneracy::AngleUndefined => "cable angle undefined (direction in the sensor's blind plane)",
                    Degeneracy::CoincidentAnchors => "coincident anchors",
                    Degeneracy::NotARotation => "anchor frame is not a rotation matrix",
                    Degeneracy::NonFiniteGeometry => "non-finite coordinate in the robot description",
                    Degeneracy::OutOfModel => "point not allowed by the pose model (planar: z = 0; point: r = 0)",
                    Degeneracy::PulleyUndefined => "swivel pulley undefined (attachment on the swivel axis or inside the pulley)",
                    Degeneracy::InvalidPulleyRadius => "pulley radius must be finite and >= 0",
                };
                if cable == usize::MAX {
                    write!(f, "degenerate geometry: {what}")
                } else {
                    write!(f, "degenerate geometry at cable {cable}: {what}")
                }
            }
            CoreError::NonFinitePose => f.write_str("pose has a NaN or infinite coordinate"),
            CoreError::InvalidOptions => f.write_str(
                "solver options out of range (tolerances must be finite and > 0, max_iterations > 0)",
            ),
            CoreError::InvalidLoss => {
                f.write_str("robust loss threshold must be finite and > 0 (in units of sigma)")
            }
            CoreError::NoClosedFormSolution => {
                f.write_str("the closed form has no solution for these measurements")
            }
            CoreError::CableIndex { cable, cables } => {
                write!(f, "cable index {cable} out of range (robot has {cables} cables)")
            }
            CoreError::InvalidPlatformSensor { sensor } => write!(
                f,
                "{} sensor: sigma must be finite and in [1e-9, 1e6], the mounting rotation finite, and the pose model spatial_rigid",
                sensor.name()
            ),
            CoreError::PlatformMeasurement { sensor } => write!(
                f,
                "{} reading is not finite (mark it missing) or undefined at the pose",
                sensor.name()
            ),
            CoreError::ModelMismatch { dof, n } => write!(
                f,
                "the pose model has {dof} degrees of freedom but the robot or coordinates have {n}"
            ),
            CoreError::MeasurementOutOfRange { cable, measurement } => write!(
                f,
                "{measurement} of cable {cable} is impossible for this robot (negative, or beyond its reach)"
            ),
            CoreError::PoseOutOfRange => {
                f.write_str("pose is beyond the robot's reach (cable lengths overflow)")
            }
            CoreError::InvalidTime => f.write_str(
                "sample time is not finite or is earlier than the previous sample's",
            ),
        }
    }
}

impl core::error::Error for CoreError {}

/// Result alias of the core.
pub type Result<T> = core::result::Result<T, CoreError>;
