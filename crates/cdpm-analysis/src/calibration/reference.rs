//! Calibration against a reference (motion capture, laser tracker with orientation): sensor
//! offsets, the attitude sensor's mount, the rigid transform from the reference frame to
//! F, the marker's pose on the platform and the clock offset between robot and reference,
//! from samples whose platform pose the reference measures (docs/conventions.md §Calibration
//! against a reference).
//!
//! ## Model
//! At robot time `t` the platform pose in F is `T_FR ∘ ref(t + τ) ∘ M⁻¹`: `ref` the marker's
//! pose in the reference frame, interpolated (linear position, slerp orientation), `T_FR`
//! reference coordinates to F, `M` the marker's pose in the platform frame. The sensors'
//! raw readings are the robot file's sensor model at that pose (`length_scale · ρ +
//! length_offset`, `θ + theta_offset`, `φ + phi_offset`, the attitude with its mount).
//! There are no per-sample pose unknowns: damped Gauss–Newton on the shared parameters,
//! the derivatives with respect to the pose from the core's analytic Jacobian (eq. 22)
//! chained with the pose's derivative with respect to each parameter.
//!
//! ## Fit and held-out parts
//! The usable samples, ordered by time, are split: the first `fit_fraction` are fitted,
//! the rest only evaluated at the solution (residual rms per sensor kind on both parts).
//! A sample is usable when `[t − τ_max, t + τ_max]` lies within the reference's span
//! without a gap longer than `max_reference_gap`; the others are counted in the report.
//!
//! ## Observability
//! Directions of the parameters the samples do not determine (the clock offset of a
//! platform that does not move, the marker position against `T_FR`'s translation when the
//! platform does not turn, …) are found from the eigenvalues of the Jacobi-scaled normal
//! matrix, as in the self-calibration, named, and returned as
//! [`CalibrationError::Unobservable`] (or held, as [`OnUnobservable::Fix`] asks).
//! Standard deviations: pseudo-inverse of the normal matrix times `σ̂² = cost / (rows −
//! rank)`.

mod model;
mod report;
mod solve;
mod start;
#[cfg(test)]
mod tests;

use cdpm_core::Measurement;

use super::{CalibrationError, OnUnobservable, UnobservableDirection};
use crate::robot_file::RobotDescription;

pub use model::Slot;

/// A log with reference poses. Arrays are row-major; NaN = missing reading.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceLog<'a> {
    /// Robot sample times `S` \[s\].
    pub times: &'a [f64],
    /// `S × M` raw lengths, θ, φ, or none.
    pub lengths: Option<&'a [f64]>,
    pub theta: Option<&'a [f64]>,
    pub phi: Option<&'a [f64]>,
    /// `S × 3` attitude readings (rotation vectors of the sensor frame in F), or none.
    pub attitude: Option<&'a [f64]>,
    /// Reference times `R` \[s\], strictly increasing, on the reference's clock.
    pub reference_times: &'a [f64],
    /// `R × 7` marker poses in the reference frame: `x y z qx qy qz qw`.
    pub reference: &'a [f64],
}

/// What to estimate and how.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceOptions {
    /// Zero offset of every length sensor.
    pub length_offsets: bool,
    /// Zero offset of every angle encoder (θ and φ).
    pub angle_offsets: bool,
    /// The attitude sensor's mounting rotation (robots with an attitude sensor).
    pub attitude_mount: bool,
    /// The marker's orientation on the platform (else the identity).
    pub marker_orientation: bool,
    /// The marker's position on the platform (else the platform origin).
    pub marker_position: bool,
    /// The clock offset τ (else 0).
    pub clock_offset: bool,
    /// Share of the usable samples (the earliest) that is fitted; the rest is held out.
    pub fit_fraction: f64,
    /// Bound on |τ| \[s\].
    pub max_clock_offset: f64,
    /// Longest reference interval to interpolate across \[s\].
    pub max_reference_gap: f64,
    pub max_iterations: usize,
    /// Converged when an iteration lowers the cost by less than `cost_tolerance · cost`.
    pub cost_tolerance: f64,
    /// Eigenvalues of the scaled normal matrix below `rank_tolerance · λ_max` are
    /// unobservable directions.
    pub rank_tolerance: f64,
    pub on_unobservable: OnUnobservable,
}

impl Default for ReferenceOptions {
    /// Everything estimated, fit fraction 0.7, |τ| ≤ 0.2 s, gaps ≤ 0.1 s, 50 iterations,
    /// cost tolerance 1e-12, rank tolerance 1e-9, unobservable directions an error.
    fn default() -> Self {
        ReferenceOptions {
            length_offsets: true,
            angle_offsets: true,
            attitude_mount: true,
            marker_orientation: true,
            marker_position: true,
            clock_offset: true,
            fit_fraction: 0.7,
            max_clock_offset: 0.2,
            max_reference_gap: 0.1,
            max_iterations: 50,
            cost_tolerance: 1e-12,
            rank_tolerance: 1e-9,
            on_unobservable: OnUnobservable::Error,
        }
    }
}

/// One estimated parameter. Rotations are reported as the components of their rotation
/// vector; their σ is that of a small rotation `exp([δ]×)` applied on the left (about F's
/// axes for `T_FR`, the platform's for the marker and the mount).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceParameter {
    /// `cable[i].length_offset`, `attitude.mount.x`, `reference_frame.rotation.z`,
    /// `reference_frame.translation.x`, `marker.position.y`, `marker.rotation.x`,
    /// `clock_offset`.
    pub name: String,
    pub slot: Slot,
    /// Value at the start (robot file, initial alignment).
    pub initial: f64,
    pub estimate: f64,
    /// Standard deviation; NaN for a parameter held along an unobservable direction.
    pub std_dev: f64,
}

