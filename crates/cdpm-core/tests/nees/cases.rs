//! The robots and poses of the covariance study (docs/covariance.md): one robot per pose
//! model (the catalog's where it has one), a pose at the workspace centre, one near its
//! edge, and one near a singularity where the linearisation behind `(AᵀW²A)⁻¹` fails.

#![allow(dead_code)]

use super::sim::{Case, FilterRow, Row, filter_row, solver_row};
use cdpm_core::nalgebra::{UnitQuaternion, Vector3};
use cdpm_core::{Method, Pose, Robot, catalog};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Which poses to study.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Centre and edge of the workspace: the covariance should be consistent.
    Regular,
    /// Near a singularity.
    NearSingular,
}

/// A planar rigid body in a 2 × 2 m square of anchors, its 0.2 × 0.2 m platform's
/// corners paired with the nearest anchor; lab sensors (1 mm, 0.1°). At yaw 0 in the
/// centre every cable lies on a diagonal through the platform's centre: no cable has a
/// lever arm, and the lengths do not see the yaw.
pub fn planar_rigid() -> Robot<f64, 4, 3> {
    Robot::planar_rigid(
        [[0.0, 0.0], [2.0, 0.0], [2.0, -2.0], [0.0, -2.0]],
        [[-0.1, 0.1], [0.1, 0.1], [0.1, -0.1], [-0.1, -0.1]],
    )
    .and_then(|r| r.with_sigmas(0.001, 0.1 * DEG))
    .expect("valid robot")
}

/// A suspended camera robot: one point under the four anchors of
/// [`catalog::four_cable_pulleys`] (2.1 × 2.3 m, 1.8 m high), lab sensors (1 mm, 0.1°).
pub fn spatial_point() -> Robot<f64, 4, 3> {
    Robot::spatial_point(catalog::FOUR_CABLE_ANCHORS)
        .and_then(|r| r.with_sigmas(0.001, 0.1 * DEG))
        .expect("valid robot")
}

fn at(p: [f64; 3], rv: [f64; 3]) -> Pose<f64> {
    Pose::new(
        Vector3::from(p),
        UnitQuaternion::from_scaled_axis(Vector3::from(rv)),
    )
}

fn planar(x: f64, y: f64, yaw: f64) -> Pose<f64> {
    at([x, y, 0.0], [0.0, 0.0, yaw])
}

