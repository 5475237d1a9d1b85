"""`cdpm calibrate --reference-topic` through the real binary: a log written by the official
writers (mcap, mcap-ros2-support) with encoder offsets and the marker's poses, in a reference
frame and on a clock 15 ms ahead, on `/mocap/pose`; the calibrated robot file and the report
recover the truth within the reported σ; a log at rest is refused (clock offset
unobservable), and so are self-calibration flags and a missing topic."""

from __future__ import annotations

import re
import tomllib

import numpy as np
from mcap_ros2.writer import Writer as Ros2Writer

import cdpm

from conftest import joint_state, register_msgdefs, stamp
from test_py_reference_calibration import MOUNT, OFFSETS, TAU, Rotation, robot_dict, simulate

T0 = 1_700_000_000_000_000_000


def imu_message(ns, q):
    """A sensor_msgs/msg/Imu carrying the orientation `q` (x, y, z, w) only."""
    none = [-1.0] + [0.0] * 8
    return {"header": {"stamp": stamp(ns), "frame_id": "imu"},
            "orientation": dict(zip("xyzw", map(float, q))), "orientation_covariance": [0.0] * 9,
            "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0}, "angular_velocity_covariance": none,
            "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 0.0},
            "linear_acceleration_covariance": none}


def write_bag(path, sim: dict, imu: bool = False) -> None:
    names = [f"cable{i + 1}_{k}" for i in range(4) for k in ("length", "theta", "phi")]
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=65536)
        js, ps = register_msgdefs(w)
        if imu:
            from test_cli_imu import IMU
            schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU)
            for t, q in zip(sim["times"], Rotation.from_rotvec(sim["attitude"]).as_quat()):
                ns = T0 + round(t * 1e9)
                w.write_message("/imu/data", schema, imu_message(ns, q), log_time=ns)
        for k, t in enumerate(sim["times"]):
            ns = T0 + round(t * 1e9)
            pos = [float(v) for i in range(4) for v in
                   (sim["lengths"][k, i], sim["angles"][k, i, 0], sim["angles"][k, i, 1])]
            w.write_message("/joint_states", js, joint_state(ns, names, pos), log_time=ns)
        for t, p in zip(sim["reference_times"], sim["reference"]):
            ns = T0 + round(t * 1e9)
            msg = {"header": {"stamp": stamp(ns), "frame_id": "mocap"},
                   "pose": {"position": dict(zip("xyz", map(float, p[:3]))),
                            "orientation": dict(zip("xyzw", map(float, p[3:])))}}
            w.write_message("/mocap/pose", ps, msg, log_time=ns)
        w.finish()


def robot_toml(robot_file):
    return robot_file(cdpm.Robot.from_dict(robot_dict(attitude=False)).to_toml_str())


def test_recovers_offsets_and_clock_offset(run_cdpm, robot_file, tmp_path):
    sim = simulate(1000, 21)
    bag = tmp_path / "in.mcap"
    write_bag(bag, sim)
    cal = tmp_path / "cal.toml"
    r = run_cdpm("calibrate", bag, "--robot", robot_toml(robot_file), "-o", cal,
                 "--reference-topic", "/mocap/pose")
    assert r.returncode == 0, r.stderr
    rows = {m[1]: (float(m[2]), float(m[3])) for m in re.finditer(
        r"^\s+(\S+)\s+\S+\s+(\S+)\s+± (\S+)$", r.stdout, re.M)}
    tau, sd = rows["clock_offset"]
    assert abs(tau - TAU) <= 4 * sd and sd < 0.005, (tau, sd)
    assert "held out: 300 samples" in r.stdout
    doc = tomllib.loads(cal.read_text())
    for i, c in enumerate(doc["cable"]):
        for k, key in enumerate(["length_offset", "theta_offset", "phi_offset"]):
            est, s = rows[f"cable[{i}].{key}"]
            assert c[key] == est or abs(c[key] - est) <= 1e-6 * max(1.0, abs(est))
            assert abs(c[key] - OFFSETS[i, k]) <= 4 * s, (i, key, c[key], OFFSETS[i, k], s)
    # The same samples through the library give the same clock offset.
    _, rep = cdpm.calibrate(
        cdpm.Robot.from_dict(robot_dict(attitude=False)), sim["lengths"], sim["angles"],
        times=sim["times"], reference=sim["reference"], reference_times=sim["reference_times"])
    assert abs(rep["clock_offset"] - tau) < 1e-5


def test_refuses_what_it_cannot_do(run_cdpm, robot_file, tmp_path):
    robot = robot_toml(robot_file)
    still = tmp_path / "still.mcap"
    write_bag(still, simulate(300, 4, moving=False))
    out = tmp_path / "cal.toml"
    r = run_cdpm("calibrate", still, "--robot", robot, "-o", out, "--reference-topic", "/mocap/pose")
    assert r.returncode == 1 and "clock_offset" in r.stderr, r.stderr
    assert not out.exists()
    r = run_cdpm("calibrate", still, "--robot", robot, "-o", out, "--reference-topic", "/nope")
    assert r.returncode == 1 and "/nope" in r.stderr, r.stderr
    r = run_cdpm("calibrate", still, "--robot", robot, "-o", out, "--reference-topic",
                 "/mocap/pose", "--anchors")
    assert r.returncode == 2 and "--anchors" in r.stderr, r.stderr
    assert not out.exists()


def test_recovers_the_attitude_mount_from_the_imu(run_cdpm, robot_file, tmp_path):
    """The same log with the AHRS's orientations as sensor_msgs/msg/Imu on /imu/data (the
    default topic of a robot file with an `attitude` section): the mount is estimated with
    the rest, within 4 reported σ of the simulated one, and written to the robot file."""
    sim = simulate(1000, 23)
    bag = tmp_path / "imu.mcap"
    write_bag(bag, sim, imu=True)
    cal = tmp_path / "cal.toml"
    robot = robot_file(cdpm.Robot.from_dict(robot_dict()).to_toml_str())
    r = run_cdpm("calibrate", bag, "--robot", robot, "-o", cal, "--reference-topic", "/mocap/pose")
    assert r.returncode == 0, r.stderr
    rows = {m[1]: (float(m[2]), float(m[3])) for m in re.finditer(
        r"^\s+(\S+)\s+\S+\s+(\S+)\s+± (\S+)$", r.stdout, re.M)}
    est = Rotation.from_rotvec([rows[f"attitude.mount.{a}"][0] for a in "xyz"])
    err = (Rotation.from_rotvec(MOUNT) * est.inv()).as_rotvec()
    for a, e in zip("xyz", err):
        sd = rows[f"attitude.mount.{a}"][1]
        assert 0 < sd < 0.01 and abs(e) <= 4 * sd, (a, e, sd)
    tau, sd = rows["clock_offset"]
    assert abs(tau - TAU) <= 4 * sd, (tau, sd)
    assert re.search(r"held out: 300 samples; .* attitude (\S+) rad", r.stdout)
    doc = tomllib.loads(cal.read_text())
    assert np.allclose(doc["attitude"]["mount"], [rows[f"attitude.mount.{a}"][0] for a in "xyz"],
                       rtol=0, atol=1e-6)  # the report prints 6 decimals
