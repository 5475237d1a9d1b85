"""`cdpm fuse --estimators …,filter,smoother` through the real binary: a 1 kHz simulated log
with white noise at the robot file's σ, every new topic decoded by the official reader (mcap,
mcap-ros2-support), errors measured against the simulation's truth, twists against the finite
differences of the truth."""

import csv
import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

# White noise at the robot files' σ (1 cm, 2°), nothing else: the setting of docs/tracking.md
# §Accuracy at 1 kHz (without its dropouts), where the filter's rms is 0.24 and the smoother's
# 0.12 of the fusion's.
WHITE_NOISE = [
    "--length-offset", "0", "--backlash", "0", "--angle-offset", "0",
    "--length-noise", "0.01", "--angle-noise", "0.0349",
    "--length-resolution", "0", "--angle-resolution", "0", "--truth-noise", "0",
]
POSE = "geometry_msgs/msg/PoseWithCovarianceStamped"
TWIST = "geometry_msgs/msg/TwistWithCovarianceStamped"


def read_topics(path):
    """Every cdr message of an MCAP file, decoded: topic → [(schema name, message)]."""
    factory = DecoderFactory()
    out = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if channel.message_encoding != "cdr":
                continue
            decoded = factory.decoder_for("cdr", schema)(message.data)
            out.setdefault(channel.topic, []).append((schema.name, decoded))
    return out


def stamp_ns(m):
    return m.header.stamp.sec * 10**9 + m.header.stamp.nanosec


def quat_rotvec_diff(q1, q0):
    """The rotation vector of q1 q0⁻¹ (quaternions x, y, z, w): the turn from q0 to q1 in
    the world frame."""
    x0, y0, z0, w0 = q0
    x1, y1, z1, w1 = q1
    # q1 * conj(q0)
    w = w1 * w0 + x1 * x0 + y1 * y0 + z1 * z0
    x = -w1 * x0 + x1 * w0 - y1 * z0 + z1 * y0
    y = -w1 * y0 + y1 * w0 - z1 * x0 + x1 * z0
    z = -w1 * z0 + z1 * w0 - x1 * y0 + y1 * x0
    v = np.array([x, y, z])
    if w < 0:
        v, w = -v, -w
    s = np.linalg.norm(v)
    return v * (2 * np.arctan2(s, w) / s) if s > 0 else v * 2


@pytest.fixture(scope="module")
def fused(tmp_path_factory, cdpm_bin):
    """CoGiRo at 1 kHz for 2 s, fused by fusion, filter and smoother."""
    import subprocess

    d = tmp_path_factory.mktemp("tracking")
    sim, out, report = d / "sim.mcap", d / "out.mcap", d / "report.json"
    run = lambda *a: subprocess.run([str(cdpm_bin), *map(str, a)], capture_output=True,
                                    text=True, timeout=600)
    r = run("simulate", "--robot", "builtin:cogiro", "-o", sim, "--rate", "1000",
            "--samples", "2000", "--period", "10", "--seed", "5", *WHITE_NOISE)
    assert r.returncode == 0, r.stderr
    r = run("fuse", sim, "--robot", "builtin:cogiro", "-o", out, "--report", report,
            "--estimators", "fusion,filter,smoother")
    assert r.returncode == 0, r.stderr
    return {"dir": d, "sim": sim, "topics": read_topics(out),
            "report": json.loads(report.read_text()), "run": run}


def truth(topics):
    """The truth's stamps [ns], positions and quaternions, in time order."""
    gt = sorted((stamp_ns(m), m.pose) for _, m in topics["/ground_truth"])
    t = np.array([s for s, _ in gt])
    p = np.array([[q.position.x, q.position.y, q.position.z] for _, q in gt])
    q = np.array([[q.orientation.x, q.orientation.y, q.orientation.z, q.orientation.w]
                  for _, q in gt])
    return t, p, q


