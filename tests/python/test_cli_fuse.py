"""`cdpm fuse`, `cdpm simulate` and `cdpm demo` through the real binary: logs written by the
official Python writers (mcap, mcap-ros2-support) are read, and what cdpm writes is decoded by
the official reader with the mcap_ros2 decoder."""

import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation
from mcap.writer import Writer as McapWriter
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

import cdpm
import foxglove_msgs
from conftest import (
    PLANAR_JOINTS, REPO, T0, joint_state, planar_measure, planar_pose_stamped, planar_robot_toml,
    register_msgdefs,
)

ROBOT = planar_robot_toml(sigma_length=0.01, sigma_angle=0.0349)


def truth_xy(i):
    return 0.5 + 0.2 * math.sin(i / 40), -0.5 + 0.1 * math.cos(i / 25)


def write_planar_bag(path, n=300, split=False, extras=True):
    """Exact measurements of a planar robot, as rosbag2 records them, plus ground truth."""
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=2048)
        js, ps = register_msgdefs(w)
        for i in range(n):
            t = T0 + i * 10_000_000
            x, y = truth_xy(i)
            l1, l2, p1, p2 = planar_measure(x, y)
            names = list(PLANAR_JOINTS)
            pos = [l1, p1, l2, p2]
            if extras and i == 50:
                pos[1] = float("nan")  # a NaN value: missing, not a crash
            if extras and i == 60:
                names, pos = names + ["gripper"], pos + [0.3]  # an unknown joint
            if extras and i == 70:
                pos = pos[:3]  # fewer positions than names
            if split:
                w.write_message("/lengths", js, joint_state(t, [names[0], names[2]],
                                                            [pos[0], pos[2]]), log_time=t)
                ta = t + 100_000
                w.write_message("/angles", js, joint_state(ta, [names[1], names[3]],
                                                           [pos[1], pos[3]]), log_time=ta)
            else:
                w.write_message("/joint_states", js, joint_state(t, names, pos, frame_id="b"),
                                log_time=t)
            w.write_message("/ground_truth", ps, planar_pose_stamped(t, x, y), log_time=t)
        w.finish()
    return path


def read_all(path):
    factory = DecoderFactory()
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.message_encoding == "cdr":
                decoded = factory.decoder_for(channel.message_encoding, schema)(message.data)
            elif channel.message_encoding == "protobuf":
                decoded = foxglove_msgs.decode(schema, channel, message.data)
            else:
                decoded = json.loads(message.data)
            out.setdefault(channel.topic, []).append((schema, channel, message, decoded))
    return out


def stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def nearest(stamped, t, tolerance_ns=500_000):
    """The message of `stamped` ({stamp: message}) nearest to `t` within the tolerance."""
    keys = np.array(sorted(stamped))
    k = keys[np.argmin(np.abs(keys - t))]
    return stamped[k] if abs(k - t) <= tolerance_ns else None


def joint_values(messages, cables, kinds):
    """{stamp: {(cable, kind): value}} of decoded JointState messages."""
    out = {}
    for *_, msg in messages:
        values = dict(zip(msg.name, msg.position))
        out[stamp_ns(msg)] = {(i, k): values.get(f"cable{i + 1}_{k}", np.nan)
                              for i in range(cables) for k in kinds}
    return out


def estimates_and_truth(by_topic, estimator):
    """The estimator's poses as (stamp, position, rotation vector), and the ground truth
    positions by stamp, decoded by the official reader."""
    poses = []
    for *_, msg in by_topic[f"/cdpm/{estimator}"]:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        poses.append((stamp_ns(msg), np.array([p.x, p.y, p.z]),
                      Rotation.from_quat([q.x, q.y, q.z, q.w]).as_rotvec()))
    truth = {stamp_ns(msg): np.array([msg.pose.position.x, msg.pose.position.y,
                                      msg.pose.position.z])
             for *_, msg in by_topic["/ground_truth"]}
    return poses, truth


def rms_cm(poses, truth, dims):
    """The rms position error [cm] against the nearest ground truth within 0.5 ms."""
    e = [p[:dims] - nearest(truth, t)[:dims] for t, p, _ in poses if nearest(truth, t) is not None]
    return 100 * math.sqrt(np.mean([v @ v for v in e])), len(e)


@pytest.fixture
def robot(robot_file):
    return robot_file(ROBOT)


