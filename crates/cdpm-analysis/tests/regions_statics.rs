//! Static feasibility and minimum-norm tensions.

use cdpm_analysis::statics::*;
use cdpm_core::{Pose, Robot};
use nalgebra::{DMatrix, DVector, Matrix2, Vector2, Vector3, Vector6};

fn at(x: f64, y: f64) -> Pose<f64> {
    Pose::from_position(Vector3::new(x, y, 0.0))
}

fn check_equilibrium(w: &DMatrix<f64>, wg: &DVector<f64>, t: &[f64], p: &StaticsParams) {
    let r = w * DVector::from_column_slice(t) + wg;
    assert!(r.norm() < 1e-6, "residual {r}");
    for &ti in t {
        assert!(ti >= p.t_min - 1e-9 && ti <= p.t_max + 1e-9, "tension {ti}");
    }
}

#[test]
fn two_cable_planar_point_tensions_are_unique() {
    let robot = Robot::<f64, 2, 2>::planar_point([[0.0, 0.0], [1.0, 0.0]]).unwrap();
    let params = StaticsParams::new(0.115, 0.0, 100.0);
    for (x, y) in [(0.5, -0.3), (0.2, -0.6), (0.9, -0.1)] {
        let pose = at(x, y);
        let t = tensions(&robot, &pose, &params).unwrap();
        let w = structure_matrix(&robot, &pose).unwrap();
        let wg = applied_wrench(&robot, &pose, &params).unwrap();
        check_equilibrium(&w, &wg, &t, &params);
        // Independent: the 2×2 system of unit vectors toward the anchors.
        let e1 = Vector2::new(-x, -y) / (x * x + y * y).sqrt();
        let e2 = Vector2::new(1.0 - x, -y) / ((1.0 - x) * (1.0 - x) + y * y).sqrt();
        let m = Matrix2::from_columns(&[e1, e2]);
        let direct = m
            .lu()
            .solve(&Vector2::new(0.0, 0.115 * STANDARD_GRAVITY))
            .unwrap();
        assert!((t[0] - direct[0]).abs() < 1e-6 && (t[1] - direct[1]).abs() < 1e-6);
        assert!(is_feasible(&robot, &pose, &params).unwrap());
    }
    // Symmetric pose, symmetric tensions.
    let t = tensions(&robot, &at(0.5, -0.3), &params).unwrap();
    assert!((t[0] - t[1]).abs() < 1e-8);
}

#[test]
fn outside_the_feasible_set_is_infeasible() {
    let robot = Robot::<f64, 2, 2>::planar_point([[0.0, 0.0], [1.0, 0.0]]).unwrap();
    let params = StaticsParams::new(0.115, 0.0, 100.0);
    // Beyond the anchors horizontally: one cable would have to push.
    let pose = at(1.5, -0.3);
    assert!(!is_feasible(&robot, &pose, &params).unwrap());
    let e = tensions(&robot, &pose, &params).unwrap_err();
    assert_eq!(e, StaticsError::Infeasible(Infeasibility::BelowMinimum));
    assert!(e.to_string().contains("push"));
    // Above the anchors.
    assert!(!is_feasible(&robot, &at(0.5, 0.3), &params).unwrap());
    // Too shallow for the tension limit: T ≈ m g / (2 sin α) grows as y → 0.
    let tight = StaticsParams::new(0.115, 0.0, 2.0);
    assert!(is_feasible(&robot, &at(0.5, -0.3), &tight).unwrap());
    assert_eq!(
        tensions(&robot, &at(0.5, -0.01), &tight).unwrap_err(),
        StaticsError::Infeasible(Infeasibility::AboveMaximum)
    );
    // A minimum tension the load cannot provide: both cables ≥ 5 N cancel horizontally only
    // if equal, and then the vertical sum is fixed by the weight (≈ 1.13 N).
    let pretension = StaticsParams::new(0.115, 5.0, 100.0);
    assert!(!is_feasible(&robot, &at(0.5, -0.3), &pretension).unwrap());
}

