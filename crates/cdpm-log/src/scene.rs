//! The robot as a Foxglove 3-D scene (`foxglove.SceneUpdate`): a pure function of the robot
//! and one estimate, so that every command that shows the robot draws the same scene.
//!
//! Entities, all in the log's world frame, each replacing the previous one of its id:
//! - `anchors`: a sphere per anchor;
//! - `cables`: a line per cable from where its straight part starts (the anchor, or the swivel
//!   pulley's tangent point) to the attachment, coloured by the cable's largest normalised
//!   residual ([`residual_color`]); the residuals are also in the entity's metadata;
//! - `platform`: a box at the estimated pose (the attachments' extent, or a cube for a point
//!   platform) with its x, y and z axes as red, green and blue arrows;
//! - `covariance`: the ellipsoid of the position block of the estimate's covariance at
//!   [`SIGMAS`] σ (a flat ellipse for a planar robot); left out when the covariance is
//!   unknown.

use cdpm_analysis::DynRobot;
use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion, Vector3 as V3};

use crate::foxglove::{
    Color, FrameTransform, Point3, Quaternion, SceneUpdate, Vector3, pose, timestamp,
};
use ::foxglove::messages::{
    ArrowPrimitive, CubePrimitive, KeyValuePair, LinePrimitive, SceneEntity, SpherePrimitive,
    line_primitive,
};

/// The covariance ellipsoid's half-axes, in standard deviations.
pub const SIGMAS: f64 = 3.0;

/// The normalised residual at which a cable is drawn red: the threshold at which `fuse` flags
/// a measurement as an outlier.
pub const RED_RESIDUAL: f64 = crate::outliers::OUTLIER_THRESHOLD;

/// One estimate, as [`cdpm_analysis::BatchOutput`] holds a sample's.
#[derive(Debug, Clone, Copy)]
pub struct Estimate<'a> {
    /// The pose's `N` coordinates.
    pub pose: &'a [f64],
    /// The normalised residuals `[length, θ, φ]` per cable (NaN: not in use).
    pub residuals: &'a [f64],
    /// The pose's `N × N` covariance, row-major.
    pub covariance: &'a [f64],
}

/// What every update of one robot's scene shares: its frame and sizes.
#[derive(Debug, Clone)]
pub struct Scene {
    frame: String,
    anchors: Vec<V3<f64>>,
    /// The size of things drawn: the workspace's half-width.
    scale: f64,
    /// The platform box's size in the platform frame, and its centre there.
    platform: (V3<f64>, V3<f64>),
    planar: bool,
}

/// The colour of a normalised residual `r` (docs/foxglove/README.md): green at 0, yellow at
/// half of [`RED_RESIDUAL`], red from [`RED_RESIDUAL`] on, linear in between; grey when
/// unknown (NaN).
pub fn residual_color(r: f64) -> Color {
    const GREEN: [f64; 3] = [0.1, 0.8, 0.2];
    const YELLOW: [f64; 3] = [1.0, 0.85, 0.0];
    const RED: [f64; 3] = [0.9, 0.1, 0.1];
    if r.is_nan() {
        return Color {
            r: 0.6,
            g: 0.6,
            b: 0.6,
            a: 1.0,
        };
    }
    let u = (r.abs() / RED_RESIDUAL).min(1.0) * 2.0;
    let (from, to, s) = if u <= 1.0 {
        (GREEN, YELLOW, u)
    } else {
        (YELLOW, RED, u - 1.0)
    };
    let mix = |k: usize| from[k] + (to[k] - from[k]) * s;
    Color {
        r: mix(0),
        g: mix(1),
        b: mix(2),
        a: 1.0,
    }
}

/// The largest magnitude of the residuals in use (NaN when none is).
pub fn largest_residual(residuals: &[f64]) -> f64 {
    residuals
        .iter()
        .filter(|r| !r.is_nan())
        .fold(
            f64::NAN,
            |m, r| if m.is_nan() { r.abs() } else { m.max(r.abs()) },
        )
}

/// `foxglove.FrameTransform`: the pose (`position`, unit quaternion `[x, y, z, w]`) of
/// `child` in `parent` at `t` \[ns\].
pub fn frame_transform(
    parent: &str,
    child: &str,
    t: u64,
    position: [f64; 3],
    orientation: [f64; 4],
) -> FrameTransform {
    let [x, y, z] = position;
    let [qx, qy, qz, qw] = orientation;
    FrameTransform {
        timestamp: Some(timestamp(t)),
        parent_frame_id: parent.to_string(),
        child_frame_id: child.to_string(),
        translation: Some(Vector3 { x, y, z }),
        rotation: Some(Quaternion {
            x: qx,
            y: qy,
            z: qz,
            w: qw,
        }),
    }
}

