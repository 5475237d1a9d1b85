"""What cdpm writes (CDR + ros2msg schema text, foxglove.PoseInFrame protobuf), decoded by the
official readers: `mcap` and `mcap_ros2.decoder`."""

import json
import math
import subprocess

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import foxglove_msgs

T0 = 1_700_000_000_000_000_000


@pytest.fixture(scope="module")
def fixture_file(write_fixture_bin, tmp_path_factory):
    path = tmp_path_factory.mktemp("rust") / "fixture.mcap"
    subprocess.run([str(write_fixture_bin), str(path)], check=True, timeout=60)
    return path


def messages(path):
    """Summary, and per topic (schema, channel, message, decoded ROS 2 message or None)."""
    factory = DecoderFactory()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        out = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            decoder = factory.decoder_for(channel.message_encoding, schema)
            decoded = decoder(message.data) if decoder else None
            out.setdefault(channel.topic, []).append((schema, channel, message, decoded))
        return summary, out


def test_summary_and_channels(fixture_file):
    summary, by_topic = messages(fixture_file)
    assert summary.statistics.message_count == 40
    assert set(by_topic) == {"/joint_states", "/ground_truth", "/cdpm/pose", "/cdpm/pose_foxglove"}
    for topic, msgs in by_topic.items():
        assert len(msgs) == 10, topic
        assert [m.log_time for _, _, m, _ in msgs] == [T0 + k * 10_000_000 for k in range(10)]


def test_joint_state_decodes(fixture_file):
    _, by_topic = messages(fixture_file)
    for k, (schema, channel, _, msg) in enumerate(by_topic["/joint_states"]):
        assert schema.name == "sensor_msgs/msg/JointState"
        assert schema.encoding == "ros2msg"
        assert channel.message_encoding == "cdr"
        assert msg.header.frame_id == "base"
        assert msg.header.stamp.sec == T0 // 10**9
        assert msg.header.stamp.nanosec == k * 10_000_000
        assert list(msg.name) == ["cable1_length", "cable1_theta", "cable2_length", "cable2_phi"]
        assert list(msg.position) == pytest.approx([1 + k, 0.1 * k, 2 + k, -0.1 * k])
        assert list(msg.velocity) == [] and list(msg.effort) == []


def check_pose(pose, k):
    assert (pose.position.x, pose.position.y, pose.position.z) == pytest.approx((k, 2 * k, 3 * k))
    q = pose.orientation
    assert (q.x, q.y, q.z, q.w) == pytest.approx((0, 0, math.sin(k / 20), math.cos(k / 20)))


def test_pose_stamped_decodes(fixture_file):
    _, by_topic = messages(fixture_file)
    for k, (schema, _, _, msg) in enumerate(by_topic["/ground_truth"]):
        assert schema.name == "geometry_msgs/msg/PoseStamped"
        assert msg.header.frame_id == "world"
        check_pose(msg.pose, k)


def test_pose_with_covariance_decodes(fixture_file):
    _, by_topic = messages(fixture_file)
    for k, (schema, _, _, msg) in enumerate(by_topic["/cdpm/pose"]):
        assert schema.name == "geometry_msgs/msg/PoseWithCovarianceStamped"
        check_pose(msg.pose.pose, k)
        assert len(msg.pose.covariance) == 36
        assert list(msg.pose.covariance) == pytest.approx([j + k / 10 for j in range(36)])


def test_schema_text_layout(fixture_file):
    _, by_topic = messages(fixture_file)
    schema = by_topic["/cdpm/pose"][0][0]
    text = schema.data.decode()
    assert text.startswith("std_msgs/Header header\nPoseWithCovariance pose\n")
    assert "\n" + "=" * 80 + "\nMSG: geometry_msgs/PoseWithCovariance\n" in text
    assert text.count("MSG: ") == 6


def test_pose_in_frame_protobuf(fixture_file):
    _, by_topic = messages(fixture_file)
    fox = by_topic["/cdpm/pose_foxglove"]
    assert len(fox) == 10
    for k, (schema, channel, message, _) in enumerate(fox):
        assert schema.name == "foxglove.PoseInFrame"
        foxglove_msgs.check_schema(schema, channel)
        msg = foxglove_msgs.decode(schema, channel, message.data)
        assert foxglove_msgs.stamp_ns(msg.timestamp) == T0 + k * 10_000_000
        assert msg.frame_id == "world"
        p = msg.pose.position
        assert (p.x, p.y, p.z) == pytest.approx((k, 2 * k, 3 * k))
        assert msg.pose.orientation.z == pytest.approx(math.sin(k / 20))
        assert msg.pose.orientation.w == pytest.approx(math.cos(k / 20))


def test_cdpm_info_reads_its_own_output(fixture_file, run_cdpm):
    r = run_cdpm("info", fixture_file, "--format", "json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["library"].startswith("cdpm/")
    assert info["usable"]["joint_states"][0]["cable_count"] == 2
