//! Error regions (eqs. 21–23) against independent brute-force computations.

use cdpm_analysis::regions::*;
use cdpm_core::{Method, Pose, PoseModel, Robot};
use nalgebra::{DMatrix, DVector, Vector3};

/// Small deterministic generator (no extra dev-dependency).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

fn random_problem(g: &mut Lcg, k: usize, n: usize) -> (DMatrix<f64>, Vec<f64>, Vec<f64>) {
    let a = DMatrix::from_fn(k, n, |_, _| g.range(-2.0, 2.0));
    let lo: Vec<f64> = (0..k).map(|_| g.range(-0.05, -0.001)).collect();
    let hi: Vec<f64> = (0..k).map(|_| g.range(0.001, 0.05)).collect();
    (a, lo, hi)
}

/// Independent brute force: intersect every n-subset of constraint hyperplanes (all 2k of
/// them, both sides of every row), keep the feasible points.
fn brute_vertices(a: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Vec<DVector<f64>> {
    let (k, n) = a.shape();
    let planes: Vec<(usize, f64)> = (0..k).flat_map(|r| [(r, lo[r]), (r, hi[r])]).collect();
    let mut out = Vec::new();
    let mut idx: Vec<usize> = (0..n).collect();
    loop {
        let m = DMatrix::from_fn(n, n, |i, j| a[(planes[idx[i]].0, j)]);
        let rhs = DVector::from_fn(n, |i, _| planes[idx[i]].1);
        if m.determinant().abs() > 1e-12
            && let Some(x) = m.lu().solve(&rhs)
        {
            let ok = (0..k).all(|r| {
                let v = (a.row(r) * &x)[0];
                v >= lo[r] - 1e-10 && v <= hi[r] + 1e-10
            });
            if ok {
                out.push(x);
            }
        }
        // next combination of n out of 2k
        let total = planes.len();
        let mut t = n;
        loop {
            if t == 0 {
                return out;
            }
            t -= 1;
            if idx[t] < total - n + t {
                idx[t] += 1;
                for u in t + 1..n {
                    idx[u] = idx[u - 1] + 1;
                }
                break;
            }
        }
    }
}

fn brute_box(v: &[DVector<f64>], n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|j| {
            let lo = v.iter().map(|x| x[j]).fold(f64::INFINITY, f64::min);
            let hi = v.iter().map(|x| x[j]).fold(f64::NEG_INFINITY, f64::max);
            [lo, hi]
        })
        .collect()
}

/// Area of the convex hull of points (gift wrapping by angle about the centroid).
fn hull_area(v: &[DVector<f64>]) -> f64 {
    let cx = v.iter().map(|p| p[0]).sum::<f64>() / v.len() as f64;
    let cy = v.iter().map(|p| p[1]).sum::<f64>() / v.len() as f64;
    let mut pts: Vec<(f64, f64, f64)> = v
        .iter()
        .map(|p| ((p[1] - cy).atan2(p[0] - cx), p[0], p[1]))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let m = pts.len();
    let mut s = 0.0;
    for i in 0..m {
        let (_, x0, y0) = pts[i];
        let (_, x1, y1) = pts[(i + 1) % m];
        s += x0 * y1 - x1 * y0;
    }
    0.5 * s.abs()
}

fn assert_box_close(b1: &[[f64; 2]], b2: &[[f64; 2]], tol: f64) {
    assert_eq!(b1.len(), b2.len());
    for (p, q) in b1.iter().zip(b2) {
        for s in 0..2 {
            assert!(
                (p[s] - q[s]).abs() <= tol * (1.0 + q[s].abs()),
                "box {b1:?} vs {b2:?}"
            );
        }
    }
}

