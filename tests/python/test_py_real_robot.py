"""A real cable robot through the Python API: 4 cables for 6 DOF, 3 cm swivel pulleys and a
platform AHRS (docs/real-robots.md), with the errors of a built one (lengths 1 mm, swivel
encoders 0.1°, attitude 0.5°, constant length-encoder offsets known from calibration).

Point-anchor against pulley-aware fusion, with and without the attitude, scored against the
simulation's truth; the error the sensors' σ predict comes from a finite-difference Jacobian
of the measurement model at the true poses, not from the estimator. Also: the pulley length
against the closed form of the swivel-pulley literature, `pulley_radius=0` against no
pulleys, the platform sensors' arguments, results and errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from conftest import assert_releases_gil

import cdpm

DEG = math.pi / 180
ANCHORS = np.array(
    [[-1.05, -1.15, 1.8], [1.05, -1.15, 1.8], [1.05, 1.15, 1.8], [-1.05, 1.15, 1.8]]
)
ATTACHMENTS = np.array(
    [[-0.075, -0.075, 0.0], [0.075, -0.075, 0.0], [0.075, 0.075, 0.0], [-0.075, 0.075, 0.0]]
)
SIGMA_LENGTH, SIGMA_SWIVEL, SIGMA_ATTITUDE = 1e-3, 0.1 * DEG, 0.5 * DEG
ENCODER_OFFSETS = np.array([0.412, -0.137, 0.905, 0.268])


def four_cables(radius: float | None, offsets: np.ndarray | None = None) -> cdpm.Robot:
    """The robot with pulleys of `radius` (None: point anchors) and length-encoder offsets."""
    r = cdpm.Robot.spatial(
        ANCHORS, ATTACHMENTS, sigma_length=SIGMA_LENGTH, sigma_angle=SIGMA_SWIVEL,
        pulley_radius=radius,
    )
    if offsets is None:
        return r
    d = r.to_dict()
    for c, o in zip(d["cable"], offsets):
        c["length_offset"] = float(o)
    return cdpm.Robot.from_dict(d)


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    """Poses over the workspace: ±0.6 m horizontally, 0.3–1.2 m high, tilts up to 5°, turns up
    to 10°."""
    p = np.column_stack(
        [rng.uniform(-0.6, 0.6, n), rng.uniform(-0.6, 0.6, n), rng.uniform(0.3, 1.2, n)]
    )
    w = np.column_stack(
        [rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-10, 10, n)]
    ) * DEG
    return np.column_stack([p, w])


def moved(poses: np.ndarray, dp: np.ndarray, dw: np.ndarray) -> np.ndarray:
    """Poses moved by `dp` and turned by `dw` in F (the twist coordinates)."""
    q = (Rotation.from_rotvec(dw) * Rotation.from_rotvec(poses[..., 3:])).as_rotvec()
    return np.concatenate([poses[..., :3] + dp, q], axis=-1)


def predicted_errors(robot: cdpm.Robot, truth: np.ndarray, attitude: bool) -> tuple[float, float]:
    """Root mean traces of the position and rotation blocks of (AᵀW²A)⁻¹ at the true poses,
    A by central differences of `robot.measure` (lengths, swivel angles) and of the attitude
    residual log(R_mᵀ Q) in the twist coordinates."""
    n, h = len(truth), 1e-6
    rows = []
    for j in range(6):
        d = np.zeros((n, 6))
        d[:, j] = h
        plus, minus = moved(truth, d[:, :3], d[:, 3:]), moved(truth, -d[:, :3], -d[:, 3:])
        (lp, ap), (lm, am) = robot.measure(plus), robot.measure(minus)
        col = [(lp - lm) / (2 * h) / SIGMA_LENGTH, (ap[..., 0] - am[..., 0]) / (2 * h) / SIGMA_SWIVEL]
        if attitude:
            q = Rotation.from_rotvec(truth[:, 3:])
            e = lambda x: (q.inv() * Rotation.from_rotvec(x[:, 3:])).as_rotvec()  # noqa: E731
            col.append((e(plus) - e(minus)) / (2 * h) / SIGMA_ATTITUDE)
        rows.append(np.concatenate(col, axis=1))
    a = np.stack(rows, axis=2)  # (n, rows, 6)
    cov = np.linalg.inv(np.einsum("nri,nrj->nij", a, a))
    tr = np.einsum("nii->ni", cov)
    return math.sqrt(tr[:, :3].sum(1).mean()), math.sqrt(tr[:, 3:].sum(1).mean())


def test_pulley_aware_fusion_with_attitude_is_best_and_as_predicted() -> None:
    rng = np.random.default_rng(20261220)
    n = 400
    truth = random_poses(rng, n)
    pulleys = four_cables(0.03)
    lengths, angles = pulleys.measure(truth)
    point_lengths, _ = four_cables(None).measure(truth)
    # What an offset calibration of the point-anchor model absorbs: its mean length error.
    model_error = (lengths - point_lengths).mean(axis=0)
    raw_lengths = lengths + ENCODER_OFFSETS + rng.normal(0, SIGMA_LENGTH, lengths.shape)
    swivel = angles.copy()
    swivel[..., 0] += rng.normal(0, SIGMA_SWIVEL, n * 4).reshape(n, 4)
    swivel[..., 1] = np.nan  # a swivel encoder only: no φ
    noise = Rotation.from_rotvec(rng.normal(0, SIGMA_ATTITUDE, (n, 3)))
    attitude = (Rotation.from_rotvec(truth[:, 3:]) * noise).as_rotvec()
    # A warm start one control period away: 5 mm and 0.5° off the truth.
    x0 = moved(truth, np.array([0.005, -0.003, 0.004]), np.array([0.5, -0.3, 0.4]) * DEG)

    cases = {
        "point anchors": four_cables(None, ENCODER_OFFSETS + model_error),
        "pulley-aware": four_cables(0.03, ENCODER_OFFSETS),
    }
    results = {}
    for name, robot in cases.items():
        for with_attitude in (False, True):
            est = robot.estimate(
                raw_lengths, swivel, attitude=attitude if with_attitude else None,
                x0=x0, warm_start=False,
            )
            assert est.converged.all()
            pos = np.linalg.norm(est.poses[:, :3] - truth[:, :3], axis=1)
            rot = (
                Rotation.from_rotvec(est.poses[:, 3:]).inv() * Rotation.from_rotvec(truth[:, 3:])
            ).magnitude()
            results[name, with_attitude] = (
                math.sqrt(np.mean(pos**2)), math.sqrt(np.mean(rot**2)), est,
            )
    best_p, best_o, best = results["pulley-aware", True]
    for key, (p, o, _) in results.items():
        if key != ("pulley-aware", True):
            assert best_p < p, (key, best_p, p)
            assert best_o < o, (key, best_o, o)
    # The error the sensors' σ predict at the truth, independently of the estimator.
    pp, po = predicted_errors(pulleys, truth, attitude=True)
    assert pp / 1.5 <= best_p <= 1.5 * pp, (best_p, pp)
    assert po / 1.5 <= best_o <= 1.5 * po, (best_o, po)
    # Without the attitude, 4 cables leave the orientation several times less certain.
    _, po_without = predicted_errors(pulleys, truth, attitude=False)
    assert po_without > 1.5 * po
    # The attitude residuals are N(0, 1)-like at the estimate (3 rows each, 6 dof fitted
    # over 11 rows: their mean square lies below 1).
    r = best.attitude_residuals
    assert r.shape == (n, 3) and np.isfinite(r).all()
    assert 0.2 < np.mean(r**2) < 1.2
    assert np.isnan(best.tilt_residuals).all() and best.tilt_residuals.shape == (n, 2)
    assert np.isnan(results["pulley-aware", False][2].attitude_residuals).all()


def test_lengths_only_on_four_cables_is_refused_and_attitude_makes_it_solvable() -> None:
    robot = four_cables(0.03)
    truth = np.array([0.1, -0.2, 0.8, 0.02, -0.03, 0.1])
    lengths, _ = robot.measure(truth)
    with pytest.raises(cdpm.SolveError, match="4 measurements"):
        robot.estimate(lengths, method="lengths", x0=truth)
    att = truth[3:]
    x0 = moved(truth, np.array([0.01, 0.01, 0.0]), np.array([0.0, 0.01, 0.0]))
    est = robot.estimate(lengths, attitude=att, method="lengths", x0=x0)
    assert est.converged and np.allclose(est.poses, truth, atol=1e-8)
    assert est.attitude_residuals.shape == (3,)


def test_measure_returns_the_platform_readings_of_a_robot_with_those_sensors() -> None:
    plain = four_cables(0.03)
    assert not plain.has_attitude and not plain.has_tilt
    assert len(plain.measure(np.zeros(6) + [0, 0, 0.8, 0, 0, 0])) == 2
    d = plain.to_dict()
    d["attitude"] = {"sigma": SIGMA_ATTITUDE}
    d["tilt"] = {"sigma": [0.002, 0.003]}
    robot = cdpm.Robot.from_dict(d)
    assert robot.has_attitude and robot.has_tilt
    truth = random_poses(np.random.default_rng(3), 5)
    lengths, angles, attitude, tilt = robot.measure(truth)
    q = Rotation.from_rotvec(truth[:, 3:])
    np.testing.assert_allclose(attitude, q.as_rotvec(), atol=1e-12)
    # Roll and pitch of the z–y–x Euler angles (scipy's "ZYX": yaw, pitch, roll).
    ypr = q.as_euler("ZYX")
    np.testing.assert_allclose(tilt, ypr[:, [2, 1]], atol=1e-12)
    # What measure returns, estimate takes back: the truth, exactly.
    est = robot.estimate(lengths, angles, attitude=attitude, tilt=tilt, x0=truth)
    np.testing.assert_allclose(est.poses, truth, atol=1e-9)
    assert np.abs(est.tilt_residuals).max() < 1e-6
    # One sample: the leading axis is dropped, as for lengths and angles.
    one = robot.measure(truth[0])
    assert one[2].shape == (3,) and one[3].shape == (2,)
    only_tilt = dict(d)
    del only_tilt["attitude"]
    m = cdpm.Robot.from_dict(only_tilt).measure(truth)
    assert np.isnan(m[2]).all() and m[2].shape == (5, 3) and m[3].shape == (5, 2)
    # … and they go back into estimate as they are: the NaN attitude is missing.
    est = cdpm.Robot.from_dict(only_tilt).estimate(m[0], m[1], attitude=m[2], tilt=m[3], x0=truth)
    np.testing.assert_allclose(est.poses, truth, atol=1e-9)
    assert np.isnan(est.attitude_residuals).all()


def test_platform_arguments_are_validated() -> None:
    robot = four_cables(0.03)
    truth = np.array([[0.1, 0.0, 0.8, 0.0, 0.0, 0.0]] * 2)
    lengths, angles = robot.measure(truth)
    with pytest.raises(cdpm.ShapeError, match="attitude"):
        robot.estimate(lengths, angles, attitude=np.zeros((3, 3)))
    with pytest.raises(cdpm.ShapeError, match="tilt"):
        robot.estimate(lengths, angles, tilt=np.zeros((2, 3)))
    with pytest.raises(cdpm.InvalidValueError, match="attitude"):
        robot.estimate(lengths, angles, attitude=np.full((2, 3), np.inf))
    for bad in (0.0, -1.0, np.nan, [0.01, 0.01]):
        with pytest.raises(ValueError, match="sigma_attitude"):
            robot.estimate(lengths, angles, attitude=truth[:, 3:], sigma_attitude=bad)
    with pytest.raises(ValueError, match="sigma_tilt"):
        robot.estimate(lengths, angles, sigma_tilt=[1e-3, 1e-3, 1e-3])
    # NaN: a missing reading, sample by sample.
    att = truth[:, 3:].copy()
    att[1, 0] = np.nan
    est = robot.estimate(lengths, angles, attitude=att)
    assert np.isfinite(est.attitude_residuals[0]).all() and np.isnan(est.attitude_residuals[1]).all()
    # A keyword σ replaces the default: an attitude 0.6° off the cables' pose pulls the
    # estimate less with a wider σ.
    off = truth[:, 3:] + [0.0, 0.0, 0.01]
    pulls = [
        robot.estimate(lengths, angles, attitude=off, sigma_attitude=s).poses[:, 5] - truth[:, 5]
        for s in (SIGMA_ATTITUDE, [SIGMA_ATTITUDE, SIGMA_ATTITUDE, 4 * SIGMA_ATTITUDE])
    ]
    assert np.all(pulls[1] < 0.5 * pulls[0]) and np.all(pulls[1] > 0)

    paper = cdpm.Robot.planar_point([[0.0, 0.0], [1.0, 0.0]])
    l, a = paper.measure([0.4, -0.5])
    for kw in ({"attitude": [0.0, 0.0, 0.0]}, {"tilt": [0.0, 0.0]}, {"sigma_attitude": 0.01}):
        with pytest.raises(cdpm.InvalidValueError, match="spatial_rigid"):
            paper.estimate(l, a, **kw)
        with pytest.raises(cdpm.InvalidValueError, match="spatial_rigid"):
            paper.filter(l, a, times=[0.0], **kw)
    point = cdpm.Robot.spatial(ANCHORS)
    with pytest.raises(cdpm.InvalidValueError, match="spatial_point"):
        point.estimate(*point.measure([0.0, 0.0, 0.8]), attitude=[0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    "radius, error, match",
    [
        (-0.01, cdpm.InvalidValueError, r"pulley_radius\[0\]"),
        (np.nan, cdpm.InvalidValueError, r"pulley_radius\[0\]"),
        ([0.03, 0.03, np.inf, 0.03], cdpm.InvalidValueError, r"pulley_radius\[2\]"),
        ([0.03, 0.03], cdpm.ShapeError, r"pulley_radius"),
        ("wide", cdpm.ShapeError, r"pulley_radius"),
    ],
)
def test_pulley_radius_is_validated(radius, error, match) -> None:
    with pytest.raises(error, match=match):
        cdpm.Robot.spatial(ANCHORS, ATTACHMENTS, pulley_radius=radius)


def test_pulley_radius_per_cable_round_trips() -> None:
    r = [0.03, 0.02, 0.0, 0.05]
    robot = cdpm.Robot.spatial(ANCHORS, ATTACHMENTS, pulley_radius=r)
    np.testing.assert_array_equal(robot.pulley_radius, r)
    assert cdpm.Robot.from_toml_str(robot.to_toml_str()) == robot
    np.testing.assert_array_equal(four_cables(None).pulley_radius, 0.0)


def test_filter_and_smooth_take_attitude() -> None:
    robot = four_cables(0.03)
    rng = np.random.default_rng(11)
    t = np.arange(30) * 0.02
    truth = np.column_stack([0.2 * t, 0 * t, 0.8 + 0 * t, 0 * t, 0 * t, 0.05 + 0 * t])
    lengths, angles = robot.measure(truth)
    lengths = lengths + rng.normal(0, SIGMA_LENGTH, lengths.shape)
    angles = angles + rng.normal(0, SIGMA_SWIVEL, angles.shape)
    att = (Rotation.from_rotvec(truth[:, 3:]) * Rotation.from_rotvec(
        rng.normal(0, SIGMA_ATTITUDE, (30, 3)))).as_rotvec()
    without = robot.filter(lengths, angles, times=t, x0=truth[0])
    for run in (robot.filter, robot.smooth):
        out = run(lengths, angles, times=t, attitude=att, x0=truth[0])
        assert out["rejected_attitude"].shape == (30,) and out["rejected_tilt"].shape == (30,)
        assert not out["rejected_tilt"].any()
        assert out["poses"].shape == (30, 6)
    rejected = int(out["rejected_attitude"].sum())
    assert out["used"].sum() - without["used"].sum() == 3 * (30 - rejected)


def test_estimate_with_attitude_releases_the_gil() -> None:
    robot = four_cables(0.03)
    truth = random_poses(np.random.default_rng(5), 4000)
    lengths, angles = robot.measure(truth)
    assert_releases_gil(
        lambda: robot.estimate(lengths, angles, attitude=truth[:, 3:], x0=truth, warm_start=False)
    )


def pott_length(robot: cdpm.Robot, pose: np.ndarray, r: float) -> np.ndarray:
    """The swivel-pulley length `ρ = r(π − ψ) + L` of Pott (Cable-Driven Parallel Robots,
    2018), `ψ = acos(e·(B − C)/|B − C|) + acos(r/|B − C|)`, in each anchor frame."""
    q = Rotation.from_rotvec(pose[3:])
    out = []
    for a, f, att in zip(robot.anchors, robot.anchor_frames, robot.attachments):
        v = f.T @ (pose[:3] + q.apply(att) - a)
        e = np.array([0.0, v[1], v[2]]) / math.hypot(v[1], v[2])
        bc = v - r * e
        d = np.linalg.norm(bc)
        psi = math.acos(e @ bc / d) + math.acos(r / d)
        out.append(r * (math.pi - psi) + math.sqrt(d * d - r * r))
    return np.array(out)


pose_strategy = st.tuples(
    st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(0.3, 1.2),
    st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.floats(-0.2, 0.2),
).map(np.array)


@settings(max_examples=40, deadline=None)
@given(pose=pose_strategy, r=st.floats(0.001, 0.1))
def test_pulley_lengths_match_the_closed_form_and_radius_zero_is_no_pulley(pose, r) -> None:
    robot = cdpm.Robot.spatial(ANCHORS, ATTACHMENTS, pulley_radius=r)
    np.testing.assert_allclose(robot.lengths(pose), pott_length(robot, pose, r), atol=1e-12)
    none, zero = cdpm.Robot.spatial(ANCHORS, ATTACHMENTS), cdpm.Robot.spatial(
        ANCHORS, ATTACHMENTS, pulley_radius=0.0
    )
    (l0, a0), (lz, az), (lr, ar) = none.measure(pose), zero.measure(pose), robot.measure(pose)
    np.testing.assert_array_equal(l0, lz)
    np.testing.assert_array_equal(a0, az)
    # The swivel angle θ does not depend on the radius; the length does.
    np.testing.assert_allclose(ar[:, 0], a0[:, 0], atol=1e-14)
    assert np.all(np.abs(lr - l0) > 0)
    x0 = moved(pose, np.array([0.01, 0.0, 0.0]), np.zeros(3))
    e0, ez = none.estimate(l0, a0, x0=x0), zero.estimate(lz, az, x0=x0)
    np.testing.assert_array_equal(e0.poses, ez.poses)
    np.testing.assert_array_equal(e0.covariance, ez.covariance)
