"""`Robot.estimate` against `scipy.optimize.least_squares` on the same weighted problem,
batch semantics (NaN = missing, warm starts, x0 per sample), covariance, closed forms,
round trips of the robot description, and GIL release."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares
from test_py_reference import (
    MODELS,
    PAPER,
    cogiro_like,
    inside_pose,
    pose_to_pq,
    reference_h,
    reference_weights,
    robots,
    wrap,
)

from conftest import assert_releases_gil

import cdpm


def noisy(robot: cdpm.Robot, truth: np.ndarray, rng: np.random.Generator, scale: float = 0.5):
    l, a = robot.measure(truth)
    return (
        l + rng.normal(0, scale * robot.sigma_length, l.shape),
        a + rng.normal(0, scale * robot.sigma_angle, a.shape),
    )


def stacked(robot: cdpm.Robot, l: np.ndarray, a: np.ndarray, method: str) -> np.ndarray:
    z = []
    planar = robot.model.startswith("planar")
    for i in range(robot.cables):
        if method in ("fusion", "lengths"):
            z.append(l[i])
        if method in ("fusion", "angles"):
            z.extend([a[i]] if planar else [a[i, 0], a[i, 1]])
    return np.array(z)


def scipy_solve(robot: cdpm.Robot, z: np.ndarray, x0: np.ndarray, method: str) -> np.ndarray:
    w = reference_weights(robot, method)
    angles_per_cable = 1 if robot.model.startswith("planar") else 2
    per_cable = ([False] if method != "angles" else []) + ([True] * angles_per_cable if method != "lengths" else [])
    is_angle = np.array(per_cable * robot.cables)

    def res(x: np.ndarray) -> np.ndarray:
        r = z - reference_h(robot, x, method)
        return w * np.where(is_angle, wrap(r), r)

    return least_squares(res, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15).x


def same_pose(model: str, a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    pa, qa = pose_to_pq(model, a)
    pb, qb = pose_to_pq(model, b)
    return bool(np.allclose(pa, pb, atol=tol) and np.allclose(qa, qb, atol=tol))


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("method", ["fusion", "lengths", "angles"])
@pytest.mark.parametrize("newton", [True, False])
def test_estimate_matches_scipy_least_squares(model: str, method: str, newton: bool) -> None:
    robot = robots()[model]
    rng = np.random.default_rng(10)
    for _ in range(5):
        truth = inside_pose(model, rng)
        l, a = noisy(robot, truth, rng)
        x0 = truth + rng.normal(0, 0.02, robot.dof)
        # Angles-only rigid bodies are weakly conditioned in orientation: with noise, plain
        # Gauss-Newton (newton=False) converges linearly, so give it room.
        est = robot.estimate(l, a, x0=x0, method=method, max_iter=2000, newton=newton)
        assert bool(est.converged), est.termination
        ref = scipy_solve(robot, stacked(robot, l, a, method), x0, method)
        assert same_pose(model, est.poses, ref, 1e-7), (est.poses, ref)
        # The reported cost is the weighted cost of eq. (19) at the estimate.
        r = stacked(robot, l, a, method) - reference_h(robot, est.poses, method)
        is_len = np.array([m == 0 for m in range(len(r))])  # not used: wrap only changes angles
        del is_len
        w = reference_weights(robot, method)
        assert np.isclose(float(est.cost), np.sum((w * r) ** 2), rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("model", MODELS)
def test_covariance_is_inverse_normal_matrix(model: str) -> None:
    robot = robots()[model]
    rng = np.random.default_rng(11)
    truth = inside_pose(model, rng)
    l, a = noisy(robot, truth, rng)
    est = robot.estimate(l, a, x0=truth)
    jac = robot.jacobian(est.poses)
    w2 = reference_weights(robot) ** 2
    cov = np.linalg.inv(jac.T @ (w2[:, None] * jac))
    assert np.allclose(est.covariance, cov, rtol=1e-6)


def test_paper_robot_defaults_and_batch_shapes() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    rng = np.random.default_rng(12)
    truth = np.column_stack([np.linspace(0.2, 0.8, 200), -0.5 + 0.2 * np.sin(np.linspace(0, 6, 200))])
    l, a = robot.measure(truth)
    est = robot.estimate(lengths=l, angles=a)  # default x0 = (0.5, -0.5), warm start
    assert est.poses.shape == (200, 2) and est.covariance.shape == (200, 2, 2)
    assert est.converged.dtype == np.bool_ and est.converged.all()
    assert est.iterations.shape == est.cost.shape == (200,)
    assert np.allclose(est.poses, truth, atol=1e-9)
    assert len(est) == 200 and est.termination[0] in ("step_tolerance", "cost_tolerance")
    assert est.errors == [None] * 200
    del rng


def test_nan_marks_missing_measurements() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    truth = np.array([[0.3, -0.6], [0.5, -0.4], [0.6, -0.7]])
    l, a = robot.measure(truth)
    l[1, 0] = np.nan  # one length missing: 3 measurements left for 2 DOF
    a[2, :] = np.nan  # both angles missing: lengths only
    est = robot.estimate(l, a, x0=[0.5, -0.5])
    assert est.converged.all()
    assert np.allclose(est.poses, truth, atol=1e-9)
    # Same as solving sample 2 by lengths only.
    only = robot.estimate(lengths=l[2], x0=est.poses[1], method="lengths")
    assert np.allclose(only.poses, est.poses[2])


def test_too_few_measurements_raise_with_sample_index_or_give_nan() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    l, a = robot.measure([[0.3, -0.6], [0.5, -0.4]])
    l[1] = np.nan
    a[1, 0] = np.nan
    with pytest.raises(cdpm.SolveError, match=r"sample 1") as e:
        robot.estimate(l, a)
    assert isinstance(e.value, ValueError) and isinstance(e.value, cdpm.CdpmError)
    est = robot.estimate(l, a, on_error="nan")
    assert np.isnan(est.poses[1]).all() and not est.converged[1] and est.converged[0]
    assert est.errors[0] is None and "measurements" in (est.errors[1] or "")
    assert est.termination[1] == "error"


def test_warm_start_and_per_sample_x0() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    truth = np.array([[0.3, -0.6], [0.31, -0.61], [0.32, -0.62]])
    l, a = robot.measure(truth)
    cold = robot.estimate(l, a, x0=truth, warm_start=False)
    # Each sample starts at its own exact solution: the residuals are at rounding level
    # already, so the solver stops before its first iteration.
    assert (cold.iterations == 0).all() and cold.converged.all() and np.allclose(cold.poses, truth)
    warm = robot.estimate(l, a, x0=[0.7, -1.0])
    assert warm.iterations[0] > warm.iterations[2]
    with pytest.raises(cdpm.ShapeError, match="x0"):
        robot.estimate(l, a, x0=np.zeros((2, 2)))


def test_sigma_override_changes_weights_not_the_robot() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    rng = np.random.default_rng(13)
    l, a = noisy(robot, np.array([0.4, -0.5]), rng, scale=3)
    base = robot.estimate(l, a)
    ang_heavy = robot.estimate(l, a, sigma_length=10.0)
    only_angles = robot.estimate(angles=a, method="angles")
    assert np.allclose(ang_heavy.poses, only_angles.poses, atol=1e-4)
    assert not np.allclose(base.poses, ang_heavy.poses, atol=1e-6)
    assert robot.sigma_length == cdpm.DEFAULT_SIGMA_LENGTH
    assert robot.with_sigmas(sigma_length=0.01).sigma_length == 0.01


def test_options_are_passed() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    l, a = robot.measure([0.3, -0.6])
    one = robot.estimate(l, a, x0=[0.8, -1.5], max_iter=1)
    assert int(one.iterations) == 1 and not bool(one.converged)
    assert one.termination == ["max_iterations"]
    loose = robot.estimate(l, a, x0=[0.8, -1.5], tol=1e-2, cost_tol=1e-2)
    tight = robot.estimate(l, a, x0=[0.8, -1.5])
    assert loose.iterations <= tight.iterations
    # newton=False is plain Gauss-Newton: the same optimum, more iterations where the
    # residuals slow it down (angles only, noise at sigma, 8 cables: 6 against 68).
    big = robots()["spatial_rigid"]
    rng = np.random.default_rng(3)
    truth = inside_pose("spatial_rigid", rng)
    l, a = noisy(big, truth, rng, scale=1.0)
    x0 = truth + 0.02
    n = big.estimate(l, a, x0=x0, method="angles")
    g = big.estimate(l, a, x0=x0, method="angles", newton=False, max_iter=500)
    assert bool(n.converged) and bool(g.converged)
    assert same_pose(big.model, n.poses, g.poses, 1e-7)
    assert int(n.iterations) < int(g.iterations), (n.iterations, g.iterations)


def test_closed_forms() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    truth = np.array([[0.3, -0.6], [0.5, -0.4], [0.9, -1.2]])
    l, a = robot.measure(truth)
    assert np.allclose(robot.closed_form(lengths=l), truth)
    assert np.allclose(robot.closed_form(angles=a), truth)
    assert np.allclose(robot.closed_form(lengths=l[0]), truth[0])
    # The branch above the anchors, chosen by a prior.
    assert np.allclose(robot.closed_form(lengths=l[0], prior=[0.3, 0.6]), [0.3, 0.6])
    l[1, 0] = np.nan  # falls back to the angles of that sample
    assert np.allclose(robot.closed_form(lengths=l, angles=a), truth)
    with pytest.raises(cdpm.SolveError, match=r"sample 0"):
        robot.closed_form(lengths=[[0.1, 0.1], [0.5, 0.6]])
    out = robot.closed_form(lengths=[[0.1, 0.1], [0.5, 0.6]], on_error="nan")
    assert np.isnan(out[0]).all() and np.isfinite(out[1]).all()


@settings(max_examples=40, deadline=None)
@given(st.floats(0.1, 0.9), st.floats(-1.5, -0.1), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
def test_hypothesis_planar_round_trip(x: float, y: float, dx: float, dy: float) -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    l, a = robot.measure([x, y])
    est = robot.estimate(l, a, x0=[x + dx, y + dy])
    assert bool(est.converged) and np.allclose(est.poses, [x, y], atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_hypothesis_6dof_round_trip(seed: int) -> None:
    a, r = cogiro_like()
    robot = cdpm.Robot.spatial(a, r)
    rng = np.random.default_rng(seed)
    truth = inside_pose("spatial_rigid", rng)
    l, ang = robot.measure(truth)
    x0 = truth + rng.normal(0, 0.05, 6)
    for method in ("fusion", "lengths", "angles"):
        est = robot.estimate(l, ang, x0=x0, method=method)
        assert bool(est.converged) and same_pose("spatial_rigid", est.poses, truth, 1e-8)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-9, 9), st.floats(-9, 9), st.floats(-9, 9)), min_size=2, max_size=16, unique=True),
    st.floats(1e-4, 1), st.floats(1e-4, 1), st.booleans(),
)
def test_hypothesis_description_round_trips(anchors: list, sl: float, sa: float, rigid: bool) -> None:
    i = np.arange(len(anchors))
    # Attachments not on one line: a platform hung at collinear points cannot show its
    # rotation about that line, and such a robot is refused at construction.
    att = 0.25 * np.stack([i, i % 2, (i // 2) % 2], axis=1) if rigid else None
    if rigid and len(anchors) < 3:
        with pytest.raises(cdpm.RobotError, match="no estimator can determine the pose"):
            cdpm.Robot.spatial(anchors, att, sigma_length=sl, sigma_angle=sa)
        return
    robot = cdpm.Robot.spatial(anchors, att, sigma_length=sl, sigma_angle=sa, name="h")
    assert cdpm.Robot.from_dict(robot.to_dict()) == robot
    assert cdpm.Robot.from_toml_str(robot.to_toml_str()) == robot
    assert pickle.loads(pickle.dumps(robot)) == robot
    assert robot.model == ("spatial_rigid" if rigid else "spatial_point")


def test_toml_file_round_trip_and_cli_format(tmp_path: Path) -> None:
    frames = np.array([np.eye(3), np.diag([1.0, -1, -1])])
    robot = cdpm.Robot.planar_point(PAPER, anchor_frames=frames @ np.diag([1.0, 1, 1]))  # custom frames
    path = tmp_path / "robot.toml"
    robot.to_toml(path)
    back = cdpm.Robot.from_toml(str(path))
    assert back == robot and np.allclose(back.anchor_frames, frames)
    text = """
