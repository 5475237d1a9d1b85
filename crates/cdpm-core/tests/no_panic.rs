//! No public function of the core panics, whatever its arguments: every call of the public
//! API, on arbitrary floats (NaN, ±∞, ±1e300, subnormals, zeros), cable indices (≥ M,
//! `usize::MAX`), poses with non-unit, zero or NaN quaternions, masks and solver options,
//! runs under `catch_unwind`; and an `Ok` that claims success (a measurement, a converged
//! solve, a tracked filter sample) holds finite numbers.
//!
//! The arguments come from one "tape" of values per case, read in turn by every call, so
//! that each call sees wild values and, often enough to reach the success paths, a
//! measurement sample of the robot at a plausible pose with some entries replaced.

use std::panic::{AssertUnwindSafe, catch_unwind};

use cdpm_core::nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};
use cdpm_core::{
    AttitudeSensor, CableSensors, CoreError, Filter, FilterOptions, FilterStatus, Loss, Mask,
    Measurement, Measurements, Method, Pose, PoseModel, ProcessNoise, Robot, SolverOptions,
    TiltSensor, atan2, catalog, chi2_quantile, cost_fits, default_anchor_frames, euler_rate_map,
    euler_zyx_to_rotation, normal_quantile, rotation_to_euler_zyx, wrap_angle,
};
use proptest::prelude::*;

/// Floats of every class, with the edges that break arithmetic over-represented, and
/// plausible values (metres, radians) often enough to reach the success paths.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -3.0..3.0f64,
        2 => any::<f64>(),
        2 => prop::sample::select(vec![
            0.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300, 1e-300,
            5e-324, -5e-324, f64::MAX, f64::MIN, f64::MIN_POSITIVE, 1e-200, 1e160, 1e200,
            1.0, -1.0, 1e-9, 1e6, 2e6, 1e-10,
        ]),
    ]
}

fn index() -> impl Strategy<Value = usize> {
    prop_oneof![
        4 => 0..10usize,
        1 => Just(usize::MAX),
        1 => any::<usize>(),
    ]
}

/// One case's arguments: floats, indices and flags read in turn (cycling).
#[derive(Debug, Clone)]
struct Tape {
    f: Vec<f64>,
    i: Vec<usize>,
    b: Vec<bool>,
    at: (usize, usize, usize),
}

