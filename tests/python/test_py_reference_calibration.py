"""Calibration against reference poses through `cdpm.calibrate(reference=...)`: a simulated
4-cable robot with swivel pulleys, θ/φ encoders and an AHRS, with known encoder offsets,
AHRS mount, reference frame, marker pose and a 15 ms clock offset, recovered within a few
reported σ of the truth (the truth the simulation used, not the estimator's own numbers);
the held-out residuals at the sensors' noise; the calibrated robot; and the errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_releases_gil

import cdpm


class Rotation:
    """Rotations as (n, 3, 3) matrices (the few operations the test needs, in numpy)."""

    def __init__(self, m: np.ndarray) -> None:
        self.m = m

    @staticmethod
    def from_rotvec(v) -> "Rotation":
        v = np.atleast_2d(np.asarray(v, dtype=float))
        t = np.linalg.norm(v, axis=1)[:, None, None]
        k = np.zeros((len(v), 3, 3))
        k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
        k = k - k.transpose(0, 2, 1)
        safe = np.where(t > 1e-12, t, 1.0)
        a = np.where(t > 1e-12, np.sin(safe) / safe, 1.0)
        b = np.where(t > 1e-12, (1 - np.cos(safe)) / safe**2, 0.5)
        return Rotation(np.eye(3) + a * k + b * k @ k)

    @staticmethod
    def from_quat(q) -> "Rotation":
        q = np.atleast_2d(np.asarray(q, dtype=float))
        q = q / np.linalg.norm(q, axis=1)[:, None]
        x, y, z, w = q.T
        return Rotation(np.stack([
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ], 1))

    @staticmethod
    def identity(n: int) -> "Rotation":
        return Rotation(np.tile(np.eye(3), (n, 1, 1)))

    def __mul__(self, other: "Rotation") -> "Rotation":
        return Rotation(self.m @ other.m)

    def inv(self) -> "Rotation":
        return Rotation(self.m.transpose(0, 2, 1))

    def apply(self, v) -> np.ndarray:
        return np.einsum("...ij,...j->...i", self.m, np.asarray(v, dtype=float))

    def as_rotvec(self) -> np.ndarray:
        """Rotation vectors (angles below π)."""
        m = self.m
        c = np.clip((np.trace(m, axis1=1, axis2=2) - 1) / 2, -1, 1)
        t = np.arccos(c)
        w = np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], -1)
        s = np.where(t > 1e-12, t / np.where(t > 1e-12, 2 * np.sin(t), 1.0), 0.5)
        out = w * s[:, None]
        return out[0] if len(out) == 1 else out

    def as_quat(self) -> np.ndarray:
        """`x y z w` (w > 0: angles below π)."""
        m = self.m
        w = np.sqrt(np.maximum(1 + np.trace(m, axis1=1, axis2=2), 1e-300)) / 2
        x = (m[:, 2, 1] - m[:, 1, 2]) / (4 * w)
        y = (m[:, 0, 2] - m[:, 2, 0]) / (4 * w)
        z = (m[:, 1, 0] - m[:, 0, 1]) / (4 * w)
        return np.stack([x, y, z, w], -1)


DEG = math.pi / 180
ANCHORS = [[-1.05, -1.15, 1.8], [1.05, -1.15, 1.8], [1.05, 1.15, 1.8], [-1.05, 1.15, 1.8]]
ATTACHMENTS = [[-0.075, -0.075, 0.0], [0.075, -0.075, 0.0], [0.075, 0.075, 0.0], [-0.075, 0.075, 0.0]]
SIGMA_LENGTH, SIGMA_ANGLE, SIGMA_ATTITUDE = 1e-3, 0.1 * DEG, 0.3 * DEG
OFFSETS = np.array(
    [[0.412, 0.8, -1.1], [-0.137, -0.5, 0.6], [0.905, 1.3, 0.2], [0.268, -0.9, -0.7]]
) * np.array([1.0, DEG, DEG])
MOUNT = np.array([1.5, -2.0, 3.0]) * DEG
FRAME_R = Rotation.from_rotvec(np.array([2.0, -1.0, 35.0]) * DEG)
FRAME_T = np.array([1.2, -0.5, 0.3])
MARKER_R = Rotation.from_rotvec(np.array([5.0, 3.0, -20.0]) * DEG)
MARKER_P = np.array([0.05, -0.03, 0.1])
TAU = 0.015


def robot_dict(mount: np.ndarray | None = None, attitude: bool = True) -> dict:
    """The robot (nominal: no offsets), with the AHRS mounted by `mount` when given."""
    d: dict = {
        "model": "spatial_rigid",
        "sigma_length": SIGMA_LENGTH,
        "sigma_angle": SIGMA_ANGLE,
        "cable": [
            {"anchor": a, "attachment": r, "pulley_radius": 0.03}
            for a, r in zip(ANCHORS, ATTACHMENTS)
        ],
    }
    if attitude:
        d["attitude"] = {"sigma": SIGMA_ATTITUDE}
    if mount is not None:
        d["attitude"]["mount"] = [float(v) for v in mount]
    return d


def platform(t: np.ndarray, moving: bool = True) -> tuple[np.ndarray, Rotation]:
    """Platform positions and orientations at robot times `t`."""
    if not moving:
        n = len(t)
        return np.tile([0.05, -0.02, 0.8], (n, 1)), Rotation.identity(n)
    p = np.column_stack(
        [0.5 * np.sin(0.5 * t), 0.5 * np.sin(0.37 * t + 1.0), 0.75 + 0.3 * np.sin(0.23 * t)]
    )
    w = np.column_stack(
        [6 * np.sin(0.41 * t), 6 * np.sin(0.29 * t + 0.5), 15 * np.sin(0.19 * t)]
    ) * DEG
    return p, Rotation.from_rotvec(w)


def simulate(samples: int, seed: int, moving: bool = True) -> dict:
    """50 Hz robot samples from t = 1 s with the robot's noise; a 100 Hz reference of the
    marker (0.2 mm, 0.05° noise) on a clock τ ahead."""
    rng = np.random.default_rng(seed)
    truth = cdpm.Robot.from_dict(robot_dict(MOUNT))
    t = 1.0 + np.arange(samples) / 50.0
    p, q = platform(t, moving)
    lengths, angles, attitude, _ = truth.measure(np.column_stack([p, q.as_rotvec()]))
    lengths = lengths + OFFSETS[:, 0] + SIGMA_LENGTH * rng.standard_normal(lengths.shape)
    angles = angles + OFFSETS[:, 1:] + SIGMA_ANGLE * rng.standard_normal(angles.shape)
    noise = Rotation.from_rotvec(SIGMA_ATTITUDE * rng.standard_normal((samples, 3)))
    attitude = (Rotation.from_rotvec(attitude) * noise).as_rotvec()
    s = np.arange(0.5, t[-1] + 0.5, 0.01)
    pp, pq = platform(s - TAU, moving)
    # Marker in F = platform ∘ M; in the reference frame: T_FR⁻¹ ∘ that.
    mq = pq * MARKER_R
    mp = pp + pq.apply(MARKER_P)
    rq = FRAME_R.inv() * mq
    rp = FRAME_R.inv().apply(mp - FRAME_T)
    if moving:
        rp = rp + 2e-4 * rng.standard_normal(rp.shape)
        rq = rq * Rotation.from_rotvec(0.05 * DEG * rng.standard_normal((len(s), 3)))
    return {
        "lengths": lengths, "angles": angles, "attitude": attitude, "times": t,
        "reference": np.column_stack([rp, rq.as_quat()]), "reference_times": s,
    }


def calibrate(sim: dict, **kw):
    return cdpm.calibrate(
        cdpm.Robot.from_dict(robot_dict()), sim["lengths"], sim["angles"],
        attitude=sim["attitude"], times=sim["times"], reference=sim["reference"],
        reference_times=sim["reference_times"], **kw,
    )


def test_recovers_the_truth_within_its_reported_sigma() -> None:
    robot, report = calibrate(simulate(1500, 11))
    assert report["converged"]
    par = {p["name"]: p for p in report["parameters"]}
    assert len(par) == 28
    est = lambda n: par[n]["estimate"]  # noqa: E731
    sd = lambda n: par[n]["std_dev"]  # noqa: E731
    errors: dict[str, float] = {}
    for i in range(4):
        for k, kind in enumerate(["length", "theta", "phi"]):
            name = f"cable[{i}].{kind}_offset"
            errors[name] = est(name) - OFFSETS[i, k]
    xyz = "xyz"
    frame_q = report["reference_frame"]["rotation"]
    marker_q = report["marker"]["rotation"]
    mount = Rotation.from_rotvec([est(f"attitude.mount.{a}") for a in xyz])
    for group, err in [
        ("reference_frame.rotation", (FRAME_R * Rotation.from_quat(frame_q).inv()).as_rotvec()),
        ("marker.rotation", (MARKER_R * Rotation.from_quat(marker_q).inv()).as_rotvec()),
        ("attitude.mount", (Rotation.from_rotvec(MOUNT) * mount.inv()).as_rotvec()),
        ("reference_frame.translation", report["reference_frame"]["translation"] - FRAME_T),
        ("marker.position", report["marker"]["position"] - MARKER_P),
    ]:
        for a in range(3):
            errors[f"{group}.{xyz[a]}"] = err[a]
    errors["clock_offset"] = report["clock_offset"] - TAU
    assert set(errors) == set(par)
    for name, err in errors.items():
        assert 0 < sd(name) and abs(err) <= 4 * sd(name), (name, err, sd(name))
    assert sd("clock_offset") < 0.005
    assert abs(report["clock_offset"] - TAU) < 0.002
    assert report["held_out"]["samples"] == 450
    assert report["held_out"]["length"] < 1.5 * SIGMA_LENGTH
    assert report["held_out"]["attitude"] < 1.5 * SIGMA_ATTITUDE
    assert report["covariance"].shape == (28, 28)
    # The calibrated robot removes the offsets: its estimate at the log's samples matches
    # the truth.
    d = robot.to_dict()
    assert d["cable"][2]["length_offset"] == pytest.approx(OFFSETS[2, 0], abs=4 * sd("cable[2].length_offset"))
    assert d["attitude"]["mount"] == pytest.approx(list(mount.as_rotvec()))


def test_releases_the_gil() -> None:
    sim = simulate(300, 2)
    assert_releases_gil(lambda: calibrate(sim))


def test_errors() -> None:
    sim = simulate(200, 3)
    with pytest.raises(ValueError, match="overlap"):
        calibrate({**sim, "reference_times": sim["reference_times"] + 1000.0})
    bad = sim["reference"].copy()
    bad[5, 2] = np.nan
    with pytest.raises(ValueError, match="reference pose 5"):
        calibrate({**sim, "reference": bad})
    with pytest.raises(ValueError, match="times="):
        cdpm.calibrate(cdpm.Robot.from_dict(robot_dict()), sim["lengths"], sim["angles"],
                       reference=sim["reference"], reference_times=sim["reference_times"])
    with pytest.raises(ValueError, match="anchors"):
        calibrate(sim, anchors=True)
    with pytest.raises(ValueError, match="only used with reference"):
        cdpm.calibrate(cdpm.Robot.from_dict(robot_dict()), sim["lengths"], sim["angles"],
                       times=sim["times"])
    with pytest.raises(cdpm.ShapeError):
        calibrate({**sim, "reference": sim["reference"][:, :3]})
    still = simulate(300, 4, moving=False)
    with pytest.raises(cdpm.SolveError, match="clock_offset"):
        calibrate(still)