fn color(rgb: [f64; 3], a: f64) -> Color {
    Color {
        r: rgb[0],
        g: rgb[1],
        b: rgb[2],
        a,
    }
}

fn point(v: V3<f64>) -> Point3 {
    Point3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn size(v: V3<f64>) -> Option<Vector3> {
    Some(Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    })
}

fn quat(q: UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

impl Scene {
    /// The scene of `robot` in the world frame `frame`.
    pub fn new(robot: &DynRobot, frame: &str) -> Self {
        let g = robot.geometry();
        let scale = crate::robot::workspace_scale(robot);
        let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
        for r in &g.attachments {
            lo = lo.inf(r);
            hi = hi.sup(r);
        }
        // A point platform (or a flat one) still shows as a box.
        let min = 0.2 * scale;
        let planar = robot.model().is_planar();
        let extent = (hi - lo).map(|e| e.max(min));
        let extent = if planar {
            V3::new(extent.x, extent.y, 0.02 * scale)
        } else {
            extent
        };
        Scene {
            frame: frame.to_string(),
            anchors: g.anchors,
            scale,
            platform: (extent, (lo + hi) / 2.0),
            planar,
        }
    }

    /// The world frame's id.
    pub fn frame(&self) -> &str {
        &self.frame
    }

    /// The scene at `t` \[ns\] of `robot` at estimate `e`. A pose that is not finite draws
    /// the anchors only.
    pub fn update(&self, robot: &DynRobot, t: u64, e: &Estimate<'_>) -> SceneUpdate {
        let entity = |id: &str| SceneEntity {
            timestamp: Some(timestamp(t)),
            frame_id: self.frame.clone(),
            id: id.to_string(),
            ..Default::default()
        };
        let d = 0.08 * self.scale;
        let anchors = SceneEntity {
            spheres: self
                .anchors
                .iter()
                .map(|a| SpherePrimitive {
                    pose: Some(pose([a.x, a.y, a.z], [0.0, 0.0, 0.0, 1.0])),
                    size: size(V3::repeat(d)),
                    color: Some(color([0.2, 0.4, 0.9], 1.0)),
                })
                .collect(),
            ..entity("anchors")
        };
        let mut entities = vec![anchors];
        let (p, q) = crate::robot::to_position_quaternion(robot.model(), e.pose);
        if !p.iter().chain(&q).all(|v| v.is_finite()) {
            return SceneUpdate {
                deletions: Vec::new(),
                entities,
            };
        }
        if let Some(cables) = self.cables(robot, e, entity("cables")) {
            entities.push(cables);
        }
        entities.push(self.platform(p, q, entity("platform")));
        if let Some(cov) = self.covariance(p, e.covariance, robot.dof(), entity("covariance")) {
            entities.push(cov);
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    /// The cables' lines; `None` where the robot's geometry is undefined at the pose (a
    /// zero-length cable, an attachment on a pulley's axis).
    fn cables(&self, robot: &DynRobot, e: &Estimate<'_>, base: SceneEntity) -> Option<SceneEntity> {
        let st = robot.structure(e.pose).ok()?;
        let (p, _) = crate::robot::to_position_quaternion(robot.model(), e.pose);
        let p = V3::from(p);
        let mut points = Vec::new();
        let mut colors = Vec::new();
        let mut metadata = Vec::new();
        for (i, (exit, arm)) in st.exits.iter().zip(&st.lever_arms).enumerate() {
            let r = e.residuals.get(3 * i..3 * i + 3).unwrap_or(&[]);
            let worst = largest_residual(r);
            let c = residual_color(worst);
            points.extend([point(*exit), point(p + arm)]);
            colors.extend([c, c]);
            metadata.push(KeyValuePair {
                key: format!("cable{} residual", i + 1),
                value: format!("{worst:.3}"),
            });
        }
        Some(SceneEntity {
            lines: vec![LinePrimitive {
                r#type: line_primitive::Type::LineList as i32,
                pose: Some(pose([0.0; 3], [0.0, 0.0, 0.0, 1.0])),
                thickness: 4.0,
                scale_invariant: true,
                points,
                color: None,
                colors,
                indices: Vec::new(),
            }],
            metadata,
            ..base
        })
    }

    /// The platform's box and axes at position `p`, orientation `q` (`[x, y, z, w]`).
    fn platform(&self, p: [f64; 3], q: [f64; 4], base: SceneEntity) -> SceneEntity {
        let rot =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
        let (extent, centre) = self.platform;
        let c = V3::from(p) + rot * centre;
        let len = 0.5 * self.scale;
        // An arrow points along its pose's +x: x as is, y and z turned onto it.
        let axes = [
            (UnitQuaternion::identity(), [0.9, 0.1, 0.1]),
            (
                UnitQuaternion::from_axis_angle(&V3::z_axis(), std::f64::consts::FRAC_PI_2),
                [0.1, 0.8, 0.2],
            ),
            (
                UnitQuaternion::from_axis_angle(&V3::y_axis(), -std::f64::consts::FRAC_PI_2),
                [0.1, 0.3, 0.9],
            ),
        ];
        SceneEntity {
            cubes: vec![CubePrimitive {
                pose: Some(pose([c.x, c.y, c.z], q)),
                size: size(extent),
                color: Some(color([0.55, 0.55, 0.6], 0.6)),
            }],
            arrows: axes
                .iter()
                .map(|(turn, rgb)| ArrowPrimitive {
                    pose: Some(pose(p, quat(rot * turn))),
                    shaft_length: 0.8 * len,
                    shaft_diameter: 0.04 * len,
                    head_length: 0.2 * len,
                    head_diameter: 0.1 * len,
                    color: Some(color(*rgb, 1.0)),
                })
                .collect(),
            ..base
        }
    }

    /// The position block's [`SIGMAS`]-σ ellipsoid at `p`; `None` when the covariance is not
    /// known (not finite, or not `n × n`).
    fn covariance(
        &self,
        p: [f64; 3],
        cov: &[f64],
        n: usize,
        base: SceneEntity,
    ) -> Option<SceneEntity> {
        if cov.len() != n * n || !cov.iter().all(|v| v.is_finite()) {
            return None;
        }
        let k = if self.planar { 2 } else { 3 };
        let mut block = Matrix3::zeros();
        for i in 0..k {
            for j in 0..k {
                block[(i, j)] = 0.5 * (cov[i * n + j] + cov[j * n + i]);
            }
        }
        let eig = SymmetricEigen::new(block);
        let mut axes = eig.eigenvectors;
        if axes.determinant() < 0.0 {
            axes.set_column(2, &(-axes.column(2)));
        }
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(axes));
        let mut diameters = eig.eigenvalues.map(|l| 2.0 * SIGMAS * l.max(0.0).sqrt());
        if self.planar {
            // The zero eigenvalue is the plane's normal: a disc 2 % as thick as it is wide.
            let flat = (0..3)
                .min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
                .unwrap_or(2);
            diameters[flat] = 0.02 * diameters.max();
        }
        Some(SceneEntity {
            spheres: vec![SpherePrimitive {
                pose: Some(pose(p, quat(rot))),
                size: size(diameters),
                color: Some(color([0.95, 0.6, 0.1], 0.35)),
            }],
            ..base
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foxglove::Pose;
    use std::path::Path;

    fn position_of(p: &Pose) -> V3<f64> {
        let v = p.position.unwrap();
        V3::new(v.x, v.y, v.z)
    }

    #[test]
    fn residual_colours_follow_the_scale() {
        let close = |c: Color, want: [f64; 3]| {
            let got = [c.r, c.g, c.b];
            assert!(
                got.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
                "{got:?}"
            );
        };
        close(residual_color(0.0), [0.1, 0.8, 0.2]);
        close(residual_color(2.5), [1.0, 0.85, 0.0]);
        close(residual_color(5.0), [0.9, 0.1, 0.1]);
        close(residual_color(-50.0), [0.9, 0.1, 0.1]);
        assert_eq!(residual_color(f64::NAN).g, 0.6);
        // Redder (r − g grows) the larger, both signs alike.
        let reds: Vec<f64> = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
            .map(|v| {
                let c = residual_color(-v);
                c.r - c.g
            })
            .into();
        assert!(reds.windows(2).all(|w| w[0] <= w[1]), "{reds:?}");
        assert_eq!(largest_residual(&[f64::NAN, -3.0, 2.0]), 3.0);
        assert!(largest_residual(&[f64::NAN; 3]).is_nan());
    }

    #[test]
    fn scene_of_cogiro() {
        let robot = crate::robot::load(Path::new("builtin:cogiro")).unwrap();
        let scene = Scene::new(&robot, "world");
        let n = robot.dof();
        let mut x = robot.default_initial_pose();
        x[0] += 0.3;
        let m = robot.cables();
        let mut residuals = vec![0.5; 3 * m];
        residuals[3] = -7.0; // cable 2's length: an outlier
        let mut cov = vec![0.0; n * n];
        // Position variances 1e-4, 4e-4, 9e-4 m²: σ = 1, 2, 3 cm along x, y, z.
        for (i, v) in [1e-4, 4e-4, 9e-4].into_iter().enumerate() {
            cov[i * n + i] = v;
        }
        for i in 3..n {
            cov[i * n + i] = 1e-6;
        }
        let e = Estimate {
            pose: &x,
            residuals: &residuals,
            covariance: &cov,
        };
        let u = scene.update(&robot, 5, &e);
        let ids: Vec<&str> = u.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["anchors", "cables", "platform", "covariance"]);
        let g = robot.geometry();
        for (s, a) in u.entities[0].spheres.iter().zip(&g.anchors) {
            assert_eq!(position_of(s.pose.as_ref().unwrap()), *a);
        }
        let lines = &u.entities[1].lines[0];
        assert_eq!(lines.points.len(), 2 * m);
        // Each line ends at the attachment p + R r_i.
        let (p, q) = crate::robot::to_position_quaternion(robot.model(), &x);
        let rot =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
        for (i, r) in g.attachments.iter().enumerate() {
            let b = V3::from(p) + rot * r;
            let end = &lines.points[2 * i + 1];
            assert!((V3::new(end.x, end.y, end.z) - b).norm() < 1e-12);
            // Cogiro has no pulleys: the line starts at the anchor.
            let start = &lines.points[2 * i];
            assert!((V3::new(start.x, start.y, start.z) - g.anchors[i]).norm() < 1e-12);
        }
        assert_eq!(lines.colors[2], residual_color(7.0));
        assert_eq!(lines.colors[0], residual_color(0.5));
        // The ellipsoid's diameters: 2 × 3σ along the axes.
        let s = u.entities[3].spheres[0].size.unwrap();
        let mut d = [s.x, s.y, s.z];
        d.sort_by(f64::total_cmp);
        for (got, want) in d.iter().zip([0.06, 0.12, 0.18]) {
            assert!((got - want).abs() < 1e-12, "{d:?}");
        }
        // Unknown covariance: no ellipsoid; no pose: anchors only.
        let nan = vec![f64::NAN; n * n];
        let u = scene.update(
            &robot,
            5,
            &Estimate {
                covariance: &nan,
                ..e
            },
        );
        assert_eq!(u.entities.len(), 3);
        let bad = vec![f64::NAN; n];
        let u = scene.update(&robot, 5, &Estimate { pose: &bad, ..e });
        assert_eq!(u.entities.len(), 1);
    }

    #[test]
    fn planar_covariance_is_a_tilted_disc() {
        let robot = crate::robot::load(Path::new("builtin:paper_planar")).unwrap();
        let scene = Scene::new(&robot, "world");
        let x = robot.default_initial_pose();
        let n = robot.dof();
        let residuals = vec![f64::NAN; 3 * robot.cables()];
        // σ 2 cm along (1, 1)/√2, 1 cm across.
        let (a, b) = (4e-4, 1e-4);
        let mut cov = vec![0.0; n * n];
        cov[0] = (a + b) / 2.0;
        cov[n + 1] = (a + b) / 2.0;
        cov[1] = (a - b) / 2.0;
        cov[n] = (a - b) / 2.0;
        let e = Estimate {
            pose: &x,
            residuals: &residuals,
            covariance: &cov,
        };
        let u = scene.update(&robot, 0, &e);
        let cov_entity = u.entities.iter().find(|e| e.id == "covariance").unwrap();
        let s = &cov_entity.spheres[0];
        let size = s.size.unwrap();
        let o = s.pose.unwrap().orientation.unwrap();
        let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z));
        // The ellipse's long axis (0.12 m) lies along (1, 1)/√2 in the plane.
        let axes = [V3::x(), V3::y(), V3::z()];
        let sizes = [size.x, size.y, size.z];
        let long = (0..3)
            .max_by(|&i, &j| sizes[i].total_cmp(&sizes[j]))
            .unwrap();
        assert!((sizes[long] - 0.12).abs() < 1e-12);
        let dir = rot * axes[long];
        assert!(
            (dir.x.abs() - dir.y.abs()).abs() < 1e-9 && dir.z.abs() < 1e-9,
            "{dir}"
        );
        assert!(sizes.iter().any(|s| (s - 0.06).abs() < 1e-12));
        // Unknown residuals: grey cables.
        let lines = &u.entities.iter().find(|e| e.id == "cables").unwrap().lines[0];
        assert!(lines.colors.iter().all(|c| c.g == 0.6));
    }
}
