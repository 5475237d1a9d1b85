//! Guard of the CoGiRo convergence rate: lengths only, initial errors up to
//! ±1 m per axis and ±40° per ZYX angle, statically feasible poses. The example runs the
//! full experiment; this test runs 400 poses in debug and requires the same ≥ 99.5 %.

mod support;

#[test]
fn cogiro_lengths_only_reaches_the_true_pose_from_far() {
    let robot = cdpm::catalog::cogiro::<f64>().unwrap();
    let t = support::convergence::run(&robot, 400, 7);
    assert_eq!(t.feasible, 400);
    assert_eq!(t.errors, 0);
    let rate = t.success as f64 / t.feasible as f64;
    assert!(rate >= 0.995, "{t:?}");
}

/// The feasibility filter is not vacuous: a pose beyond the anchors' footprint needs a
/// push that cables cannot give.
#[test]
fn feasibility_filter_rejects_a_pose_outside_the_frame() {
    use cdpm::analysis::statics::{StaticsParams, is_feasible};
    let robot = cdpm::catalog::cogiro::<f64>().unwrap();
    let params = StaticsParams::new(cdpm::catalog::COGIRO_MASS, 10.0, 10_000.0);
    let outside = cdpm::Pose::from_position(cdpm::nalgebra::Vector3::new(9.0, 0.0, 1.0));
    let inside = cdpm::Pose::from_position(cdpm::nalgebra::Vector3::new(0.0, 0.0, 1.5));
    assert!(!is_feasible(&robot, &outside, &params).unwrap());
    assert!(is_feasible(&robot, &inside, &params).unwrap());
}
