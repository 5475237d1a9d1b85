//! The CoGiRo convergence experiment shared by `examples/cogiro_convergence.rs` (thousands
//! of poses) and `tests/cogiro_convergence.rs` (a smaller guard). See the example's docs.

use cdpm::analysis::statics::{StaticsParams, is_feasible};
use cdpm::nalgebra::{Rotation3, UnitQuaternion, Vector3};
use cdpm::{
    Method, Pose, Robot, SolverOptions, catalog, euler_zyx_to_rotation, rotation_to_euler_zyx,
};

#[path = "../../crates/cdpm-core/tests/support/rng.rs"]
mod rng;
pub use rng::SplitMix as Uniform;

/// Outcome counts of one run.
#[derive(Debug, Default, Clone, Copy)]
pub struct Tally {
    pub drawn: usize,
    pub feasible: usize,
    pub success: usize,
    pub wrong_pose: usize,
    pub not_converged: usize,
    pub errors: usize,
}

#[allow(dead_code)] // used by the example and the far-start test, not by every test
pub fn run(robot: &Robot<f64, 8, 6>, poses: usize, seed: u64) -> Tally {
    run_with(robot, poses, seed, Method::Lengths, false)
}

/// The experiment with `method`, from the far starts or, with `cold`, from no start at all
/// (`Robot::solve_cold`; the far start is drawn all the same, so that the poses are those
/// of the far-start run).
pub fn run_with(
    robot: &Robot<f64, 8, 6>,
    poses: usize,
    seed: u64,
    method: Method,
    cold: bool,
) -> Tally {
    let mut rng = Uniform::new(seed);
    let mut params = StaticsParams::new(catalog::COGIRO_MASS, 10.0, 10_000.0);
    params.com = Vector3::from(catalog::COGIRO_CENTER_OF_MASS);
    let opts = SolverOptions::default();
    let deg = std::f64::consts::PI / 180.0;
    let mut t = Tally::default();
    while t.feasible < poses {
        t.drawn += 1;
        let e = Vector3::new(
            rng.range(-20.0, 20.0),
            rng.range(-20.0, 20.0),
            rng.range(-20.0, 20.0),
        ) * deg;
        let truth = Pose {
            position: Vector3::new(
                rng.range(-5.0, 5.0),
                rng.range(-3.5, 3.5),
                rng.range(0.5, 3.5),
            ),
            orientation: UnitQuaternion::from_rotation_matrix(&euler_zyx_to_rotation(&e)),
        };
        if !is_feasible(robot, &truth, &params).unwrap_or(false) {
            continue;
        }
        t.feasible += 1;
        let de = Vector3::new(
            rng.range(-40.0, 40.0),
            rng.range(-40.0, 40.0),
            rng.range(-40.0, 40.0),
        ) * deg;
        let dp = Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        let start_e = rotation_to_euler_zyx(&Rotation3::from(truth.orientation)) + de;
        let start = Pose {
            position: truth.position + dp,
            orientation: UnitQuaternion::from_rotation_matrix(&euler_zyx_to_rotation(&start_e)),
        };
        let z = robot.measure(&truth).expect("feasible poses are regular");
        let solved = if cold {
            robot
                .solve_cold(&z, method, &opts)
                .map(|c| (c.pose, c.report))
        } else {
            robot.solve(&z, method, &start, &opts)
        };
        match solved {
            Ok((pose, report)) => {
                let ep = (pose.position - truth.position).norm();
                let ew = pose.orientation.angle_to(&truth.orientation);
                if ep < 0.1 && ew < deg {
                    t.success += 1;
                } else if report.converged() {
                    t.wrong_pose += 1;
                    if std::env::var_os("CDPM_DEBUG").is_some() {
                        eprintln!(
                            "wrong: cost {:.3e} it {} ep {ep:.3} ew {:.1}deg truth {:?} start-err {dp:?} {de:?}",
                            report.cost,
                            report.iterations,
                            ew / deg,
                            truth.position
                        );
                    }
                } else {
                    t.not_converged += 1;
                }
            }
            Err(_) => t.errors += 1,
        }
    }
    t
}
