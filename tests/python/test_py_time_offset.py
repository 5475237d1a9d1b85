"""`Robot.time_offset`: the offset between a length stream and an angle stream, against the
truth of a simulation, and the typed errors of logs that cannot tell it."""

import numpy as np
import pytest

import cdpm

ROBOT = cdpm.Robot.builtin("cogiro")


def poses(t):
    return np.stack([1.0 * np.sin(1.1 * t), 0.8 * np.cos(0.9 * t), 2.0 + 0.3 * np.sin(1.3 * t),
                     0.05 * np.sin(0.7 * t), 0.04 * np.cos(0.8 * t), 0.1 * np.sin(0.6 * t)], axis=1)


def streams(tau, seed, moving=True):
    rng = np.random.default_rng(seed)
    tl = np.arange(400) / 100.0
    ta = np.arange(360) / 90.0
    pl = poses(tl) if moving else poses(np.zeros_like(tl))
    pa = poses(ta) if moving else poses(np.zeros_like(ta))
    lengths = ROBOT.measure(pl)[0] + rng.normal(0, 0.01, (400, 8))
    angles = ROBOT.measure(pa)[1] + rng.normal(0, 0.0349, (360, 8, 2))
    return lengths, angles, tl, ta + tau   # angles read at ta, stamped ta + tau


def test_the_offset_is_found_within_its_sigma():
    lengths, angles, tl, ta = streams(-0.031, 4)
    r = ROBOT.time_offset(lengths, angles, length_times=tl, angle_times=ta)
    assert abs(r["offset"] + 0.031) < 4 * r["sigma"], r
    assert 1e-4 < r["sigma"] < 0.01 and r["samples"] > 300


def test_a_platform_at_rest_raises():
    lengths, angles, tl, ta = streams(0.02, 1, moving=False)
    with pytest.raises(cdpm.SolveError):
        ROBOT.time_offset(lengths, angles, length_times=tl, angle_times=ta)


def test_bad_arguments():
    lengths, angles, tl, ta = streams(0.0, 1)
    with pytest.raises(cdpm.ShapeError, match="length_times"):
        ROBOT.time_offset(lengths, angles, length_times=tl[:-1], angle_times=ta)
    with pytest.raises(cdpm.InvalidValueError, match="max_offset"):
        ROBOT.time_offset(lengths, angles, length_times=tl, angle_times=ta, max_offset=-1)
    with pytest.raises(cdpm.InvalidValueError, match="increasing"):
        ROBOT.time_offset(lengths, angles, length_times=tl[::-1], angle_times=ta)
