//! Robots from the literature, ready to use in examples, tests and benchmarks.

use nalgebra::RealField;

use crate::error::Result;
use crate::robot::Robot;

/// σ of a length in the paper's experiment (Sec. VI: about 1 cm from encoder
/// initialisation and backlash), metres: the σ of the built-in robot files of the paper's
/// robot and CoGiRo. The constructors here carry the core's defaults instead
/// ([`DEFAULT_SIGMA_LENGTH`](crate::DEFAULT_SIGMA_LENGTH), the bound of Sec. V);
/// `with_sigmas(EXPERIMENT_SIGMA_LENGTH, EXPERIMENT_SIGMA_ANGLE)` gives the files' robots.
pub const EXPERIMENT_SIGMA_LENGTH: f64 = 0.01;
/// σ of an angle in the paper's experiment (Sec. VI: about 2° from initialisation),
/// radians; see [`EXPERIMENT_SIGMA_LENGTH`].
pub const EXPERIMENT_SIGMA_ANGLE: f64 = 0.0349;

/// The paper's planar robot (Fig. 4): anchors `[0, 0]` and `[d, 0]`, one point platform
/// below them, length and in-plane angle sensors with the paper's bounds.
pub fn paper_planar<T: RealField + Copy>(d: T) -> Result<Robot<T, 2, 2>> {
    Robot::planar_point([[T::zero(), T::zero()], [d, T::zero()]])
}

fn cast<T: RealField + Copy, const M: usize>(p: &[[f64; 3]; M]) -> [[T; 3]; M] {
    let mut out = [[T::zero(); 3]; M];
    for (o, q) in out.iter_mut().zip(p) {
        *o = [
            nalgebra::convert(q[0]),
            nalgebra::convert(q[1]),
            nalgebra::convert(q[2]),
        ];
    }
    out
}

/// CoGiRo's cable exit points `a_i` in F (metres, +Z up), cable `i` = cdpyr's kinematic
/// chain `i`. Source: the `cogiro()` sample robot of the `cdpyr` Python package
/// (`docs/cogiro.md` has the tables and conventions).
pub const COGIRO_ANCHORS: [[f64; 3]; 8] = [
    [-7.11966, 5.47261, 5.41063],
    [7.50556, 5.07892, 5.41820],
    [7.14351, -5.54158, 5.39749],
    [-7.47855, -5.15440, 5.40093],
    [-7.40830, 5.19141, 5.39874],
    [7.22425, 5.36889, 5.40799],
    [7.42883, -5.26133, 5.38777],
    [-7.19673, -5.43978, 5.39277],
];

/// CoGiRo's platform attachment points `r_i` (metres, platform frame), already paired with
/// the anchors: cdpyr connects a0–b1, a1–b2, a2–b3, a3–b0, a4–b7, a5–b4, a6–b5, a7–b6
/// (the upper cables cross to the far side of the platform).
pub const COGIRO_ATTACHMENTS: [[f64; 3]; 8] = [
    [0.49605, 0.35613, 0.99961],
    [0.49983, -0.34038, 0.99913],
    [-0.50453, -0.34632, 0.99765],
    [-0.50968, 0.35080, 0.99759],
    [-0.50316, -0.26997, 0.0],
    [-0.50316, 0.49282, 0.0],
    [0.50214, 0.27502, -0.00067],
    [0.50316, -0.49282, 0.0],
];

/// CoGiRo's platform mass, kg (cdpyr sample).
pub const COGIRO_MASS: f64 = 91.058;
/// CoGiRo's platform centre of mass in the platform frame, metres (cdpyr sample).
pub const COGIRO_CENTER_OF_MASS: [f64; 3] = [-0.034, -0.013, 0.264];
/// CoGiRo's home position, metres (cdpyr sample; its orientation is within 0.02 rad of identity).
pub const COGIRO_HOME: [f64; 3] = [0.0109, -0.0101, 1.3176];

/// The 8-cable, 6-DOF suspended robot CoGiRo (LIRMM/Tecnalia), with lengths-and-angles
/// sensors at the paper's σ and the default anchor frames of `docs/conventions.md` (z down, x toward the centre).
pub fn cogiro<T: RealField + Copy>() -> Result<Robot<T, 8, 6>> {
    Robot::spatial_rigid(cast(&COGIRO_ANCHORS), cast(&COGIRO_ATTACHMENTS))
}

/// Anchors of [`four_cable_pulleys`]: the corners of a 2.1 × 2.3 m rectangle, 1.8 m high.
pub const FOUR_CABLE_ANCHORS: [[f64; 3]; 4] = [
    [-1.05, -1.15, 1.8],
    [1.05, -1.15, 1.8],
    [1.05, 1.15, 1.8],
    [-1.05, 1.15, 1.8],
];

/// Attachments of [`four_cable_pulleys`]: ±7.5 cm on the platform's top face.
pub const FOUR_CABLE_ATTACHMENTS: [[f64; 3]; 4] = [
    [-0.075, -0.075, 0.0],
    [0.075, -0.075, 0.0],
    [0.075, 0.075, 0.0],
    [-0.075, 0.075, 0.0],
];

/// Swivel-pulley radius of [`four_cable_pulleys`], metres.
pub const FOUR_CABLE_PULLEY_RADIUS: f64 = 0.03;

/// A small 4-cable, 6-DOF suspended robot as labs build them (docs/conventions.md §Swivel
/// pulleys, §Attitude and tilt): 3 cm swivel pulleys at the anchors (default anchor
/// frames: the cable arrives horizontally toward the centre), a length sensor (σ 1 mm) and
/// the pulley's swivel encoder θ (σ 0.1°) per cable, and a platform AHRS (σ 0.5° per axis,
/// mounted without rotation). With fewer cables than degrees of freedom, lengths alone do
/// not fix the pose.
pub fn four_cable_pulleys<T: RealField + Copy>() -> Result<Robot<T, 4, 6>> {
    let deg = core::f64::consts::PI / 180.0;
    let sensors = crate::sensors::CableSensors {
        length: Some(nalgebra::convert(0.001)),
        theta: Some(nalgebra::convert(0.1 * deg)),
        phi: None,
    };
    Robot::spatial_rigid(cast(&FOUR_CABLE_ANCHORS), cast(&FOUR_CABLE_ATTACHMENTS))?
        .with_sensors([sensors; 4])?
        .with_pulleys([nalgebra::convert(FOUR_CABLE_PULLEY_RADIUS); 4])?
        .with_attitude(Some(crate::platform_sensors::AttitudeSensor {
            sigma: [nalgebra::convert(0.5 * deg); 3],
            mount: nalgebra::UnitQuaternion::identity(),
        }))
}
