//! A start from nothing: [`Robot::solve_cold`] solves eq. (19) without a prior pose.
//!
//! Starts are built from the measurements themselves (conventions: Starts from nothing),
//! each refined by the solver, and the best fitting minimum is kept:
//! - **cable lines**, for estimators that use the angles: each cable's θ, φ fix its
//!   direction `d_i` from the anchor. The platform point of a point model is the
//!   least-squares intersection of the lines; a rigid body's attachments lie on them
//!   (at `a_i + ρ_i d_i` when the lengths are used too), and a Kabsch fit of the
//!   attachments `r_i` to those points gives its orientation and position. Without the
//!   lengths the fit alternates with projecting the attachments onto their lines.
//! - **multilateration**, for estimators that use the lengths: for each orientation of a
//!   fixed set (identity, ±30° about each axis, ±90° and 180° about z; the attitude
//!   sensor's reading instead when it is in use), the spheres `|p + R r_i − a_i| = ρ_i`
//!   give `p` by linear least squares. When the anchors (less `R r_i`) are nearly
//!   coplanar (collinear for planar robots) the distance from their plane is fixed only up
//!   to its sign, and both sides are tried.
//!
//! Every start costs one solve (at most [`MAX_STARTS`]), so the time is bounded; nothing is
//! allocated. Converged minima that fit the measurements — at most `restart_cost ·
//! measurements` (the warm solver's χ² rule at the σ given) and at most 4 × the least cost
//! found (plus the cost that the step tolerance leaves; a ratio, which the σ scale does not
//! change, so that σ set too large does not make a wrong minimum fit) or within 10⁻³ per
//! measurement of it (near-exact second solutions) — and lie more than
//! 10 σ apart are counted in [`ColdSolve::minima`]: more than one means the measurements do
//! not tell those poses apart (lengths alone, or lengths and an attitude sensor, cannot
//! tell a platform below coplanar anchors from its mirror image above them). Among fitting
//! minima the lowest (against gravity) is returned, the pose of a suspended robot;
//! otherwise the converged minimum of least cost.

use nalgebra::{Matrix3, RealField, UnitQuaternion, Vector3, convert};

use crate::error::{CoreError, Measurement, Result};
use crate::loss::Loss;
use crate::model::Pose;
use crate::normal::Sample;
use crate::robot::Robot;
use crate::sensors::{Measurements, Method};
use crate::solver::{SolveReport, SolverOptions};

/// Orientations tried by multilateration without an attitude reading: rotation vectors
/// about x, y, z, in degrees.
const TURNS: [(usize, f64); 10] = [
    (2, 0.0),
    (0, 30.0),
    (0, -30.0),
    (1, 30.0),
    (1, -30.0),
    (2, 30.0),
    (2, -30.0),
    (2, 90.0),
    (2, -90.0),
    (2, 180.0),
];

/// The most starts a cold solve refines: the cable lines and two sides per orientation.
pub const MAX_STARTS: usize = 1 + 2 * TURNS.len();

/// Alternations of the angles-only line fit for rigid bodies.
const LINE_FIT_ROUNDS: usize = 8;

/// The result of [`Robot::solve_cold`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColdSolve<T: RealField + Copy, const N: usize> {
    /// The minimum found: of those that fit the measurements the lowest (against gravity),
    /// else the converged one of least cost.
    pub pose: Pose<T>,
    /// Its report; `iterations` counts the refinements of every start.
    pub report: SolveReport<T, N>,
    /// Starts refined.
    pub starts: usize,
    /// Distinct minima that fit the measurements (see the module docs): 1 for a pose the
    /// measurements determine, more where they admit other exact solutions, 0 when none fits.
    pub minima: usize,
}

