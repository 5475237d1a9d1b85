"""`cdpm info` on MCAP files written by the official Python writers (mcap, mcap-ros2-support)."""

import io
import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer as McapWriter
from mcap_ros2.writer import Writer as Ros2Writer

from conftest import JOINT_STATE, POSE_STAMPED

T0 = 1_700_000_000_000_000_000


def joint_state(t, names, positions):
    return {
        "header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "base"},
        "name": names,
        "position": list(positions),
        "velocity": [],
        "effort": [],
    }


def pose_stamped(t, x):
    return {
        "header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "world"},
        "pose": {
            "position": {"x": x, "y": -0.5, "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        },
    }


CABLE_NAMES = [
    "cable1_length", "cable1_theta", "cable1_phi",
    "cable2_length", "cable2_theta", "cable2_phi",
    "cable3_length", "cable4_length", "gripper",
]


def write_bag(path, n=200, truth_topic="/ground_truth", names=CABLE_NAMES):
    """A bag like rosbag2 records: 100 Hz JointState, 50 Hz PoseStamped, zstd chunks."""
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=4096)
        js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        ps = w.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_STAMPED)
        rng = np.random.default_rng(0)
        for i in range(n):
            t = T0 + i * 10_000_000
            pos = 1.0 + rng.normal(0.0, 0.01, len(names))
            w.write_message("/joint_states", js, joint_state(t, names, pos), log_time=t)
            if i % 2 == 0:
                w.write_message(truth_topic, ps, pose_stamped(t, 0.001 * i), log_time=t)
        w.finish()
    return path


