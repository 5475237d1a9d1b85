"""`Robot.smooth`: on two samples it is the batch least-squares solution of the whole
problem (prior from the fused first sample, constant-velocity process factor, the second
sample's measurements), solved here by SciPy; on a simulated 1 kHz log it beats the filter
by what the steady-state theory predicts, with covariances that only shrink; typed errors,
GIL release."""

from __future__ import annotations


import numpy as np
import pytest
from scipy.optimize import least_squares
from test_py_reference import PAPER

from conftest import assert_releases_gil

import cdpm

SIGMA = 1e-4  # σ of lengths (m) and angles (rad): small, so the problem is nearly linear


def process_sqrt_info(dt: float, q: float, dof: int) -> np.ndarray:
    """Whitening of the constant-velocity factor [x1 − x0 − v0 dt; v1 − v0] (white
    acceleration of density q: Q = q [[dt³/3, dt²/2], [dt²/2, dt]] per coordinate)."""
    block = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    cov = np.zeros((2 * dof, 2 * dof))
    for k in range(dof):
        idx = [k, dof + k]
        cov[np.ix_(idx, idx)] = block
    return np.linalg.inv(np.linalg.cholesky(cov))


def test_two_samples_equal_the_batch_least_squares_solution() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    dof, dt, q = 2, 0.05, 1.0
    x_a, x_b = np.array([0.4, -0.6]), np.array([0.4003, -0.5998])
    rng = np.random.default_rng(3)
    la, aa = robot.measure(x_a)
    lb, ab = robot.measure(x_b)
    la, aa, lb, ab = (v + rng.normal(0, SIGMA, v.shape) for v in (la, aa, lb, ab))
    lengths, angles = np.stack([la, lb]), np.stack([aa, ab])
    times = np.array([0.0, dt])
    kw = dict(sigma_length=SIGMA, sigma_angle=SIGMA, gate_probability=None)
    out = robot.smooth(lengths, angles, times=times, x0=x_a, **kw)
    filt = robot.filter(lengths, angles, times=times, x0=x_a, **kw)
    assert out["status"] == ["initialised", "tracking"]
    # The filter starts from the fused first sample, its covariance, and a zero twist of
    # σ 1 m/s (docs/conventions.md §Tracking filter).
    first = robot.estimate(la, aa, x0=x_a, sigma_length=SIGMA, sigma_angle=SIGMA)
    p0_info = np.linalg.inv(np.linalg.cholesky(first.covariance))
    w_proc = process_sqrt_info(dt, q, dof)

    def residuals(y: np.ndarray) -> np.ndarray:
        x0, v0, x1, v1 = y[:2], y[2:4], y[4:6], y[6:]
        lh, ah = robot.measure(x1)
        return np.concatenate(
            [
                p0_info @ (x0 - first.poses),
                v0 / 1.0,
                w_proc @ np.concatenate([x1 - x0 - v0 * dt, v1 - v0]),
                (lb - lh) / SIGMA,
                (ab - ah) / SIGMA,
            ]
        )

    y0 = np.concatenate([first.poses, np.zeros(2), first.poses, np.zeros(2)])
    sol = least_squares(residuals, y0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    j = sol.jac
    cov = np.linalg.inv(j.T @ j)
    x0, v0, x1, v1 = sol.x[:2], sol.x[2:4], sol.x[4:6], sol.x[6:]
    # The smoother linearises the second sample's rows at the filter's prediction, the
    # batch solution at its optimum, 0.3 mm away: their difference is of order
    # |δ|²/ρ ≈ 1e-7 m (ρ ≈ 0.7 m the cable length), far below σ.
    pos_tol = 2e-6
    np.testing.assert_allclose(out["poses"][1], x1, atol=pos_tol)
    np.testing.assert_allclose(out["poses"][0], x0, atol=pos_tol)
    np.testing.assert_allclose(out["velocities"][1], v1, atol=pos_tol / dt)
    np.testing.assert_allclose(out["velocities"][0], v0, atol=pos_tol / dt)
    # The last sample is the filter's; the first learnt its velocity from the second (the
    # filter starts it at zero, σ 1 m/s; the motion is (0.3, 0.2) mm over 50 ms).
    np.testing.assert_array_equal(out["poses"][1], filt["poses"][1])
    np.testing.assert_array_equal(filt["velocities"][0], [0.0, 0.0])
    assert np.linalg.norm(out["velocities"][0]) > 20 * pos_tol / dt
    assert out["covariances"][0][2, 2] < 0.05 * filt["covariances"][0][2, 2]
    # Covariances: the marginals of the batch covariance, [pose; velocity] per sample.
    for k, idx in ((0, [0, 1, 2, 3]), (1, [4, 5, 6, 7])):
        np.testing.assert_allclose(out["covariances"][k], cov[np.ix_(idx, idx)], rtol=1e-3, atol=1e-14)


def test_paper_robot_smoother_beats_the_filter() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    n = 1500
    t = np.arange(n) * 1e-3
    acc = np.array([0.1, 0.05])
    truth = np.array([0.3, -0.6]) + np.outer(t, [0.1, 0.0]) + 0.5 * np.outer(t**2, acc)
    lengths, angles = robot.measure(truth)
    rng = np.random.default_rng(4)
    lengths = lengths + rng.normal(0, robot.sigma_length, lengths.shape)
    angles = angles + rng.normal(0, robot.sigma_angle, angles.shape)
    filt = robot.filter(lengths, angles, times=t, x0=truth[0])
    out = robot.smooth(lengths, angles, times=t, x0=truth[0])
    inner = slice(200, n - 200)

    def rms(p: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum((p[inner] - truth[inner]) ** 2, axis=1))))

    # Steady-state theory of the constant-velocity model (white acceleration of density
    # q = 1 m²/s³, per-sample σ_f every T): the smoother's position variance per axis is
    # q^¼ r^¾ / (2√2), r = σ_f² T, a quarter of the filter's noise term.
    cov = robot.estimate(*robot.measure(truth[750]), x0=truth[750]).covariance
    r = np.diag(cov) * 1e-3
    theory = float(np.sqrt(np.sum(r**0.75 / (2 * np.sqrt(2)))))
    assert rms(out["poses"]) < 1.5 * theory, (rms(out["poses"]), theory)
    assert rms(out["poses"]) < 0.7 * rms(filt["poses"]), (rms(out["poses"]), rms(filt["poses"]))
    tr = lambda c: np.trace(c[:, :2, :2], axis1=1, axis2=2)  # noqa: E731
    assert np.all(tr(out["covariances"]) <= tr(filt["covariances"]) * (1 + 1e-9))
    assert out["status"] == filt["status"]
    np.testing.assert_array_equal(out["rejected"], filt["rejected"])
    assert out["poses"].shape == (n, 2) and out["covariances"].shape == (n, 4, 4)