impl<T: RealField + Copy, const M: usize, const N: usize> Robot<T, M, N> {
    /// Solve eq. (19) with no prior pose: from starts built from the measurements (cable
    /// lines, multilateration; see [`crate::cold_start`]'s docs), keeping the best minimum.
    ///
    /// Errors as [`Robot::solve`]'s; [`CoreError::SingularNormalMatrix`] when no start
    /// could be built or solved from (the measurements in use do not fix the pose). With a
    /// robust `options.loss` the least-squares minimum kept is refined by
    /// [`Robot::solve_robust`].
    pub fn solve_cold(
        &self,
        z: &Measurements<T, M>,
        method: Method,
        options: &SolverOptions<T>,
    ) -> Result<ColdSolve<T, N>> {
        self.check_options(options)?;
        let sample = self.sample(z, method)?;
        let threshold = options.restart_cost.unwrap_or(convert(2.0)) * convert(sample.used as f64);
        let mut search = Search::new(threshold, sample.used, options.step_tolerance);
        // `None` unless the estimator uses the angles of two cables or more.
        if let Some(start) = self.start_from_lines(z, method) {
            search.refine(self, &sample, &start, options);
        }
        if method.uses(Measurement::Length) {
            let attitude = self.attitude_in_use(z);
            let turns = if attitude.is_some() { 1 } else { TURNS.len() };
            for &(axis, deg) in &TURNS[..turns] {
                let orientation = attitude.unwrap_or_else(|| turn(axis, deg));
                for position in self.multilaterate(z, &orientation).into_iter().flatten() {
                    let start = self.project(&Pose {
                        position,
                        orientation,
                    });
                    search.refine(self, &sample, &start, options);
                }
            }
        }
        let cold = search.finish(self)?;
        if options.loss == Loss::Squared {
            return Ok(cold);
        }
        // A robust loss refines the least-squares minimum found (conventions: Robust
        // loss); the starts have already searched the orientations.
        let robust = SolverOptions {
            restart_cost: None,
            ..*options
        };
        let (pose, mut report, _) = self.solve_robust(z, method, &cold.pose, &robust)?;
        report.iterations += cold.report.iterations;
        report.restarts = cold.report.restarts;
        Ok(ColdSolve {
            pose,
            report,
            ..cold
        })
    }

    /// The solver's option checks, shared by the warm and the cold solve.
    pub(crate) fn check_options(&self, options: &SolverOptions<T>) -> Result<()> {
        let ok = |t: T| t.is_finite() && t > T::zero();
        if options.max_iterations == 0
            || !ok(options.step_tolerance)
            || !ok(options.cost_tolerance)
            || options.restart_cost.is_some_and(|c| !ok(c))
            || options.sigma_tolerance.is_some_and(|c| !ok(c))
        {
            return Err(CoreError::InvalidOptions);
        }
        if !options.loss.is_valid() {
            return Err(CoreError::InvalidLoss);
        }
        Ok(())
    }

    /// The pose of the robot's model nearest `pose`: its own coordinates of it (planar
    /// robots: x, y and the turn about z; point models: the position).
    fn project(&self, pose: &Pose<T>) -> Pose<T> {
        let x = pose.coordinates_unchecked::<N>(self.model());
        Pose::from_coordinates(self.model(), &x).unwrap_or(*pose)
    }

    /// The platform orientation that the attitude reading gives, when it is in use (every
    /// estimator uses the platform sensors).
    fn attitude_in_use(&self, z: &Measurements<T, M>) -> Option<UnitQuaternion<T>> {
        let sensor = self.attitude_sensor()?;
        let finite = z.attitude.iter().all(|a| a.is_finite());
        (z.mask.attitude && finite)
            .then(|| sensor.platform_from_reading(&Vector3::from(z.attitude)))
    }

    /// The direction of cable `i` in F from its angles (conventions: cable angles), if
    /// they are in use: `v ∝ (sin φ |cos θ|, sin θ |cos φ|, cos θ |cos φ|)` in the anchor
    /// frame satisfies `θ = atan2(v_y, v_z)`, `φ = atan2(v_x, v_z)`. Planar cables lie in
    /// their anchor frame's x–z plane (θ = 0).
    fn cable_direction(
        &self,
        z: &Measurements<T, M>,
        method: Method,
        i: usize,
    ) -> Option<Vector3<T>> {
        let present = |m: Measurement, on: bool, v: T| {
            on && method.uses(m) && self.weight(i, m).is_some() && v.is_finite()
        };
        if !present(Measurement::Phi, z.mask.phi[i], z.phi[i]) {
            return None;
        }
        let theta = if self.model().is_planar() {
            T::zero()
        } else if present(Measurement::Theta, z.mask.theta[i], z.theta[i]) {
            z.theta[i]
        } else {
            return None;
        };
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = z.phi[i].sin_cos();
        let v = Vector3::new(sp * ct.abs(), st * cp.abs(), ct * cp.abs());
        let n = v.norm();
        (n > T::default_epsilon()).then(|| self.anchor_frames()[i] * (v / n))
    }