def position_rms(topics, est):
    t, p, _ = truth(topics)
    index = {s: i for i, s in enumerate(t)}
    err = []
    for _, m in topics[f"/cdpm/{est}"]:
        i = index.get(stamp_ns(m))
        if i is None:
            continue
        x = m.pose.pose.position
        err.append(np.array([x.x, x.y, x.z]) - p[i])
    assert len(err) > 1900, (est, len(err))
    return float(np.sqrt(np.mean(np.sum(np.square(err), axis=1))))


def test_new_topics_have_their_schemas_and_every_sample(fused):
    topics = fused["topics"]
    samples = fused["report"]["input_counts"]["samples"]
    for est in ["filter", "smoother"]:
        poses, twists = topics[f"/cdpm/{est}"], topics[f"/cdpm/{est}/twist"]
        assert {s for s, _ in poses} == {POSE}
        assert {s for s, _ in twists} == {TWIST}
        assert len(poses) == len(twists) == samples
        assert [stamp_ns(m) for _, m in poses] == [stamp_ns(m) for _, m in twists]
        assert all(m.header.frame_id == "world" for _, m in poses + twists)


def test_covariances_are_symmetric_positive(fused):
    for est in ["filter", "smoother"]:
        for topic, field in [(f"/cdpm/{est}", "pose"), (f"/cdpm/{est}/twist", "twist")]:
            for _, m in fused["topics"][topic]:
                c = np.array(getattr(m, field).covariance).reshape(6, 6)
                assert np.allclose(c, c.T, rtol=0, atol=1e-15), topic
                assert np.linalg.eigvalsh(c).min() > 0, topic


def test_filter_beats_fusion_and_smoother_beats_filter(fused):
    topics = fused["topics"]
    rms = {e: position_rms(topics, e) for e in ["fusion", "filter", "smoother"]}
    # docs/tracking.md measures 0.24 (filter / fused) and 0.5 (smoother / filter) on this
    # setting; the bounds leave a factor of two and of 1.5 for the seed and the shorter log.
    assert rms["filter"] < 0.5 * rms["fusion"], rms
    assert rms["smoother"] < 0.75 * rms["filter"], rms
    # The report's error table says the same, from the same estimates.
    report = {e["estimator"]: e for e in fused["report"]["estimators"]}
    assert list(report) == ["fusion", "filter", "smoother"]
    for est, value in rms.items():
        assert report[est]["errors"]["raw"]["rms_cm"] == pytest.approx(100 * value, rel=1e-6)
        assert report[est]["converged"] == fused["report"]["input_counts"]["samples"]


def test_twist_follows_the_truths_velocity(fused):
    topics = fused["topics"]
    t, p, q = truth(topics)
    ts = t * 1e-9
    v_true = np.gradient(p, ts, axis=0)
    # Angular velocity in the world frame: central differences of the orientation.
    w_true = np.zeros_like(p)
    for i in range(1, len(t) - 1):
        w_true[i] = quat_rotvec_diff(q[i + 1], q[i - 1]) / (ts[i + 1] - ts[i - 1])
    index = {s: i for i, s in enumerate(t)}
    speed = np.sqrt(np.mean(np.sum(v_true**2, axis=1)))
    turn = np.sqrt(np.mean(np.sum(w_true[1:-1] ** 2, axis=1)))
    assert speed > 0.5 and turn > 0.01, (speed, turn)  # a moving platform
    errors = {}
    for est in ["filter", "smoother"]:
        ev, ew, var_w = [], [], []
        for _, m in topics[f"/cdpm/{est}/twist"][100:]:  # after the twist's start-up (0.1 s)
            i = index.get(stamp_ns(m))
            if i is None or i in (0, len(t) - 1):
                continue
            lin, ang = m.twist.twist.linear, m.twist.twist.angular
            ev.append(np.array([lin.x, lin.y, lin.z]) - v_true[i])
            ew.append(np.array([ang.x, ang.y, ang.z]) - w_true[i])
            var_w.append(np.trace(np.array(m.twist.covariance).reshape(6, 6)[3:, 3:]))
        lin_rms = np.sqrt(np.mean(np.sum(np.square(ev), axis=1)))
        ang_rms = np.sqrt(np.mean(np.sum(np.square(ew), axis=1)))
        errors[est] = (lin_rms, ang_rms)
        # Measured: 0.08 (filter) and 0.04 (smoother) of the rms speed.
        assert lin_rms < 0.2 * speed, (est, lin_rms, speed)
        # The platform turns slowly (0.05 rad/s rms), below what 2° angles resolve in the
        # angular velocity: the error is checked against the twist's own σ instead, which it
        # must not exceed (measured: half of it).
        assert ang_rms < np.sqrt(np.mean(var_w)), (est, ang_rms, np.sqrt(np.mean(var_w)))
    assert errors["smoother"][0] < errors["filter"][0], errors
    assert errors["smoother"][1] < errors["filter"][1], errors