impl Tape {
    fn f(&mut self) -> f64 {
        self.at.0 += 1;
        self.f[self.at.0 % self.f.len()]
    }
    fn i(&mut self) -> usize {
        self.at.1 += 1;
        self.i[self.at.1 % self.i.len()]
    }
    fn b(&mut self) -> bool {
        self.at.2 += 1;
        self.b[self.at.2 % self.b.len()]
    }
    fn v3(&mut self) -> Vector3<f64> {
        Vector3::new(self.f(), self.f(), self.f())
    }
    /// A quaternion that is unit, non-unit, zero or non-finite.
    fn quat(&mut self) -> UnitQuaternion<f64> {
        let q = Quaternion::new(self.f(), self.f(), self.f(), self.f());
        match self.i() % 3 {
            0 => UnitQuaternion::new_normalize(q),
            1 => UnitQuaternion::new_unchecked(q),
            _ => UnitQuaternion::from_scaled_axis(self.v3()),
        }
    }
    fn pose(&mut self) -> Pose<f64> {
        Pose::new(self.v3(), self.quat())
    }
    fn measurement(&mut self) -> Measurement {
        Measurement::ALL[self.i() % 3]
    }
    fn method(&mut self) -> Method {
        Method::ALL[self.i() % 3]
    }
    fn sigma(&mut self) -> Option<f64> {
        if self.b() { Some(self.f()) } else { None }
    }
    fn mask<const M: usize>(&mut self) -> Mask<M> {
        let mut m = Mask::NONE;
        for i in 0..M {
            m.length[i] = self.b();
            m.theta[i] = self.b();
            m.phi[i] = self.b();
        }
        m.attitude = self.b();
        m.tilt = self.b();
        m
    }
    fn options(&mut self) -> SolverOptions<f64> {
        if self.b() {
            return SolverOptions::default();
        }
        SolverOptions {
            max_iterations: self.i() % 60,
            step_tolerance: self.f(),
            cost_tolerance: self.f(),
            restart_cost: if self.b() { Some(self.f()) } else { None },
            newton: self.b(),
            sigma_tolerance: if self.b() { Some(self.f()) } else { None },
            loss: match self.i() % 3 {
                0 => Loss::Squared,
                1 => Loss::Huber(self.f()),
                _ => Loss::Cauchy(self.f()),
            },
        }
    }
    /// A sample: either all wild, or the robot's measurements at a plausible pose with a
    /// few entries (and mask bits) replaced.
    fn sample<const M: usize, const N: usize>(
        &mut self,
        robot: &Robot<f64, M, N>,
    ) -> Measurements<f64, M> {
        let mut z = Measurements::empty();
        let truth = plausible(robot, self.f(), self.f());
        if self.b()
            && let Ok(m) = robot.measure(&truth)
        {
            z = m;
        } else {
            for i in 0..M {
                z.length[i] = self.f();
                z.theta[i] = self.f();
                z.phi[i] = self.f();
            }
            z.mask = self.mask();
        }
        for _ in 0..self.i() % 3 {
            let (i, m, v) = (self.i(), self.measurement(), self.f());
            let set = z.set(i, m, v);
            check_index(set, i, M);
        }
        if self.b() {
            let a = [self.f(), self.f(), self.f()];
            z.set_attitude(a);
        }
        if self.b() {
            let t = [self.f(), self.f()];
            z.set_tilt(t);
        }
        if self.b() {
            z.mask_non_finite();
        }
        z
    }
}

/// A pose near the middle of the anchors, shifted down and turned a little.
fn plausible<const M: usize, const N: usize>(
    robot: &Robot<f64, M, N>,
    a: f64,
    b: f64,
) -> Pose<f64> {
    let mut c = Vector3::zeros();
    for p in robot.anchors() {
        c += p;
    }
    c /= M as f64;
    let (a, b) = (a.clamp(-1.0, 1.0) * 0.3, b.clamp(-1.0, 1.0) * 0.3);
    let x = match robot.model() {
        PoseModel::PlanarPoint => Vector3::new(c.x + a, c.y - 0.5 + b, 0.0),
        PoseModel::PlanarRigid => Vector3::new(c.x + a, c.y - 0.5, 0.0),
        _ => Vector3::new(c.x + a, c.y + b, c.z - 1.0),
    };
    let q = match robot.model() {
        PoseModel::SpatialRigid => UnitQuaternion::from_scaled_axis(Vector3::new(a, b, a * b)),
        PoseModel::PlanarRigid => UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, b)),
        _ => UnitQuaternion::identity(),
    };
    Pose::new(x, q)
}

fn tape() -> impl Strategy<Value = Tape> {
    (
        prop::collection::vec(wild(), 64),
        prop::collection::vec(index(), 32),
        prop::collection::vec(any::<bool>(), 32),
    )
        .prop_map(|(f, i, b)| Tape {
            f,
            i,
            b,
            at: (0, 0, 0),
        })
}

fn finite_pose(p: &Pose<f64>) -> bool {
    p.is_finite()
}

