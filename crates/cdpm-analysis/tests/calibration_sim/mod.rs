//! Simulated logs for the calibration tests, example and benchmark (shared by `#[path]`).
#![allow(dead_code)]

use cdpm_analysis::Readings;
use cdpm_analysis::calibration::LogData;
use cdpm_analysis::{BatchInput, DynRobot, RobotDescription};
use cdpm_core::{Method, SolverOptions};

#[path = "../../../cdpm-core/tests/support/rng.rs"]
mod rng;
pub use rng::XorshiftStar as Rng;

pub const SIGMA_LENGTH: f64 = 0.001;
pub const SIGMA_ANGLE_DEG: f64 = 0.1;

/// The paper's planar robot (anchors [0,0], [1,0]) with 1 mm / 0.1° σ.
pub fn planar_robot() -> RobotDescription {
    let s = format!(
        "name = \"paper planar\"\nmodel = \"planar_point\"\nsigma_length = {SIGMA_LENGTH}\nsigma_angle = {}\n\
         [[cable]]\nanchor = [0.0, 0.0]\n[[cable]]\nanchor = [1.0, 0.0]\n",
        SIGMA_ANGLE_DEG.to_radians()
    );
    RobotDescription::from_toml_str(&s, "planar").unwrap()
}

/// A CoGiRo-like suspended 8-cable robot: frame 15 × 11 × 5.5 m, two anchors per post,
/// attachments on the corners of a 1 m cube (crossed cables).
pub fn cogiro_robot() -> RobotDescription {
    let (lx, ly, h): (f64, f64, f64) = (7.5, 5.5, 5.5);
    let mut s = format!(
        "name = \"cogiro-like\"\nmodel = \"spatial_rigid\"\nsigma_length = {SIGMA_LENGTH}\nsigma_angle = {}\n",
        SIGMA_ANGLE_DEG.to_radians()
    );
    let posts = [(-lx, -ly), (lx, -ly), (lx, ly), (-lx, ly)];
    for (k, &(px, py)) in posts.iter().enumerate() {
        for j in 0..2 {
            // Two exit points per post, 0.5 m apart along x or y.
            let (ax, ay) = if j == 0 {
                (px - px.signum() * 0.5, py)
            } else {
                (px, py - py.signum() * 0.5)
            };
            // Attachment: the cube corner on the far side (crossed), top or bottom.
            let (cx, cy) = (-0.5 * px.signum(), -0.5 * py.signum());
            let (cx, cy) = if j == 0 { (cx, -cy) } else { (-cx, cy) };
            let cz = if (k + j) % 2 == 0 { 0.5 } else { -0.5 };
            s += &format!(
                "[[cable]]\nanchor = [{ax}, {ay}, {h}]\nattachment = [{cx}, {cy}, {cz}]\n"
            );
        }
    }
    RobotDescription::from_toml_str(&s, "cogiro").unwrap()
}

/// A simulated log: truth poses and raw readings (with the sensor model of `faulty`).
pub struct SimLog {
    pub samples: usize,
    pub truth: Vec<f64>,
    pub lengths: Vec<f64>,
    pub theta: Option<Vec<f64>>,
    pub phi: Vec<f64>,
}

impl SimLog {
    pub fn data(&self) -> LogData<'_> {
        LogData {
            samples: self.samples,
            lengths: Some(&self.lengths),
            theta: self.theta.as_deref(),
            phi: Some(&self.phi),
        }
    }
}

/// Quasi-static Lissajous trajectory through the workspace: planar y ∈ [−0.9, −0.1];
/// spatial |x| ≤ 5, |y| ≤ 3.5, z ∈ [0.8, 3.2], orientation ±10°.
pub fn trajectory(spatial: bool, samples: usize, amplitude: f64) -> Vec<f64> {
    let mut out = Vec::new();
    for k in 0..samples {
        let t = k as f64 / samples as f64 * 2.0 * std::f64::consts::PI;
        if spatial {
            let a = amplitude;
            out.extend([
                5.0 * a * (3.0 * t).sin(),
                3.5 * a * (4.0 * t + 0.5).sin(),
                2.0 + 1.2 * a * (7.0 * t + 1.0).sin(),
                0.17 * a * (5.0 * t).sin(),
                0.17 * a * (6.0 * t + 0.3).sin(),
                0.17 * a * (2.0 * t + 0.7).sin(),
            ]);
        } else {
            out.extend([
                0.5 + 0.4 * amplitude * (3.0 * t).sin(),
                -0.5 + 0.4 * amplitude * (4.0 * t + 0.5).sin(),
            ]);
        }
    }
    out
}

