"""Every Foxglove message `cdpm fuse` writes (PoseInFrame, FrameTransform, SceneUpdate), decoded
with Foxglove's published protobuf classes and checked against the simulation's truth and the
robot file: poses within a bound from the noise, anchors where the robot file puts them, each
cable's colour the documented colour of its normalised residual (computed here from the
measurements), the ellipse the covariance of the measurement noise."""

import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.writer import Writer as Ros2Writer

import foxglove_msgs
from conftest import (
    PLANAR_JOINTS, T0, joint_state, planar_measure, planar_pose_stamped, planar_robot_toml,
    register_msgdefs,
)

SIGMA_L, SIGMA_A = 0.001, 0.002
N, DT = 300, 10_000_000  # 100 Hz
RATE = 20  # Hz: every 5th sample


def truth_xy(i):
    return 0.5 + 0.2 * math.sin(i / 40), -0.5 + 0.1 * math.cos(i / 25)


def h(xy):
    """[l1, phi1, l2, phi2] (the bag's joint order) at (x, y)."""
    l1, l2, p1, p2 = planar_measure(*xy)
    return np.array([l1, p1, l2, p2])


SIGMAS = np.array([SIGMA_L, SIGMA_A, SIGMA_L, SIGMA_A])


def noise_cov(xy):
    """(JᵀWJ)⁻¹ of the four measurements at (x, y), J by central differences."""
    e = 1e-6
    j = np.column_stack([(h(np.add(xy, d)) - h(np.subtract(xy, d))) / (2 * e)
                         for d in ([e, 0], [0, e])])
    jw = j / SIGMAS[:, None]
    return np.linalg.inv(jw.T @ jw)


def colour(r):
    """docs/foxglove/README.md: green 0, yellow 2.5, red from 5 on, linear; grey unknown."""
    green, yellow, red = (0.1, 0.8, 0.2), (1.0, 0.85, 0.0), (0.9, 0.1, 0.1)
    if math.isnan(r):
        return (0.6, 0.6, 0.6)
    u = min(abs(r) / 5.0, 1.0) * 2.0
    a, b, s = (green, yellow, u) if u <= 1 else (yellow, red, u - 1)
    return tuple(a[k] + (b[k] - a[k]) * s for k in range(3))