fn finite<const R: usize, const C: usize>(m: &cdpm_core::nalgebra::SMatrix<f64, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// An index call must fail exactly when the index is out of range, with the index named.
fn check_index<T: std::fmt::Debug>(r: cdpm_core::Result<T>, i: usize, m: usize) {
    if i >= m {
        assert_eq!(
            r.err(),
            Some(CoreError::CableIndex {
                cable: i,
                cables: m
            })
        );
    } else {
        assert!(r.is_ok(), "{r:?}");
    }
}

/// Every public call on one robot.
fn exercise<const M: usize, const N: usize>(robot: &Robot<f64, M, N>, t: &mut Tape) {
    let model = robot.model();
    // Accessors and indices.
    let i = t.i();
    let m = t.measurement();
    let w = robot.weight(i, m);
    assert!(i < M || w.is_none());
    assert!(w.is_none_or(|w| w.is_finite() && w > 0.0));
    let pose = if t.b() {
        t.pose()
    } else {
        plausible(robot, t.f(), t.f())
    };
    check_index(robot.cable(i, &pose), i, M);
    let _ = robot.lengths(&pose);
    let _ = robot.angles(&pose);
    let _ = robot.length_jacobian(&pose);
    let _ = robot.angle_jacobian(&pose);
    let _ = robot.jacobian(&pose);
    let mask = t.mask::<M>();
    let method = t.method();
    let _ = robot.for_each_row(&pose, method, &mask, |_, _, _, _, _| {});
    let _ = (robot.coordinates(&pose), robot.local(&pose, &t.pose()));
    let delta = SVector::<f64, N>::from_fn(|_, _| t.f());
    let _ = robot.retract(&pose, &delta);

    // Measurements: every value in use of a successful measure is finite.
    if let Ok(z) = robot.measure(&pose) {
        for i in 0..M {
            for m in Measurement::ALL {
                if z.mask.get(i, m) {
                    let v = z.value(i, m).unwrap();
                    assert!(v.is_finite(), "measure: {m} of cable {i} = {v} at {pose:?}");
                }
            }
        }
    }
    let z = t.sample(robot);
    let _ = z.value(t.i(), t.measurement());
    let mut mk = z.mask;
    check_index(mk.set(i, m, t.b()), i, M);
    check_index(mk.set_cable(i, t.b()), i, M);
    let _ = mk.get(t.i(), m);
    let _ = z.cast::<f32>();
    let _ = robot.platform_rows(&z, &pose);
    let _ = robot
        .residuals(&z, method, &pose)
        .map(|r| (r.cost(), r.worst(), r.get(i, m)));
    if let Ok(ne) = robot.normal_equations(&z, method, &pose) {
        let _ = ne.cost;
    }

    // Solves: a converged report has a finite pose and cost.
    let options = t.options();
    let start = if t.b() {
        t.pose()
    } else {
        plausible(robot, t.f(), t.f())
    };
    if let Ok((p, report)) = robot.solve(&z, method, &start, &options) {
        if report.converged() {
            assert!(
                finite_pose(&p) && report.cost.is_finite(),
                "solve: {p:?} {report:?}"
            );
            assert!(report.covariance.is_none_or(|c| finite(&c)));
        }
        let _ = (report.consistent(), report.fits(t.f()));
    }
    // The robust solve: converged means a finite pose and cost, weights in [0, 1].
    if let Ok((p, report, w)) = robot.solve_robust(&z, method, &start, &options)
        && report.converged()
    {
        assert!(
            finite_pose(&p) && report.cost.is_finite(),
            "solve_robust: {report:?}"
        );
        let all = w
            .length
            .iter()
            .chain(&w.theta)
            .chain(&w.phi)
            .chain(&w.attitude);
        assert!(
            all.chain(&w.tilt).all(|&w| (0.0..=1.0).contains(&w)),
            "{w:?}"
        );
    }
    if t.b()
        && let Ok(cold) = robot.solve_cold(&z, method, &options)
        && cold.report.converged()
    {
        assert!(
            finite_pose(&cold.pose) && cold.report.cost.is_finite(),
            "solve_cold: {cold:?}"
        );
    }

    // The filter: a tracked sample has a finite pose.
    let fo = FilterOptions {
        method,
        process_noise: ProcessNoise {
            linear: t.f().abs(),
            angular: t.f().abs(),
        },
        gate_probability: if t.b() { Some(t.f()) } else { None },
        reinit_after: t.i() % 4,
        initial_twist: ProcessNoise {
            linear: t.f().abs(),
            angular: t.f().abs(),
        },
        solver: options,
    };
    let fo = if t.b() { FilterOptions::default() } else { fo };
    if let Ok(mut filter) = Filter::new(*robot, fo, start) {
        for k in 0..3 {
            let z = t.sample(robot);
            let time = if t.b() { k as f64 * 1e-3 } else { t.f() };
            if let Ok(r) = filter.update(&z, time)
                && matches!(r.status, FilterStatus::Tracking | FilterStatus::Initialised)
            {
                assert!(finite_pose(&r.state.pose), "filter: {r:?}");
            }
        }
        let _ = filter.reset(t.pose());
    }

    // Builders: wild σ, α, radii and platform sensors are errors, never panics.
    let _ = robot.with_sigma(t.i(), t.measurement(), t.sigma());
    let s = CableSensors {
        length: t.sigma(),
        theta: t.sigma(),
        phi: t.sigma(),
    };
    let _ = robot.with_cable_sensors(t.i(), s);
    let _ = robot.with_sensors([s; M]);
    // σ outside SIGMA_RANGE (1e-200, 1e160, …) is refused, for cables and platform sensors.
    let in_range = |s: f64| (1e-9..=1e6).contains(&s);
    let (sl, sa) = (t.f(), t.f());
    let accepted = robot.with_sigmas(sl, sa).is_ok();
    assert_eq!(accepted, in_range(sl) && in_range(sa), "σ {sl}, {sa}");
    let sigma = t.f();
    let attitude = AttitudeSensor {
        sigma: [sigma; 3],
        mount: UnitQuaternion::identity(),
    };
    let accepted = robot.with_attitude(Some(attitude)).is_ok();
    let expected = in_range(sigma) && model == PoseModel::SpatialRigid;
    assert_eq!(accepted, expected, "attitude σ {sigma}");
    let _ = robot.with_alpha(t.f(), t.f());
    let _ = robot.with_pulleys([t.f(); M]);
    let _ = robot.with_attitude(Some(AttitudeSensor {
        sigma: [t.f(); 3],
        mount: t.quat(),
    }));
    let _ = robot.with_tilt(Some(TiltSensor {
        sigma: [t.f(); 2],
        mount: t.quat(),
    }));
    if let Ok(r32) = robot.cast::<f32>() {
        let _ = r32.measure(&pose.cast::<f32>());
    }

    // Pose coordinates for every N the test has, right or wrong for the model.
    let _ = pose.coordinates::<2>(model);
    let _ = pose.coordinates::<6>(model);
    let _ = pose.coordinates::<8>(model);
    let _ = Pose::from_coordinates(model, &delta);
    let _ = Pose::from_coordinates(model, &SVector::<f64, 8>::from_fn(|_, _| t.f()));
    let _ = pose.retract_model(model, &SVector::<f64, 2>::from_fn(|_, _| t.f()));
    let _ = pose.local_model::<5>(model, &t.pose());
    let _ = pose.retract(&t.v3(), &t.v3());
    let _ = pose.cast::<f32>();
}

/// The free functions and constructors on wild arguments.
fn free_functions(t: &mut Tape) {
    let _ = (
        wrap_angle(t.f()),
        atan2(t.f(), t.f()),
        normal_quantile(t.f()),
    );
    let _ = (chi2_quantile(t.i(), t.f()), chi2_quantile(t.i() % 4, t.f()));
    let _ = cost_fits(t.f(), t.i(), t.i(), t.f());
    let e = t.v3();
    let _ = (euler_rate_map(&e), euler_zyx_to_rotation(&e));
    let _ = rotation_to_euler_zyx(&cdpm_core::nalgebra::Rotation3::from_matrix_unchecked(
        Matrix3::from_fn(|_, _| t.f()),
    ));
    let _ = default_anchor_frames(&[t.v3(), t.v3(), t.v3()], t.b());
    let _ = catalog::paper_planar(t.f());
    let model = [
        PoseModel::PlanarPoint,
        PoseModel::PlanarRigid,
        PoseModel::SpatialPoint,
        PoseModel::SpatialRigid,
    ][t.i() % 4];
    let frames = if t.b() {
        None
    } else {
        Some([0; 4].map(|_| Matrix3::from_fn(|_, _| t.f())))
    };
    let _ = Robot::<f64, 4, 3>::new(
        model,
        [0; 4].map(|_| t.v3()),
        [0; 4].map(|_| t.v3()),
        frames,
    );
    // No robot of 5 degrees of freedom exists: always the mismatch, named as such.
    let r = Robot::<f64, 8, 5>::new(model, [0; 8].map(|_| t.v3()), [0; 8].map(|_| t.v3()), None);
    assert_eq!(
        r.err(),
        Some(CoreError::ModelMismatch {
            dof: model.dof(),
            n: 5
        })
    );
    let _ = Robot::<f64, 2, 2>::planar_point([[t.f(), t.f()], [t.f(), t.f()]]);
    let _ = Robot::<f64, 3, 3>::planar_rigid([[t.f(); 2]; 3], [[t.f(); 2]; 3]);
    let _ = Robot::<f64, 3, 3>::spatial_point([[t.f(), t.f(), t.f()]; 3]);
    let _ = Robot::<f64, 3, 6>::spatial_rigid([[t.f(), t.f(), t.f()]; 3], [[t.f(); 3]; 3]);
    if let Ok(r) = catalog::paper_planar(t.f()) {
        let _ = r.circle_intersection(t.i(), t.i(), t.f(), t.f(), Some(&t.pose()));
        let _ = r.line_intersection(t.i(), t.i(), t.f(), t.f());
    }
}

fn no_panic(what: &str, f: impl FnOnce()) -> Result<(), TestCaseError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(TestCaseError::fail(format!("{what} panicked: {msg}")))
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn free_functions_never_panic(mut t in tape()) {
        no_panic("free functions", || free_functions(&mut t))?;
    }

    #[test]
    fn planar_two_cables_never_panic(mut t in tape()) {
        let d = 0.5 + t.f().abs().min(2.0);
        let robot = catalog::paper_planar(d).unwrap();
        no_panic("paper_planar", || exercise(&robot, &mut t))?;
    }

    #[test]
    fn planar_rigid_never_panics(mut t in tape()) {
        let robot = Robot::<f64, 3, 3>::planar_rigid(
            [[0.0, 0.0], [2.0, 0.0], [1.0, 1.5]],
            [[-0.1, 0.0], [0.1, 0.0], [0.0, 0.1]],
        )
        .unwrap();
        no_panic("planar_rigid", || exercise(&robot, &mut t))?;
    }

    #[test]
    fn cogiro_never_panics(mut t in tape()) {
        let mut robot = catalog::cogiro::<f64>().unwrap();
        if t.b() {
            let a = AttitudeSensor { sigma: [0.01; 3], mount: UnitQuaternion::identity() };
            let s = TiltSensor { sigma: [0.01; 2], mount: UnitQuaternion::identity() };
            robot = robot.with_attitude(Some(a)).unwrap().with_tilt(Some(s)).unwrap();
        }
        no_panic("cogiro", || exercise(&robot, &mut t))?;
    }

    #[test]
    fn four_cable_pulleys_never_panic(mut t in tape()) {
        let robot = catalog::four_cable_pulleys::<f64>().unwrap();
        no_panic("four_cable_pulleys", || exercise(&robot, &mut t))?;
    }

    #[test]
    fn spatial_point_never_panics(mut t in tape()) {
        let robot = Robot::<f64, 4, 3>::spatial_point([
            [0.0, 0.0, 3.0], [2.0, 0.0, 3.0], [2.0, 2.0, 3.0], [0.0, 2.0, 3.0],
        ])
        .unwrap();
        no_panic("spatial_point", || exercise(&robot, &mut t))?;
    }
}