#[test]
fn box_2d_matches_brute_force_vertices() {
    let mut g = Lcg(7);
    for trial in 0..40 {
        let k = 2 + trial % 5;
        let (a, lo, hi) = random_problem(&mut g, k, 2);
        let verts = brute_vertices(&a, &lo, &hi);
        let expect = brute_box(&verts, 2);
        let lp = error_box_lp(&a, &lo, &hi).unwrap();
        let exact = error_box_exact_2d(&a, &lo, &hi).unwrap();
        assert_box_close(&lp, &expect, 1e-9);
        assert_box_close(&exact, &expect, 1e-9);
        assert_eq!(error_box(&a, &lo, &hi).unwrap(), exact);
        // The polygon: area vs the hull of the brute-force vertices, CCW, all vertices feasible.
        let poly = error_polygon(&a, &lo, &hi).unwrap();
        let area = polygon_area(&poly);
        let ha = hull_area(&verts);
        assert!((area - ha).abs() <= 1e-9 * ha, "area {area} vs {ha}");
        let mut signed = 0.0;
        for i in 0..poly.len() {
            let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
            signed += p[0] * q[1] - q[0] * p[1];
        }
        assert!(signed > 0.0, "polygon not counter-clockwise");
        assert_eq!(poly.len(), verts_unique(&verts).len());
        // Library vertex enumeration agrees too.
        assert_eq!(error_vertices(&a, &lo, &hi).unwrap().len(), poly.len());
    }
}

fn verts_unique(v: &[DVector<f64>]) -> Vec<DVector<f64>> {
    let mut out: Vec<DVector<f64>> = Vec::new();
    for p in v {
        if !out.iter().any(|q| (q - p).norm() < 1e-10) {
            out.push(p.clone());
        }
    }
    out
}

#[test]
fn box_3d_matches_brute_force_vertices() {
    let mut g = Lcg(11);
    for trial in 0..15 {
        let k = 3 + trial % 5;
        let (a, lo, hi) = random_problem(&mut g, k, 3);
        let verts = brute_vertices(&a, &lo, &hi);
        let expect = brute_box(&verts, 3);
        let lp = error_box(&a, &lo, &hi).unwrap();
        assert_box_close(&lp, &expect, 1e-9);
    }
}

/// Random rows with symmetric bounds (the mirrored-vertex shortcut of the LPs applies) or
/// asymmetric ones (it does not).
fn random_problem_sym(g: &mut Lcg, k: usize, n: usize) -> (DMatrix<f64>, Vec<f64>, Vec<f64>) {
    let (a, lo, hi) = random_problem(g, k, n);
    if g.next() < 0.5 {
        let hi = lo.iter().map(|v| -v).collect();
        (a, lo, hi)
    } else {
        (a, lo, hi)
    }
}

#[test]
fn default_2d_box_agrees_with_the_lps() {
    let mut g = Lcg(23);
    for trial in 0..300 {
        let k = 2 + trial % 9;
        let (a, lo, hi) = random_problem_sym(&mut g, k, 2);
        let auto = error_box(&a, &lo, &hi).unwrap();
        let lp = error_box_lp(&a, &lo, &hi).unwrap();
        assert_box_close(&auto, &lp, 1e-9);
        assert_eq!(error_box_with(&a, &lo, &hi, BoxMethod::Auto).unwrap(), auto);
        assert_eq!(error_box_with(&a, &lo, &hi, BoxMethod::Lp).unwrap(), lp);
    }
    // The paper's robot over its workspace, all three sensor sets, symmetric and shifted
    // bounds.
    let robot = paper_robot();
    for bounds in [
        ErrorBounds::paper(),
        ErrorBounds {
            length: [-0.01, 0.03],
            angle: [-0.02, 0.005],
        },
    ] {
        for pose in planar_grid([0.02, 1.4], [-1.5, -0.02], 9, 9) {
            for m in Method::ALL {
                let rs = robot_rows(&robot, &pose, m, &bounds).unwrap();
                let auto = rs.error_box().unwrap();
                assert_eq!(robot_error_box(&robot, &pose, m, &bounds).unwrap(), auto);
                assert_box_close(&auto, &rs.error_box_lp().unwrap(), 1e-9);
                assert_eq!(rs.error_box_with(BoxMethod::Lp), rs.error_box_lp());
            }
        }
    }
}