#[test]
fn redundant_planar_rigid_minimum_norm() {
    let robot = Robot::<f64, 4, 3>::planar_rigid(
        [[0.0, 0.0], [2.0, 0.0], [2.0, -2.0], [0.0, -2.0]],
        [[-0.1, 0.05], [0.1, 0.05], [0.1, -0.05], [-0.1, -0.05]],
    )
    .unwrap();
    let mut params = StaticsParams::new(2.0, 0.0, 1000.0);
    params.com = Vector3::new(0.02, 0.0, 0.0);
    let pose = Pose {
        position: Vector3::new(1.0, -0.9, 0.0),
        orientation: nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.1),
    };
    let w = structure_matrix(&robot, &pose).unwrap();
    let wg = applied_wrench(&robot, &pose, &params).unwrap();
    let t = tensions(&robot, &pose, &params).unwrap();
    check_equilibrium(&w, &wg, &t, &params);
    // Independent check: the unconstrained minimum-norm solution W⁺(−w); if it satisfies the
    // limits it is the QP optimum.
    let pinv = w.clone().pseudo_inverse(1e-12).unwrap();
    let t0 = pinv * (-&wg);
    if t0.iter().all(|&v| v >= params.t_min && v <= params.t_max) {
        for i in 0..4 {
            assert!((t[i] - t0[i]).abs() < 1e-6, "{t:?} vs {t0}");
        }
    } else {
        // Constrained optimum: no better than any feasible point, e.g. the LP's; and the
        // min-norm unconstrained solution is a lower bound.
        assert!(DVector::from_column_slice(&t).norm() >= t0.norm() - 1e-9);
    }
    assert_eq!(wrench_components(robot.model()), vec!["fx", "fy", "mz"]);
}

#[test]
fn wrench_outside_span_and_external_wrench() {
    // Two cables on a rigid body: a pure external moment cannot be balanced in general.
    let robot =
        Robot::<f64, 2, 3>::planar_rigid([[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]])
            .unwrap();
    let mut params = StaticsParams::new(0.0, 0.0, 100.0);
    params.external = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let e = tensions(&robot, &at(0.5, -0.3), &params).unwrap_err();
    assert!(matches!(
        e,
        StaticsError::Infeasible(Infeasibility::WrenchNotInSpan { .. })
    ));
    // Spatial point with 4 cables, a horizontal push.
    let robot = Robot::<f64, 4, 3>::spatial_point([
        [0.0, 0.0, 2.0],
        [2.0, 0.0, 2.0],
        [2.0, 2.0, 2.0],
        [0.0, 2.0, 2.0],
    ])
    .unwrap();
    let mut params = StaticsParams::new(1.0, 0.5, 50.0);
    params.external = Vector6::new(1.0, -0.5, 0.0, 0.0, 0.0, 0.0);
    let pose = Pose::from_position(Vector3::new(0.8, 1.2, 0.7));
    let t = tensions(&robot, &pose, &params).unwrap();
    let w = structure_matrix(&robot, &pose).unwrap();
    let wg = applied_wrench(&robot, &pose, &params).unwrap();
    check_equilibrium(&w, &wg, &t, &params);
    assert!((wg[2] + STANDARD_GRAVITY).abs() < 1e-12 && (wg[0] - 1.0).abs() < 1e-12);
}

#[test]
fn sweeps_and_bad_parameters() {
    let robot = Robot::<f64, 2, 2>::planar_point([[0.0, 0.0], [1.0, 0.0]]).unwrap();
    let params = StaticsParams::new(0.115, 0.0, 100.0);
    let poses = vec![at(0.5, -0.3), at(1.5, -0.3), at(0.0, 0.0)];
    let t = tensions_sweep(&robot, &poses, &params);
    assert!(t[0].is_ok());
    assert!(matches!(t[1], Err(StaticsError::Infeasible(_))));
    assert!(matches!(t[2], Err(StaticsError::Core(_))));
    let f = feasibility_sweep(&robot, &poses, &params);
    assert_eq!(f[0], Ok(true));
    assert_eq!(f[1], Ok(false));
    for bad in [
        StaticsParams::new(-1.0, 0.0, 1.0),
        StaticsParams::new(1.0, 2.0, 1.0),
        StaticsParams::new(1.0, f64::NAN, 1.0),
        StaticsParams::new(f64::INFINITY, 0.0, 1.0),
    ] {
        assert!(matches!(
            tensions(&robot, &poses[0], &bad),
            Err(StaticsError::InvalidParameter(_))
        ));
    }
    // No upper limit is allowed.
    let open = StaticsParams::new(0.115, 0.0, f64::INFINITY);
    assert!(tensions(&robot, &poses[0], &open).is_ok());
    let nan_pose = at(f64::NAN, 0.0);
    assert!(matches!(
        is_feasible(&robot, &nan_pose, &params),
        Err(StaticsError::Core(_))
    ));
}

