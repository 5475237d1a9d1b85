"""Error regions (eqs. 21-23), workspace maps and statics of the Python module, checked
against independent computations: ``scipy.optimize.linprog`` (HiGHS) on the rows of
``robot.jacobian``, and the structure matrix built in NumPy from the geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog
from test_py_reference import PAPER, cogiro_like, inside_pose, lift, pose_to_pq, robots

import cdpm

LB, AB = 0.02, math.radians(1.8)
METHODS = ["fusion", "lengths", "angles"]


def row_bounds(robot: cdpm.Robot, method: str, lb: tuple[float, float], ab: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) per row of ``robot.jacobian(pose, method)``: cable by cable, length, theta, phi."""
    planar = robot.model.startswith("planar")
    lo, hi = [], []
    for _ in range(robot.cables):
        if method in ("fusion", "lengths"):
            lo.append(lb[0])
            hi.append(lb[1])
        if method in ("fusion", "angles"):
            for _ in range(1 if planar else 2):
                lo.append(ab[0])
                hi.append(ab[1])
    return np.array(lo), np.array(hi)


def linprog_box(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """[min, max] of every coordinate over {x : lo <= A x <= hi} by HiGHS; None if unbounded."""
    n = a.shape[1]
    a_ub = np.vstack([a, -a])
    b_ub = np.concatenate([hi, -lo])
    out = np.zeros((n, 2))
    for j in range(n):
        for k, sign in enumerate((1.0, -1.0)):
            c = np.zeros(n)
            c[j] = sign
            r = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * n, method="highs")
            if r.status == 3:
                return None
            assert r.status == 0, r.message
            out[j, k] = sign * r.fun
    return out


CASES = [
    ("planar_point", np.array([0.5, -0.3])),
    ("planar_point", np.array([0.2, -0.9])),
    ("planar_rigid", np.array([1.1, -0.8, 0.2])),
    ("spatial_point", np.array([1.5, 1.2, 1.0])),
    ("spatial_rigid", np.array([0.5, -0.4, 2.5, 0.1, -0.05, 0.2])),
]


@pytest.mark.parametrize("box_method", ["auto", "lp"])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("model,pose", CASES, ids=[f"{m}{i}" for i, (m, _) in enumerate(CASES)])
def test_error_box_matches_linprog(model: str, pose: np.ndarray, method: str, box_method: str) -> None:
    robot = robots()[model]
    a = robot.jacobian(pose, method)
    lo, hi = row_bounds(robot, method, (-LB, LB), (-AB, AB))
    ref = linprog_box(a, lo, hi)
    if ref is None:
        with pytest.raises(cdpm.UnboundedRegionError):
            robot.error_box(pose, LB, AB, method, box_method=box_method)
        return
    box = robot.error_box(pose, LB, AB, method, box_method=box_method)
    assert box.shape == (robot.dof, 2)
    np.testing.assert_allclose(box, ref, rtol=1e-6, atol=1e-9)


def test_box_methods_agree_and_fail_alike() -> None:
    """2-DOF: the default box (exact polygon) equals the LP box, and both raise the same
    errors; the keyword is checked."""
    robot = cdpm.Robot.planar_point(PAPER)
    for pose in ([0.5, -0.3], [0.1, -0.05], [0.9, -1.5], [1.4, -0.2]):
        for method in METHODS:
            auto = robot.error_box(pose, (-0.01, 0.03), AB, method)
            lp = robot.error_box(pose, (-0.01, 0.03), AB, method, box_method="lp")
            np.testing.assert_allclose(auto, lp, rtol=0, atol=1e-12)
    for box_method in ("auto", "lp"):
        with pytest.raises(cdpm.UnboundedRegionError, match=r"2 rows of rank 1 cannot bound 2"):
            robot.error_box([0.5, 0.0], method="lengths", box_method=box_method)
        with pytest.raises(cdpm.GeometryError):
            robot.error_box([0.0, 0.0], box_method=box_method)
    with pytest.raises(cdpm.InvalidValueError, match=r"box_method: expected 'auto' or 'lp'"):
        robot.error_box([0.5, -0.3], box_method="simplex")


@pytest.mark.parametrize("model", ["planar_point", "spatial_point", "spatial_rigid"])
def test_error_box_asymmetric_bounds_match_linprog(model: str) -> None:
    robot = robots()[model]
    rng = np.random.default_rng(7)
    pose = inside_pose(model, rng)
    lb, ab = (-0.01, 0.03), (-0.02, 0.005)
    a = robot.jacobian(pose, "fusion")
    lo, hi = row_bounds(robot, "fusion", lb, ab)
    ref = linprog_box(a, lo, hi)
    assert ref is not None
    np.testing.assert_allclose(robot.error_box(pose, lb, ab), ref, rtol=1e-6, atol=1e-9)