#[test]
fn both_2d_box_paths_fail_alike() {
    let m = |r, c, v: &[f64]| DMatrix::from_row_slice(r, c, v);
    let cases: Vec<(DMatrix<f64>, Vec<f64>, Vec<f64>)> = vec![
        (m(1, 2, &[1.0, 2.0]), vec![-1.0], vec![1.0]), // one row: unbounded
        (
            m(3, 2, &[1.0, 2.0, 2.0, 4.0, -1.0, -2.0]),
            vec![-1.0; 3],
            vec![1.0; 3],
        ), // rank 1
        (DMatrix::zeros(0, 2), vec![], vec![]),        // no rows
        (DMatrix::zeros(2, 2), vec![-1.0; 2], vec![1.0; 2]), // zero rows
        (DMatrix::identity(2, 2), vec![0.1, -1.0], vec![-0.1, 1.0]), // lo > hi
        (
            m(3, 2, &[1.0, 0.0, 1.0, 0.0, 0.0, 1.0]),
            vec![1.0, -1.0, -1.0],
            vec![2.0, 0.0, 1.0],
        ), // rows contradict: empty
        (
            m(4, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, -1.0]),
            vec![-1.0, -1.0, 2.5, -0.1],
            vec![1.0, 1.0, 3.0, 0.1],
        ), // x + y ≥ 2.5 outside the unit box: empty
        (
            m(2, 2, &[1.0, f64::NAN, 0.0, 1.0]),
            vec![-1.0; 2],
            vec![1.0; 2],
        ),
        (
            m(2, 2, &[1.0, 0.0, f64::INFINITY, 1.0]),
            vec![-1.0; 2],
            vec![1.0; 2],
        ),
        (
            DMatrix::identity(2, 2),
            vec![-1.0; 2],
            vec![f64::INFINITY; 2],
        ),
        (DMatrix::identity(2, 2), vec![f64::NAN; 2], vec![1.0; 2]),
        (DMatrix::identity(2, 2), vec![-1.0; 3], vec![1.0; 2]), // shapes
    ];
    for (a, lo, hi) in &cases {
        let auto = error_box(a, lo, hi);
        let lp = error_box_lp(a, lo, hi);
        assert!(auto.is_err(), "{a} {lo:?} {hi:?}: {auto:?}");
        assert_eq!(auto, lp, "{a} {lo:?} {hi:?}");
    }
    // The same errors from the robot helpers: lengths on the anchor line (rank 1), fusion at
    // an anchor (undefined kinematics), invalid bounds.
    let robot = paper_robot();
    let b = ErrorBounds::paper();
    let rs = robot_rows(&robot, &at(0.5, 0.0), Method::Lengths, &b).unwrap();
    assert!(matches!(
        rs.error_box(),
        Err(RegionError::Unbounded { rank: 1, .. })
    ));
    assert_eq!(rs.error_box(), rs.error_box_lp());
    assert!(matches!(
        robot_error_box(&robot, &at(0.0, 0.0), Method::Fusion, &b),
        Err(RegionError::Core(_))
    ));
}

#[test]
fn lp_box_exact_at_degenerate_vertices() {
    // At the centre of a symmetric 4-cable spatial robot more than three constraint planes
    // meet at the extreme vertices; the LP answer must still be the exact vertex.
    let robot = square_spatial_point();
    let pose = Pose::from_position(Vector3::new(1.0, 1.0, 0.6));
    for bounds in [
        ErrorBounds::paper(),
        ErrorBounds {
            length: [-0.01, 0.03],
            angle: [-0.02, 0.005],
        },
    ] {
        for m in Method::ALL {
            let rs = robot_rows(&robot, &pose, m, &bounds).unwrap();
            let v = error_vertices(&rs.a, &rs.lo, &rs.hi).unwrap();
            assert_box_close(&rs.error_box().unwrap(), &brute_box(&v, 3), 1e-12);
        }
    }
}

