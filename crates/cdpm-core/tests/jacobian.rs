//! Every analytic Jacobian against central finite differences, over random geometries,
//! anchor frames and poses of all four pose models.

#[macro_use]
mod common;

use approx::assert_relative_eq;
use cdpm_core::nalgebra::{Rotation3, Vector3};
use cdpm_core::{Pose, PoseModel, euler_rate_map, euler_zyx_to_rotation};
use common::{check_fd, robot_and_pose, well_conditioned};
use proptest::prelude::*;

each_pose_model!(robot_and_pose, well_conditioned, check_fd => [
    planar_point_jacobian,
    planar_rigid_jacobian,
    spatial_point_jacobian,
    spatial_rigid_jacobian
]);

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// J1 and K (eqs. 3–5) and the D_i (eq. 13) in full twist coordinates agree with `A`
    /// (eq. 22): A = diag(K, 1)⁻¹ [J1; J2].
    #[test]
    fn paper_blocks_match_combined((robot, pose) in robot_and_pose::<8, 6>(PoseModel::SpatialRigid)) {
        prop_assume!(well_conditioned(&robot, &pose));
        let a = robot.jacobian(&pose).unwrap();
        let (j1, k) = robot.length_jacobian(&pose);
        let d = robot.angle_jacobian(&pose).unwrap();
        for i in 0..8 {
            let row = j1.row(i) / k[i];
            assert_relative_eq!(row.transpose(), a.length.row(i).transpose(), epsilon = 1e-12);
            assert_relative_eq!(d[i], a.angle[i], epsilon = 1e-12);
        }
    }

    /// eq. (18): ω = S(e) ė, with ω from the derivative of Q(e) = R_z R_y R_x.
    #[test]
    fn euler_rate_map_matches_finite_differences(
        yaw in -3.0..3.0f64, pitch in -1.4..1.4f64, roll in -3.0..3.0f64,
        rate in common::vec3(),
    ) {
        let e = Vector3::new(yaw, pitch, roll);
        let h = 1e-6;
        let q_plus = euler_zyx_to_rotation(&(e + rate * h));
        let q_minus = euler_zyx_to_rotation(&(e - rate * h));
        // [ω]× = Q̇ Qᵀ.
        let qdot = (q_plus.matrix() - q_minus.matrix()) / (2.0 * h);
        let w = qdot * euler_zyx_to_rotation(&e).matrix().transpose();
        let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        assert_relative_eq!(euler_rate_map(&e) * rate, omega, epsilon = 1e-6 * (1.0 + rate.norm()));
    }

    #[test]
    fn euler_round_trip(yaw in -3.0..3.0f64, pitch in -1.5..1.5f64, roll in -3.0..3.0f64) {
        let e = Vector3::new(yaw, pitch, roll);
        let r: Rotation3<f64> = euler_zyx_to_rotation(&e);
        assert_relative_eq!(cdpm_core::rotation_to_euler_zyx(&r), e, epsilon = 1e-9);
    }
}

/// eq. (25) is the paper's closed-form A for the planar robot; its transcription is garbled,
/// so compare with the derivative of eq. (24) written out by hand.
#[test]
fn paper_planar_jacobian_matches_eq24_derivative() {
    let d = 1.0;
    let robot = cdpm_core::catalog::paper_planar::<f64>(d).unwrap();
    for &(x, y) in &[(0.5, -0.3), (0.1, -0.8), (0.9, -0.05), (-0.2, -0.5)] {
        let pose = Pose::from_position(Vector3::new(x, y, 0.0));
        let a = robot.jacobian(&pose).unwrap();
        let l1 = (x * x + y * y).sqrt();
        let l2 = ((d - x) * (d - x) + y * y).sqrt();
        assert_relative_eq!(a.length[(0, 0)], x / l1, epsilon = 1e-12);
        assert_relative_eq!(a.length[(0, 1)], y / l1, epsilon = 1e-12);
        assert_relative_eq!(a.length[(1, 0)], (x - d) / l2, epsilon = 1e-12);
        assert_relative_eq!(a.length[(1, 1)], y / l2, epsilon = 1e-12);
        // φ1 = atan(x / −y): ∂/∂x = −y / l1², ∂/∂y = x / l1².
        assert_relative_eq!(a.angle[0][(1, 0)], -y / (l1 * l1), epsilon = 1e-12);
        assert_relative_eq!(a.angle[0][(1, 1)], x / (l1 * l1), epsilon = 1e-12);
        // φ2 = atan((d − x) / −y): ∂/∂x = y / l2², ∂/∂y = (d − x) / l2².
        assert_relative_eq!(a.angle[1][(1, 0)], y / (l2 * l2), epsilon = 1e-12);
        assert_relative_eq!(a.angle[1][(1, 1)], (d - x) / (l2 * l2), epsilon = 1e-12);
        // And the angles themselves are eq. (24).
        let ang = robot.angles(&pose).unwrap();
        assert_relative_eq!(ang[0][1], (x / -y).atan(), epsilon = 1e-12);
        assert_relative_eq!(ang[1][1], ((d - x) / -y).atan(), epsilon = 1e-12);
    }
}

/// Default anchor frames are rotations with z down and x toward the centroid.
#[test]
fn default_frames_follow_spec() {
    let robot = cdpm_core::catalog::paper_planar::<f64>(1.0).unwrap();
    let f = robot.anchor_frames();
    assert_relative_eq!(f[0].column(0).into_owned(), Vector3::x(), epsilon = 1e-15);
    assert_relative_eq!(f[1].column(0).into_owned(), -Vector3::x(), epsilon = 1e-15);
    for q in f {
        assert_relative_eq!(q.column(2).into_owned(), -Vector3::y(), epsilon = 1e-15);
        assert_relative_eq!(q.determinant(), 1.0, epsilon = 1e-12);
    }
}

/// The named angles against nalgebra's own ZYX Euler angles (`from_euler_angles(roll, pitch,
/// yaw)` is `R_z(yaw) R_y(pitch) R_x(roll)`, and `euler_angles()` returns `(roll, pitch, yaw)`).
#[test]
fn yaw_pitch_roll_matches_nalgebra() {
    use cdpm_core::YawPitchRoll;
    for (yaw, pitch, roll) in [(0.3, -0.2, 1.1), (-2.9, 1.2, -0.4), (1.0, 0.0, 3.0)] {
        let named = YawPitchRoll::new(yaw, pitch, roll);
        let r = Rotation3::from_euler_angles(roll, pitch, yaw);
        assert_relative_eq!(named.to_rotation(), r, epsilon = 1e-12);
        let back = YawPitchRoll::from_rotation(&r);
        let (nr, np, ny) = r.euler_angles();
        assert_relative_eq!(back.to_vector(), Vector3::new(ny, np, nr), epsilon = 1e-12);
        assert_relative_eq!(
            back.to_vector(),
            Vector3::new(yaw, pitch, roll),
            epsilon = 1e-12
        );
        assert_eq!(named.rate_map(), euler_rate_map(&named.to_vector()));
    }
}
