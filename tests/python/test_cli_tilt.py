"""Inclinometer readings from logs, through the real binary: the four-cable robot with a `tilt`
section instead of its AHRS; its lengths, swivel angles and roll/pitch computed by
`Robot.measure` with noise at the σ; the inclinometer published as `sensor_msgs/msg/Imu`
(official writer, mcap-ros2-support) with a yaw that changes from message to message (it must
not matter). `cdpm fuse` must give the poses that `Robot.estimate(…, tilt=…)` gives on the
same readings; the same log as CSV (`tilt_roll`, `tilt_pitch` columns) and as JSON lines of
`cdpm live` give the same poses again; `read_log` returns the readings; and the tilt makes
roll and pitch better than without it."""

import json
import math
import subprocess

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
from scipy.spatial.transform import Rotation

import cdpm
from conftest import REPO, joint_state, register_msgdefs, stamp
from test_cli_calibrate_reference import imu_message
from test_cli_imu import IMU

DEG = math.pi / 180
SIGMA_LENGTH, SIGMA_ANGLE, SIGMA_TILT = 1e-3, 0.1 * DEG, 0.1 * DEG
T0, DT, N = 1_700_000_000_000_000_000, 10_000_000, 300
ROBOT = (REPO / "robots/four_cable_pulleys.toml").read_text()


def robot_text(tilt=True):
    """The four-cable robot file without its AHRS, with an inclinometer when `tilt`."""
    lines = [line for line in ROBOT.splitlines(keepends=True)
             if not line.startswith(("attitude =", "imu ="))]
    text = "".join(lines)
    if tilt:
        text = text.replace('model = "spatial_rigid"\n',
                            f'model = "spatial_rigid"\ntilt = {{ sigma = {SIGMA_TILT} }}\n', 1)
    return text


def readings(seed=5):
    """True poses and noisy lengths, swivel angles and tilt of N samples."""
    rng = np.random.default_rng(seed)
    robot = cdpm.Robot.from_toml_str(robot_text())
    t = np.arange(N) * 0.01
    poses = np.column_stack([
        0.3 * np.sin(0.7 * t), 0.25 * np.sin(0.5 * t + 1), 0.9 + 0.1 * np.sin(0.3 * t),
        4 * DEG * np.sin(0.9 * t), 3 * DEG * np.sin(0.6 * t + 0.5), 10 * DEG * np.sin(0.4 * t)])
    lengths, angles, _, tilt = robot.measure(poses)
    lengths = lengths + SIGMA_LENGTH * rng.standard_normal(lengths.shape)
    theta = angles[..., 0] + SIGMA_ANGLE * rng.standard_normal(lengths.shape)
    tilt = tilt + SIGMA_TILT * rng.standard_normal(tilt.shape)
    return poses, lengths, theta, tilt


def write_mcap(path, lengths, theta, tilt):
    names = [f"cable{i + 1}_{k}" for i in range(4) for k in ("length", "theta")]
    yaws = np.linspace(-3, 3, N)
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=65536)
        js, _ = register_msgdefs(w)
        imu = w.register_msgdef("sensor_msgs/msg/Imu", IMU)
        for k in range(N):
            ns = T0 + k * DT
            pos = [float(v) for i in range(4) for v in (lengths[k, i], theta[k, i])]
            w.write_message("/joint_states", js, joint_state(ns, names, pos), log_time=ns)
            q = Rotation.from_euler("ZYX", [yaws[k], tilt[k, 1], tilt[k, 0]]).as_quat()
            w.write_message("/tilt", imu, imu_message(ns, q), log_time=ns)
        w.finish()