#[test]
fn box_6d_lengths_matches_vertices() {
    // CoGiRo with its 8 lengths: 8 rows, 6 coordinates — few enough to enumerate vertices.
    let robot = cdpm_core::catalog::cogiro::<f64>().unwrap();
    let [x, y, z] = cdpm_core::catalog::COGIRO_HOME;
    for (dx, bounds) in [
        (0.0, ErrorBounds::paper()),
        (
            0.8,
            ErrorBounds {
                length: [-0.01, 0.03],
                angle: [-0.02, 0.005],
            },
        ),
    ] {
        let pose = Pose {
            position: Vector3::new(x + dx, y - 0.5 * dx, z + 0.3),
            orientation: nalgebra::UnitQuaternion::from_euler_angles(0.05, -0.03, 0.1),
        };
        let rs = robot_rows(&robot, &pose, Method::Lengths, &bounds).unwrap();
        let v = error_vertices(&rs.a, &rs.lo, &rs.hi).unwrap();
        assert_box_close(&rs.error_box().unwrap(), &brute_box(&v, 6), 1e-9);
    }
}

#[test]
fn asymmetric_bounds_box_not_centred() {
    // Region {0.01 ≤ x ≤ 0.03, −0.02 ≤ x + y ≤ 0.0}: y ∈ [−0.05, −0.01].
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 1.0]);
    for b in [
        error_box(&a, &[0.01, -0.02], &[0.03, 0.0]).unwrap(),
        error_box_lp(&a, &[0.01, -0.02], &[0.03, 0.0]).unwrap(),
    ] {
        assert_box_close(&b, &[[0.01, 0.03], [-0.05, -0.01]], 1e-12);
    }
}

fn paper_robot() -> Robot<f64, 2, 2> {
    Robot::planar_point([[0.0, 0.0], [1.0, 0.0]]).unwrap()
}

fn at(x: f64, y: f64) -> Pose<f64> {
    Pose::from_position(Vector3::new(x, y, 0.0))
}

#[test]
fn fig6_fused_box_inside_both_single_boxes() {
    let robot = paper_robot();
    let pose = at(0.5, -0.3);
    let bounds = ErrorBounds::paper();
    let bl = robot_error_box(&robot, &pose, Method::Lengths, &bounds).unwrap();
    let ba = robot_error_box(&robot, &pose, Method::Angles, &bounds).unwrap();
    let bf = robot_error_box(&robot, &pose, Method::Fusion, &bounds).unwrap();
    for j in 0..2 {
        for single in [&bl, &ba] {
            assert!(bf[j][0] >= single[j][0] - 1e-12 && bf[j][1] <= single[j][1] + 1e-12);
        }
        // Symmetric bounds give a symmetric region.
        assert!((bf[j][0] + bf[j][1]).abs() < 1e-12);
    }
    // Fusion = intersection of the two row sets.
    let rl = robot_rows(&robot, &pose, Method::Lengths, &bounds).unwrap();
    let ra = robot_rows(&robot, &pose, Method::Angles, &bounds).unwrap();
    let inter = rl.intersect(&ra).unwrap();
    assert_box_close(&inter.error_box().unwrap(), &bf, 1e-12);
    // Lengths rows are those of eq. (25): (x/ρ1, y/ρ1), ((x−d)/ρ2, y/ρ2).
    let r = (0.5f64 * 0.5 + 0.3 * 0.3).sqrt();
    assert!((rl.a[(0, 0)] - 0.5 / r).abs() < 1e-12 && (rl.a[(0, 1)] + 0.3 / r).abs() < 1e-12);
    assert!((rl.a[(1, 0)] + 0.5 / r).abs() < 1e-12 && (rl.a[(1, 1)] + 0.3 / r).abs() < 1e-12);
    // Lengths-only box by hand: x ∈ ±0.02 ρ/(2·0.5)·... solve the symmetric parallelogram:
    // |0.5x − 0.3y| ≤ 0.02ρ and |−0.5x − 0.3y| ≤ 0.02ρ ⇒ |x| ≤ 0.02ρ/0.5, |y| ≤ 0.02ρ/0.3.
    assert!((bl[0][1] - 0.02 * r / 0.5).abs() < 1e-12);
    assert!((bl[1][1] - 0.02 * r / 0.3).abs() < 1e-12);
    // Areas: fusion strictly smaller than both here.
    let area = |m| polygon_area(&robot_error_polygon(&robot, &pose, m, &bounds).unwrap());
    let (al, aa, af) = (
        area(Method::Lengths),
        area(Method::Angles),
        area(Method::Fusion),
    );
    assert!(af < al && af < aa, "{af} {al} {aa}");
}

