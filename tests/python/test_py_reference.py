"""An independent NumPy implementation of docs/conventions.md (kinematics, default anchor frames,
rotation vectors) and the tests that the compiled library matches it. Other
``test_py_*`` files import the helpers from here."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cdpm

# --- the robots used across the Python tests ---------------------------------------------

PAPER = [[0.0, 0.0], [1.0, 0.0]]


def cogiro_like() -> tuple[np.ndarray, np.ndarray]:
    """8 cables: anchors on the top corners of a 15 x 11 x 5.5 m box (two per corner
    pillar, 0.4 m apart), attachments on the corners of a 1 m cube (CoGiRo-like)."""
    anchors, attach = [], []
    for sx, sy in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
        anchors.append([sx * 7.5, sy * 5.5 - sy * 0.4, 5.5])
        anchors.append([sx * 7.5 - sx * 0.4, sy * 5.5, 5.5])
        attach.append([sx * 0.5, -sy * 0.5, 0.5])
        attach.append([-sx * 0.5, sy * 0.5, -0.5])
    return np.array(anchors), np.array(attach)


def robots() -> dict[str, cdpm.Robot]:
    a8, r8 = cogiro_like()
    return {
        "planar_point": cdpm.Robot.planar_point(PAPER),
        "planar_rigid": cdpm.Robot.planar(
            [[0, 0], [2, 0], [2, -2], [0, -2]], [[0.1, 0.1], [0.1, -0.1], [-0.1, -0.1], [-0.1, 0.1]]
        ),
        "spatial_point": cdpm.Robot.spatial([[0, 0, 3], [4, 0, 3], [4, 3, 3], [0, 3, 3]]),
        "spatial_rigid": cdpm.Robot.spatial(a8, r8),
    }


def inside_pose(model: str, rng: np.random.Generator) -> np.ndarray:
    """A random pose well inside the workspace of ``robots()[model]``."""
    if model == "planar_point":
        return np.array([rng.uniform(0.2, 0.8), rng.uniform(-1.0, -0.2)])
    if model == "planar_rigid":
        return np.array([rng.uniform(0.6, 1.4), rng.uniform(-1.4, -0.6), rng.uniform(-0.3, 0.3)])
    if model == "spatial_point":
        return np.array([rng.uniform(1, 3), rng.uniform(0.8, 2.2), rng.uniform(0, 2)])
    p = [rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(1.5, 3.5)]
    return np.concatenate([p, rng.uniform(-0.25, 0.25, 3)])


# --- docs/conventions.md in NumPy ------------------------------------------------------------------------


def rotvec_to_matrix(r: np.ndarray) -> np.ndarray:
    """Rodrigues' formula."""
    th = float(np.linalg.norm(r))
    k = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    if th < 1e-12:
        return np.eye(3) + k
    k = k / th
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k


def lift(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, float)
    if points.shape[1] == 2:
        return np.column_stack([points, np.zeros(len(points))])
    return points


def default_frames(anchors: np.ndarray, planar: bool) -> np.ndarray:
    """conventions: z down (-Y planar, -Z spatial), x horizontal toward the anchors' centroid."""
    a = lift(anchors)
    down = np.array([0, -1.0, 0]) if planar else np.array([0, 0, -1.0])
    c = a.mean(axis=0)
    scale = np.max(np.linalg.norm(a - c, axis=1))
    out = []
    for ai in a:
        h = (c - ai) - down * np.dot(down, c - ai)
        n = np.linalg.norm(h)
        x = h / n if n > 1e-9 * scale else np.array([1.0, 0, 0])
        out.append(np.column_stack([x, np.cross(down, x), down]))
    return np.array(out)


def pose_to_pq(model: str, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, float)
    if model == "planar_point":
        return np.array([x[0], x[1], 0.0]), np.eye(3)
    if model == "spatial_point":
        return x[:3].copy(), np.eye(3)
    if model == "planar_rigid":
        return np.array([x[0], x[1], 0.0]), rotvec_to_matrix(np.array([0, 0, x[2]]))
    return x[:3].copy(), rotvec_to_matrix(x[3:6])