def fused_poses(path):
    """Stamp → [x, y, z, rotation vector] of `/cdpm/fusion`, by the official reader."""
    factory = DecoderFactory()
    out = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=["/cdpm/fusion"]):
            m = factory.decoder_for("cdr", schema)(message.data)
            p, q = m.pose.pose.position, m.pose.pose.orientation
            rv = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_rotvec()
            out[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = np.r_[p.x, p.y, p.z, rv]
    return out


def same(a, b, tol=1e-6):
    """Two {stamp: pose} agree: the same stamps, positions and orientations within `tol`."""
    assert a.keys() == b.keys() and len(a) == N
    for t in a:
        assert np.abs(a[t][:3] - b[t][:3]).max() < tol, (t, a[t], b[t])
        turn = (Rotation.from_rotvec(a[t][3:]).inv() * Rotation.from_rotvec(b[t][3:])).magnitude()
        assert turn < tol, (t, turn)


def test_tilt_from_mcap_csv_and_live_gives_the_library_estimate(run_cdpm, cdpm_bin, tmp_path):
    poses, lengths, theta, tilt = readings()
    robot = tmp_path / "tilt.toml"
    robot.write_text(robot_text())
    log = tmp_path / "tilt.mcap"
    write_mcap(log, lengths, theta, tilt)

    out = tmp_path / "fused.mcap"
    r = run_cdpm("fuse", log, "--robot", robot, "-o", out, "--estimators", "fusion",
                 "--report", tmp_path / "rep.json")
    assert r.returncode == 0, r.stderr
    counts = json.loads((tmp_path / "rep.json").read_text())["input_counts"]["tilt"]
    assert counts["topic"] == "/tilt" and counts["reads"] == "tilt"
    assert counts["samples_with_tilt"] == N and counts["invalid"] == 0
    from_mcap = fused_poses(out)

    # The library on the same readings (the yaw of the messages is in none of them).
    lib = cdpm.Robot.from_toml(robot)
    angles = np.stack([theta, np.full_like(theta, np.nan)], axis=-1)
    est = lib.estimate(lengths, angles, tilt=tilt, x0=[0, 0, 0.9, 0, 0, 0])
    assert est.converged.all()
    same(from_mcap, {T0 + k * DT: est.poses[k] for k in range(N)})

    d = cdpm.read_log(log, robot)
    assert np.abs(d["tilt"] - tilt).max() < 1e-12

    # The same readings as CSV columns, and as JSON lines of `cdpm live`.
    csv = tmp_path / "tilt.csv"
    header = ["time"] + [f"cable{i + 1}_{k}" for i in range(4) for k in ("length", "theta")]
    rows = [[str(T0 + k * DT)] + [repr(float(v)) for i in range(4)
                                  for v in (lengths[k, i], theta[k, i])]
            + [repr(float(tilt[k, 0])), repr(float(tilt[k, 1]))] for k in range(N)]
    csv.write_text("\n".join([",".join(header + ["tilt_roll", "tilt_pitch"])]
                             + [",".join(r) for r in rows]) + "\n")
    csv_robot = tmp_path / "tilt-csv.toml"
    csv_robot.write_text(robot_text() + '\n[log.csv]\ntime_unit = "ns"\n')
    out_csv = tmp_path / "from-csv.mcap"
    r = run_cdpm("fuse", csv, "--robot", csv_robot, "-o", out_csv, "--estimators", "fusion")
    assert r.returncode == 0, r.stderr
    same(fused_poses(out_csv), from_mcap)

    lines = [json.dumps({"timestamp_ns": T0 + k * DT, "lengths": lengths[k].tolist(),
                         "theta": theta[k].tolist(), "tilt": tilt[k].tolist()})
             for k in range(N)]
    rec = tmp_path / "live.mcap"
    r = subprocess.run([str(cdpm_bin), "live", "--robot", str(robot), "--bind", "127.0.0.1:0",
                        "--estimators", "fusion", "--record", str(rec)],
                       input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    same(fused_poses(rec), from_mcap)

    # Without the inclinometer (the same log, a file without the tilt section), roll and
    # pitch are worse.
    plain = tmp_path / "plain.toml"
    plain.write_text(robot_text(tilt=False))
    out_plain = tmp_path / "plain.mcap"
    r = run_cdpm("fuse", log, "--robot", plain, "-o", out_plain, "--estimators", "fusion")
    assert r.returncode == 0, r.stderr
    truth = {T0 + k * DT: poses[k] for k in range(N)}

    def roll_pitch_rms(fused):
        err = [(Rotation.from_rotvec(truth[t][3:]).inv() * Rotation.from_rotvec(p[3:]))
               .as_rotvec()[:2] for t, p in fused.items()]
        return math.sqrt(np.mean(np.square(err)))

    with_tilt, without = roll_pitch_rms(from_mcap), roll_pitch_rms(fused_poses(out_plain))
    assert with_tilt < 0.5 * without, (math.degrees(with_tilt), math.degrees(without))
