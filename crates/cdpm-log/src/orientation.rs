//! Orientation readings as the logs carry them: a quaternion's rotation vector (the attitude
//! sensor's reading) and its roll and pitch (an inclinometer's), docs/conventions.md
//! §Attitude and tilt. Shared by the Imu reader, JSON samples and CSV logs.

use cdpm_core::nalgebra::{Quaternion as NQuaternion, UnitQuaternion};

/// Largest departure of an orientation quaternion's norm from 1: drivers publish unit
/// quaternions (to single precision at worst); anything further is not an orientation.
const MAX_NORM_ERROR: f64 = 1e-3;

/// The inclinometer reading (roll, pitch \[rad\], docs/conventions.md §Attitude and tilt) of
/// a sensor frame given as a rotation vector in F; `None` where roll is undefined (the
/// sensor's x axis vertical).
pub fn tilt_of(rotation_vector: [f64; 3]) -> Option<[f64; 2]> {
    let q = UnitQuaternion::from_scaled_axis(cdpm_core::nalgebra::Vector3::from(rotation_vector));
    // The core's own tilt model at the identity mount: the reading of a sensor whose frame
    // is `q`.
    let sensor = cdpm_core::TiltSensor {
        sigma: [1.0; 2],
        mount: UnitQuaternion::identity(),
    };
    sensor.reading(&q, 1e-12).map(|(v, _)| v)
}

/// The rotation vector of a sensor frame whose roll and pitch are `tilt` (yaw 0): the
/// orientation an Imu message carries for an inclinometer reading.
pub fn tilt_orientation([roll, pitch]: [f64; 2]) -> [f64; 4] {
    let q = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
    [q.i, q.j, q.k, q.w]
}

/// The rotation vector \[rad\] of an orientation quaternion `[x, y, z, w]`; `None` when it
/// is not a unit quaternion (to [`MAX_NORM_ERROR`]) or not finite.
pub fn quaternion_reading([x, y, z, w]: [f64; 4]) -> Option<[f64; 3]> {
    let q = NQuaternion::new(w, x, y, z);
    let norm = q.norm();
    if !(norm.is_finite() && (norm - 1.0).abs() <= MAX_NORM_ERROR) {
        return None;
    }
    let v = UnitQuaternion::from_quaternion(q).scaled_axis();
    Some([v.x, v.y, v.z])
}
