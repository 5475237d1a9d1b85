"""Results that look like success and are not: overflowing lengths, impossible batches,
wrong local minima and mis-signed bounds are errors or flagged, never a silent fit; the
per-measurement residuals are those of the cost."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

import cdpm


def paper() -> cdpm.Robot:
    return cdpm.Robot.planar_point([[0.0, 0.0], [1.0, 0.0]])


def test_overflowing_lengths_are_errors_not_converged():
    robot = paper()
    with pytest.raises(cdpm.InvalidValueError, match="impossible"):
        robot.estimate(lengths=[1e300, 1e300], method="lengths")
    # In a batch, the sample of 1e200 fails on its own; it is not "converged" at the
    # previous sample's pose.
    good = robot.lengths([0.5, -0.5])
    est = robot.estimate(lengths=[good, [1e200, 1e200], good], method="lengths", on_error="nan")
    assert list(est.converged) == [True, False, True]
    assert list(est.consistent) == [True, False, True]
    assert np.isnan(est.poses[1]).all()


def test_parallel_rays_are_not_converged():
    est = paper().estimate(angles=[0.0, 0.0], method="angles", x0=[0.5, -0.5])
    assert not est.converged and not est.consistent


def test_consistent_follows_the_chi2_quantile():
    rng = np.random.default_rng(3)
    robot = paper()
    truth = np.array([0.4, -0.6])
    l, a = robot.measure(truth)
    # 2 redundant measurements: the cost is χ²(2) at the truth. A 10σ jump in one length
    # puts it far above the 0.999 quantile.
    l = l + rng.normal(0, robot.sigma_length, 2)
    a = a + rng.normal(0, robot.sigma_angle, 2)
    jumped = l.copy()
    jumped[1] += 10 * robot.sigma_length
    est = robot.estimate(lengths=[l, jumped], angles=[a, a], x0=truth)
    bound = chi2.ppf(0.999, 2)
    assert est.converged.all()
    for k in range(2):
        assert est.consistent[k] == (est.cost[k] <= bound)
        assert est.fits(0.999)[k] == (est.cost[k] <= bound)
    assert not est.consistent[1]
    assert est.residuals.shape == (2, 2, 3)
    # Normalised residuals: their squares sum to the cost; θ of a planar robot is unused.
    r = est.residuals
    assert np.isnan(r[:, :, 1]).all()
    np.testing.assert_allclose(np.nansum(r**2, axis=(1, 2)), est.cost, rtol=1e-9)
    with pytest.raises(cdpm.InvalidValueError):
        est.fits(1.5)


def test_negative_and_complex_bounds_and_arrays_are_rejected():
    robot = paper()
    with pytest.raises(cdpm.InvalidValueError, match="b >= 0"):
        robot.error_box([0.5, -0.5], length_bound=-0.02)
    box = robot.error_box([0.5, -0.5], length_bound=0.02)
    np.testing.assert_allclose(box, robot.error_box([0.5, -0.5], length_bound=(-0.02, 0.02)))
    with pytest.raises(cdpm.InvalidValueError, match="complex"):
        robot.lengths(np.array([0.5 + 1j, -0.5]))
    with pytest.raises(cdpm.InvalidValueError, match="complex"):
        robot.estimate(lengths=[0.7 + 0j, 0.7])