def test_csv_output_has_the_filter_and_smoother_columns(fused):
    out = fused["dir"] / "out.csv"
    r = fused["run"]("fuse", fused["sim"], "--robot", "builtin:cogiro", "-o", out,
                     "--estimators", "filter,smoother,fusion", "--process-noise", "1,1")
    assert r.returncode == 0, r.stderr
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == fused["report"]["input_counts"]["samples"]
    mcap_poses = {e: [m.pose.pose.position for _, m in fused["topics"][f"/cdpm/{e}"]]
                  for e in ["filter", "smoother"]}
    for est in ["filter", "smoother"]:
        for row, p in zip(rows[::97], mcap_poses[est][::97]):
            assert float(row[f"{est}_x"]) == pytest.approx(p.x, abs=1e-9)
            assert float(row[f"{est}_z"]) == pytest.approx(p.z, abs=1e-9)
            assert float(row[f"{est}_sd_x"]) > 0 and row[f"{est}_converged"] == "1"


def test_planar_twist_fills_the_unused_components_with_zero(tmp_path, run_cdpm):
    sim, out = tmp_path / "sim.mcap", tmp_path / "out.mcap"
    r = run_cdpm("simulate", "--robot", "builtin:paper_planar", "-o", sim, "--rate", "1000",
                 "--samples", "300", *WHITE_NOISE)
    assert r.returncode == 0, r.stderr
    r = run_cdpm("fuse", sim, "--robot", "builtin:paper_planar", "-o", out,
                 "--estimators", "filter")
    assert r.returncode == 0, r.stderr
    twists = read_topics(out)["/cdpm/filter/twist"]
    assert len(twists) > 290
    for _, m in twists:
        tw, c = m.twist.twist, np.array(m.twist.covariance).reshape(6, 6)
        assert (tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z) == (0, 0, 0, 0)
        # x, y owned; the rest 0, as the pose topics write them (docs/conventions.md).
        assert np.all(c[2:, :] == 0) and np.all(c[:, 2:] == 0)
        assert np.linalg.eigvalsh(c[:2, :2]).min() > 0


@pytest.mark.parametrize("flags,message", [
    (["--estimators", "fusion,kalman"], "invalid value 'kalman'"),
    (["--estimators", "filter", "--process-noise", "0,1"], "--process-noise"),
    (["--estimators", "filter", "--process-noise", "1"], "--process-noise"),
    (["--estimators", "filter", "--process-noise", "nan,1"], "--process-noise"),
    (["--estimators", "smoother", "--process-noise", "1,-2"], "--process-noise"),
    (["--estimators", "smoother", "--tracking-memory", "x"], "--tracking-memory"),
])
def test_bad_flags_exit_2(fused, flags, message):
    out = fused["dir"] / "bad.mcap"
    r = fused["run"]("fuse", fused["sim"], "--robot", "builtin:cogiro", "-o", out, *flags)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert message in r.stderr, r.stderr
    assert not out.exists()


def test_a_log_beyond_the_tracking_memory_is_refused_before_any_output(fused):
    out = fused["dir"] / "big.mcap"
    r = fused["run"]("fuse", fused["sim"], "--robot", "builtin:cogiro", "-o", out,
                     "--estimators", "fusion,smoother", "--tracking-memory", "1")
    assert r.returncode == 1, r.stderr
    assert "the smoother would hold" in r.stderr and "--tracking-memory 1 MiB" in r.stderr
    assert not out.exists()