/// Simulate `truth` poses through `faulty` (a description carrying the true offsets and
/// scale), with Gaussian noise and `outlier_rate` of the samples spiked by ±10σ on one reading.
pub fn simulate(
    faulty: &RobotDescription,
    truth: Vec<f64>,
    outlier_rate: f64,
    seed: u64,
) -> SimLog {
    let robot = DynRobot::new(faulty.clone()).unwrap();
    let (m, n) = (robot.cables(), robot.dof());
    let samples = truth.len() / n;
    let planar = n == 2 || faulty.model == cdpm_analysis::robot_file::ModelName::PlanarRigid;
    let mut rng = Rng::new(seed);
    let (sl, sa) = (SIGMA_LENGTH, SIGMA_ANGLE_DEG.to_radians());
    let mut l = Vec::with_capacity(samples * m);
    let mut th = Vec::with_capacity(samples * m);
    let mut ph = Vec::with_capacity(samples * m);
    for k in 0..samples {
        let h = robot.measure(&truth[k * n..(k + 1) * n]).unwrap();
        for i in 0..m {
            l.push(h[3 * i] + sl * rng.normal());
            th.push(h[3 * i + 1] + sa * rng.normal());
            ph.push(h[3 * i + 2] + sa * rng.normal());
        }
        if rng.uniform() < outlier_rate {
            let i = (rng.uniform() * m as f64) as usize % m;
            let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            match (rng.uniform() * 3.0) as usize {
                0 => l[k * m + i] += sign * 10.0 * sl,
                1 if !planar => th[k * m + i] += sign * 10.0 * sa,
                _ => ph[k * m + i] += sign * 10.0 * sa,
            }
        }
    }
    let raw = robot.apply_sensor_model(Some(&l), (!planar).then_some(&th[..]), Some(&ph));
    SimLog {
        samples,
        truth,
        lengths: raw.lengths.unwrap(),
        theta: raw.theta,
        phi: raw.phi.unwrap(),
    }
}

/// The nominal robot with the paper's error sources: ~1 cm length offsets, ~2° angle
/// offsets (deterministic, mixed signs).
pub fn with_offsets(nominal: &RobotDescription, seed: u64) -> RobotDescription {
    let mut d = nominal.clone();
    let mut rng = Rng::new(seed);
    let planar = matches!(
        d.model,
        cdpm_analysis::robot_file::ModelName::PlanarPoint
            | cdpm_analysis::robot_file::ModelName::PlanarRigid
    );
    for c in d.cables.iter_mut() {
        let sgn = |r: &mut Rng| if r.uniform() < 0.5 { -1.0 } else { 1.0 };
        c.length_offset = Some(sgn(&mut rng) * (0.007 + 0.006 * rng.uniform()));
        if !planar {
            c.theta_offset = Some(sgn(&mut rng) * (1.5 + rng.uniform()).to_radians());
        }
        c.phi_offset = Some(sgn(&mut rng) * (1.5 + rng.uniform()).to_radians());
    }
    d
}

/// Fused estimate of every sample with `robot`, started at the first truth pose; returns
/// (rms, max) position error in metres against `truth`, and the number of failed samples.
pub fn fused_error(robot: &RobotDescription, log: &SimLog) -> (f64, f64, usize) {
    let r = DynRobot::new(robot.clone()).unwrap();
    let n = r.dof();
    let out = r
        .estimate(&BatchInput {
            readings: Readings {
                samples: log.samples,
                lengths: Some(&log.lengths),
                theta: log.theta.as_deref(),
                phi: Some(&log.phi),
                attitude: None,
                tilt: None,
            },
            x0: &log.truth[..n],
            warm_start: true,
            method: Method::Fusion,
            options: SolverOptions::default(),
        })
        .unwrap();
    let dims = if n == 2 { 2 } else { 3 };
    let (mut s2, mut max, mut failed) = (0.0, 0.0f64, 0);
    for k in 0..log.samples {
        let e: f64 = (0..dims)
            .map(|j| (out.poses[k * n + j] - log.truth[k * n + j]).powi(2))
            .sum::<f64>()
            .sqrt();
        if !e.is_finite() {
            failed += 1;
            continue;
        }
        s2 += e * e;
        max = max.max(e);
    }
    (
        (s2 / (log.samples - failed).max(1) as f64).sqrt(),
        max,
        failed,
    )
}