    /// The start from the cable lines, if at least two cables have their angles in use.
    pub(crate) fn start_from_lines(
        &self,
        z: &Measurements<T, M>,
        method: Method,
    ) -> Option<Pose<T>> {
        let mut lines = [(Vector3::zeros(), Vector3::zeros()); M];
        let mut on = [false; M];
        let mut count = 0;
        for i in 0..M {
            if let Some(d) = self.cable_direction(z, method, i) {
                lines[i] = (self.anchors()[i], d);
                on[i] = true;
                count += 1;
            }
        }
        if count < 2 {
            return None;
        }
        let position = intersect(&lines, &on)?;
        let mut pose = Pose {
            position,
            orientation: UnitQuaternion::identity(),
        };
        if self.model().is_point() {
            return Some(self.project(&pose));
        }
        let lengths = method.uses(Measurement::Length);
        let mut targets = [Vector3::zeros(); M];
        for round in 0..LINE_FIT_ROUNDS {
            for i in (0..M).filter(|&i| on[i]) {
                let (a, d) = lines[i];
                let rho = if lengths && z.mask.length[i] && z.length[i].is_finite() {
                    z.length[i]
                } else {
                    // The attachment's projection onto its line (not behind the anchor).
                    let b = pose.position + pose.orientation * self.attachments()[i];
                    d.dot(&(b - a)).max(T::zero())
                };
                targets[i] = a + d * rho;
            }
            pose = kabsch(self.attachments(), &targets, &on)?;
            if lengths && round == 0 && on.iter().zip(z.mask.length).all(|(o, l)| !o || l) {
                break; // The lengths place every attachment: one fit is the answer.
            }
        }
        Some(self.project(&pose))
    }

    /// Positions `p` with `|p + R r_i − a_i| ≈ ρ_i` for the lengths in use: one, or two
    /// (mirrored across the plane of `a_i − R r_i`) when those points are nearly coplanar
    /// (collinear for planar robots).
    fn multilaterate(
        &self,
        z: &Measurements<T, M>,
        r: &UnitQuaternion<T>,
    ) -> [Option<Vector3<T>>; 2] {
        let planar = self.model().is_planar();
        let mut pts = [(Vector3::zeros(), T::zero()); M];
        let mut n = 0;
        for i in 0..M {
            let used = z.mask.length[i] && self.weight(i, Measurement::Length).is_some();
            if used && z.length[i].is_finite() {
                pts[n] = (self.anchors()[i] - r * self.attachments()[i], z.length[i]);
                n += 1;
            }
        }
        if n < 2 {
            return [None, None];
        }
        // 2 (c_i − c_0)ᵀ p = ρ_0² − ρ_i² + |c_i|² − |c_0|², as normal equations.
        let (c0, r0) = pts[0];
        let mut g = Matrix3::zeros();
        let mut h = Vector3::zeros();
        for &(c, rho) in &pts[1..n] {
            let row = (c - c0) * convert::<f64, T>(2.0);
            let rhs = r0 * r0 - rho * rho + c.norm_squared() - c0.norm_squared();
            g += row * row.transpose();
            h += row * rhs;
        }
        // Bounded iterations: nalgebra's unbounded ones never end on non-finite input
        // (lengths near the reach overflow their squares).
        let Some(eig) = g.try_symmetric_eigen(T::default_epsilon(), 100) else {
            return [None, None];
        };
        let scale = eig.eigenvalues.amax();
        // NaN-safe: a NaN scale is no scale either.
        if scale.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) {
            return [None, None];
        }
        // Minimum-norm solution on the well-determined directions; for planar robots the
        // z direction is not a coordinate.
        let mut p = Vector3::zeros();
        let mut null = None;
        for k in 0..3 {
            let (lambda, v) = (eig.eigenvalues[k], eig.eigenvectors.column(k).into_owned());
            let out_of_plane = planar && v.z.abs() > convert(0.5);
            if out_of_plane {
                continue;
            }
            if lambda > scale * convert(1e-4) {
                p += v * (v.dot(&h) / lambda);
            } else if null.is_none() {
                null = Some(v);
            }
        }
        let Some(v) = null else {
            return [Some(p), None];
        };
        // Along the badly determined direction: |p + t v − c_i|² = ρ_i², averaged.
        let (mut b, mut c) = (T::zero(), T::zero());
        for &(ci, rho) in &pts[..n] {
            b += v.dot(&(p - ci));
            c += (p - ci).norm_squared() - rho * rho;
        }
        let count: T = convert(n as f64);
        let (b, c) = (b / count, c / count);
        let disc = (b * b - c).max(T::zero()).sqrt();
        [Some(p + v * (-b + disc)), Some(p + v * (-b - disc))]
    }
}

