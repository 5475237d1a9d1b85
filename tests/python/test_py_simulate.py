"""`cdpm.simulate`: the arrays are what `cdpm simulate` writes (read back by the official
MCAP reader through `cdpm.read_log`), exact without errors, noisy at the model's σ, and
bad arguments raise typed errors."""

import subprocess

import numpy as np
import pytest

import cdpm

COGIRO = cdpm.Robot.from_toml("builtin:cogiro")
FOUR = cdpm.Robot.from_toml("builtin:four_cable_pulleys")
PLANAR = cdpm.Robot.from_toml("builtin:paper_planar")


def test_shapes_and_reproducibility():
    d = cdpm.simulate(COGIRO, samples=400, seed=5)
    assert d["times"].shape == (400,) and d["poses"].shape == (400, 6)
    assert d["lengths"].shape == (400, 8) and d["angles"].shape == (400, 8, 2)
    assert d["attitude"].shape == (400, 3) and np.isnan(d["attitude"]).all()
    assert d["offsets"]["length"].shape == (8,)
    again = cdpm.simulate(COGIRO, samples=400, seed=5)
    for k in ("poses", "lengths", "angles", "ground_truth"):
        np.testing.assert_array_equal(d[k], again[k])
    other = cdpm.simulate(COGIRO, samples=400, seed=6)
    assert not np.array_equal(np.nan_to_num(d["lengths"]), np.nan_to_num(other["lengths"]))
    p = cdpm.simulate(PLANAR, samples=50)
    assert p["angles"].shape == (50, 2) and p["poses"].shape == (50, 2)


def test_without_errors_the_readings_are_the_model():
    d = cdpm.simulate(FOUR, samples=300, errors="none")
    lengths, angles, attitude, _ = FOUR.measure(d["poses"])
    np.testing.assert_array_equal(d["lengths"], lengths)
    np.testing.assert_array_equal(d["angles"][:, :, 0], angles[:, :, 0])   # swivel θ
    assert np.isnan(d["angles"][:, :, 1]).all()                             # no φ sensor
    # The AHRS (mounted without rotation) reads the true orientation's rotation vector.
    np.testing.assert_allclose(d["attitude"], attitude, atol=1e-12)
    np.testing.assert_allclose(d["attitude"], d["poses"][:, 3:], atol=1e-12)
    assert not d["lost"].any() and d["dropped_joints"] == 0


def test_angle_noise_has_its_sigma():
    d = cdpm.simulate(COGIRO, samples=2000, errors={"angle_noise": 0.003,
                                                    "length_offset": 0.0, "backlash": 0.0,
                                                    "length_resolution": 0.0, "angle_offset": 0.0,
                                                    "angle_resolution": 0.0, "joint_dropout": 0.0,
                                                    "message_dropout": 0.0})
    e = (d["angles"] - COGIRO.measure(d["poses"])[1]).ravel()
    # 32 000 readings: the σ estimate's standard error is σ/√(2n) = 0.4 %.
    assert abs(e.mean()) < 4 * 0.003 / np.sqrt(e.size)
    assert abs(e.std() / 0.003 - 1) < 0.03


def test_the_arrays_are_what_the_command_writes(cdpm_bin, tmp_path):
    out = tmp_path / "sim.mcap"
    subprocess.run([str(cdpm_bin), "simulate", "--robot", "builtin:four_cable_pulleys",
                    "--samples", "500", "--seed", "3", "-o", str(out)], check=True,
                   capture_output=True)
    d = cdpm.simulate(FOUR, samples=500, seed=3)
    log = cdpm.read_log(out, FOUR)
    kept = ~d["lost"]
    assert log["lengths"].shape[0] == kept.sum()
    np.testing.assert_array_equal(log["lengths"], d["lengths"][kept])
    np.testing.assert_array_equal(log["angles"], d["angles"][kept])
    np.testing.assert_allclose(log["ground_truth"], d["ground_truth"][kept], rtol=0, atol=0)


@pytest.mark.parametrize("kwargs, message", [
    ({"rate": 0.0}, "rate must be"),
    ({"trajectory": "spiral"}, "trajectory"),
    ({"errors": {"length_noise": -1.0}}, "length_noise must be"),
    ({"errors": {"noise": 1.0}}, "unknown field"),
    ({"errors": "some"}, "errors"),
    ({"samples": 10**9}, "samples"),
])
def test_bad_arguments_raise(kwargs, message):
    with pytest.raises(cdpm.CdpmError, match=message):
        cdpm.simulate(COGIRO, **kwargs)