#[test]
fn unbounded_and_infeasible_are_errors() {
    // One row cannot bound two coordinates.
    let a = DMatrix::from_row_slice(1, 2, &[1.0, 2.0]);
    assert!(matches!(
        error_box(&a, &[-1.0], &[1.0]),
        Err(RegionError::Unbounded {
            rank: 1,
            dof: 2,
            ..
        })
    ));
    assert!(matches!(
        error_polygon(&a, &[-1.0], &[1.0]),
        Err(RegionError::Unbounded { .. })
    ));
    // Dependent rows.
    let a = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, -1.0, -2.0]);
    assert!(matches!(
        error_box(&a, &[-1.0; 3], &[1.0; 3]),
        Err(RegionError::Unbounded { rank: 1, .. })
    ));
    // No rows.
    let a = DMatrix::<f64>::zeros(0, 2);
    assert!(matches!(
        error_box(&a, &[], &[]),
        Err(RegionError::Unbounded { rows: 0, .. })
    ));
    // lo > hi.
    let a = DMatrix::<f64>::identity(2, 2);
    assert!(matches!(
        error_box(&a, &[0.1, -1.0], &[-0.1, 1.0]),
        Err(RegionError::EmptyBounds { row: 0, .. })
    ));
    // Rows that contradict each other: x ∈ [1, 2] and x ∈ [−1, 0].
    let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
    let (lo, hi) = ([1.0, -1.0, -1.0], [2.0, 0.0, 1.0]);
    assert_eq!(error_box(&a, &lo, &hi), Err(RegionError::Infeasible));
    assert_eq!(error_polygon(&a, &lo, &hi), Err(RegionError::Infeasible));
    assert_eq!(error_vertices(&a, &lo, &hi), Err(RegionError::Infeasible));
    // Non-finite input and shape mismatch.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0]);
    assert!(matches!(
        error_box(&a, &[-1.0; 2], &[1.0; 2]),
        Err(RegionError::NonFinite { row: 0 })
    ));
    let a = DMatrix::<f64>::identity(2, 2);
    assert!(matches!(
        error_box(&a, &[-1.0; 2], &[f64::INFINITY; 2]),
        Err(RegionError::NonFinite { .. })
    ));
    assert!(matches!(
        error_box(&a, &[-1.0; 3], &[1.0; 2]),
        Err(RegionError::Dimension(_))
    ));
    assert!(matches!(
        error_polygon(&DMatrix::<f64>::identity(3, 3), &[-1.0; 3], &[1.0; 3]),
        Err(RegionError::WrongDof { .. })
    ));
    // Robot: lengths on the anchor line (y = 0) are rank 1; a pose at an anchor is undefined.
    let robot = paper_robot();
    let b = ErrorBounds::paper();
    let e = robot_error_box(&robot, &at(0.5, 0.0), Method::Lengths, &b).unwrap_err();
    assert!(matches!(e, RegionError::Unbounded { .. }), "{e}");
    assert!(e.to_string().contains("unbounded"));
    assert!(matches!(
        robot_error_box(&robot, &at(0.0, 0.0), Method::Fusion, &b),
        Err(RegionError::Core(_))
    ));
    let bad = ErrorBounds::symmetric(-0.02, 0.01);
    assert!(matches!(
        robot_error_box(&robot, &at(0.5, -0.3), Method::Fusion, &bad),
        Err(RegionError::InvalidBound { .. })
    ));
}