/// The rotation of `deg` degrees about axis `axis`.
fn turn<T: RealField + Copy>(axis: usize, deg: f64) -> UnitQuaternion<T> {
    let mut w = Vector3::zeros();
    w[axis] = convert(deg.to_radians());
    UnitQuaternion::from_scaled_axis(w)
}

/// The least-squares intersection of lines `(a, d)` (`d` unit): `Σ (I − d dᵀ)(p − a) = 0`.
fn intersect<T: RealField + Copy, const M: usize>(
    lines: &[(Vector3<T>, Vector3<T>); M],
    on: &[bool; M],
) -> Option<Vector3<T>> {
    let mut g = Matrix3::zeros();
    let mut h = Vector3::zeros();
    for (&(a, d), _) in lines.iter().zip(on).filter(|(_, o)| **o) {
        let p = Matrix3::identity() - d * d.transpose();
        g += p;
        h += p * a;
    }
    let p = g.cholesky()?.solve(&h);
    p.iter().all(|x| x.is_finite()).then_some(p)
}

/// The rigid motion that best maps the points `r` onto `b` (Kabsch): the pose whose
/// attachments are nearest the targets, in the least-squares sense.
fn kabsch<T: RealField + Copy, const M: usize>(
    r: &[Vector3<T>; M],
    b: &[Vector3<T>; M],
    on: &[bool; M],
) -> Option<Pose<T>> {
    let count: T = convert(on.iter().filter(|o| **o).count() as f64);
    let (mut rc, mut bc) = (Vector3::zeros(), Vector3::zeros());
    for i in (0..M).filter(|&i| on[i]) {
        rc += r[i];
        bc += b[i];
    }
    rc /= count;
    bc /= count;
    let mut h = Matrix3::zeros();
    for i in (0..M).filter(|&i| on[i]) {
        h += (r[i] - rc) * (b[i] - bc).transpose();
    }
    // Bounded iterations: an unbounded SVD never ends on non-finite input.
    let svd = h.try_svd(true, true, T::default_epsilon(), 100)?;
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut fix = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < T::zero() {
        fix[(2, 2)] = -T::one();
    }
    let rot = vt.transpose() * fix * u.transpose();
    // `rot` is a rotation already (orthogonal, det +1): converted in closed form, not by
    // `from_matrix`'s iteration, which has no bound either.
    let orientation =
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(rot));
    let position = bc - orientation * rc;
    let pose = Pose {
        position,
        orientation,
    };
    pose.is_finite().then_some(pose)
}

/// The height of a pose against gravity (conventions: −Y planar, −Z spatial).
fn height<T: RealField + Copy, const M: usize, const N: usize>(
    robot: &Robot<T, M, N>,
    pose: &Pose<T>,
) -> T {
    if robot.model().is_planar() {
        pose.position.y
    } else {
        pose.position.z
    }
}

/// A minimum fits about as well as the best one found when its cost is at most this many
/// times the best cost (plus the cost that the step tolerance leaves): a ratio of costs,
/// which no common scale of the σ changes. Other exact solutions of noise-free
/// measurements cost as little as the true one; a wrong minimum costs orders of magnitude
/// more.
const AS_GOOD: f64 = 4.0;

/// Minima whose cost exceeds the least by at most this per measurement (residuals that
/// differ by a few hundredths of σ) are not told apart from it either, whatever the ratio:
/// a near-exact second solution of noise-free measurements (a mirror image with pulleys or
/// an attitude sensor) costs more than the exact one by orders of magnitude, yet far less
/// than any noise.
const INDISTINCT: f64 = 1e-3;

/// The refinements of a cold solve: every converged minimum, kept until the best cost is
/// known, and the least-cost unconverged result as a fallback.
struct Search<T: RealField + Copy, const N: usize> {
    threshold: T,
    indistinct: T,
    step_tolerance: T,
    found: [Option<(Pose<T>, SolveReport<T, N>)>; MAX_STARTS],
    fallback: Option<(Pose<T>, SolveReport<T, N>)>,
    error: Option<CoreError>,
    starts: usize,
    iterations: usize,
}

