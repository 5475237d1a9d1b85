//! Far starts on a FAST-like robot (6 cables): the geometry of CASPR's `FAST` model
//! (`data/model_config/models/SCDM/spatial_manipulators/FAST`: six anchors on a circle of
//! radius 300 m, 270 m up; the cables paired on three attachment points of a triangle of
//! radius 6.5 m). Six lengths of six cables, coplanar anchors and coplanar attachments:
//! from starts tens of degrees off, fusion reaches wrong minima of eq. (19) whose cost,
//! noise-free, is far above zero yet small against `restart_cost · measurements` with σ
//! ten times too large. The restart rule (`SolverOptions::restart_cost`) must let the
//! angles choose: fusion succeeds at least as often as angles only, whatever the σ scale.
//! Lengths only admit other exact solutions here (the mirror image through the anchor
//! plane), which a start from nothing must report (`ColdSolve::minima`).

use cdpm_core::nalgebra::{Rotation3, UnitQuaternion, Vector3};
use cdpm_core::{Method, Pose, Robot, SolverOptions, euler_zyx_to_rotation, rotation_to_euler_zyx};

#[path = "support/rng.rs"]
mod rng;
use rng::SplitMix as Uniform;

/// CASPR's FAST anchors and attachments (metres), σ scaled by `scale`.
fn fast(scale: f64) -> Robot<f64, 6, 6> {
    let a = [
        [259.8076, 150.0, 270.0],
        [0.0, 300.0, 270.0],
        [-259.8076, 150.0, 270.0],
        [-259.8076, -150.0, 270.0],
        [0.0, -300.0, 270.0],
        [259.8076, -150.0, 270.0],
    ];
    let (p, q, r) = ([3.25, 5.6292, 0.0], [-6.5, 0.0, 0.0], [3.25, -5.6292, 0.0]);
    Robot::spatial_rigid(a, [p, p, q, q, r, r])
        .and_then(|robot| robot.with_alpha(scale, scale))
        .unwrap()
}

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Poses with positions uniform in the box `lo`–`hi` \[m\] and ZYX angles within ±20°, and
/// starts off by up to ±`offset` \[m\] per axis and ±40° per ZYX angle.
fn poses_and_starts(
    count: usize,
    seed: u64,
    lo: [f64; 3],
    hi: [f64; 3],
    offset: f64,
) -> Vec<(Pose<f64>, Pose<f64>)> {
    let mut rng = Uniform(seed);
    (0..count)
        .map(|_| {
            let e = Vector3::from(rng.triple(20.0 * DEG));
            let truth = Pose {
                position: Vector3::from([0, 1, 2].map(|k| rng.range(lo[k], hi[k]))),
                orientation: UnitQuaternion::from_rotation_matrix(&euler_zyx_to_rotation(&e)),
            };
            let start_e = rotation_to_euler_zyx(&Rotation3::from(truth.orientation))
                + Vector3::from(rng.triple(40.0 * DEG));
            let start = Pose {
                position: truth.position + Vector3::from(rng.triple(offset)),
                orientation: UnitQuaternion::from_rotation_matrix(&euler_zyx_to_rotation(&start_e)),
            };
            (truth, start)
        })
        .collect()
}

/// Poses below the FAST anchors (x, y within ±100 m, 50–200 m up) and starts off by up to
/// ±10 m per axis.
fn cases(count: usize, seed: u64) -> Vec<(Pose<f64>, Pose<f64>)> {
    poses_and_starts(
        count,
        seed,
        [-100.0, -100.0, 50.0],
        [100.0, 100.0, 200.0],
        10.0,
    )
}

/// CoGiRo poses inside its frame (x ±3 m, y ±2 m, 1–3 m up) and starts off by up to ±1 m
/// per axis (`examples/cogiro_convergence.rs`, without its statics filter).
fn cogiro_cases(count: usize, seed: u64) -> Vec<(Pose<f64>, Pose<f64>)> {
    poses_and_starts(count, seed, [-3.0, -2.0, 1.0], [3.0, 2.0, 3.0], 1.0)
}

/// Within 1 cm and 0.1° of the truth.
fn reached(pose: &Pose<f64>, truth: &Pose<f64>) -> bool {
    (pose.position - truth.position).norm() < 0.01
        && pose.orientation.angle_to(&truth.orientation) < 0.1 * DEG
}

/// Successes and wrong minima accepted as converged, over `cases`.
fn rate<const M: usize>(
    robot: &Robot<f64, M, 6>,
    method: Method,
    options: &SolverOptions<f64>,
    cases: &[(Pose<f64>, Pose<f64>)],
) -> (usize, usize) {
    let (mut ok, mut wrong) = (0, 0);
    for (truth, start) in cases {
        let z = robot.measure(truth).unwrap();
        let (pose, report) = robot.solve(&z, method, start, options).unwrap();
        if reached(&pose, truth) {
            ok += 1;
        } else if report.converged() {
            wrong += 1;
        }
    }
    (ok, wrong)
}

