//! # cdpm-core
//!
//! Allocation-free kinematics and length/angle sensor fusion for cable-driven parallel
//! robots, after Fortin-Côté, Cardou and Campeau-Lecours (IROS 2016). Equation numbers
//! (1)–(25) are the paper's; `docs/conventions.md` fixes the frames, angles and array layouts.
//!
//! `#![no_std]`, no `alloc`, no `unsafe`: every type is fixed-size, so the whole estimator
//! runs inside a 1–4 kHz control loop on a microcontroller.
//!
//! ## Dimensions, named once
//! - `T`: the scalar, any [`nalgebra::RealField`] + `Copy` (`f64`, or `f32` on an MCU).
//! - `M`: the number of cables (const generic, any `M ≥ 1`).
//! - `N`: the pose's degrees of freedom — 2 (planar point), 3 (planar rigid body,
//!   spatial point) or 6 (spatial rigid body); see [`PoseModel`].
//! - Twists `t = [ṗ; ω]` have 6 components; a model owns `N` of them.
//! - Measurements: per cable a length ρ, and angles θ, φ (eq. 6); up to `3M` in use.
//!
//! ## A fused estimate in five lines
//! ```
//! use cdpm_core::{Method, Pose, Robot, SolverOptions};
//! use nalgebra::Vector3;
//! let robot = Robot::<f64, 2, 2>::planar_point([[0.0, 0.0], [1.0, 0.0]]).unwrap();
//! let truth = Pose::from_position(Vector3::new(0.5, -0.3, 0.0));
//! let z = robot.measure(&truth).unwrap(); // lengths (1) and angles (6)
//! let start = Pose::from_position(Vector3::new(0.4, -0.5, 0.0));
//! let (pose, report) = robot.solve(&z, Method::Fusion, &start, &SolverOptions::default()).unwrap();
//! assert!(report.converged() && (pose.position - truth.position).norm() < 1e-9);
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![allow(missing_docs)] // struct fields are documented where they are not self-evident

// The unit tests' shared random numbers (tests/support/rng.rs) use std's f64 functions.
#[cfg(test)]
extern crate std;

pub mod catalog;
mod chi2;
mod closed_form;
pub mod cold_start;
mod equations;
mod error;
mod euler;
mod fd;
mod filter;
mod jacobian;
mod kinematics;
mod linalg;
mod loss;
mod model;
mod normal;
mod normal_pulley;
mod platform;
mod platform_sensors;
mod pulley;
mod residuals;
mod robot;
mod robust;
mod sensors;
mod solver;
mod tracker;
mod trig;

pub use chi2::{chi2_quantile, normal_quantile};
pub use cold_start::ColdSolve;
pub use equations::NormalEquations;
pub use error::{CoreError, Degeneracy, Measurement, PlatformSensor, Result};
pub use euler::{YawPitchRoll, euler_rate_map, euler_zyx_to_rotation, rotation_to_euler_zyx};
pub use filter::{
    DEFAULT_ANGULAR_ACCELERATION, DEFAULT_GATE_PROBABILITY, DEFAULT_LINEAR_ACCELERATION, Filter,
    FilterOptions, FilterReport, FilterState, FilterStatus, Prediction, ProcessNoise,
};
pub use jacobian::Jacobian;
pub use kinematics::{CableGeometry, wrap_angle};
pub use loss::{DEFAULT_CAUCHY, DEFAULT_HUBER, FLAG_RESIDUAL, Loss};
pub use model::{Pose, PoseModel};
pub use platform::PlatformRows;
pub use platform_sensors::{AttitudeSensor, TiltSensor};
pub use pulley::PulleyWrap;
pub use residuals::Residuals;
pub use robot::{
    DEFAULT_SIGMA_ANGLE, DEFAULT_SIGMA_LENGTH, REACH, Robot, SIGMA_RANGE, default_anchor_frames,
};
pub use robust::Weights;
pub use sensors::{CableSensors, Mask, Measurements, Method};
pub use solver::{
    FIT_PROBABILITY, REAL_TIME_ITERATIONS, REAL_TIME_SIGMA_TOLERANCE, SolveReport, SolverOptions,
    Termination, cost_fits,
};
pub use tracker::Tracker;
pub use trig::atan2;

pub use nalgebra;
