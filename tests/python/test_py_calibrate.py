"""`cdpm.calibrate` on logs simulated in NumPy: a true robot with sensor offsets produces
raw readings (ideal ``measure`` plus the offsets, plus noise); the nominal robot is
calibrated from them, recovers the offsets, and then estimates poses closer to the truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_py_reference import PAPER

import cdpm


def planar_trajectory(n: int, rng: np.random.Generator) -> np.ndarray:
    return np.column_stack([rng.uniform(0.15, 0.85, n), rng.uniform(-1.0, -0.2, n)])


def spatial_trajectory(n: int, rng: np.random.Generator) -> np.ndarray:
    return np.column_stack([rng.uniform(1, 3, n), rng.uniform(0.8, 2.2, n), rng.uniform(0.2, 2.0, n)])


def simulate(robot: cdpm.Robot, poses: np.ndarray, lo: np.ndarray, ao: np.ndarray, rng: np.random.Generator, sl: float = 1e-4, sa: float = 2e-4) -> tuple[np.ndarray, np.ndarray]:
    """Raw readings: ideal h(x) + offsets + Gaussian noise (σ_l, σ_a)."""
    lengths, angles = robot.measure(poses)
    lengths = lengths + lo + rng.normal(0, sl, lengths.shape)
    angles = angles + ao + rng.normal(0, sa, angles.shape)
    return lengths, angles


def derived_offset_std(robot: cdpm.Robot, truth: np.ndarray, sl: float, sa: float) -> dict[str, float]:
    """The standard deviation of every sensor offset that Gaussian noise (σ_l, σ_a) on each
    reading leaves when the offsets are estimated together with every pose of `truth`, to
    first order: the inverse of the Schur complement Σ_k (W − W H (HᵀWH)⁻¹ HᵀW), with H the
    readings' derivative by the pose from central differences of `measure` (independent of
    the calibration code)."""
    n, m = robot.dof, robot.cables

    def readings(x: np.ndarray) -> np.ndarray:
        lengths, angles = robot.measure(x)
        return np.concatenate([lengths[:, :, None], angles.reshape(len(x), m, -1)], axis=2).reshape(len(x), -1)

    per_cable = readings(truth[:1]).shape[1] // m
    h = 1e-6
    jac = np.stack([(readings(truth + h * e) - readings(truth - h * e)) / (2 * h) for e in np.eye(n)], axis=2)
    w = np.tile([sl**-2] + [sa**-2] * (per_cable - 1), m)
    info = np.zeros((len(w), len(w)))
    for hk in jac:
        hw = hk.T * w
        info += np.diag(w) - hw.T @ np.linalg.solve(hw @ hk, hw)
    sigma = np.sqrt(np.diag(np.linalg.inv(info)))
    kinds = ["length", "phi"] if per_cable == 2 else ["length", "theta", "phi"]
    return {f"cable[{i}].{k}_offset": sigma[per_cable * i + j] for i in range(m) for j, k in enumerate(kinds)}


def rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(e**2, axis=-1))))


def test_planar_offsets_recovered_and_fused_estimate_improves() -> None:
    rng = np.random.default_rng(1)
    nominal = cdpm.Robot.planar_point(PAPER, sigma_length=1e-4, sigma_angle=2e-4)
    length_offsets = np.array([0.012, -0.008])
    phi_offsets = np.array([math.radians(2.0), math.radians(-1.5)])
    truth = planar_trajectory(200, rng)
    lengths, angles = simulate(nominal, truth, length_offsets, phi_offsets, rng)

    calibrated, report = cdpm.calibrate(nominal, lengths, angles)
    assert isinstance(calibrated, cdpm.Robot)
    assert report["converged"]
    assert report["final_cost"] < report["initial_cost"]
    assert report["poses"].shape == (200, 2)
    assert report["samples_used"] == 200
    est = {p["name"]: p for p in report["parameters"]}
    sigma = derived_offset_std(nominal, truth, 1e-4, 2e-4)
    true = {"cable[0].length_offset": length_offsets[0], "cable[1].length_offset": length_offsets[1],
            "cable[0].phi_offset": phi_offsets[0], "cable[1].phi_offset": phi_offsets[1]}
    assert set(est) == set(true) == set(sigma)
    for name, value in true.items():
        p = est[name]
        assert p["observable"]
        assert abs(p["estimate"] - value) < 4.5 * sigma[name], (name, p, sigma[name])
        assert p["std_dev"] == pytest.approx(sigma[name], rel=0.1), name
    # the calibrated robot carries the offsets
    d = calibrated.to_dict()
    assert d["cable"][0]["length_offset"] == pytest.approx(est["cable[0].length_offset"]["estimate"])
    # The residual σ matches the simulated noise (the robot's σ are the noise's): σ̂² is
    # χ²(dof)/dof, whose square root has a standard deviation of 1/√(2 dof).
    dof = report["residuals"] - 2 * report["samples_used"] - len(report["parameters"])
    assert dof == 200 * 4 - 200 * 2 - 4
    assert abs(report["residual_sigma"] - 1) < 4.5 / math.sqrt(2 * dof)

    # fresh poses: the calibrated fused estimate beats the nominal one against the truth
    test = planar_trajectory(50, rng)
    tl, ta = simulate(nominal, test, length_offsets, phi_offsets, rng)
    e_nom = nominal.estimate(tl, ta, method="fusion").poses - test
    e_cal = calibrated.estimate(tl, ta, method="fusion").poses - test
    assert rms(e_cal) < 0.2 * rms(e_nom)
    assert rms(e_cal) < 1e-3


def test_spatial_offsets_recovered() -> None:
    rng = np.random.default_rng(2)
    anchors = [[0, 0, 3], [4, 0, 3], [4, 3, 3], [0, 3, 3]]
    nominal = cdpm.Robot.spatial(anchors, sigma_length=1e-4, sigma_angle=2e-4)
    lo = np.array([0.01, -0.02, 0.005, 0.0])
    ao = np.column_stack([rng.uniform(-0.03, 0.03, 4), rng.uniform(-0.03, 0.03, 4)])  # (theta, phi)
    truth = spatial_trajectory(150, rng)
    lengths, angles = simulate(nominal, truth, lo, ao, rng)
    calibrated, report = cdpm.calibrate(nominal, lengths, angles, loss="squared")
    assert report["converged"]
    est = {p["name"]: p for p in report["parameters"]}
    sigma = derived_offset_std(nominal, truth, 1e-4, 2e-4)
    for i in range(4):
        for name, value in [("length", lo[i]), ("theta", ao[i, 0]), ("phi", ao[i, 1])]:
            key = f"cable[{i}].{name}_offset"
            assert abs(est[key]["estimate"] - value) < 4.5 * sigma[key], (key, est[key], sigma[key])
            assert est[key]["std_dev"] == pytest.approx(sigma[key], rel=0.1), key
    test = spatial_trajectory(30, rng)
    tl, ta = simulate(nominal, test, lo, ao, rng)
    e_nom = nominal.estimate(tl, ta).poses - test
    e_cal = calibrated.estimate(tl, ta).poses - test
    assert rms(e_cal) < 0.2 * rms(e_nom)


def test_lengths_only_and_report_contents() -> None:
    rng = np.random.default_rng(4)
    nominal = cdpm.Robot.planar_point(PAPER, sigma_length=1e-4, sigma_angle=2e-4)
    truth = planar_trajectory(80, rng)
    lengths, angles = simulate(nominal, truth, np.array([0.01, 0.01]), np.zeros(2), rng)
    _, report = cdpm.calibrate(nominal, lengths, angles, angle_offsets=False, length_scale=True, max_iterations=100)
    names = [p["name"] for p in report["parameters"]]
    assert "length_scale" in names and not any("phi_offset" in n for n in names)
    for key in ("iterations", "cost_history", "singular_values", "condition_number", "rank", "residuals", "fixed", "unobservable", "downweighted", "samples_dropped"):
        assert key in report
    assert report["cost_history"].ndim == 1 and report["singular_values"].ndim == 1


def test_calibrate_argument_errors() -> None:
    nominal = cdpm.Robot.planar_point(PAPER)
    lengths, angles = nominal.measure(np.array([[0.5, -0.5], [0.4, -0.6], [0.6, -0.4]]))
    with pytest.raises(cdpm.ShapeError, match=r"lengths: expected shape \(2,\) or \(N, 2\)"):
        cdpm.calibrate(nominal, lengths[:, :1], angles)
    with pytest.raises(cdpm.ShapeError, match=r"angles: 2 samples given but lengths has 3"):
        cdpm.calibrate(nominal, lengths, angles[:2])
    with pytest.raises(cdpm.InvalidValueError, match=r"loss: expected"):
        cdpm.calibrate(nominal, lengths, angles, loss="l1")
    with pytest.raises(cdpm.InvalidValueError, match=r"on_unobservable"):
        cdpm.calibrate(nominal, lengths, angles, on_unobservable="ignore")
    with pytest.raises(cdpm.InvalidValueError, match=r"nothing to estimate"):
        cdpm.calibrate(nominal, lengths, angles, length_offsets=False, angle_offsets=False)
    with pytest.raises(cdpm.InvalidValueError, match=r"max_iterations"):
        cdpm.calibrate(nominal, lengths, angles, max_iterations=0)
    with pytest.raises(cdpm.ShapeError, match=r"x0: expected shape \(2,\)"):
        cdpm.calibrate(nominal, lengths, angles, x0=[0.5, -0.5, 0.0])
    with pytest.raises(cdpm.InvalidValueError, match=r"lengths, angles: give at least one"):
        cdpm.calibrate(nominal)