def test_fuse_official_bag(run_cdpm, robot, tmp_path):
    bag = write_planar_bag(tmp_path / "in.mcap")
    out = tmp_path / "out.mcap"
    report = tmp_path / "report.json"
    r = run_cdpm("fuse", bag, "--robot", robot, "-o", out, "--report", report)
    assert r.returncode == 0, r.stderr
    assert "position error" in r.stdout
    by_topic = read_all(out)
    # Input copied through.
    assert len(by_topic["/joint_states"]) == 300 and len(by_topic["/ground_truth"]) == 300
    for est in ["lengths", "angles", "fusion"]:
        poses = by_topic[f"/cdpm/{est}"]
        schema = poses[0][0]
        assert schema.name == "geometry_msgs/msg/PoseWithCovarianceStamped"
        assert schema.encoding == "ros2msg"
        assert len(poses) >= 295
        for _, _, m, msg in poses[:: 37]:
            i = (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec - T0) // 10_000_000
            x, y = truth_xy(i)
            assert abs(msg.pose.pose.position.x - x) < 1e-6
            assert abs(msg.pose.pose.position.y - y) < 1e-6
            assert msg.header.frame_id == "world"
            assert len(msg.pose.covariance) == 36 and msg.pose.covariance[0] > 0
        fox = by_topic[f"/cdpm/{est}/foxglove"]
        assert fox[0][0].name == "foxglove.PoseInFrame"
        foxglove_msgs.check_schema(fox[0][0], fox[0][1])
        # The same pose as the ROS 2 message of the same sample.
        assert len(fox) == len(poses)
        for (_, _, _, ros), (_, _, _, f) in zip(poses[:: 37], fox[:: 37]):
            assert foxglove_msgs.stamp_ns(f.timestamp) == stamp_ns(ros)
            assert f.frame_id == "world"
            assert f.pose.position.x == ros.pose.pose.position.x
            assert f.pose.position.y == ros.pose.pose.position.y
            assert f.pose.orientation.w == ros.pose.pose.orientation.w
    diag = by_topic["/cdpm/diagnostics"]
    assert len(diag) == 300
    assert diag[0][3]["fusion"]["converged"] is True
    rep = json.loads(report.read_text())
    c = rep["input_counts"]
    assert c["samples"] == 300
    assert c["nan_values"] == 1
    assert c["unknown_joints"] == ["gripper"]
    assert c["joint_count_mismatches"] == 1
    for e in rep["estimators"]:
        assert e["errors"]["raw"]["max_cm"] < 1e-3
        assert e["errors"]["raw"]["samples"] >= 295