#[test]
fn zero_width_region_is_a_point() {
    let a = DMatrix::<f64>::identity(2, 2);
    for b in [
        error_box(&a, &[0.0, 0.0], &[0.0, 0.0]).unwrap(),
        error_box_lp(&a, &[0.0, 0.0], &[0.0, 0.0]).unwrap(),
    ] {
        assert_box_close(&b, &[[0.0, 0.0], [0.0, 0.0]], 1e-9);
    }
    let p = error_polygon(&a, &[0.0, 0.0], &[0.0, 0.0]).unwrap();
    assert_eq!(polygon_area(&p), 0.0);
}

#[test]
fn gaussian_is_inverse_normal_matrix() {
    let robot = paper_robot();
    let pose = at(0.3, -0.4);
    let g = robot_gaussian(&robot, &pose, Method::Fusion).unwrap();
    let rows = robot_rows(&robot, &pose, Method::Fusion, &ErrorBounds::paper()).unwrap();
    let w: Vec<f64> = rows.hi.iter().map(|h| 1.0 / h).collect(); // default σ = the paper bounds
    let mut wa = rows.a.clone();
    for (r, &s) in w.iter().enumerate() {
        wa.row_mut(r).iter_mut().for_each(|v| *v *= s);
    }
    let normal = wa.transpose() * &wa;
    let id = &g.covariance * normal;
    assert!((id - DMatrix::<f64>::identity(2, 2)).norm() < 1e-9);
    assert!(g.semi_axes[0] >= g.semi_axes[1]);
    for i in 0..2 {
        let v = g.axes.column(i);
        let sv = &g.covariance * v;
        assert!((sv - v * g.semi_axes[i].powi(2)).norm() < 1e-12);
    }
    assert!(matches!(
        gaussian(&DMatrix::from_row_slice(1, 2, &[1.0, 0.0]), &[1.0]),
        Err(RegionError::Unbounded { .. })
    ));
    assert!(matches!(
        gaussian(&DMatrix::<f64>::identity(2, 2), &[1.0, 0.0]),
        Err(RegionError::InvalidWeight { index: 1, .. })
    ));
}

#[test]
fn sensitivity_of_a_diagonal_jacobian() {
    let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 4.0]);
    let s = sensitivity(&a, PoseModel::PlanarPoint).unwrap();
    assert!((s.position_inf - 0.5).abs() < 1e-12);
    let e = (0.25f64 + 0.0625).sqrt();
    assert!((s.position_inf_euclidean.unwrap() - e).abs() < 1e-12);
    assert!((s.position_2 - 0.5).abs() < 1e-12);
    assert!(s.rotation_inf.is_none() && s.rotation_2.is_none());
    // Planar rigid: yaw separate from position.
    let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 10.0]);
    let s = sensitivity(&a, PoseModel::PlanarRigid).unwrap();
    assert!((s.position_inf - 1.0).abs() < 1e-9);
    assert!((s.rotation_inf.unwrap() - 0.1).abs() < 1e-9);
    assert!((s.rotation_2.unwrap() - 0.1).abs() < 1e-9);
    assert!((s.position_inf_euclidean.unwrap() - 1.25f64.sqrt()).abs() < 1e-9);
}

#[test]
fn paper_robot_sensitivity_near_the_anchor_line() {
    // Lengths lose sensitivity as y → 0 (J1 near singular), angles do not (Sec. V).
    let robot = paper_robot();
    let deep = robot_sensitivity(&robot, &at(0.5, -0.5), Method::Lengths).unwrap();
    let shallow = robot_sensitivity(&robot, &at(0.5, -0.05), Method::Lengths).unwrap();
    assert!(shallow.position_inf > 5.0 * deep.position_inf);
    let ang = robot_sensitivity(&robot, &at(0.5, -0.05), Method::Angles).unwrap();
    assert!(ang.position_inf < shallow.position_inf);
    let fus = robot_sensitivity(&robot, &at(0.5, -0.05), Method::Fusion).unwrap();
    assert!(fus.position_2.is_finite());
}