impl<T: RealField + Copy, const N: usize> Search<T, N> {
    fn new(threshold: T, used: usize, step_tolerance: T) -> Self {
        Search {
            threshold,
            indistinct: convert::<f64, T>(INDISTINCT) * convert(used as f64),
            step_tolerance,
            found: [None; MAX_STARTS],
            fallback: None,
            error: None,
            starts: 0,
            iterations: 0,
        }
    }

    fn refine<const M: usize>(
        &mut self,
        robot: &Robot<T, M, N>,
        sample: &Sample<T, M>,
        start: &Pose<T>,
        options: &SolverOptions<T>,
    ) {
        if !start.is_finite() || self.starts == MAX_STARTS {
            return;
        }
        self.starts += 1;
        let (pose, report) = match robot.solve_from(sample, start, options) {
            Ok(found) => found,
            Err(e) => {
                self.error.get_or_insert(e);
                return;
            }
        };
        self.iterations += report.iterations;
        if report.converged() {
            if let Some(slot) = self.found.iter_mut().find(|m| m.is_none()) {
                *slot = Some((pose, report));
            }
        } else if self.fallback.is_none_or(|(_, f)| report.cost < f.cost) {
            self.fallback = Some((pose, report));
        }
    }

    /// The cost a pose error of the step tolerance in one coordinate explains at `pose`
    /// (`tol² (1 + ‖p‖)² Σ_k 1/C_kk`, `C` the covariance): the floor below which costs of
    /// converged minima do not differ.
    fn floor(&self, pose: &Pose<T>, report: &SolveReport<T, N>) -> T {
        let tol = self.step_tolerance * (T::one() + pose.position.norm());
        let info = report.covariance.map_or(T::zero(), |c| {
            (0..N)
                .map(|k| c[(k, k)])
                .filter(|v| *v > T::zero())
                .fold(T::zero(), |acc, v| acc + T::one() / v)
        });
        tol * tol * info
    }

    /// Whether `pose` lies within 10 σ (its own covariance's, per coordinate) of `other`.
    fn same<const M: usize>(
        robot: &Robot<T, M, N>,
        (pose, report): &(Pose<T>, SolveReport<T, N>),
        other: &Pose<T>,
    ) -> bool {
        let ten: T = convert(10.0);
        let d = robot.local(pose, other);
        (0..N).all(|k| {
            let sd = report
                .covariance
                .map_or(T::zero(), |c| c[(k, k)].max(T::zero()).sqrt());
            d[k].abs() <= ten * sd + convert(1e-9)
        })
    }

    fn finish<const M: usize>(self, robot: &Robot<T, M, N>) -> Result<ColdSolve<T, N>> {
        let found = || self.found.iter().flatten();
        let least = found().map(|(_, r)| r.cost).fold(None, |m: Option<T>, c| {
            Some(m.map_or(c, |m| if c < m { c } else { m }))
        });
        let fits = |(p, r): &(Pose<T>, SolveReport<T, N>)| {
            least.is_some_and(|least| {
                let close = r.cost - least <= self.indistinct;
                r.cost <= self.threshold
                    && (close || r.cost <= least * convert(AS_GOOD) + self.floor(p, r))
            })
        };
        // Distinct fitting minima, the lowest (against gravity) of them, and else the
        // converged minimum of least cost, else the unconverged one.
        let mut distinct: [Option<&(Pose<T>, SolveReport<T, N>)>; MAX_STARTS] = [None; MAX_STARTS];
        let mut minima = 0;
        let mut lowest: Option<&(Pose<T>, SolveReport<T, N>)> = None;
        for m in found().filter(|m| fits(m)) {
            if !distinct
                .iter()
                .flatten()
                .any(|d| Self::same(robot, m, &d.0))
            {
                distinct[minima] = Some(m);
                minima += 1;
            }
            if lowest.is_none_or(|l| height(robot, &m.0) < height(robot, &l.0)) {
                lowest = Some(m);
            }
        }
        let cheapest = found().fold(None, |b: Option<&(Pose<T>, SolveReport<T, N>)>, m| {
            Some(b.map_or(m, |b| if m.1.cost < b.1.cost { m } else { b }))
        });
        let Some(&(pose, mut report)) = lowest.or(cheapest).or(self.fallback.as_ref()) else {
            return Err(self.error.unwrap_or(CoreError::SingularNormalMatrix));
        };
        report.iterations = self.iterations;
        Ok(ColdSolve {
            pose,
            report,
            starts: self.starts,
            minima,
        })
    }
}