def reference_measure(robot: cdpm.Robot, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rho, theta, phi) of eqs. (1), (6), (8) at one pose."""
    p, q = pose_to_pq(robot.model, x)
    a, r = lift(robot.anchors), lift(robot.attachments)
    frames = robot.anchor_frames
    u = p + r @ q.T - a
    rho = np.linalg.norm(u, axis=1)
    ua = np.einsum("kji,kj->ki", frames, u)  # Q_Ai^T u_i
    theta = np.arctan2(ua[:, 1], ua[:, 2])
    phi = np.arctan2(ua[:, 0], ua[:, 2])
    return rho, theta, phi


def reference_h(robot: cdpm.Robot, x: np.ndarray, method: str = "fusion") -> np.ndarray:
    """The stacked measurement vector in the order of ``robot.jacobian`` rows (cable by
    cable: length, theta, phi — the sensors the robot has and the method uses)."""
    rho, theta, phi = reference_measure(robot, x)
    planar = robot.model.startswith("planar")
    out = []
    for i in range(robot.cables):
        if method in ("fusion", "lengths"):
            out.append(rho[i])
        if method in ("fusion", "angles"):
            if not planar:
                out.append(theta[i])
            out.append(phi[i])
    return np.array(out)


def reference_weights(robot: cdpm.Robot, method: str = "fusion") -> np.ndarray:
    planar = robot.model.startswith("planar")
    w = []
    for _ in range(robot.cables):
        if method in ("fusion", "lengths"):
            w.append(1 / robot.sigma_length)
        if method in ("fusion", "angles"):
            w.extend([1 / robot.sigma_angle] * (1 if planar else 2))
    return np.array(w)


def wrap(a: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(a), np.cos(a))


def twist_fd_jacobian(robot: cdpm.Robot, x: np.ndarray, method: str = "fusion", h: float = 1e-6) -> np.ndarray:
    """dh/dt by central differences; orientation perturbed on the manifold, in F."""
    x = np.asarray(x, float)
    cols = []
    for j in range(robot.dof):
        xs = []
        for s in (+h, -h):
            xp = x.copy()
            if robot.model == "spatial_rigid" and j >= 3:
                dw = np.zeros(3)
                dw[j - 3] = s
                q = rotvec_to_matrix(dw) @ rotvec_to_matrix(x[3:])
                xp[3:] = matrix_to_rotvec(q)
            else:
                xp[j] += s
            xs.append(reference_h(robot, xp, method))
        d = xs[0] - xs[1]
        cols.append(d / (2 * h))
    return np.column_stack(cols)


def matrix_to_rotvec(q: np.ndarray) -> np.ndarray:
    c = np.clip((np.trace(q) - 1) / 2, -1, 1)
    th = np.arccos(c)
    v = np.array([q[2, 1] - q[1, 2], q[0, 2] - q[2, 0], q[1, 0] - q[0, 1]])
    if th < 1e-9:
        return v / 2
    return v * th / (2 * np.sin(th))


# --- tests --------------------------------------------------------------------------------

MODELS = ["planar_point", "planar_rigid", "spatial_point", "spatial_rigid"]


def test_paper_frames_are_eq_24() -> None:
    r = cdpm.Robot.planar_point(PAPER)
    f = r.anchor_frames
    assert np.allclose(f[0][:, 0], [1, 0, 0]) and np.allclose(f[1][:, 0], [-1, 0, 0])
    assert np.allclose(f[:, :, 2], [[0, -1, 0]] * 2)
    x, y = 0.3, -0.7
    phi = r.angles([x, y])
    assert np.allclose(phi, [np.arctan(x / -y), np.arctan((1 - x) / -y)])


@pytest.mark.parametrize("model", MODELS)
def test_default_frames_match_spec(model: str) -> None:
    r = robots()[model]
    assert np.allclose(r.anchor_frames, default_frames(r.anchors, model.startswith("planar")), atol=1e-12)


@pytest.mark.parametrize("model", MODELS)
def test_lengths_and_angles_match_numpy(model: str) -> None:
    r = robots()[model]
    rng = np.random.default_rng(1)
    poses = np.array([inside_pose(model, rng) for _ in range(50)])
    rho, theta, phi = zip(*(reference_measure(r, x) for x in poses))
    assert np.allclose(r.lengths(poses), np.array(rho), atol=1e-12)
    ang = r.angles(poses)
    if model.startswith("planar"):
        assert ang.shape == (50, r.cables)
        assert np.allclose(wrap(ang - np.array(phi)), 0, atol=1e-12)
    else:
        assert ang.shape == (50, r.cables, 2)
        assert np.allclose(wrap(ang[..., 0] - np.array(theta)), 0, atol=1e-12)
        assert np.allclose(wrap(ang[..., 1] - np.array(phi)), 0, atol=1e-12)
    # A single pose drops the batch axis.
    assert r.lengths(poses[0]).shape == (r.cables,)
    l1, a1 = r.measure(poses[0])
    assert np.allclose(l1, r.lengths(poses)[0]) and np.allclose(a1, ang[0])


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("method", ["fusion", "lengths", "angles"])
def test_jacobian_matches_finite_differences(model: str, method: str) -> None:
    r = robots()[model]
    x = inside_pose(model, np.random.default_rng(2))
    a = r.jacobian(x, method=method)
    fd = twist_fd_jacobian(r, x, method)
    assert a.shape == fd.shape == (len(reference_h(r, x, method)), r.dof)
    assert np.allclose(a, fd, atol=1e-6 * max(1, np.abs(fd).max()))


def test_euler_rate_map_matches_numpy() -> None:
    rng = np.random.default_rng(3)
    for e in rng.uniform(-1.2, 1.2, (20, 3)):
        # omega = S(e) e_dot: differentiate R(e) = Rz Ry Rx numerically.
        def rot(e: np.ndarray) -> np.ndarray:
            rz = rotvec_to_matrix(np.array([0, 0, e[0]]))
            ry = rotvec_to_matrix(np.array([0, e[1], 0]))
            rx = rotvec_to_matrix(np.array([e[2], 0, 0]))
            return rz @ ry @ rx

        s = np.zeros((3, 3))
        for j in range(3):
            d = np.zeros(3)
            d[j] = 1e-6
            w = (rot(e + d) - rot(e - d)) / 2e-6 @ rot(e).T
            s[:, j] = [w[2, 1], w[0, 2], w[1, 0]]
        assert np.allclose(cdpm.euler_rate_map(e), s, atol=1e-7)
    assert cdpm.euler_rate_map(rng.uniform(size=(5, 3))).shape == (5, 3, 3)


coord = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(coord, coord), min_size=2, max_size=6, unique=True),
    st.tuples(st.floats(-3, 3), st.floats(-8, -6)),
)
def test_hypothesis_planar_point_measure_matches_numpy(anchors: list, pose: tuple) -> None:
    r = cdpm.Robot.planar_point(anchors)
    rho, _, phi = reference_measure(r, np.array(pose))
    assert np.allclose(r.lengths(pose), rho, atol=1e-12)
    assert np.allclose(wrap(r.angles(pose) - phi), 0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.floats(-3, 3), st.floats(-2, 2), st.floats(1.5, 3.5), st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
def test_hypothesis_spatial_rigid_measure_matches_numpy(x: float, y: float, z: float, rv: list) -> None:
    a, att = cogiro_like()
    r = cdpm.Robot.spatial(a, att)
    pose = np.array([x, y, z, *rv])
    rho, theta, phi = reference_measure(r, pose)
    l, ang = r.measure(pose)
    assert np.allclose(l, rho, atol=1e-11)
    assert np.allclose(wrap(ang[:, 0] - theta), 0, atol=1e-11)
    assert np.allclose(wrap(ang[:, 1] - phi), 0, atol=1e-11)