def test_refused_samples_and_bad_arguments() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    truth = np.array([[0.4, -0.6]] * 5)
    lengths, angles = robot.measure(truth)
    times = np.array([0.0, 1e-3, 2e-3, 1e-3, 4e-3])
    with pytest.raises(cdpm.InvalidValueError, match="sample 3"):
        robot.smooth(lengths, angles, times=times, x0=truth[0])
    out = robot.smooth(lengths, angles, times=times, x0=truth[0], on_error="nan")
    assert out["status"][3] == "error" and np.isnan(out["poses"][3]).all()
    assert np.isfinite(np.delete(out["poses"], 3, axis=0)).all()
    with pytest.raises(cdpm.InvalidValueError, match="sigma_length"):
        robot.smooth(lengths, angles, times=times[:5], sigma_length=-1.0)
    with pytest.raises(cdpm.ShapeError, match="times"):
        robot.smooth(lengths, angles, times=times[:4])
    with pytest.raises(ValueError, match="method"):
        robot.smooth(lengths, angles, times=times, method="bogus")


def test_smooth_releases_the_gil() -> None:
    robot = cdpm.Robot.planar_point(PAPER)
    n = 20000
    truth = np.tile([0.4, -0.6], (n, 1))
    lengths, angles = robot.measure(truth)
    times = np.arange(n) * 1e-3
    assert_releases_gil(lambda: robot.smooth(lengths, angles, times=times, x0=truth[0]))