/// A calibrated parameter, for [`derived_std_devs`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Param {
    LengthOffset(usize),
    ThetaOffset(usize),
    PhiOffset(usize),
    LengthScale,
}

impl Param {
    /// The name the calibration report gives it.
    pub fn name(self) -> String {
        match self {
            Param::LengthOffset(i) => format!("cable[{i}].length_offset"),
            Param::ThetaOffset(i) => format!("cable[{i}].theta_offset"),
            Param::PhiOffset(i) => format!("cable[{i}].phi_offset"),
            Param::LengthScale => "length_scale".into(),
        }
    }
}

/// Every offset of `d`'s sensors, in the report's order.
pub fn offsets(d: &RobotDescription) -> Vec<Param> {
    let planar = matches!(
        d.model,
        cdpm_analysis::robot_file::ModelName::PlanarPoint
            | cdpm_analysis::robot_file::ModelName::PlanarRigid
    );
    let mut out = Vec::new();
    for i in 0..d.cables.len() {
        out.push(Param::LengthOffset(i));
        if !planar {
            out.push(Param::ThetaOffset(i));
        }
        out.push(Param::PhiOffset(i));
    }
    out
}

/// The standard deviations of `params` that the noise of [`simulate`] (σ = [`SIGMA_LENGTH`],
/// [`SIGMA_ANGLE_DEG`] on every reading) leaves when they are estimated together with every
/// pose of `truth`, to first order: the inverse of the Schur complement
/// `Σ_k Bᵀ (W − W H (Hᵀ W H)⁻¹ Hᵀ W) B` over the samples, with `H` the readings' derivative
/// by the pose (central differences of `measure`, independent of the calibration code and
/// of the analytic Jacobians) and `B` by the parameters (1 for an offset, `ρ` for the scale).
pub fn derived_std_devs(robot: &RobotDescription, truth: &[f64], params: &[Param]) -> Vec<f64> {
    use nalgebra::{DMatrix, DVector};
    let r = DynRobot::new(robot.clone()).unwrap();
    let (m, n) = (r.cables(), r.dof());
    let planar = offsets(robot).len() == 2 * m;
    // Readings in use: (cable, 0 = length / 1 = θ / 2 = φ), as `measure` lays them out.
    let readings: Vec<(usize, usize)> = (0..m)
        .flat_map(|i| {
            let kinds: &[usize] = if planar { &[0, 2] } else { &[0, 1, 2] };
            kinds.iter().map(move |&k| (i, k))
        })
        .collect();
    let w = DVector::from_iterator(
        readings.len(),
        readings.iter().map(|&(_, k)| {
            let s = if k == 0 {
                SIGMA_LENGTH
            } else {
                SIGMA_ANGLE_DEG.to_radians()
            };
            1.0 / (s * s)
        }),
    );
    let wm = DMatrix::from_diagonal(&w);
    let mut info = DMatrix::<f64>::zeros(params.len(), params.len());
    let h = 1e-6;
    for x in truth.chunks(n) {
        let z = r.measure(x).unwrap();
        let mut hm = DMatrix::<f64>::zeros(readings.len(), n);
        for j in 0..n {
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[j] += h;
            xm[j] -= h;
            let (zp, zm) = (r.measure(&xp).unwrap(), r.measure(&xm).unwrap());
            for (row, &(i, k)) in readings.iter().enumerate() {
                hm[(row, j)] = (zp[3 * i + k] - zm[3 * i + k]) / (2.0 * h);
            }
        }
        let mut b = DMatrix::<f64>::zeros(readings.len(), params.len());
        for (row, &(i, k)) in readings.iter().enumerate() {
            for (c, p) in params.iter().enumerate() {
                b[(row, c)] = match (*p, k) {
                    (Param::LengthOffset(pi), 0)
                    | (Param::ThetaOffset(pi), 1)
                    | (Param::PhiOffset(pi), 2)
                        if pi == i =>
                    {
                        1.0
                    }
                    (Param::LengthScale, 0) => z[3 * i],
                    _ => 0.0,
                };
            }
        }
        let hw = hm.transpose() * &wm;
        let pose_info = (&hw * &hm).try_inverse().unwrap();
        let projected = &wm - hw.transpose() * pose_info * &hw;
        info += b.transpose() * projected * &b;
    }
    let cov = info
        .try_inverse()
        .expect("parameters not identifiable from the log");
    (0..params.len()).map(|c| cov[(c, c)].sqrt()).collect()
}
