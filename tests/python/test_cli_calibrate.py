"""`cdpm calibrate` through the real binary: a log with sensor offsets, written by the official
Python writers (mcap, mcap-ros2-support), is calibrated; the calibrated robot file (read back
as TOML) holds the offsets, and `cdpm fuse` with it is more accurate than with the nominal
robot."""

import json
import math
import tomllib

import numpy as np
import pytest
from mcap_ros2.writer import Writer as Ros2Writer

import cdpm

from conftest import (
    PLANAR_JOINTS, T0, joint_state, planar_measure, planar_pose_stamped, planar_robot_toml,
    register_msgdefs,
)

ROBOT = planar_robot_toml(sigma_length=0.001, sigma_angle=0.002)
# The true sensor offsets of the log (lengths [m], angles [rad]).
LENGTH_OFFSETS = (0.02, -0.015)
PHI_OFFSETS = (0.04, -0.03)


def truth_xy(i):
    return 0.5 + 0.25 * math.sin(i / 40), -0.6 + 0.2 * math.cos(i / 23)


def readings(i):
    """The raw readings of sample `i`, in PLANAR_JOINTS order: the true values, the offsets
    and a small deterministic noise."""
    x, y = truth_xy(i)
    l1, l2, p1, p2 = planar_measure(x, y)
    e = 1e-4 * math.sin(7.3 * i)
    return [l1 + LENGTH_OFFSETS[0] + e, p1 + PHI_OFFSETS[0] - e,
            l2 + LENGTH_OFFSETS[1] - e, p2 + PHI_OFFSETS[1] + e]


def write_offset_bag(path, n=800):
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=4096)
        js, ps = register_msgdefs(w)
        for i in range(n):
            t = T0 + i * 10_000_000
            x, y = truth_xy(i)
            pos = readings(i)
            w.write_message("/joint_states", js, joint_state(t, PLANAR_JOINTS, pos), log_time=t)
            w.write_message("/ground_truth", ps, planar_pose_stamped(t, x, y), log_time=t)
        w.finish()
    return path


@pytest.fixture
def robot(robot_file):
    return robot_file(ROBOT)


def fusion_rms(run_cdpm, bag, robot, tmp_path, name):
    rep = tmp_path / f"{name}.json"
    r = run_cdpm("fuse", bag, "--robot", robot, "-o", tmp_path / f"{name}.mcap",
                 "--estimators", "fusion", "--report", rep, "-q")
    assert r.returncode == 0, r.stderr
    return json.loads(rep.read_text())["estimators"][0]["errors"]["raw"]["rms_cm"]


def test_calibrate_recovers_offsets_and_improves_fusion(run_cdpm, robot, tmp_path):
    bag = write_offset_bag(tmp_path / "in.mcap")
    cal = tmp_path / "cal.toml"
    r = run_cdpm("calibrate", bag, "--robot", robot, "-o", cal, "--max-samples", 400)
    assert r.returncode == 0, r.stderr
    assert "cable[0].length_offset" in r.stdout and "±" in r.stdout
    assert "cost:" in r.stdout and "before" in r.stdout and "after" in r.stdout
    assert "400 used" in r.stderr
    doc = tomllib.loads(cal.read_text())
    cables = doc["cable"]
    # The command calibrates with the library: `cdpm.calibrate` on the 400 samples it keeps
    # (every other one) gives the same offsets.
    raw = np.array([readings(i) for i in range(0, 800, 2)])
    _, report = cdpm.calibrate(cdpm.Robot.from_toml(robot), raw[:, [0, 2]], raw[:, [1, 3]])
    lib = {p["name"]: p["estimate"] for p in report["parameters"]}
    for i in range(2):
        for kind, true in [("length", LENGTH_OFFSETS[i]), ("phi", PHI_OFFSETS[i])]:
            value = cables[i][f"{kind}_offset"]
            assert value == pytest.approx(lib[f"cable[{i}].{kind}_offset"], rel=1e-9, abs=1e-12)
            # The noise has an amplitude of 1e-4 on every reading; 400 samples average it
            # down by about √400 (4.5 times that as the bound).
            assert abs(value - true) < 4.5 * 1e-4 / math.sqrt(400), (i, kind, value, true)
    nominal = fusion_rms(run_cdpm, bag, robot, tmp_path, "nominal")
    calibrated = fusion_rms(run_cdpm, bag, cal, tmp_path, "calibrated")
    assert calibrated < 0.3 * nominal, (nominal, calibrated)


def test_calibrate_window_loss_and_fixed(run_cdpm, robot, tmp_path):
    bag = write_offset_bag(tmp_path / "in.mcap", n=400)
    cal = tmp_path / "cal.toml"
    r = run_cdpm("calibrate", bag, "--robot", robot, "-o", cal, "--window", "1..3.5",
                 "--loss", "cauchy", "--anchors", "--scale")
    assert r.returncode == 0, r.stderr
    assert "250 in the window" in r.stderr
    # Free anchors and a free scale: the scale is a gauge freedom, held and explained.
    assert "fixed (held at nominal):" in r.stdout and "length_scale:" in r.stdout
    assert cal.exists()


def test_calibrate_exit_codes(run_cdpm, robot, robot_file, tmp_path):
    bag = write_offset_bag(tmp_path / "in.mcap", n=50)
    cal = tmp_path / "cal.toml"
    r = run_cdpm("calibrate", bag, "--robot", robot, "-o", cal, "--no-offsets")
    assert r.returncode == 2
    r = run_cdpm("calibrate", bag, "--robot", robot, "-o", cal, "--loss", "nope")
    assert r.returncode == 2
    bad = robot_file(ROBOT.replace("anchor = [1.0, 0.0]", "anchor = [1.0, 0.0, 2.0]"), "bad.toml")
    r = run_cdpm("calibrate", bag, "--robot", bad, "-o", cal)
    assert r.returncode == 2 and "cable[1].anchor" in r.stderr
    data = bag.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    r = run_cdpm("calibrate", cut, "--robot", robot, "-o", cal)
    assert r.returncode == 1
    r = run_cdpm("calibrate", tmp_path / "missing.mcap", "--robot", robot, "-o", cal)
    assert r.returncode == 1
    assert not cal.exists()
