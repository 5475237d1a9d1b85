//! Random robots and poses for the property tests.
#![allow(dead_code)]

use cdpm_core::nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use cdpm_core::nalgebra::{SMatrix, SVector};
use cdpm_core::{Measurement, Measurements, Method, Pose, PoseModel, Robot, wrap_angle};
use proptest::prelude::*;

pub fn coord() -> impl Strategy<Value = f64> {
    -3.0..3.0f64
}

pub fn vec3() -> impl Strategy<Value = Vector3<f64>> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

pub fn rotation() -> impl Strategy<Value = Matrix3<f64>> {
    (vec3(), 0.0..3.1f64).prop_map(|(axis, angle)| {
        let axis = if axis.norm() < 1e-3 {
            Vector3::z()
        } else {
            axis
        };
        *Rotation3::from_scaled_axis(axis.normalize() * angle).matrix()
    })
}

/// A random robot of `model` with `M` cables, random anchor frames, and a random pose.
pub fn robot_and_pose<const M: usize, const N: usize>(
    model: PoseModel,
) -> impl Strategy<Value = (Robot<f64, M, N>, Pose<f64>)> {
    (
        prop::array::uniform::<_, M>(vec3()),
        prop::array::uniform::<_, M>(vec3()),
        prop::array::uniform::<_, M>(rotation()),
        vec3(),
        vec3(),
        any::<bool>(),
    )
        .prop_filter_map(
            "degenerate draw",
            move |(mut a, mut r, f, p, w, default_frames)| {
                let planar = model.is_planar();
                for k in 0..M {
                    if planar {
                        a[k].z = 0.0;
                        r[k].z = 0.0;
                    }
                    if model.is_point() {
                        r[k] = Vector3::zeros();
                    }
                    r[k] *= 0.3;
                }
                let frames = if planar || default_frames {
                    None
                } else {
                    Some(f)
                };
                let robot = Robot::<f64, M, N>::new(model, a, r, frames).ok()?;
                let mut pose =
                    Pose::from_position(Vector3::new(p.x, p.y, if planar { 0.0 } else { p.z }));
                pose.orientation = match model {
                    PoseModel::PlanarRigid => {
                        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), w.x)
                    }
                    PoseModel::SpatialRigid => UnitQuaternion::from_scaled_axis(w * 0.5),
                    _ => UnitQuaternion::identity(),
                };
                Some((robot, pose))
            },
        )
}

/// True when every cable of the pose is far from the singular directions of its angles,
/// where finite differences of atan2 are meaningless.
pub fn well_conditioned<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    pose: &Pose<f64>,
) -> bool {
    (0..M).all(|i| {
        let g = robot.cable(i, pose).unwrap();
        let v = g.v;
        g.rho > 0.05 && v.y * v.y + v.z * v.z > 0.01 && v.x * v.x + v.z * v.z > 0.01
    })
}

/// `H = AᵀW²A`, `g = AᵀW²r` and the cost at `pose`, from `for_each_row`.
pub fn reference<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    z: &Measurements<f64, M>,
    method: Method,
    pose: &Pose<f64>,
) -> (SMatrix<f64, N, N>, SVector<f64, N>, f64) {
    let mut h = SMatrix::<f64, N, N>::zeros();
    let mut g = SVector::<f64, N>::zeros();
    let mut cost = 0.0;
    robot
        .for_each_row(pose, method, &z.mask, |i, m, hk, w, row| {
            let raw = z.value(i, m).unwrap() - hk;
            let r = if m == Measurement::Length {
                raw
            } else {
                wrap_angle(raw)
            };
            h += row.transpose() * row * (w * w);
            g += row.transpose() * (w * w * r);
            cost += (w * r) * (w * r);
        })
        .unwrap();
    (h, g, cost)
}

/// `z` with the measurements flagged in `missing` (cable `k / 3`, measurement `k % 3`)
/// marked missing: the mask path of the solver.
pub fn without<const M: usize>(
    z: Measurements<f64, M>,
    missing: &[bool; 9],
) -> Measurements<f64, M> {
    let mut mask = z.mask;
    for (k, &gone) in missing.iter().enumerate() {
        if gone && k / 3 < M {
            mask.set(k / 3, Measurement::ALL[k % 3], false).unwrap();
        }
    }
    Measurements { mask, ..z }
}

/// `A` (eq. 22) against central finite differences: O(h²) accurate, so 1e-5 relative to
/// each row's scale is ample.
pub fn check_fd<const M: usize, const N: usize>(robot: &Robot<f64, M, N>, pose: &Pose<f64>) {
    let a = robot.jacobian(pose).unwrap();
    let fd = robot.jacobian_numerical(pose, 1e-6).unwrap();
    for i in 0..M {
        let scale = 1.0 + a.length.row(i).norm();
        assert!(
            (a.length.row(i) - fd.length.row(i)).norm() < 1e-5 * scale,
            "length row {i}: {} vs {}",
            a.length.row(i),
            fd.length.row(i)
        );
        for k in 0..2 {
            let scale = 1.0 + a.angle[i].row(k).norm();
            assert!(
                (a.angle[i].row(k) - fd.angle[i].row(k)).norm() < 1e-5 * scale,
                "angle row {k} of cable {i}: {} vs {}",
                a.angle[i].row(k),
                fd.angle[i].row(k)
            );
        }
    }
}

/// A property test per pose model, 200 cases each: `$check(&robot, &pose)` on the random
/// robots and poses of `$strategy` (2-cable planar point, 4-cable planar rigid, 3-cable
/// spatial point and 8-cable spatial rigid) that `$usable` accepts, named by `$names`.
#[allow(unused_macros)] // not every test file that includes this module uses it
macro_rules! each_pose_model {
    ($strategy:ident, $usable:ident, $check:ident => [$pp:ident, $pr:ident, $sp:ident, $sr:ident]) => {
        proptest! {
            #![proptest_config(ProptestConfig::with_cases(200))]

            #[test]
            fn $pp((robot, pose) in $strategy::<2, 2>(PoseModel::PlanarPoint)) {
                prop_assume!($usable(&robot, &pose));
                $check(&robot, &pose);
            }

            #[test]
            fn $pr((robot, pose) in $strategy::<4, 3>(PoseModel::PlanarRigid)) {
                prop_assume!($usable(&robot, &pose));
                $check(&robot, &pose);
            }

            #[test]
            fn $sp((robot, pose) in $strategy::<3, 3>(PoseModel::SpatialPoint)) {
                prop_assume!($usable(&robot, &pose));
                $check(&robot, &pose);
            }

            #[test]
            fn $sr((robot, pose) in $strategy::<8, 6>(PoseModel::SpatialRigid)) {
                prop_assume!($usable(&robot, &pose));
                $check(&robot, &pose);
            }
        }
    };
}