#[test]
fn fusion_from_far_starts_succeeds_at_least_as_often_as_angles_only() {
    let cases = cases(120, 7);
    let defaults = SolverOptions::default();
    let single = SolverOptions {
        restart_cost: None,
        ..defaults
    };
    // The geometry has the wrong minima: a single fused solve lands on some of them.
    let (_, wrong_single) = rate(&fast(1.0), Method::Fusion, &single, &cases);
    assert!(
        wrong_single >= 5,
        "fusion without restarts: {wrong_single} wrong minima of {}",
        cases.len()
    );
    for scale in [1.0, 10.0, 0.1] {
        let robot = fast(scale);
        let (fusion, fusion_wrong) = rate(&robot, Method::Fusion, &defaults, &cases);
        let (angles, _) = rate(&robot, Method::Angles, &defaults, &cases);
        assert!(
            fusion >= angles && fusion_wrong == 0,
            "σ × {scale}: fusion {fusion} ({fusion_wrong} wrong minima), angles {angles} of {}",
            cases.len()
        );
        assert!(
            fusion == cases.len(),
            "σ × {scale}: fusion reached {fusion} of {}",
            cases.len()
        );
    }
}

/// Angles only and fusion on FAST; lengths only have other exact solutions on FAST (which
/// of several zero-cost minima a solve reaches is no success rate), so their rate is that
/// of CoGiRo (8 cables), whose lengths fix the pose.
#[test]
fn far_start_rates_do_not_depend_on_the_sigma_scale() {
    let defaults = SolverOptions::default();
    let scales = [1.0, 10.0, 0.1];
    let fast_cases = cases(120, 11);
    for method in [Method::Angles, Method::Fusion] {
        let rates: Vec<_> = scales
            .iter()
            .map(|&s| rate(&fast(s), method, &defaults, &fast_cases).0)
            .collect();
        assert!(
            rates.iter().all(|&r| r == rates[0]),
            "FAST {method:?}: successes at σ × 1, 10, 0.1: {rates:?}"
        );
    }
    let cogiro_cases = cogiro_cases(150, 13);
    for method in [Method::Lengths, Method::Angles, Method::Fusion] {
        let rates: Vec<_> = scales
            .iter()
            .map(|&s| {
                let robot = cdpm_core::catalog::cogiro::<f64>()
                    .and_then(|r| r.with_alpha(s, s))
                    .unwrap();
                rate(&robot, method, &defaults, &cogiro_cases).0
            })
            .collect();
        assert!(
            rates.iter().all(|&r| r == rates[0]),
            "CoGiRo {method:?}: successes at σ × 1, 10, 0.1: {rates:?}"
        );
    }
}

#[test]
fn warm_solves_take_no_restarts() {
    let robot = fast(1.0);
    let mut rng = Uniform(3);
    for (truth, _) in cases(40, 5) {
        let z = robot.measure(&truth).unwrap();
        let near = Pose {
            position: truth.position + Vector3::from(rng.triple(0.05)),
            orientation: UnitQuaternion::from_scaled_axis(Vector3::from(rng.triple(DEG)))
                * truth.orientation,
        };
        for method in [Method::Lengths, Method::Angles, Method::Fusion] {
            let (pose, report) = robot
                .solve(&z, method, &near, &SolverOptions::default())
                .unwrap();
            assert!(reached(&pose, &truth), "{method:?} from {near:?}");
            assert_eq!(report.restarts, 0, "{method:?}: a warm solve restarted");
        }
    }
}

/// Lengths only: FAST's coplanar anchors and attachments give every pose a mirror image
/// through the anchor plane with the same lengths; a start from nothing reports both, and
/// returns the one below the anchors. The angles tell them apart. The counts do not depend
/// on the σ scale.
#[test]
fn cold_lengths_only_reports_the_mirror_image() {
    for (truth, _) in cases(12, 17) {
        for scale in [1.0, 10.0, 0.1] {
            let robot = fast(scale);
            let z = robot.measure(&truth).unwrap();
            for method in [Method::Lengths, Method::Angles, Method::Fusion] {
                let c = robot
                    .solve_cold(&z, method, &SolverOptions::default())
                    .unwrap();
                let case = format!("σ × {scale} {method:?} {truth:?}: {c:?}");
                assert!(c.report.converged(), "{case}");
                if method == Method::Lengths {
                    assert!(c.minima >= 2, "{case}");
                    assert!(c.pose.position.z < 270.0, "{case}");
                } else {
                    assert_eq!(c.minima, 1, "{case}");
                    assert!(reached(&c.pose, &truth), "{case}");
                }
            }
        }
    }
}
