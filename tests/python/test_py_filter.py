"""`Robot.filter` against the truth of a simulation (poses of a constant-acceleration
motion, measurements by the Rust kinematics, Gaussian noise at the robot's σ): the filter
beats the per-sample fusion by what the steady-state theory of the constant-velocity
Kalman filter predicts; dropouts, an outlier flagged, typed errors, GIL release."""

from __future__ import annotations


import numpy as np
import pytest
from test_py_reference import PAPER, cogiro_like

from conftest import assert_releases_gil

import cdpm


def predicted_rms(sigma_f: np.ndarray, accel: np.ndarray, q: float, period: float) -> float:
    """Kalman–Bucy steady state of a constant-velocity filter on per-sample estimates of σ_f
    per coordinate (variance √2 q^¼ r^¾ with r = σ_f² T), plus the lag a √(r/q) of a
    constant acceleration a."""
    r = sigma_f**2 * period
    return float(np.sqrt(np.sum(np.sqrt(2) * q**0.25 * r**0.75 + accel**2 * r / q)))


def simulate(robot: cdpm.Robot, truth: np.ndarray, seed: int):
    lengths, angles = robot.measure(truth)
    rng = np.random.default_rng(seed)
    lengths = lengths + rng.normal(0, robot.sigma_length, lengths.shape)
    angles = angles + rng.normal(0, robot.sigma_angle, angles.shape)
    return lengths, angles


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def paper_motion(n: int):
    t = np.arange(n) * 1e-3
    v0, acc = np.array([0.1, 0.0]), np.array([0.1, 0.05])
    truth = np.array([0.3, -0.6]) + np.outer(t, v0) + 0.5 * np.outer(t**2, acc)
    return t, truth, v0, acc


def test_paper_robot_filter_beats_fusion_as_theory_predicts() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    t, truth, v0, acc = paper_motion(2000)
    lengths, angles = simulate(robot, truth, 1)
    out = robot.filter(lengths, angles, times=t, x0=truth[0])
    fused = robot.estimate(lengths, angles, x0=truth[0])
    settle = 100
    filt_rms = rms(out["poses"][settle:], truth[settle:])
    fused_rms = rms(fused.poses[settle:], truth[settle:])
    cov = robot.estimate(*robot.measure(truth[1000]), x0=truth[1000]).covariance
    theory = predicted_rms(np.sqrt(np.diag(cov)), acc, 1.0, 1e-3)
    assert abs(fused_rms / np.sqrt(np.trace(cov)) - 1) < 0.2
    assert filt_rms < 1.5 * theory, (filt_rms, theory)
    assert filt_rms < 0.5 * fused_rms, (filt_rms, fused_rms)
    assert out["poses"].shape == (2000, 2)
    assert out["velocities"].shape == (2000, 2)
    assert out["covariances"].shape == (2000, 4, 4)
    assert out["rejected"].shape == (2000, 2, 3)
    assert out["status"][0] == "initialised"
    assert set(out["status"][1:]) == {"tracking"}
    # The velocity at the end, within four of the filter's own σ.
    v_end = v0 + acc * t[-1]
    s = np.sqrt(np.diag(out["covariances"][-1])[2:])
    assert np.all(np.abs(out["velocities"][-1] - v_end) < 4 * s)


def test_spatial_rigid_filter_beats_fusion() -> None:
    a, r = cogiro_like()
    robot = cdpm.Robot.spatial(a, r)
    n = 1000
    t = np.arange(n) * 1e-3
    acc = np.array([1.0, -0.6, 0.3])
    truth = np.zeros((n, 6))
    truth[:, :3] = np.array([-0.3, 0.2, 1.5]) + 0.5 * np.outer(t**2, acc)
    truth[:, 3:] = [0.02, -0.01, 0.05]
    lengths, angles = simulate(robot, truth, 2)
    out = robot.filter(lengths, angles, times=t, x0=truth[0])
    fused = robot.estimate(lengths, angles, x0=truth[0])
    settle = 100
    filt_rms = rms(out["poses"][settle:, :3], truth[settle:, :3])
    fused_rms = rms(fused.poses[settle:, :3], truth[settle:, :3])
    cov = robot.estimate(*robot.measure(truth[500]), x0=truth[500]).covariance
    theory = predicted_rms(np.sqrt(np.diag(cov)[:3]), acc, 1.0, 1e-3)
    assert filt_rms < 1.5 * theory, (filt_rms, theory)
    assert filt_rms < 0.5 * fused_rms, (filt_rms, fused_rms)
    assert out["covariances"].shape == (n, 12, 12)
    c = out["covariances"][-1]
    assert np.allclose(c, c.T) and np.all(np.linalg.eigvalsh(c) > 0)


def test_dropouts_and_an_outlier() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    t, truth, _, _ = paper_motion(1000)
    lengths, angles = simulate(robot, truth, 3)
    lengths[400:450] = np.nan  # lengths lost for 50 ms
    angles[400:420] = np.nan  # and everything for 20 ms
    lengths[600, 1] += 0.5  # a slipped cable: 25 σ
    out = robot.filter(lengths, angles, times=t, x0=truth[0])
    assert np.all(out["used"][400:420] == 0)
    assert np.all(out["used"][420:450] == 2)
    assert out["rejected"][600, 1, 0] and out["rejected"][600].sum() == 1
    assert out["used"][600] == 3
    assert np.isfinite(out["poses"]).all()
    # Through the gap and the outlier the error stays below the fused σ (2.1 cm).
    assert np.max(np.linalg.norm(out["poses"][100:] - truth[100:], axis=1)) < 0.02


def test_irregular_times_and_errors() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    t, truth, _, _ = paper_motion(200)
    lengths, angles = simulate(robot, truth, 4)
    rng = np.random.default_rng(5)
    keep = np.sort(rng.choice(200, 120, replace=False))
    out = robot.filter(lengths[keep], angles[keep], times=t[keep], x0=truth[0])
    assert np.isfinite(out["poses"]).all()
    bad_t = t.copy()
    bad_t[50] = bad_t[48]
    with pytest.raises(cdpm.InvalidValueError, match="sample 50"):
        robot.filter(lengths, angles, times=bad_t, x0=truth[0])
    out = robot.filter(lengths, angles, times=bad_t, x0=truth[0], on_error="nan")
    assert out["status"][50] == "error" and np.isnan(out["poses"][50]).all()
    assert out["errors"][50] is not None and out["status"][51] == "tracking"
    with pytest.raises(cdpm.ShapeError, match="times"):
        robot.filter(lengths, angles, times=t[:-1])
    with pytest.raises(cdpm.InvalidValueError, match="process_noise"):
        robot.filter(lengths, angles, times=t, process_noise=-1.0)
    with pytest.raises(cdpm.InvalidValueError, match="gate_probability"):
        robot.filter(lengths, angles, times=t, gate_probability=1.5)
    with pytest.raises(cdpm.InvalidValueError, match="times"):
        robot.filter(lengths, angles, times=np.full(200, np.nan))


def test_filter_releases_the_gil() -> None:
    a, r = cogiro_like()
    robot = cdpm.Robot.spatial(a, r)
    n = 3000
    truth = np.tile([0.0, 0.0, 1.5, 0.0, 0.0, 0.0], (n, 1))
    lengths, angles = simulate(robot, truth, 6)
    times = np.arange(n) * 1e-3
    assert_releases_gil(lambda: robot.filter(lengths, angles, times=times, x0=truth[0]))