def test_defaults_are_the_papers_bounds() -> None:
    r = cdpm.Robot.planar_point(PAPER)
    pose = [0.5, -0.3]
    np.testing.assert_array_equal(r.error_box(pose), r.error_box(pose, 0.02, math.radians(1.8), "fusion"))
    np.testing.assert_array_equal(r.error_polygon(pose), r.error_polygon(pose, (-0.02, 0.02), (-AB, AB)))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("pose", [[0.5, -0.3], [0.15, -0.6], [0.8, -1.2]])
def test_error_polygon_satisfies_rows_and_spans_the_box(pose: list[float], method: str) -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    poly = robot.error_polygon(pose, LB, AB, method)
    assert poly.ndim == 2 and poly.shape[1] == 2 and len(poly) >= 3
    a = robot.jacobian(pose, method)
    lo, hi = row_bounds(robot, method, (-LB, LB), (-AB, AB))
    v = poly @ a.T
    tol = 1e-9
    assert np.all(v >= lo - tol) and np.all(v <= hi + tol)
    # every vertex lies on (at least) two constraint lines
    active = (np.abs(v - lo) < 1e-9) | (np.abs(v - hi) < 1e-9)
    assert np.all(active.sum(axis=1) >= 2)
    # counter-clockwise, convex
    d = np.roll(poly, -1, axis=0) - poly
    cross = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    assert np.all(cross > -1e-15)
    box = robot.error_box(pose, LB, AB, method)
    np.testing.assert_allclose(np.column_stack([poly.min(axis=0), poly.max(axis=0)]), box, atol=1e-12)


def test_fused_box_inside_both_single_boxes_at_the_papers_pose() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    pose = [0.5, -0.3]
    fused = robot.error_box(pose, method="fusion")
    for method in ("lengths", "angles"):
        single = robot.error_box(pose, method=method)
        assert np.all(fused[:, 0] >= single[:, 0] - 1e-12)
        assert np.all(fused[:, 1] <= single[:, 1] + 1e-12)
    # and strictly smaller than each in area (the paper's point)
    area = lambda p: 0.5 * abs(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - p[:, 1] * np.roll(p[:, 0], -1)))  # noqa: E731
    af = area(robot.error_polygon(pose))
    assert af < area(robot.error_polygon(pose, method="lengths"))
    assert af < area(robot.error_polygon(pose, method="angles"))


def test_unbounded_region_is_a_typed_error() -> None:
    # Two length sensors cannot bound a spatial point.
    r = cdpm.Robot.spatial([[0, 0, 3], [4, 0, 3]])
    with pytest.raises(cdpm.UnboundedRegionError, match=r"unbounded.*2 rows of rank 2 cannot bound 3"):
        r.error_box([1, 0.5, 1], method="lengths")
    # On the anchor line both lengths measure the same direction.
    p = cdpm.Robot.planar_point(PAPER)
    with pytest.raises(cdpm.UnboundedRegionError) as e:
        p.error_polygon([0.5, 0.0], method="lengths")
    assert isinstance(e.value, cdpm.CdpmError) and isinstance(e.value, ValueError)


def test_region_argument_errors_name_the_argument() -> None:
    p = cdpm.Robot.planar_point(PAPER)
    with pytest.raises(cdpm.ShapeError, match=r"pose: expected shape \(2,\)"):
        p.error_box([0.5, -0.3, 0.0])
    with pytest.raises(cdpm.InvalidValueError, match=r"pose\[1\]: must be finite"):
        p.error_box([0.5, np.nan])
    with pytest.raises(cdpm.ShapeError, match=r"length_bound: expected a number"):
        p.error_box([0.5, -0.3], length_bound=[1, 2, 3])
    with pytest.raises(cdpm.InvalidValueError, match=r"angle_bound: \[0.1, -0.1\]"):
        p.error_box([0.5, -0.3], angle_bound=(0.1, -0.1))
    with pytest.raises(cdpm.InvalidValueError, match=r"method: expected"):
        p.error_box([0.5, -0.3], method="both")
    with pytest.raises(cdpm.InvalidValueError, match=r"error_polygon: defined for 2-DOF"):
        robots()["spatial_point"].error_polygon([1.5, 1.2, 1.0])
    with pytest.raises(cdpm.GeometryError):
        p.error_box([0.0, 0.0])


# --- workspace map ------------------------------------------------------------------------


