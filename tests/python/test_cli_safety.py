"""`cdpm fuse` keeps what it copies whole: the input's attachments and metadata records (which
rosbag2 writes) reach the output, read back with the official `mcap` reader both through the
summary's indexes and by scanning the records; and the diagnostics say whether each estimate
fits the robot's σ."""

import json

from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import Writer as McapWriter

from conftest import T0, planar_measure, planar_robot_toml

ROBOT = planar_robot_toml(sigma_length=0.01, sigma_angle=0.0349)


def write_json_log(path, n=200):
    """Exact planar measurements on the JSON input channel, an attachment and two metadata
    records (as rosbag2 and the Foxglove tools write them), in chunks of their own."""
    with open(path, "wb") as f:
        w = McapWriter(f, chunk_size=4096)
        w.start(profile="", library="test")
        sid = w.register_schema("cdpm.CableSample", "jsonschema", b"{}")
        cid = w.register_channel("/cable_samples", "json", sid)
        w.add_metadata("rosbag2", {"serialized_bytes": "123", "ros_distro": "jazzy"})
        for i in range(n):
            t = T0 + i * 10_000_000
            x, y = 0.5 + 0.1 * (i / n), -0.5
            l1, l2, p1, p2 = planar_measure(x, y)
            msg = {"timestamp_ns": t, "lengths": [l1, l2], "phi": [p1, p2]}
            w.add_message(cid, log_time=t, data=json.dumps(msg).encode(), publish_time=t)
            if i == n // 2:
                w.add_attachment(create_time=t, log_time=t, name="calibration.yaml",
                                 media_type="application/yaml", data=b"offsets: [0.1, 0.2]\n")
        w.add_metadata("site", {"robot": "planar test rig"})
        w.finish()
    return path


def test_attachments_and_metadata_are_copied(run_cdpm, robot_file, tmp_path):
    robot = robot_file(ROBOT)
    log = write_json_log(tmp_path / "in.mcap")
    out = tmp_path / "out.mcap"
    r = run_cdpm("fuse", log, "--robot", robot, "-o", out, "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["copied"]["attachments_and_metadata"] == 3
    # Through the summary's indexes (the seeking reader) and by scanning every record.
    with open(out, "rb") as f:
        reader = make_reader(f)
        stats = reader.get_summary().statistics
        assert (stats.attachment_count, stats.metadata_count) == (1, 2)
        attachments = list(reader.iter_attachments())
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    with open(out, "rb") as f:
        scanned = NonSeekingReader(f)
        scanned_att = list(scanned.iter_attachments())
    with open(out, "rb") as f:
        scanned_meta = {m.name: m.metadata for m in NonSeekingReader(f).iter_metadata()}
    for a in (attachments, scanned_att):
        assert len(a) == 1
        assert a[0].name == "calibration.yaml" and a[0].media_type == "application/yaml"
        assert a[0].data == b"offsets: [0.1, 0.2]\n"
        assert a[0].log_time == T0 + 100 * 10_000_000
    for m in (metadata, scanned_meta):
        assert m == {"rosbag2": {"serialized_bytes": "123", "ros_distro": "jazzy"},
                     "site": {"robot": "planar test rig"}}
    # The diagnostics: exact measurements fit, and nothing is flagged.
    with open(out, "rb") as f:
        diags = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages(
            topics=["/cdpm/diagnostics"])]
    assert len(diags) == 200
    assert all(d["fusion"]["fits"] is True and "outlier" not in d["fusion"] for d in diags)


def test_no_copy_copies_neither(run_cdpm, robot_file, tmp_path):
    robot = robot_file(ROBOT)
    log = write_json_log(tmp_path / "in.mcap", n=50)
    out = tmp_path / "out.mcap"
    r = run_cdpm("fuse", log, "--robot", robot, "-o", out, "--no-copy")
    assert r.returncode == 0, r.stderr
    with open(out, "rb") as f:
        reader = make_reader(f)
        assert list(reader.iter_attachments()) == [] and list(reader.iter_metadata()) == []