/// `(pose name, kind, pose)` for one robot.
type Poses = [(&'static str, Kind, Pose<f64>)];

/// The rows of one kind being collected, each with its own noise stream.
struct Study {
    kind: Kind,
    k: usize,
    seed: u64,
    out: Vec<Row>,
}

impl Study {
    /// Every method at every pose of `poses` of the study's kind.
    fn rows_of<const M: usize, const N: usize>(
        &mut self,
        robot: &Robot<f64, M, N>,
        name: &'static str,
        poses: &Poses,
    ) {
        for &(pose_name, pose_kind, truth) in poses {
            if pose_kind != self.kind {
                continue;
            }
            let case = Case {
                robot,
                robot_name: name,
                pose_name,
                truth,
            };
            for m in Method::ALL {
                self.seed += 1;
                self.out.push(solver_row(&case, m, self.k, self.seed));
            }
        }
    }
}

/// Every solver row of one kind, `k` samples each, seeded from `seed`.
pub fn solver_rows(kind: Kind, k: usize, seed: u64) -> Vec<Row> {
    use Kind::{NearSingular as S, Regular as R};
    let mut study = Study {
        kind,
        k,
        seed,
        out: vec![],
    };
    let paper = catalog::paper_planar(1.0).expect("valid robot");
    let poses = [
        ("centre (0.5, −0.6)", R, planar(0.5, -0.6, 0.0)),
        ("edge (1.3, −0.3)", R, planar(1.3, -0.3, 0.0)),
        // 2 cm below the line of the anchors both cables are almost horizontal: their
        // lengths and angles barely change with y.
        ("near-singular (0.5, −0.02)", S, planar(0.5, -0.02, 0.0)),
    ];
    study.rows_of(&paper, "paper_planar", &poses);

    let rigid = planar_rigid();
    let poses = [
        ("centre (1, −1), yaw 0.3", R, planar(1.0, -1.0, 0.3)),
        ("edge (1.7, −0.3), yaw −0.2", R, planar(1.7, -0.3, -0.2)),
        // Yaw 0.01 rad from the pose where no cable has a lever arm (see planar_rigid).
        (
            "near-singular (1, −1), yaw 0.01",
            S,
            planar(1.0, -1.0, 0.01),
        ),
    ];
    study.rows_of(&rigid, "square 4-cable", &poses);

    let point = spatial_point();
    let poses = [
        ("centre (0, 0, 0.9)", R, at([0.0, 0.0, 0.9], [0.0; 3])),
        ("edge (0.85, 0.95, 0.3)", R, at([0.85, 0.95, 0.3], [0.0; 3])),
        // 2 cm below the anchors' plane every cable is almost horizontal.
        (
            "near-singular (0, 0, 1.78)",
            S,
            at([0.0, 0.0, 1.78], [0.0; 3]),
        ),
    ];
    study.rows_of(&point, "4-cable point", &poses);

    let cogiro = catalog::cogiro().expect("valid robot");
    let h = catalog::COGIRO_HOME;
    let poses = [
        ("centre (home)", R, at(h, [0.02, -0.01, 0.05])),
        (
            "edge (5, 3.5, 1.5)",
            R,
            at([5.0, 3.5, 1.5], [0.05, 0.1, -0.2]),
        ),
        // The platform's top attachments 10 cm below the anchors: the upper cables are
        // almost horizontal.
        (
            "near-singular (0, 0, 4.3)",
            S,
            at([0.0, 0.0, 4.3], [0.0; 3]),
        ),
    ];
    study.rows_of(&cogiro, "cogiro", &poses);

    let four = catalog::four_cable_pulleys().expect("valid robot");
    let poses = [
        ("centre (0, 0, 0.9)", R, at([0.0, 0.0, 0.9], [0.0; 3])),
        (
            "edge (0.8, 0.9, 0.4)",
            R,
            at([0.8, 0.9, 0.4], [0.1, -0.05, 0.3]),
        ),
        (
            "near-singular (0, 0, 1.75)",
            S,
            at([0.0, 0.0, 1.75], [0.0; 3]),
        ),
    ];
    study.rows_of(&four, "four_cable_pulleys + AHRS", &poses);
    study.out
}

/// The filter at the workspace centre of every robot: `runs` runs of `steps` samples at
/// 100 Hz.
pub fn filter_rows(runs: usize, steps: usize, seed: u64) -> Vec<FilterRow> {
    let dt = 0.01;
    let mut out = vec![];
    let paper = catalog::paper_planar(1.0).expect("valid robot");
    let case = Case {
        robot: &paper,
        robot_name: "paper_planar",
        pose_name: "centre",
        // A metre below the anchors: the random walk stays below their line.
        truth: planar(0.5, -1.0, 0.0),
    };
    out.push(filter_row(&case, runs, steps, dt, seed + 1));
    let rigid = planar_rigid();
    let case = Case {
        robot: &rigid,
        robot_name: "square 4-cable",
        pose_name: "centre",
        truth: planar(1.0, -1.0, 0.3),
    };
    out.push(filter_row(&case, runs, steps, dt, seed + 2));
    let point = spatial_point();
    let case = Case {
        robot: &point,
        robot_name: "4-cable point",
        pose_name: "centre",
        truth: at([0.0, 0.0, 0.9], [0.0; 3]),
    };
    out.push(filter_row(&case, runs, steps, dt, seed + 3));
    let cogiro = catalog::cogiro().expect("valid robot");
    let case = Case {
        robot: &cogiro,
        robot_name: "cogiro",
        pose_name: "centre",
        truth: at(catalog::COGIRO_HOME, [0.02, -0.01, 0.05]),
    };
    out.push(filter_row(&case, runs, steps, dt, seed + 4));
    let four = catalog::four_cable_pulleys().expect("valid robot");
    let case = Case {
        robot: &four,
        robot_name: "four_cable_pulleys + AHRS",
        pose_name: "centre",
        truth: at([0.0, 0.0, 0.9], [0.0; 3]),
    };
    out.push(filter_row(&case, runs, steps, dt, seed + 5));
    out
}