/// Residual rms on a set of samples, in each sensor's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualRms {
    pub samples: usize,
    /// Lengths \[m\], θ and φ \[rad\], attitude per axis \[rad\]; NaN without readings.
    pub length: f64,
    pub theta: f64,
    pub phi: f64,
    pub attitude: f64,
    /// Of the residuals in units of their σ.
    pub normalised: f64,
}

/// What [`calibrate_reference`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceReport {
    pub converged: bool,
    pub iterations: usize,
    pub initial_cost: f64,
    pub final_cost: f64,
    /// `√(cost / (rows − rank))`: 1 when the robot's σ match the noise.
    pub residual_sigma: f64,
    pub parameters: Vec<ReferenceParameter>,
    /// Covariance of the parameters (row-major, `parameters.len()²`).
    pub covariance: Vec<f64>,
    /// Directions held at their start (with [`OnUnobservable::Fix`]).
    pub unobservable: Vec<UnobservableDirection>,
    /// Eigenvalues of the Jacobi-scaled normal matrix, descending.
    pub singular_values: Vec<f64>,
    pub condition_number: f64,
    pub rank: usize,
    pub fit: ResidualRms,
    pub held_out: ResidualRms,
    /// Samples outside the reference's span (± the clock-offset bound) or across a gap.
    pub samples_outside_reference: usize,
    /// Samples without readings or whose pose a sensor cannot measure.
    pub samples_unusable: usize,
    /// `T_FR`: rotation (quaternion `x y z w`) and translation \[m\].
    pub frame_rotation: [f64; 4],
    pub frame_translation: [f64; 3],
    /// The marker's pose in the platform frame.
    pub marker_rotation: [f64; 4],
    pub marker_position: [f64; 3],
    /// τ \[s\]: robot time `t` is reference time `t + τ`.
    pub clock_offset: f64,
}

impl ReferenceReport {
    /// The estimate of a parameter by name.
    pub fn parameter(&self, name: &str) -> Option<&ReferenceParameter> {
        self.parameters.iter().find(|p| p.name == name)
    }
}

/// The calibrated robot (offsets and mount written back) and the report.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceCalibration {
    pub robot: RobotDescription,
    pub report: ReferenceReport,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl Slot {
    /// The parameter's name in reports.
    pub fn name(self) -> String {
        match self {
            Slot::Offset(i, m) => format!("cable[{i}].{}_offset", m.name()),
            Slot::Mount(a) => format!("attitude.mount.{}", AXES[a as usize]),
            Slot::FrameRotation(a) => format!("reference_frame.rotation.{}", AXES[a as usize]),
            Slot::FrameTranslation(a) => {
                format!("reference_frame.translation.{}", AXES[a as usize])
            }
            Slot::MarkerRotation(a) => format!("marker.rotation.{}", AXES[a as usize]),
            Slot::MarkerPosition(a) => format!("marker.position.{}", AXES[a as usize]),
            Slot::ClockOffset => "clock_offset".into(),
        }
    }
}

/// Calibrate `robot` (a spatial rigid body) against reference poses. See the module
/// documentation for the model, the split and the report.
pub fn calibrate_reference(
    robot: &RobotDescription,
    log: &ReferenceLog,
    opts: &ReferenceOptions,
) -> Result<ReferenceCalibration, CalibrationError> {
    check_options(opts)?;
    let robot = crate::DynRobot::new(robot.clone())?;
    if robot.dof() != 6 {
        return Err(CalibrationError::InvalidOption {
            option: "robot",
            message: format!(
                "reference calibration needs a spatial_rigid robot, got {}",
                robot.model().name()
            ),
        });
    }
    let track = start::track(log)?;
    let ctx = solve::Context::new(&robot, log, &track, opts)?;
    let state0 = start::initial_state(&ctx)?;
    let fit = solve::iterate(&ctx, state0.clone())?;
    report::report(&ctx, &state0, fit)
}

fn check_options(opts: &ReferenceOptions) -> Result<(), CalibrationError> {
    let bad = |option, message: String| Err(CalibrationError::InvalidOption { option, message });
    if !(opts.fit_fraction > 0.0 && opts.fit_fraction <= 1.0) {
        return bad(
            "fit_fraction",
            format!("must be in (0, 1], got {}", opts.fit_fraction),
        );
    }
    if !(opts.max_clock_offset.is_finite() && opts.max_clock_offset >= 0.0) {
        return bad(
            "max_clock_offset",
            format!("must be finite and ≥ 0, got {}", opts.max_clock_offset),
        );
    }
    if opts.clock_offset && opts.max_clock_offset == 0.0 {
        return bad(
            "max_clock_offset",
            "must be > 0 when the clock offset is estimated".into(),
        );
    }
    if !(opts.max_reference_gap.is_finite() && opts.max_reference_gap > 0.0) {
        return bad(
            "max_reference_gap",
            format!("must be finite and > 0, got {}", opts.max_reference_gap),
        );
    }
    if opts.max_iterations == 0 {
        return bad("max_iterations", "must be at least 1".into());
    }
    if !(opts.cost_tolerance.is_finite() && opts.cost_tolerance >= 0.0) {
        return bad(
            "cost_tolerance",
            format!("must be finite and ≥ 0, got {}", opts.cost_tolerance),
        );
    }
    if !(opts.rank_tolerance > 0.0 && opts.rank_tolerance < 1.0) {
        return bad(
            "rank_tolerance",
            format!("must be in (0, 1), got {}", opts.rank_tolerance),
        );
    }
    Ok(())
}

/// Measurement kinds in offset order.
const KINDS: [Measurement; 3] = Measurement::ALL;