def messages_before(data, cut):
    """By the official reader: (messages in the chunks that end before byte `cut`, messages
    in the chunk that `cut` falls into)."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    whole = partial = 0
    for ci in summary.chunk_indexes:
        start, end = ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length
        if start >= cut:
            continue
        chunk = next(r for r in StreamReader(io.BytesIO(data[start:end]), skip_magic=True,
                                             emit_chunks=True).records if isinstance(r, Chunk))
        n = sum(isinstance(r, Message) for r in breakup_chunk(chunk))
        if end <= cut:
            whole += n
        else:
            partial += n
    return whole, partial


def info_json(run_cdpm, path, *args):
    r = run_cdpm("info", path, "--format", "json", *args)
    return r, json.loads(r.stdout)


def test_ros2_bag(tmp_path, run_cdpm):
    path = write_bag(tmp_path / "bag.mcap")
    r, info = info_json(run_cdpm, path)
    assert r.returncode == 0, r.stderr
    assert info["profile"] == "ros2"
    assert "mcap-ros2-support" in info["library"]
    assert info["message_count"] == 300
    assert info["start_ns"] == T0
    assert info["end_ns"] == T0 + 199 * 10_000_000
    assert info["error"] is None
    by_topic = {c["topic"]: c for c in info["channels"]}
    js = by_topic["/joint_states"]
    assert js["schema"] == "sensor_msgs/msg/JointState"
    assert js["schema_encoding"] == "ros2msg"
    assert js["message_encoding"] == "cdr"
    assert js["message_count"] == 200
    assert js["rate_hz"] == pytest.approx(100.0)
    assert by_topic["/ground_truth"]["rate_hz"] == pytest.approx(50.0)

    [use] = info["usable"]["joint_states"]
    assert use["topic"] == "/joint_states"
    assert use["joints"] == CABLE_NAMES
    assert use["cable_count"] == 4
    cables = {c["cable"]: c for c in use["cables"]}
    assert cables[1] == {"cable": 1, "length": True, "theta": True, "phi": True}
    assert cables[3] == {"cable": 3, "length": True, "theta": False, "phi": False}
    assert use["unmatched_joints"] == ["gripper"]
    assert use["missing_cables"] == []
    assert use["problems"] == []
    [gt] = info["usable"]["ground_truth"]
    assert gt["is_default_topic"] and gt["frame_id"] == "world"
    assert info["usable"]["ground_truth_found"]


def test_text_output(tmp_path, run_cdpm):
    path = write_bag(tmp_path / "bag.mcap")
    r = run_cdpm("info", path)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "profile:  ros2" in out
    assert "300 in 2 channels" in out
    assert "2023-11-14T22:13:20.000000000Z" in out
    assert "/joint_states: 4 cables, 200 messages" in out
    assert "cable1 length+theta+phi" in out
    assert "other joints: gripper" in out
    assert "/ground_truth (ground-truth topic): 100 messages, frame `world`" in out
    assert r.stderr == ""


def test_other_ground_truth_topic_and_patterns(tmp_path, run_cdpm):
    names = ["rho_1", "rho_2", "th_1", "th_2"]
    path = write_bag(tmp_path / "bag.mcap", truth_topic="/vicon/pose", names=names)
    r, info = info_json(run_cdpm, path)
    assert r.returncode == 0
    assert not info["usable"]["ground_truth_found"]
    assert info["usable"]["joint_states"][0]["cable_count"] == 0
    assert info["usable"]["joint_states"][0]["problems"]
    r, info = info_json(
        run_cdpm, path, "--ground-truth", "/vicon/pose",
        "--length-joint", "rho_<i>", "--theta-joint", "th_<i>",
    )
    assert r.returncode == 0
    assert info["usable"]["ground_truth_found"]
    use = info["usable"]["joint_states"][0]
    assert use["cable_count"] == 2
    assert use["cables"][0] == {"cable": 1, "length": True, "theta": True, "phi": False}


def test_plain_mcap_without_ros(tmp_path, run_cdpm):
    """A Foxglove-style JSON recording: listed, nothing usable."""
    path = tmp_path / "json.mcap"
    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start(profile="", library="test")
        sid = w.register_schema("Thing", "jsonschema", b'{"type":"object"}')
        cid = w.register_channel("/things", "json", sid)
        for i in range(5):
            w.add_message(cid, log_time=T0 + i, publish_time=T0 + i, data=b'{"a":1}')
        w.finish()
    r, info = info_json(run_cdpm, path)
    assert r.returncode == 0
    assert info["channels"][0]["message_count"] == 5
    assert info["usable"]["joint_states"] == []
    r = run_cdpm("info", path)
    assert "none: no JointState channel" in r.stdout


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.8, 0.97])
def test_truncated_bag(tmp_path, run_cdpm, fraction):
    path = write_bag(tmp_path / "bag.mcap", n=400)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    r, info = info_json(run_cdpm, cut)
    assert r.returncode == 1
    assert "at byte" in r.stderr and "cut.mcap" in r.stderr
    assert info["error"] is not None and info["truncated"]
    assert info["error_offset"] <= len(data) * fraction
    # Every message of the chunks before the cut is counted, none after it.
    whole, partial = messages_before(data, int(len(data) * fraction))
    assert whole <= info["message_count"] <= whole + partial, (whole, partial)
    if fraction >= 0.5:
        # Whole chunks before the cut are kept, and so is what cdpm can use.
        assert info["message_count"] > 0
        assert info["usable"]["joint_states"][0]["cable_count"] == 4
    r = run_cdpm("info", cut)
    assert r.returncode == 1
    assert "damaged:" in r.stdout


def test_garbage_and_missing_files(tmp_path, run_cdpm):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(np.random.default_rng(1).bytes(10_000))
    r = run_cdpm("info", junk)
    assert r.returncode == 1
    assert "not an MCAP file" in r.stderr
    r = run_cdpm("info", tmp_path / "missing.mcap")
    assert r.returncode == 1
    assert "missing.mcap" in r.stderr and "No such file" in r.stderr
    assert r.stdout == ""


def test_usage_errors(run_cdpm, tmp_path):
    assert run_cdpm("info").returncode == 2
    assert run_cdpm("info", "a.mcap", "--format", "xml").returncode == 2
    r = run_cdpm("info", tmp_path / "x.mcap", "--length-joint", "no_placeholder")
    assert r.returncode == 2
    assert "<i>" in r.stderr
    r = run_cdpm("info", "--help")
    assert r.returncode == 0
    assert "Exit codes" in r.stdout
