//! The reference calibration's measurement model (docs/conventions.md §Calibration against
//! a reference): the reference pose interpolated at `t + τ`, carried into F and onto the
//! platform, and each sensor's weighted residual with its derivatives with respect to the
//! shared parameters.

use nalgebra::{DMatrix, UnitQuaternion, Vector3};

use cdpm_core::{AttitudeSensor, Measurement, Method, Pose, PoseModel, wrap_angle};

use crate::dynamic::DynRobot;

/// The reference's samples: strictly increasing times \[s\] and marker poses in the
/// reference frame.
pub(super) struct Track {
    pub times: Vec<f64>,
    pub positions: Vec<Vector3<f64>>,
    pub orientations: Vec<UnitQuaternion<f64>>,
}

/// The reference at one time: the marker's pose in the reference frame and its rates
/// (velocity, angular velocity in the reference frame) on the interpolation segment.
#[derive(Debug, Clone, Copy)]
pub(super) struct RefPose {
    pub position: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
}

impl Track {
    /// The segment `[k, k + 1]` holding `t`, or `None` outside the span or across a gap
    /// longer than `max_gap`.
    pub fn segment(&self, t: f64, max_gap: f64) -> Option<usize> {
        let n = self.times.len();
        if !(t >= self.times[0] && t <= self.times[n - 1]) {
            return None;
        }
        let k = self.times.partition_point(|&x| x <= t).clamp(1, n - 1) - 1;
        (self.times[k + 1] - self.times[k] <= max_gap).then_some(k)
    }

    /// Linear position and slerp orientation on segment `k` at `t` (extrapolated
    /// linearly when `t` leaves it slightly during the iterations).
    pub fn at(&self, k: usize, t: f64) -> RefPose {
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = (t - t0) / dt;
        let (p0, p1) = (self.positions[k], self.positions[k + 1]);
        let q0 = self.orientations[k];
        let step = self.orientations[k + 1] * q0.inverse();
        let w = step.scaled_axis();
        RefPose {
            position: p0 + (p1 - p0) * s,
            orientation: UnitQuaternion::from_scaled_axis(w * s) * q0,
            velocity: (p1 - p0) / dt,
            angular_velocity: w / dt,
        }
    }
}

/// The shared parameters' current values.
#[derive(Debug, Clone)]
pub(super) struct State {
    /// `[length, θ, φ]` offsets per cable.
    pub offsets: Vec<[f64; 3]>,
    /// The attitude sensor's mount (sensor to platform).
    pub mount: UnitQuaternion<f64>,
    /// `T_FR`: reference coordinates to F.
    pub frame_rotation: UnitQuaternion<f64>,
    pub frame_translation: Vector3<f64>,
    /// The marker's pose in the platform frame.
    pub marker_rotation: UnitQuaternion<f64>,
    pub marker_position: Vector3<f64>,
    /// Clock offset τ \[s\]: robot time `t` is reference time `t + τ`.
    pub tau: f64,
}

/// What a parameter is, in the layout's order (docs/conventions.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// Offset of cable `.0`'s measurement `.1`.
    Offset(usize, Measurement),
    /// Small rotation of the attitude mount about the platform's axis.
    Mount(u8),
    /// Small rotation of `T_FR` about F's axis.
    FrameRotation(u8),
    /// Translation of `T_FR` along F's axis \[m\].
    FrameTranslation(u8),
    /// Small rotation of the marker about the platform's axis.
    MarkerRotation(u8),
    /// Marker position along the platform's axis \[m\].
    MarkerPosition(u8),
    /// Clock offset \[s\].
    ClockOffset,
}

impl State {
    /// The state moved by `dp` (one value per slot): rotations `exp([δ]×) R`, the rest
    /// added.
    pub fn retract(&self, slots: &[Slot], dp: &[f64]) -> State {
        let mut out = self.clone();
        let (mut dm, mut dr, mut dk) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        for (s, &d) in slots.iter().zip(dp) {
            match *s {
                Slot::Offset(i, m) => out.offsets[i][m as usize] += d,
                Slot::Mount(a) => dm[a as usize] += d,
                Slot::FrameRotation(a) => dr[a as usize] += d,
                Slot::FrameTranslation(a) => out.frame_translation[a as usize] += d,
                Slot::MarkerRotation(a) => dk[a as usize] += d,
                Slot::MarkerPosition(a) => out.marker_position[a as usize] += d,
                Slot::ClockOffset => out.tau += d,
            }
        }
        out.mount = UnitQuaternion::from_scaled_axis(dm) * self.mount;
        out.frame_rotation = UnitQuaternion::from_scaled_axis(dr) * self.frame_rotation;
        out.marker_rotation = UnitQuaternion::from_scaled_axis(dk) * self.marker_rotation;
        out
    }