/// Per-cable limits: a cable whose own `t_max` is below the tension the pose needs makes a
/// pose infeasible that the common pair allows (the two-cable tensions are unique: the
/// closed form decides), and a redundant robot's tensions keep each cable's own limits.
#[test]
fn per_cable_limits_are_each_cables_own() {
    let anchors = [[0.0, 0.0], [1.0, 0.0]];
    let robot = Robot::<f64, 2, 2>::planar_point(anchors).unwrap();
    let common = StaticsParams::new(0.115, 0.0, 100.0);
    let pose = at(0.3, -0.3);
    let (t1, t2) = two_cable_tensions(anchors, [0.3, -0.3], 0.115 * STANDARD_GRAVITY).unwrap();
    assert!(is_feasible(&robot, &pose, &common).unwrap());
    let mut low = common.clone();
    low.cable_t_max = vec![Some(0.99 * t1), None];
    assert!(!is_feasible(&robot, &pose, &low).unwrap());
    assert_eq!(
        tensions(&robot, &pose, &low).unwrap_err(),
        StaticsError::Infeasible(Infeasibility::AboveMaximum)
    );
    // The same limit on the other cable, which pulls less: still feasible.
    assert!(t2 < 0.99 * t1);
    low.cable_t_max = vec![None, Some(0.99 * t1)];
    let t = tensions(&robot, &pose, &low).unwrap();
    assert!((t[0] - t1).abs() < 1e-6 && (t[1] - t2).abs() < 1e-6);
    // A per-cable minimum above what the load gives that cable.
    let mut pre = common.clone();
    pre.cable_t_min = vec![None, Some(1.01 * t2)];
    assert_eq!(
        tensions(&robot, &pose, &pre).unwrap_err(),
        StaticsError::Infeasible(Infeasibility::BelowMinimum)
    );
    // Bad per-cable limits are typed errors naming the cable or the count.
    let mut bad = common.clone();
    bad.cable_t_max = vec![Some(-1.0), None];
    let e = tensions(&robot, &pose, &bad).unwrap_err();
    assert!(e.to_string().contains("cable 1"), "{e}");
    bad.cable_t_max = vec![Some(1.0)];
    assert!(matches!(
        is_feasible(&robot, &pose, &bad),
        Err(StaticsError::InvalidParameter(_))
    ));

    let robot = Robot::<f64, 4, 3>::planar_rigid(
        [[0.0, 0.0], [2.0, 0.0], [2.0, -2.0], [0.0, -2.0]],
        [[-0.1, 0.05], [0.1, 0.05], [0.1, -0.05], [-0.1, -0.05]],
    )
    .unwrap();
    let pose = Pose::from_position(Vector3::new(1.0, -0.9, 0.0));
    let mut params = StaticsParams::new(2.0, 1.0, 1000.0);
    let free = tensions(&robot, &pose, &params).unwrap();
    // The lower cables hang at the common minimum (1 N): with one internal force, capping
    // cable 1 below its free tension cannot be balanced, and pretensioning cable 3 raises
    // every tension within its own limits.
    assert!(
        (free[2] - 1.0).abs() < 1e-6 && (free[3] - 1.0).abs() < 1e-6,
        "{free:?}"
    );
    params.cable_t_max = vec![Some(free[0] - 0.5), None, None, None];
    assert!(!is_feasible(&robot, &pose, &params).unwrap());
    params.cable_t_max = vec![Some(free[0] + 5.0), None, None, None];
    params.cable_t_min = vec![None, None, Some(free[2] + 2.0), None];
    let t = tensions(&robot, &pose, &params).unwrap();
    let w = structure_matrix(&robot, &pose).unwrap();
    let wg = applied_wrench(&robot, &pose, &params).unwrap();
    let r = &w * DVector::from_column_slice(&t) + &wg;
    assert!(r.norm() < 1e-6, "residual {r}");
    let (lo, hi) = params.cable_limits(4).unwrap();
    for i in 0..4 {
        assert!(
            t[i] >= lo[i] - 1e-9 && t[i] <= hi[i] + 1e-9,
            "{t:?} vs {lo:?} {hi:?}"
        );
    }
    assert!(
        (t[2] - lo[2]).abs() < 1e-6 && t[0] > free[0] + 1e-3,
        "{t:?}"
    );
}
