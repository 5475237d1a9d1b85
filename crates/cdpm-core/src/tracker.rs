//! [`Tracker`]: the fusion solver warm-started sample after sample, for a control loop.

use nalgebra::RealField;

use crate::error::Result;
use crate::model::Pose;
use crate::robot::Robot;
use crate::sensors::{Measurements, Method};
use crate::solver::{SolveReport, SolverOptions};

/// A warm-started estimator for a control loop: each [`Tracker::update`] starts from the
/// previous estimate (conventions: Estimation: started from the previous pose). A sample that
/// fails or does not converge leaves the estimate where it was.
///
/// Bounded time: the options are [`SolverOptions::real_time`] (no restarts, at most
/// [`REAL_TIME_ITERATIONS`](crate::REAL_TIME_ITERATIONS) iterations). With
/// [`Tracker::recover`] (the default), an update whose warm solve fails or does not
/// converge — a held pose far from the platform, one on which a cable passes through its
/// anchor, a singular problem there — solves the sample from nothing
/// ([`Robot::solve_cold`]: at most [`MAX_STARTS`](crate::cold_start::MAX_STARTS) more
/// solves), and takes its result if it converged; the report's `restarts` are the starts
/// refined and `iterations` counts both solves. The worst case of an update is then
/// `(1 + MAX_STARTS) · REAL_TIME_ITERATIONS` iterations; without recovery it is one solve.
///
/// Not `Copy`: it holds the whole robot, and a copy made by mistake would track on its own.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracker<T: RealField + Copy, const M: usize, const N: usize> {
    pub robot: Robot<T, M, N>,
    pub method: Method,
    pub options: SolverOptions<T>,
    /// Solve from nothing when the warm solve fails or does not converge (default `true`).
    pub recover: bool,
    pose: Pose<T>,
}

impl<T: RealField + Copy, const M: usize, const N: usize> Tracker<T, M, N> {
    /// A tracker starting from `initial`, with [`SolverOptions::real_time`] and recovery.
    pub fn new(robot: Robot<T, M, N>, method: Method, initial: Pose<T>) -> Self {
        Tracker {
            robot,
            method,
            options: SolverOptions::real_time(),
            recover: true,
            pose: initial,
        }
    }

    /// The current estimate.
    pub fn pose(&self) -> &Pose<T> {
        &self.pose
    }

    /// Restart from a known pose (e.g. after homing).
    pub fn reset(&mut self, pose: Pose<T>) {
        self.pose = pose;
    }

    /// Process one sample. Returns the new estimate with its report; the estimate is only
    /// replaced when the solve converged. An error is the warm solve's, when recovery is off
    /// or could not solve the sample either.
    pub fn update(&mut self, z: &Measurements<T, M>) -> Result<(Pose<T>, SolveReport<T, N>)> {
        let mut solved = self.robot.solve(z, self.method, &self.pose, &self.options);
        let converged = matches!(&solved, Ok((_, r)) if r.converged());
        let cold = (!converged && self.recover)
            .then(|| self.robot.solve_cold(z, self.method, &self.options).ok())
            .flatten();
        if let Some(cold) = cold {
            let warm_iterations = solved.as_ref().map_or(0, |(_, r)| r.iterations);
            if cold.report.converged() {
                solved = Ok((cold.pose, cold.report));
            }
            if let Ok((_, r)) = &mut solved {
                r.iterations = warm_iterations + cold.report.iterations;
                r.restarts = cold.starts;
            }
        }
        if let Ok((pose, report)) = &solved
            && report.converged()
        {
            self.pose = *pose;
        }
        solved
    }
}