    /// The platform pose at reference pose `r`: `T_FR ∘ r ∘ M⁻¹`, and the derivative of its
    /// twist `[δp; δω]` (ω in F) with respect to each slot (6 × slots; offsets and mount
    /// have zero columns).
    pub fn platform(&self, r: &RefPose, slots: &[Slot]) -> (Pose<f64>, DMatrix<f64>) {
        let rf = self.frame_rotation.to_rotation_matrix().into_inner();
        let q = self.frame_rotation * r.orientation * self.marker_rotation.inverse();
        let qm = q * self.marker_position;
        let p = rf * r.position + self.frame_translation - qm;
        let qmat = q.to_rotation_matrix().into_inner();
        let mut g = DMatrix::zeros(6, slots.len());
        let mut put = |j: usize, dp: Vector3<f64>, dw: Vector3<f64>| {
            g.fixed_view_mut::<3, 1>(0, j).copy_from(&dp);
            g.fixed_view_mut::<3, 1>(3, j).copy_from(&dw);
        };
        for (j, s) in slots.iter().enumerate() {
            let e = |a: u8| Vector3::ith(a as usize, 1.0);
            match *s {
                Slot::Offset(..) | Slot::Mount(_) => {}
                // R ← exp(δ) R turns everything about F's origin: δp = δ × (p − t).
                Slot::FrameRotation(a) => put(j, e(a).cross(&(p - self.frame_translation)), e(a)),
                Slot::FrameTranslation(a) => put(j, e(a), Vector3::zeros()),
                // R_M ← exp(δ) R_M: Q ← Q exp(−δ) = exp(−Qδ) Q, and p = marker − Q m.
                Slot::MarkerRotation(a) => {
                    let dw = -(qmat * e(a));
                    put(j, qm.cross(&dw), dw)
                }
                Slot::MarkerPosition(a) => put(j, -(qmat * e(a)), Vector3::zeros()),
                Slot::ClockOffset => {
                    let dw = rf * r.angular_velocity;
                    put(j, rf * r.velocity - dw.cross(&qm), dw)
                }
            }
        }
        (Pose::new(p, q), g)
    }
}

/// One sample's readings: raw lengths, θ, φ per cable (NaN = missing) and the attitude.
pub(super) struct SampleReadings<'a> {
    pub cables: [Option<&'a [f64]>; 3],
    pub attitude: Option<[f64; 3]>,
}

/// Which kind of sensor a residual row is, for the per-kind rms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RowKind {
    Cable(Measurement),
    Attitude,
}

/// The weighted residuals of one sample at `state`, appended to `rows` with their kind,
/// their unweighted value, and their derivative rows (`rows.len() × slots`, pushed to
/// `jac`); `None` when the pose is degenerate for a sensor.
#[allow(clippy::too_many_arguments)]
pub(super) fn sample_rows(
    robot: &DynRobot,
    attitude_sigma: Option<[f64; 3]>,
    state: &State,
    slots: &[Slot],
    r: &RefPose,
    z: &SampleReadings,
    out: &mut Vec<(RowKind, f64, f64)>,
    jac: &mut Vec<f64>,
) -> Option<()> {
    let (pose, g) = state.platform(r, slots);
    let x = pose.coordinates::<6>(PoseModel::SpatialRigid).ok()?;
    let rows = robot.jacobian(x.as_slice(), Method::Fusion).ok()?;
    let scale = robot.description().length_scale.unwrap_or(1.0);
    // ∂h/∂(slots) = A G, A of eq. (22) in twist coordinates.
    let ag = &rows.a * &g;
    let offset_col = |i: usize, m: Measurement| slots.iter().position(|s| *s == Slot::Offset(i, m));
    for (row, &(i, m)) in rows.labels.iter().enumerate() {
        let Some(zv) = z.cables[m as usize].map(|a| a[i]).filter(|v| v.is_finite()) else {
            continue;
        };
        let w = rows.weights[row];
        let off = state.offsets[i][m as usize];
        let (pred, k) = match m {
            Measurement::Length => (scale * rows.predicted[row] + off, scale),
            _ => (rows.predicted[row] + off, 1.0),
        };
        let e = match m {
            Measurement::Length => zv - pred,
            _ => wrap_angle(zv - pred),
        };
        let start = jac.len();
        jac.extend(ag.row(row).iter().map(|v| -w * k * v));
        if let Some(j) = offset_col(i, m) {
            jac[start + j] -= w;
        }
        out.push((RowKind::Cable(m), w * e, e));
    }
    if let (Some(v), Some(sigma)) = (z.attitude, attitude_sigma) {
        let sensor = AttitudeSensor {
            sigma,
            mount: state.mount,
        };
        let measured = sensor.platform_from_reading(&Vector3::from(v));
        let (e, jq) = sensor.residual(&measured, &pose.orientation);
        if !e.iter().all(|v| v.is_finite()) {
            return None;
        }
        // M ← exp(δ) M: R_mᵀ Q ← exp(δ) E = E exp(Eᵀ δ), so ∂e/∂δ = J_r⁻¹(e) Eᵀ = J_q Q Eᵀ.
        let qmat = pose.orientation.to_rotation_matrix().into_inner();
        let et = UnitQuaternion::from_scaled_axis(e)
            .inverse()
            .to_rotation_matrix()
            .into_inner();
        let jm = jq * qmat * et;
        let alpha = robot.description().alpha_angle;
        for (ax, s) in sigma.iter().enumerate() {
            let w = 1.0 / (alpha * s);
            for (j, slot) in slots.iter().enumerate() {
                let mut v = (jq.row(ax) * g.fixed_view::<3, 1>(3, j))[(0, 0)];
                if let Slot::Mount(a) = *slot {
                    v += jm[(ax, a as usize)];
                }
                jac.push(w * v);
            }
            out.push((RowKind::Attitude, w * e[ax], e[ax]));
        }
    }
    Some(())
}