def test_fuse_split_topics_paired(run_cdpm, robot, tmp_path):
    bag = write_planar_bag(tmp_path / "in.mcap", split=True, extras=False)
    out = tmp_path / "out.mcap"
    r = run_cdpm("fuse", bag, "--robot", robot, "-o", out, "--topic", "/lengths",
                 "--topic", "/angles", "--estimators", "fusion", "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["input_counts"]["samples"] == 300
    assert rep["input_counts"]["paired_messages"] == 300
    assert rep["input_counts"]["incomplete_samples"] == 0
    by_topic = read_all(out)
    assert "/cdpm/lengths" not in by_topic and len(by_topic["/cdpm/fusion"]) == 300


def test_json_input_channel(run_cdpm, robot, tmp_path):
    path = tmp_path / "json.mcap"
    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start()
        sid = w.register_schema("cdpm.CableSample", "jsonschema", b"{}")
        cid = w.register_channel("/joint_states", "json", sid)
        for i in range(50):
            x, y = truth_xy(i)
            l1, l2, p1, p2 = planar_measure(x, y)
            t = T0 + i * 10_000_000
            msg = {"timestamp_ns": t, "lengths": [l1, l2], "phi": [p1, None if i == 5 else p2]}
            w.add_message(cid, log_time=t, data=json.dumps(msg).encode(), publish_time=t)
        w.finish()
    out = tmp_path / "out.mcap"
    r = run_cdpm("fuse", path, "--robot", robot, "-o", out, "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["input_counts"]["samples"] == 50
    assert rep["input_counts"]["missing_measurements"] == 1
    msgs = read_all(out)["/cdpm/fusion"]
    x, y = truth_xy(10)
    assert abs(msgs[10][3].pose.pose.position.x - x) < 1e-6


def test_truncated_input_exit_1(run_cdpm, robot, tmp_path):
    bag = write_planar_bag(tmp_path / "in.mcap")
    data = bag.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    out = tmp_path / "out.mcap"
    r = run_cdpm("fuse", cut, "--robot", robot, "-o", out)
    assert r.returncode == 1
    assert "byte" in r.stderr
    # What could be read was processed and written, as a valid file.
    by_topic = read_all(out)
    assert 0 < len(by_topic["/cdpm/fusion"]) < 300


def test_usage_errors_exit_2(run_cdpm, robot, robot_file, tmp_path):
    bag = write_planar_bag(tmp_path / "in.mcap", n=5)
    bad = robot_file(ROBOT.replace("anchor = [1.0, 0.0]", "anchor = [1.0, 0.0, 2.0]"), "bad.toml")
    r = run_cdpm("fuse", bag, "--robot", bad, "-o", tmp_path / "o.mcap")
    assert r.returncode == 2
    # The line of cable 1's `anchor =` (the header is line 10).
    line = 1 + ROBOT.splitlines().index("anchor = [1.0, 0.0]")
    assert f"bad.toml:{line}: cable[1].anchor:" in r.stderr, r.stderr
    r = run_cdpm("fuse", bag, "--robot", robot, "-o", tmp_path / "o.mcap", "--estimators", "x")
    assert r.returncode == 2
    assert not (tmp_path / "o.mcap").exists()


def test_no_measurements_exit_1(run_cdpm, robot, tmp_path):
    bag = write_planar_bag(tmp_path / "in.mcap", n=5)
    r = run_cdpm("fuse", bag, "--robot", robot, "-o", tmp_path / "o.mcap", "--topic", "/nope")
    assert r.returncode == 1
    assert "/nope" in r.stderr


def test_simulate_reproducible_and_fusable(run_cdpm, tmp_path):
    """The paper's robot with every simulated error source: each fused pose is the optimum
    of eq. (19) for the measurements of its message, computed independently by SciPy, and
    the reported rms is the one of those poses against the ground truth."""
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    for p in (a, b):
        r = run_cdpm("simulate", "--robot", "builtin:paper_planar", "-o", p, "--samples", 500,
                     "--seed", 7)
        assert r.returncode == 0, r.stderr
    assert a.read_bytes() == b.read_bytes()
    by_topic = read_all(a)
    js = by_topic["/joint_states"]
    assert js[0][0].name == "sensor_msgs/msg/JointState"
    names = set(js[0][3].name)
    assert {"cable1_length", "cable1_phi", "cable2_length", "cable2_phi"} >= names
    assert len(by_topic["/ground_truth"]) == 500
    out = tmp_path / "f.mcap"
    r = run_cdpm("fuse", a, "--robot", "builtin:paper_planar", "-o", out, "--report",
                 tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    fusion = [e for e in rep["estimators"] if e["estimator"] == "fusion"][0]

    # The robot file's σ; anchors (0, 0), (1, 0); default anchor frames (docs/conventions.md).
    sl, sa = 0.01, 0.0349
    measured = joint_values(js, 2, ["length", "phi"])
    fused = read_all(out)
    poses, truth = estimates_and_truth(fused, "fusion")
    assert len(poses) == fusion["converged"] >= 490
    for t, p, _ in poses:
        z = measured[t]

        def residuals(x):
            h = {(0, "length"): math.hypot(x[0], x[1]), (1, "length"): math.hypot(1 - x[0], x[1]),
                 (0, "phi"): math.atan2(x[0], -x[1]), (1, "phi"): math.atan2(1 - x[0], -x[1])}
            return np.array([(z[k] - h[k]) / (sl if k[1] == "length" else sa)
                             for k in h if not math.isnan(z[k])])

        ref = least_squares(residuals, nearest(truth, t)[:2], xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert np.abs(p[:2] - ref.x).max() < 1e-6, (t, p, ref.x)
    rms, matched = rms_cm(poses, truth, 2)
    assert fusion["errors"]["raw"]["samples"] == matched
    assert fusion["errors"]["raw"]["rms_cm"] == pytest.approx(rms, rel=1e-9)


def test_simulate_split_and_spatial(run_cdpm, tmp_path):
    """CoGiRo, lengths and angles on separate topics: each fused pose, paired from the two
    messages, is the optimum of the library's estimator for them (a solve started at it
    stays there), and the reported rms is the one of those poses."""
    p = tmp_path / "s.mcap"
    r = run_cdpm("simulate", "--robot", "builtin:cogiro", "-o", p, "--samples", 200,
                 "--split-topics")
    assert r.returncode == 0, r.stderr
    by_topic = read_all(p)
    assert len(by_topic["/joint_states/angles"][0][3].name) >= 15
    out = tmp_path / "f.mcap"
    r = run_cdpm("fuse", p, "--robot", "builtin:cogiro", "-o", out, "--topic",
                 "/joint_states/lengths", "--topic", "/joint_states/angles", "--report",
                 tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["input_counts"]["samples"] == 200
    fusion = [e for e in rep["estimators"] if e["estimator"] == "fusion"][0]
    assert fusion["converged"] >= 195

    robot = cdpm.Robot.from_toml(REPO / "robots/cogiro.toml")
    m = robot.cables
    lengths_by_t = joint_values(by_topic["/joint_states/lengths"], m, ["length"])
    angles_by_t = joint_values(by_topic["/joint_states/angles"], m, ["theta", "phi"])
    poses, truth = estimates_and_truth(read_all(out), "fusion")
    assert len(poses) == fusion["converged"]
    lengths = np.full((len(poses), m), np.nan)
    angles = np.full((len(poses), m, 2), np.nan)
    for k, (t, _, _) in enumerate(poses):
        lz, az = nearest(lengths_by_t, t), nearest(angles_by_t, t)
        for i in range(m):
            if lz is not None:
                lengths[k, i] = lz[(i, "length")]
            if az is not None:
                angles[k, i] = [az[(i, "theta")], az[(i, "phi")]]
    x0 = np.array([np.concatenate([p, rv]) for _, p, rv in poses])
    again = robot.estimate(lengths, angles, x0=x0, warm_start=False)
    assert again.converged.all()
    assert np.abs(again.poses[:, :3] - x0[:, :3]).max() < 1e-6
    assert np.abs(again.poses[:, 3:] - x0[:, 3:]).max() < 1e-6
    rms, matched = rms_cm(poses, truth, 3)
    assert fusion["errors"]["raw"]["samples"] == matched
    assert fusion["errors"]["raw"]["rms_cm"] == pytest.approx(rms, rel=1e-9)


def test_demo(run_cdpm, tmp_path):
    d = tmp_path / "demo"
    r = run_cdpm("demo", "--out", d, "--samples", 1000)
    assert r.returncode == 0, r.stderr
    for name in ["sim.mcap", "fused.mcap", "report.json", "trajectory.svg", "robot.toml"]:
        assert (d / name).exists(), name
    assert "paper I rms" in r.stdout and "fusion" in r.stdout
    assert (d / "trajectory.svg").read_text().startswith("<svg")
    # Fuse, self-calibrate from the same log, fuse again: both tables, and a calibration that
    # helps. The simulation's constant offsets (~1 cm, ~2°) dominate the nominal robot's
    # error; the calibrated robot's error is left with noise and backlash (±2 mm).
    for name in ["calibrated.toml", "fused-calibrated.mcap", "report-calibrated.json",
                 "trajectory-calibrated.svg"]:
        assert (d / name).exists(), name
    assert "2. Self-calibrated" in r.stdout and "3. Fused again" in r.stdout
    before = json.loads((d / "report.json").read_text())
    after = json.loads((d / "report-calibrated.json").read_text())
    rms = lambda rep: {e["estimator"]: e["errors"]["raw"]["rms_cm"] for e in rep["estimators"]}
    b, a = rms(before), rms(after)
    for est in ["lengths", "angles", "fusion"]:
        assert a[est] < 0.6 * b[est], (est, a[est], b[est])
        assert a[est] < 0.6, (est, a[est])
    # Each figure also as PNG, twice the SVG's width (read from the PNG's own header).
    for stem in ["trajectory", "trajectory-calibrated"]:
        png = (d / f"{stem}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and png[12:16] == b"IHDR"
        svg = (d / f"{stem}.svg").read_text()
        width = float(svg.split('width="', 1)[1].split('"', 1)[0])
        assert int.from_bytes(png[16:20], "big") == math.ceil(2 * width)
    cal = (d / "calibrated.toml").read_text()
    assert "length_offset" in cal and "phi_offset" in cal