model = "planar_point"
sigma_length = 0.01
[[cable]]
anchor = [0.0, 0.0]
[[cable]]
anchor = [1.0, 0.0]
sensors = ["length"]
"""
    r = cdpm.Robot.from_toml_str(text)
    assert r.sigma_length == 0.01 and r.jacobian([0.5, -0.5]).shape == (3, 2)
    d = r.to_dict()
    d["cable"][0]["anchor"] = np.array([0.0, 0.0])  # numpy values are accepted
    assert cdpm.Robot.from_dict(d) == r


def test_planar_rigid_and_spatial_point_constructors() -> None:
    r = cdpm.Robot.planar([[0, 0], [1, 0], [1, -1]], [[0, 0.1], [0.1, 0], [0, -0.1]])
    assert (r.model, r.dof, r.cables) == ("planar_rigid", 3, 3)
    assert r.angles([0.5, -0.5, 0.1]).shape == (3,)
    s = cdpm.Robot.spatial([[0, 0, 1], [1, 0, 1], [0, 1, 1]])
    assert (s.model, s.dof) == ("spatial_point", 3)
    assert s.angles([[0.3, 0.3, 0], [0.2, 0.2, 0]]).shape == (2, 3, 2)
    assert "spatial_point" in repr(s)


def test_batch_releases_the_gil() -> None:
    a, r = cogiro_like()
    robot = cdpm.Robot.spatial(a, r)
    n = 3000
    truth = np.tile(inside_pose("spatial_rigid", np.random.default_rng(0)), (n, 1))
    l, ang = robot.measure(truth)
    x0 = truth + 0.05  # every sample solved from a perturbed start: several iterations
    assert_releases_gil(lambda: robot.estimate(l, ang, x0=x0, warm_start=False))
