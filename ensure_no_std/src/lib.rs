//! Links a real fused solve of the core, in f32 and f64, into a `#![no_std]` staticlib
//! without a global allocator. Building this crate is the proof; nothing runs it.
#![no_std]

use cdpm_core::nalgebra::Vector3;
use cdpm_core::{Method, Pose, Robot, SolverOptions, Tracker, catalog};

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// One fused planar solve (f32, as on a microcontroller); returns x, or NaN on error.
#[unsafe(no_mangle)]
pub extern "C" fn cdpm_planar_solve_f32(l1: f32, l2: f32, phi1: f32, phi2: f32) -> f32 {
    let Ok(robot) = catalog::paper_planar::<f32>(1.0) else {
        return f32::NAN;
    };
    let Ok(mut z) = robot.measure(&Pose::from_position(Vector3::new(0.5, -0.5, 0.0))) else {
        return f32::NAN;
    };
    z.length = [l1, l2];
    z.phi = [phi1, phi2];
    let start = Pose::from_position(Vector3::new(0.5, -0.5, 0.0));
    match robot.solve(&z, Method::Fusion, &start, &SolverOptions::default()) {
        Ok((pose, _)) => pose.position.x,
        Err(_) => f32::NAN,
    }
}

/// One warm-started 8-cable 6-DOF update (f64) through the tracker; returns z of the pose.
#[unsafe(no_mangle)]
pub extern "C" fn cdpm_spatial_track_f64(lengths: &[f64; 8]) -> f64 {
    let d = 0.2;
    let anchors = [
        [-3.0, -2.0, 3.0],
        [-3.0, -2.0, 2.9],
        [3.0, -2.0, 3.0],
        [3.0, -2.0, 2.9],
        [3.0, 2.0, 3.0],
        [3.0, 2.0, 2.9],
        [-3.0, 2.0, 3.0],
        [-3.0, 2.0, 2.9],
    ];
    let att = [
        [-d, -d, d],
        [-d, -d, -d],
        [d, -d, d],
        [d, -d, -d],
        [d, d, d],
        [d, d, -d],
        [-d, d, d],
        [-d, d, -d],
    ];
    let Ok(robot) = Robot::<f64, 8, 6>::spatial_rigid(anchors, att) else {
        return f64::NAN;
    };
    let start = Pose::from_position(Vector3::new(0.0, 0.0, 1.0));
    let Ok(mut z) = robot.measure(&start) else {
        return f64::NAN;
    };
    z.length = *lengths;
    let mut tracker = Tracker::new(robot, Method::Fusion, start);
    match tracker.update(&z) {
        Ok((pose, _)) => pose.position.z,
        Err(_) => f64::NAN,
    }
}

/// One tracking-filter update of CoGiRo (f32 and f64); returns x of the f32 pose.
#[unsafe(no_mangle)]
pub extern "C" fn cdpm_cogiro_filter(lengths: &[f64; 8], t: f64) -> f32 {
    use cdpm_core::{Filter, FilterOptions};
    let (Ok(r64), Ok(r32)) = (catalog::cogiro::<f64>(), catalog::cogiro::<f32>()) else {
        return f32::NAN;
    };
    let start = Pose::from_position(Vector3::new(0.0, 0.0, 1.3));
    let Ok(mut z) = r64.measure(&start) else {
        return f32::NAN;
    };
    z.length = *lengths;
    let (Ok(mut f64_), Ok(mut f32_)) = (
        Filter::new(r64, FilterOptions::default(), start),
        Filter::new(r32, FilterOptions::default(), start.cast()),
    ) else {
        return f32::NAN;
    };
    match (f64_.update(&z, t), f32_.update(&z.cast(), t as f32)) {
        (Ok(_), Ok(r)) => r.state.pose.position.x,
        _ => f32::NAN,
    }
}

/// A solve from nothing (no prior pose) of the four-cable robot with swivel pulleys and an
/// attitude sensor (f64) and of CoGiRo (f32); returns z of the f64 pose.
#[unsafe(no_mangle)]
pub extern "C" fn cdpm_cold_solve(lengths: &[f64; 4], attitude: &[f64; 3]) -> f64 {
    let (Ok(four), Ok(cogiro)) = (
        catalog::four_cable_pulleys::<f64>(),
        catalog::cogiro::<f32>(),
    ) else {
        return f64::NAN;
    };
    let Ok(mut z) = four.measure(&Pose::from_position(Vector3::new(0.0, 0.0, 0.8))) else {
        return f64::NAN;
    };
    z.length = *lengths;
    z.attitude = *attitude;
    let Ok(z8) = cogiro.measure(&Pose::from_position(Vector3::new(0.0, 0.0, 1.3))) else {
        return f64::NAN;
    };
    let options = SolverOptions::default();
    match (
        four.solve_cold(&z, Method::Fusion, &options),
        cogiro.solve_cold(&z8, Method::Lengths, &SolverOptions::default()),
    ) {
        (Ok(c), Ok(_)) => c.pose.position.z,
        _ => f64::NAN,
    }
}