def test_workspace_map_planar_point() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    xs, ys = np.meshgrid(np.linspace(0.1, 0.9, 5), np.linspace(-1.0, 0.0, 6))
    poses = np.column_stack([xs.ravel(), ys.ravel()])
    m = cdpm.workspace_map(robot, poses, LB, AB)
    p = len(poses)
    assert m["poses"].shape == (p, 2)
    assert m["bounded"].shape == (p, 3) and m["bounded"].dtype == bool
    for name in METHODS:
        assert m[f"{name}_box"].shape == (p, 2, 2)
        assert m[f"{name}_half_widths"].shape == (p, 2)
        assert m[f"{name}_measure"].shape == (p,)
        column = ["lengths", "angles", "fusion"].index(name)
        np.testing.assert_array_equal(m[f"{name}_bounded"], m["bounded"][:, column])
    on_line = poses[:, 1] == 0.0
    # lengths are unbounded on the anchor line: NaN and not bounded
    assert not m["lengths_bounded"][on_line].any()
    assert np.isnan(m["lengths_half_widths"][on_line]).all()
    assert np.isnan(m["lengths_measure"][on_line]).all()
    assert m["lengths_bounded"][~on_line].all() and m["fusion_bounded"][~on_line].all()
    gain = m["fusion_gain"][~on_line]
    assert np.all((gain > 0) & (gain <= 1 + 1e-12))
    for k in np.flatnonzero(~on_line)[:6]:
        for name in METHODS:
            box = robot.error_box(poses[k], LB, AB, name)
            np.testing.assert_allclose(m[f"{name}_box"][k], box, atol=1e-12)
            np.testing.assert_allclose(m[f"{name}_half_widths"][k], 0.5 * (box[:, 1] - box[:, 0]), atol=1e-12)
            poly = robot.error_polygon(poses[k], LB, AB, name)
            x, y = poly[:, 0], poly[:, 1]
            area = 0.5 * abs(np.sum(x * np.roll(y, -1) - y * np.roll(x, -1)))
            assert m[f"{name}_measure"][k] == pytest.approx(area, rel=1e-9)
    # the LP path agrees with the exact polygon
    lp = cdpm.workspace_map(robot, poses[~on_line][:4], LB, AB, box_method="lp")
    np.testing.assert_allclose(lp["fusion_box"], m["fusion_box"][~on_line][:4], atol=1e-9)


def test_workspace_map_spatial_rigid_volumes() -> None:
    robot = robots()["spatial_rigid"]
    rng = np.random.default_rng(3)
    poses = np.array([inside_pose("spatial_rigid", rng) for _ in range(3)])
    m = cdpm.workspace_map(robot, poses)
    assert m["fusion_box"].shape == (3, 6, 2)
    for k in range(3):
        box = robot.error_box(poses[k])
        np.testing.assert_allclose(m["fusion_box"][k], box, rtol=1e-6, atol=1e-12)
        assert m["fusion_measure"][k] == pytest.approx(np.prod(box[:, 1] - box[:, 0]), rel=1e-6)
    single = cdpm.workspace_map(robot, poses[0])
    assert single["fusion_box"].shape == (6, 2) and single["bounded"].shape == (3,)


def test_workspace_map_argument_errors() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    with pytest.raises(cdpm.ShapeError, match=r"poses: expected shape \(2,\) or \(N, 2\)"):
        cdpm.workspace_map(robot, np.zeros((3, 3)))
    with pytest.raises(cdpm.InvalidValueError, match=r"box_method"):
        cdpm.workspace_map(robot, [[0.5, -0.3]], box_method="simplex")


# --- statics ------------------------------------------------------------------------------

G = cdpm.STANDARD_GRAVITY