#[test]
fn spatial_point_box_lp_vs_vertices() {
    let robot = square_spatial_point();
    let pose = Pose::from_position(Vector3::new(0.7, 1.1, 0.5));
    let b = ErrorBounds::paper();
    for m in Method::ALL {
        let rs = robot_rows(&robot, &pose, m, &b).unwrap();
        let lp = rs.error_box().unwrap();
        let v = error_vertices(&rs.a, &rs.lo, &rs.hi).unwrap();
        assert_box_close(&lp, &brute_box(&v, 3), 1e-9);
        assert_eq!(rs.error_box_lp().unwrap(), lp);
    }
}

#[test]
fn workspace_map_fig5() {
    let robot = paper_robot();
    let mut poses = planar_grid([0.1, 0.9], [-0.8, -0.1], 5, 4);
    poses.push(at(0.5, 0.0)); // on the anchor line: single sensors unbounded
    poses.push(at(0.0, 0.0)); // at an anchor: undefined
    let b = ErrorBounds::paper();
    let auto = workspace_map(&robot, &poses, &b, &MapOptions::default()).unwrap();
    let lp = workspace_map(
        &robot,
        &poses,
        &b,
        &MapOptions {
            box_method: BoxMethod::Lp,
        },
    )
    .unwrap();
    assert_eq!(auto.len(), poses.len());
    for (e, f) in auto.iter().zip(&lp) {
        assert_eq!(e.pose, f.pose);
        for (r, s) in [
            (&e.lengths, &f.lengths),
            (&e.angles, &f.angles),
            (&e.fusion, &f.fusion),
        ] {
            match (r, s) {
                (
                    RegionSummary::Bounded {
                        bbox: b1,
                        measure: m1,
                        ..
                    },
                    RegionSummary::Bounded {
                        bbox: b2,
                        measure: m2,
                        ..
                    },
                ) => {
                    assert_box_close(b1, b2, 1e-9);
                    assert!((m1 - m2).abs() <= 1e-12 * m1.abs().max(1.0));
                }
                (x, y) => assert_eq!(
                    std::mem::discriminant(x),
                    std::mem::discriminant(y),
                    "{x:?} {y:?}"
                ),
            }
        }
    }
    for e in &auto[..20] {
        let g = e.fusion_gain.unwrap();
        assert!(g > 0.0 && g <= 1.0 + 1e-12, "gain {g}");
        let hf = e.fusion.half_widths().unwrap();
        let hl = e.lengths.half_widths().unwrap();
        assert!(hf[0] <= hl[0] + 1e-12 && hf[1] <= hl[1] + 1e-12);
    }
    let line = &auto[20];
    assert!(
        matches!(&line.lengths, RegionSummary::Unbounded(r) if r.contains("rank 1")),
        "{:?}",
        line.lengths
    );
    // On the anchor line both cable lines coincide: angles only fix y, lengths only fix x,
    // so each single region is unbounded but the fused one is bounded (no finite gain).
    assert!(matches!(line.angles, RegionSummary::Unbounded(_)));
    assert_eq!(line.angles.status(), "unbounded");
    assert!(matches!(line.fusion, RegionSummary::Bounded { .. }));
    assert_eq!(line.fusion_gain, None);
    assert!(matches!(auto[21].fusion, RegionSummary::Undefined(_)));
    assert_eq!(auto[21].fusion_gain, None);
    // The gain improves toward the anchor line (the paper's observation).
    let deep = auto.iter().find(|e| e.pose.position.y < -0.75).unwrap();
    let shallow = auto
        .iter()
        .find(|e| {
            e.pose.position.y > -0.15 && (e.pose.position.x - deep.pose.position.x).abs() < 1e-12
        })
        .unwrap();
    let hw = |e: &MapEntry| e.lengths.half_widths().unwrap()[1];
    assert!(hw(shallow) > hw(deep));
}

/// A 4-cable spatial point robot with its anchors on a 2 m square at 2 m height.
fn square_spatial_point() -> Robot<f64, 4, 3> {
    Robot::<f64, 4, 3>::spatial_point([
        [0.0, 0.0, 2.0],
        [2.0, 0.0, 2.0],
        [2.0, 2.0, 2.0],
        [0.0, 2.0, 2.0],
    ])
    .unwrap()
}