@pytest.fixture(scope="module")
def fused(tmp_path_factory, cdpm_bin):
    import subprocess
    d = tmp_path_factory.mktemp("scene")
    rng = np.random.default_rng(7)
    z = {}
    with open(d / "in.mcap", "wb") as f:
        w = Ros2Writer(f, chunk_size=4096)
        js, ps = register_msgdefs(w)
        for i in range(N):
            t = T0 + i * DT
            xy = truth_xy(i)
            z[t] = h(xy) + rng.normal(0.0, SIGMAS)
            w.write_message("/joint_states", js, joint_state(t, PLANAR_JOINTS, list(z[t])),
                            log_time=t)
            w.write_message("/ground_truth", ps, planar_pose_stamped(t, *xy), log_time=t)
        w.finish()
    (d / "robot.toml").write_text(planar_robot_toml(SIGMA_L, SIGMA_A))
    r = subprocess.run([str(cdpm_bin), "fuse", str(d / "in.mcap"), "--robot", str(d / "robot.toml"),
                        "-o", str(d / "out.mcap"), "--scene-rate", str(RATE)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    by_topic = {}
    with open(d / "out.mcap", "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if channel.message_encoding != "protobuf":
                continue
            # Every Foxglove message, with the published classes.
            foxglove_msgs.check_schema(schema, channel)
            msg = foxglove_msgs.decode(schema, channel, message.data)
            fields = msg.DESCRIPTOR.fields_by_name
            ts = msg.timestamp if "timestamp" in fields else msg.entities[0].timestamp
            assert foxglove_msgs.stamp_ns(ts) == message.log_time
            by_topic.setdefault(channel.topic, []).append((schema.name, msg))
    return z, by_topic


def test_every_foxglove_topic_and_type(fused):
    _, by_topic = fused
    want = {"/cdpm/scene": "foxglove.SceneUpdate"}
    for est in ["lengths", "angles", "fusion"]:
        want[f"/cdpm/{est}/foxglove"] = "foxglove.PoseInFrame"
        want[f"/cdpm/{est}/transform"] = "foxglove.FrameTransform"
    assert {t: msgs[0][0] for t, msgs in by_topic.items()} == want
    assert len(by_topic["/cdpm/fusion/foxglove"]) == N
    # The display rate: a scene every 5 samples of the 100 Hz log.
    scenes = by_topic["/cdpm/scene"]
    assert len(scenes) == N * RATE // 100
    stamps = [foxglove_msgs.stamp_ns(m.entities[0].timestamp) for _, m in scenes]
    assert np.all(np.diff(stamps) == 10**9 // RATE)


def fused_poses(by_topic, est="fusion"):
    return {foxglove_msgs.stamp_ns(m.timestamp): m for _, m in by_topic[f"/cdpm/{est}/foxglove"]}


def test_poses_within_the_noise_bound(fused):
    _, by_topic = fused
    for est in ["lengths", "fusion"]:
        for t, m in fused_poses(by_topic, est).items():
            i = (t - T0) // DT
            xy = truth_xy(i)
            # 5σ of the estimate's error along its worst direction, from the noise alone.
            cov = noise_cov(xy)
            if est == "lengths":
                jl = np.delete(np.arange(4), [1, 3])
                e = 1e-6
                j = np.column_stack([(h(np.add(xy, d)) - h(np.subtract(xy, d)))[jl] / (2 * e)
                                     for d in ([e, 0], [0, e])]) / SIGMA_L
                cov = np.linalg.inv(j.T @ j)
            bound = 5 * math.sqrt(np.linalg.eigvalsh(cov).max())
            err = math.hypot(m.pose.position.x - xy[0], m.pose.position.y - xy[1])
            assert err < bound, (est, i, err, bound)
            assert m.frame_id == "world" and m.pose.position.z == 0.0


def test_transforms_are_the_poses(fused):
    _, by_topic = fused
    for est in ["lengths", "angles", "fusion"]:
        poses = fused_poses(by_topic, est)
        tfs = by_topic[f"/cdpm/{est}/transform"]
        assert len(tfs) == len(by_topic["/cdpm/scene"])
        for _, tf in tfs:
            assert tf.parent_frame_id == "world" and tf.child_frame_id == f"cdpm_{est}"
            p = poses[foxglove_msgs.stamp_ns(tf.timestamp)].pose
            assert (tf.translation.x, tf.translation.y) == (p.position.x, p.position.y)
            assert tf.rotation.w == p.orientation.w


def test_scene_matches_robot_measurements_and_noise(fused):
    z, by_topic = fused
    poses = fused_poses(by_topic)
    anchors = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0)]
    for _, upd in by_topic["/cdpm/scene"]:
        ents = {e.id: e for e in upd.entities}
        assert set(ents) == {"anchors", "cables", "platform", "covariance"}
        assert all(e.frame_id == "world" for e in upd.entities)
        t = foxglove_msgs.stamp_ns(ents["anchors"].timestamp)
        pos = poses[t].pose.position
        xy = (pos.x, pos.y)
        got = [(s.pose.position.x, s.pose.position.y, s.pose.position.z)
               for s in ents["anchors"].spheres]
        assert got == anchors
        # Cables: anchor → attachment (the point platform's position), coloured by the
        # largest normalised residual of the cable's measurements at the fused pose.
        line = ents["cables"].lines[0]
        assert line.type == line.LINE_LIST and len(line.points) == 4
        r = (z[t] - h(xy)) / SIGMAS
        for i in range(2):
            a, b = line.points[2 * i], line.points[2 * i + 1]
            assert (a.x, a.y, a.z) == anchors[i]
            assert (b.x, b.y) == pytest.approx(xy, abs=1e-12)
            worst = max(abs(r[2 * i]), abs(r[2 * i + 1]))
            c = line.colors[2 * i]
            assert (c.r, c.g, c.b) == pytest.approx(colour(worst), abs=1e-6), (t, i, worst)
            meta = {kv.key: kv.value for kv in ents["cables"].metadata}
            assert float(meta[f"cable{i + 1} residual"]) == pytest.approx(worst, abs=2e-3)
        cube = ents["platform"].cubes[0]
        assert (cube.pose.position.x, cube.pose.position.y) == pytest.approx(xy, abs=1e-12)
        assert len(ents["platform"].arrows) == 3
        # The ellipse: 2 × 3σ of the noise's covariance at the fused pose.
        s = ents["covariance"].spheres[0]
        d = sorted([s.size.x, s.size.y, s.size.z])
        want = sorted(2 * 3 * np.sqrt(np.linalg.eigvalsh(noise_cov(xy))))
        assert d[1:] == pytest.approx(want, rel=1e-3)
        assert d[0] == pytest.approx(0.02 * d[2])  # a flat disc in the robot's plane


def test_layout_names_what_fuse_writes(fused):
    """docs/foxglove/cdpm-layout.json's panels show topics and fields that the log has."""
    import json
    from conftest import REPO
    _, by_topic = fused
    layout = json.loads((REPO / "docs/foxglove/cdpm-layout.json").read_text())
    panels = layout["configById"]
    assert set(panels) == {"3D!cdpmscene", "Plot!cdpmx", "Plot!cdpmy", "Plot!cdpmz"}
    for topic in panels["3D!cdpmscene"]["topics"]:
        assert topic in by_topic, topic
    for axis in "xyz":
        for path in panels[f"Plot!cdpm{axis}"]["paths"]:
            topic, field = path["value"].split(".", 1)
            assert field == f"pose.position.{axis}"
            assert by_topic[topic][0][0] == "foxglove.PoseInFrame"
    # Every panel of the layout tree is configured.
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)
