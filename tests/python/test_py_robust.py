"""Robust fusion from Python (docs/conventions.md §Robust loss): `Robot.estimate(loss=...)`
against SciPy's robust `least_squares` on the independent NumPy measurement model, the
weights and flags of a slipped cable, and typed errors for bad losses.

SciPy minimises ``0.5 Σ C² ρ_s((f/C)²)`` with ``C = f_scale``; on the normalised residuals
``f = w (z − h)`` its ``huber`` (``ρ_s(s) = s`` up to 1, ``2√s − 1`` beyond) and ``cauchy``
(``ρ_s(s) = ln(1 + s)``) are cdpm's ``2ρ(e)`` of Huber and Cauchy with ``k = C``: the same
minimiser."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares
from test_py_reference import cogiro_like, reference_h, reference_weights, wrap

import cdpm

SIGMA_LENGTH = 0.001
SIGMA_ANGLE = np.radians(0.1)
TRUTH = np.array([0.6, -0.4, 2.5, 0.05, -0.03, 0.2])
DEFAULT_SCALE = {"huber": 1.345, "cauchy": 2.385}


def robot() -> cdpm.Robot:
    a, r = cogiro_like()
    return cdpm.Robot.spatial(a, r, sigma_length=SIGMA_LENGTH, sigma_angle=SIGMA_ANGLE)


def noisy(rob: cdpm.Robot, rng: np.random.Generator, n: int = 1):
    l, a = rob.measure(TRUTH)
    ls = l + rng.normal(0, SIGMA_LENGTH, (n,) + l.shape)
    an = a + rng.normal(0, SIGMA_ANGLE, (n,) + a.shape)
    return ls, an


def scipy_robust(rob: cdpm.Robot, l: np.ndarray, a: np.ndarray, x0: np.ndarray, loss: str, scale: float):
    z = np.column_stack([l, a[:, 0], a[:, 1]]).ravel()
    w = reference_weights(rob)
    is_angle = np.tile([False, True, True], rob.cables)

    def res(x: np.ndarray) -> np.ndarray:
        r = z - reference_h(rob, x)
        return w * np.where(is_angle, wrap(r), r)

    return least_squares(res, x0, loss=loss, f_scale=scale, method="trf",
                         xtol=1e-15, ftol=1e-15, gtol=1e-15).x


@pytest.mark.parametrize("loss", ["huber", "cauchy"])
def test_robust_estimate_matches_scipy(loss: str) -> None:
    rob = robot()
    rng = np.random.default_rng(5)
    for k in range(4):
        l, a = noisy(rob, rng)
        l, a = l[0], a[0]
        if k % 2:
            l[k] += 0.05  # a slipped cable
        else:
            a[k, 0] += np.radians(10)  # a jumped encoder
        scale = DEFAULT_SCALE[loss] if k < 2 else 2.0
        est = rob.estimate(l, a, x0=TRUTH, loss=loss, loss_scale=None if k < 2 else scale)
        assert est.converged and est.loss == loss
        ls = rob.estimate(l, a, x0=TRUTH).poses
        ref = scipy_robust(rob, l, a, ls, loss, scale)
        np.testing.assert_allclose(est.poses, ref, atol=1e-7, err_msg=f"{loss} sample {k}")
        # The faulty measurement is flagged, with the lowest weight; Cauchy flags it alone
        # (Huber's pull on a weakly checked length can push another beyond 5σ).
        m = 0 if k % 2 else 1
        assert est.weights.shape == (8, 3) and est.flagged.shape == (8, 3)
        assert est.flagged[k, m], est.weights
        assert loss == "huber" or est.flagged.sum() == 1, est.weights
        assert np.nanargmin(est.weights) == 3 * k + m
        # The weights are ψ(e)/e of the residuals at the estimate.
        e = est.residuals
        c = scale
        want = np.minimum(1, c / np.abs(e)) if loss == "huber" else 1 / (1 + (e / c) ** 2)
        np.testing.assert_allclose(est.weights, want, rtol=1e-12)


def test_batch_with_slips_robust_is_closer_and_flags_the_slip() -> None:
    rob = robot()
    rng = np.random.default_rng(11)
    l, a = noisy(rob, rng, n=40)
    slipped = np.arange(40) % 4 == 0
    l[slipped, 2] += 0.05
    ls = rob.estimate(l, a)  # cold, then warm-started
    for loss in ["huber", "cauchy"]:
        est = rob.estimate(l, a, loss=loss)
        assert est.converged.all()
        assert est.weights.shape == (40, 8, 3)
        assert est.flagged[slipped, 2, 0].all()
        assert (np.nanargmin(est.weights[slipped].reshape(-1, 24), axis=1) == 6).all()
        assert not est.flagged[~slipped].any()
        err = np.linalg.norm(est.poses[slipped, :3] - TRUTH[:3], axis=1)
        err_ls = np.linalg.norm(ls.poses[slipped, :3] - TRUTH[:3], axis=1)
        assert np.sqrt(np.mean(err**2)) < 0.3 * np.sqrt(np.mean(err_ls**2)), loss
    sq = rob.estimate(l, a, loss="squared")
    np.testing.assert_array_equal(sq.poses, ls.poses)
    assert (sq.weights == 1).all() and not sq.flagged.any() and sq.loss == "squared"


@pytest.mark.parametrize("kwargs", [{"loss": "tukey"}, {"loss": "Huber"}, {"loss": "huber", "loss_scale": 0.0},
                                    {"loss": "cauchy", "loss_scale": -1.0}, {"loss": "huber", "loss_scale": np.nan},
                                    {"loss": "huber", "loss_scale": np.inf}])
def test_bad_losses_are_value_errors(kwargs: dict) -> None:
    rob = robot()
    l, a = rob.measure(TRUTH)
    with pytest.raises(ValueError, match="loss"):
        rob.estimate(l, a, x0=TRUTH, **kwargs)