def numpy_wrench_matrix(robot: cdpm.Robot, pose: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """W (n x m) from the geometry: columns [f_i; (Q r_i) x f_i], f_i = -u_i/rho_i, restricted
    to the model's wrench components."""
    p, q = pose_to_pq(robot.model, pose)
    a, r = lift(robot.anchors), lift(robot.attachments)
    s = r @ q.T
    u = p + s - a
    f = -u / np.linalg.norm(u, axis=1)[:, None]
    full = np.vstack([f.T, np.cross(s, f).T])
    idx = {"planar_point": [0, 1], "planar_rigid": [0, 1, 5], "spatial_point": [0, 1, 2], "spatial_rigid": list(range(6))}[robot.model]
    return full[idx], idx


def numpy_applied(robot: cdpm.Robot, pose: np.ndarray, mass: float, com: np.ndarray, ext: np.ndarray) -> np.ndarray:
    _, q = pose_to_pq(robot.model, pose)
    planar = robot.model.startswith("planar")
    g = np.array([0, -G, 0]) if planar else np.array([0, 0, -G])
    force = mass * g
    moment = np.cross(q @ com, force)
    return np.concatenate([force, moment]) + ext


STATICS = [
    ("planar_point", np.array([0.5, -0.3]), 1.0, 0.0),
    ("planar_rigid", np.array([1.1, -0.8, 0.2]), 2.0, 1.0),
    ("spatial_point", np.array([1.5, 1.2, 1.0]), 3.0, 0.5),
    ("spatial_rigid", np.array([0.5, -0.4, 2.5, 0.1, -0.05, 0.2]), 100.0, 10.0),
]


def statics_robots() -> dict[str, cdpm.Robot]:
    """``robots()``, but a planar rigid robot whose cables do not cross (the crossed one of
    ``robots()`` has every cable's moment of one sign: no tensions >= 0 balance it) and
    whose platform is not homothetic to the anchor square (that would make every cable
    line meet in one point: a singular W)."""
    out = robots()
    out["planar_rigid"] = cdpm.Robot.planar(
        [[0, 0], [2, 0], [2, -2], [0, -2]], [[-0.2, 0.05], [0.2, 0.05], [0.2, -0.05], [-0.2, -0.05]]
    )
    return out


@pytest.mark.parametrize("model,pose,mass,t_min", STATICS, ids=[s[0] for s in STATICS])
def test_tensions_satisfy_equilibrium_and_limits(model: str, pose: np.ndarray, mass: float, t_min: float) -> None:
    robot = statics_robots()[model]
    rigid = model.endswith("rigid")
    com = np.array([0.02, -0.01, 0.03]) if rigid else np.zeros(3)
    ext = np.array([0.5, -0.3, 0.2, 0.05, -0.02, 0.01])
    if model.startswith("planar"):
        ext = ext * np.array([1, 1, 0, 0, 0, 1])
    if not rigid:
        ext[3:] = 0
    t = robot.tensions(pose, mass=mass, t_min=t_min, com=com if rigid else None, external=ext)
    assert t.shape == (robot.cables,)
    w, idx = numpy_wrench_matrix(robot, pose)
    b = numpy_applied(robot, pose, mass, com, ext)[idx]
    np.testing.assert_allclose(w @ t, -b, atol=1e-7 * max(1.0, mass * G))
    assert np.all(t >= t_min - 1e-9)
    assert robot.is_feasible(pose, mass=mass, t_min=t_min, com=com if rigid else None, external=ext)
    # an upper limit just above the largest tension still holds; it binds
    t_max = float(t.max()) * 1.001
    t2 = robot.tensions(pose, mass, t_min, t_max, com if rigid else None, ext)
    assert np.all(t2 <= t_max + 1e-9)
    np.testing.assert_allclose(w @ t2, -b, atol=1e-7 * max(1.0, mass * G))


def test_tensions_of_the_papers_robot_by_hand() -> None:
    # Symmetric pose: each cable carries m g / (2 sin angle) with sin = 0.3/sqrt(0.25+0.09).
    r = cdpm.Robot.planar_point(PAPER)
    t = r.tensions([0.5, -0.3], mass=1.0)
    np.testing.assert_allclose(t, G / (2 * 0.3 / math.hypot(0.5, 0.3)), rtol=1e-9)


def test_model_sized_external_wrench() -> None:
    r = statics_robots()["planar_rigid"]
    pose = np.array([1.1, -0.8, 0.2])
    np.testing.assert_allclose(
        r.tensions(pose, 2.0, 1.0, external=[0.5, -0.3, 0.01]),
        r.tensions(pose, 2.0, 1.0, external=[0.5, -0.3, 0, 0, 0, 0.01]),
        atol=1e-9,
    )


def test_crossed_cables_cannot_balance_a_moment() -> None:
    # robots()["planar_rigid"]: every cable's moment about P has the same sign.
    r = robots()["planar_rigid"]
    w, _ = numpy_wrench_matrix(r, np.array([1.0, -1.0, 0.0]))
    assert np.all(w[2] > 0)
    assert not r.is_feasible([1.0, -1.0, 0.0], mass=2.0)


def test_infeasible_pose_names_why() -> None:
    r = cdpm.Robot.planar_point(PAPER)
    with pytest.raises(cdpm.InfeasiblePoseError, match="below t_min") as e:
        r.tensions([0.5, 0.3], mass=1.0)  # above the anchors: cables would push
    assert e.value.reason == "below_minimum"
    assert isinstance(e.value, cdpm.CdpmError) and isinstance(e.value, ValueError)
    assert not r.is_feasible([0.5, 0.3], mass=1.0)
    with pytest.raises(cdpm.InfeasiblePoseError) as e:
        r.tensions([0.5, -0.3], mass=1.0, t_max=5.0)
    assert e.value.reason == "above_maximum"
    assert not r.is_feasible([0.5, -0.3], mass=1.0, t_max=5.0)
    # two cables of a spatial point cannot hold it off their plane... a side force in y:
    s = cdpm.Robot.spatial([[0, 0, 3], [4, 0, 3]])
    with pytest.raises(cdpm.InfeasiblePoseError) as e:
        s.tensions([2, 0, 1], mass=1.0, external=[0, 1.0, 0, 0, 0, 0])
    assert e.value.reason == "wrench_not_in_span"


def test_statics_argument_errors() -> None:
    r = cdpm.Robot.planar_point(PAPER)
    with pytest.raises(cdpm.InvalidValueError, match="mass"):
        r.tensions([0.5, -0.3], mass=-1.0)
    with pytest.raises(cdpm.ShapeError, match=r"external: expected shape \(2,\) or \(6,\)"):
        r.tensions([0.5, -0.3], mass=1.0, external=[1, 2, 3])
    with pytest.raises(cdpm.ShapeError, match=r"com: expected shape"):
        robots()["spatial_rigid"].tensions(np.zeros(6), mass=1.0, com=[1.0])
    with pytest.raises(cdpm.ShapeError, match=r"pose: expected shape \(2,\)"):
        r.is_feasible([0.5], mass=1.0)
    with pytest.raises(cdpm.InvalidValueError, match="tension limits"):
        r.tensions([0.5, -0.3], mass=1.0, t_min=5.0, t_max=1.0)


def test_cogiro_centre_is_feasible_with_positive_minimum() -> None:
    a8, r8 = cogiro_like()
    robot = cdpm.Robot.spatial(a8, r8)
    pose = np.array([0, 0, 2.5, 0, 0, 0])
    assert robot.is_feasible(pose, mass=200.0, t_min=50.0)
    t = robot.tensions(pose, mass=200.0, t_min=50.0)
    assert np.all(t >= 50.0 - 1e-9)


def test_per_cable_tension_limits_against_linprog() -> None:
    """A cable whose own t_max (robot file, or one value per cable) is below the least
    tension it can carry at a pose makes the pose infeasible, where the common pair allows
    it; just above, it is feasible and respected. The least tension is scipy's LP (HiGHS) on
    the independent structure matrix."""
    robot = statics_robots()["spatial_rigid"]
    pose, mass, t_min = STATICS[3][1], STATICS[3][2], STATICS[3][3]
    w, idx = numpy_wrench_matrix(robot, pose)
    b = numpy_applied(robot, pose, mass, np.zeros(3), np.zeros(6))[idx]
    m = robot.cables
    k = int(np.argmax(robot.tensions(pose, mass, t_min)))
    least = linprog(np.eye(m)[k], A_eq=w, b_eq=-b, bounds=[(t_min, None)] * m, method="highs")
    assert least.status == 0
    assert robot.is_feasible(pose, mass, t_min)
    for factor, feasible in [(0.95, False), (1.05, True)]:
        cap = factor * least.fun
        bounds = [(t_min, cap if i == k else None) for i in range(m)]
        ref = linprog(np.zeros(m), A_eq=w, b_eq=-b, bounds=bounds, method="highs")
        assert (ref.status == 0) == feasible, ref.message
        d = robot.to_dict()
        d["cable"][k]["t_max"] = cap
        in_file = cdpm.Robot.from_dict(d)
        per_cable = [math.inf] * m
        per_cable[k] = cap
        for r, t_max in [(in_file, math.inf), (robot, per_cable)]:
            assert r.is_feasible(pose, mass, t_min, t_max) == feasible
            if feasible:
                t = r.tensions(pose, mass, t_min, t_max)
                assert t[k] <= cap + 1e-9 and np.all(t >= t_min - 1e-9)
                np.testing.assert_allclose(w @ t, -b, atol=1e-7 * mass * G)
            else:
                with pytest.raises(cdpm.InfeasiblePoseError):
                    r.tensions(pose, mass, t_min, t_max)
    # Per-cable minima, and a wrong count.
    lows = [t_min] * m
    lows[k] = least.fun + 1.0
    t = robot.tensions(pose, mass, lows)
    assert t[k] >= least.fun + 1.0 - 1e-9
    with pytest.raises(cdpm.CdpmError, match="per-cable t_max"):
        robot.tensions(pose, mass, t_min, [1.0, 2.0])
