"""`cdpm live` end to end: samples of a simulated planar robot fed on stdin (and over UDP),
a real WebSocket client (the `websockets` package, Foxglove's `foxglove.sdk.v1` subprotocol)
subscribed to the pose channels, the binary messages decoded with Foxglove's published
protobuf classes, and the poses checked against the simulation's truth with a bound from its
noise (5σ along the worst direction of (JᵀWJ)⁻¹, J by central differences). The recording is
read with the official `mcap` reader. No sleeps: the test waits for the server's "listening"
line on stderr and for messages, each with a timeout."""

import asyncio
import base64
import json
import math
import re
import socket
import struct
import subprocess
import threading

import numpy as np
import pytest
from mcap.reader import make_reader

import foxglove_msgs
from conftest import T0, planar_measure, planar_robot_toml

websockets = pytest.importorskip("websockets")
from websockets.asyncio.client import connect  # noqa: E402

SIGMA_L, SIGMA_A = 0.001, 0.002
N, DT = 150, 10_000_000  # 100 Hz
SIGMAS = np.array([SIGMA_L, SIGMA_A, SIGMA_L, SIGMA_A])
TIMEOUT = 60  # s, for each wait
ESTIMATORS = ["lengths", "angles", "fusion"]


def truth_xy(i):
    return 0.5 + 0.2 * math.sin(i / 40), -0.5 + 0.1 * math.cos(i / 25)


def h(xy):
    """[l1, phi1, l2, phi2] at (x, y)."""
    l1, l2, p1, p2 = planar_measure(*xy)
    return np.array([l1, p1, l2, p2])


def bound_5_sigma(xy, rows):
    """5σ of the error along the worst direction of the estimate from measurements `rows`
    of h, from the noise alone."""
    e = 1e-6
    j = np.column_stack([(h(np.add(xy, d)) - h(np.subtract(xy, d)))[rows] / (2 * e)
                         for d in ([e, 0], [0, e])]) / SIGMAS[rows, None]
    return 5 * math.sqrt(np.linalg.eigvalsh(np.linalg.inv(j.T @ j)).max())


ROWS = {"fusion": [0, 1, 2, 3], "lengths": [0, 2], "angles": [1, 3]}


def samples(seed=3):
    """The JSON lines of N noisy samples, and the truth by timestamp."""
    rng = np.random.default_rng(seed)
    lines, truth = [], {}
    for i in range(N):
        t = T0 + i * DT
        xy = truth_xy(i)
        z = h(xy) + rng.normal(0.0, SIGMAS)
        truth[t] = xy
        lines.append(json.dumps({"timestamp_ns": t, "lengths": [z[0], z[2]],
                                 "phi": [z[1], z[3]]}))
    return lines, truth


RUNNING = []


@pytest.fixture(autouse=True)
def no_server_left():
    """A test that fails before its server has ended does not leave it running."""
    yield
    while RUNNING:
        proc = RUNNING.pop()
        if proc.poll() is None:
            proc.kill()
            proc.wait(TIMEOUT)


class Live:
    """A running `cdpm live`; its stderr is collected on a thread."""

    def __init__(self, cdpm_bin, robot, *extra):
        self.proc = subprocess.Popen(
            [str(cdpm_bin), "live", "--robot", str(robot), "--bind", "127.0.0.1:0", *extra],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        RUNNING.append(self.proc)
        self.lines = []
        self._listening = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        assert self._listening.wait(TIMEOUT), self.stderr()
        m = re.search(r"listening on (ws://\S+)", self.stderr())
        assert m, self.stderr()
        self.url = m.group(1)

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line)
            if "listening on" in line:
                self._listening.set()
        self._listening.set()

    def stderr(self):
        return "".join(self.lines)

    def send(self, lines):
        self.proc.stdin.write("".join(line + "\n" for line in lines))
        self.proc.stdin.flush()

    def close(self):
        """EOF on stdin; returns the exit code and stderr."""
        self.proc.stdin.close()
        code = self.proc.wait(TIMEOUT)
        self._reader.join(TIMEOUT)
        return code, self.stderr()


async def subscribe(ws, topics):
    """Waits for the advertisement of `topics`, subscribes; returns {subscription id: (topic,
    schema name, schema bytes)}."""
    want, subs = set(topics), {}
    while want:
        msg = json.loads(await asyncio.wait_for(ws.recv(), TIMEOUT))
        if msg.get("op") != "advertise":
            continue
        for ch in msg["channels"]:
            if ch["topic"] in want:
                want.discard(ch["topic"])
                sub = len(subs) + 1
                assert ch["encoding"] == "protobuf" and ch["schemaEncoding"] == "protobuf"
                subs[sub] = (ch["topic"], ch["schemaName"], base64.b64decode(ch["schema"]))
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": sub, "channelId": ch["id"]}]}))
    return subs


def probe(lines, truth, k):
    """The first sample again, `k` periods before it: the same truth."""
    j = json.loads(lines[0])
    j["timestamp_ns"] -= k * DT
    truth[j["timestamp_ns"]] = truth[T0]
    return json.dumps(j)


async def frame(ws, subs, timeout):
    """The next message data frame (topic, decoded message), or None on timeout."""
    while True:
        try:
            f = await asyncio.wait_for(ws.recv(), timeout)
        except asyncio.TimeoutError:
            return None
        if isinstance(f, bytes) and f[0] == 0x01:  # 0x01: message data
            sub, _log_time = struct.unpack_from("<IQ", f, 1)
            topic, name, _ = subs[sub]
            return topic, foxglove_msgs.official_class(name).FromString(f[13:])


def run_client(live, send, topics, lines, truth):
    """Connects, subscribes to `topics`, then sends probes (the first sample, earlier) until
    one has come back on every topic — the subscriptions are in place — then `lines`;
    returns each topic's messages once every sample's has arrived."""
    async def go():
        async with connect(live.url, subprotocols=["foxglove.sdk.v1"], open_timeout=TIMEOUT,
                           max_size=None) as ws:
            assert ws.subprotocol == "foxglove.sdk.v1"
            subs = await subscribe(ws, topics)
            got = {t: [] for t in topics}
            for k in range(1, 200):
                send([probe(lines, truth, k)])
                while (f := await frame(ws, subs, 0.25)) is not None:
                    got[f[0]].append(f[1])
                if all(got.values()):
                    break
            assert all(got.values()), live.stderr()
            send(lines)
            want = {T0 + i * DT for i in range(N)}
            while any(want - {foxglove_msgs.stamp_ns(m.timestamp) for m in got[t]}
                      for t in topics):
                f = await frame(ws, subs, TIMEOUT)
                assert f is not None, live.stderr()
                got[f[0]].append(f[1])
            return subs, got
    return asyncio.run(go())


def check_poses(poses, truth, est):
    """Every sample's pose, each within the bound of its truth."""
    assert {foxglove_msgs.stamp_ns(m.timestamp) for m in poses} >= {T0 + i * DT for i in range(N)}
    for m in poses:
        t = foxglove_msgs.stamp_ns(m.timestamp)
        xy = truth[t]
        err = math.hypot(m.pose.position.x - xy[0], m.pose.position.y - xy[1])
        assert err < bound_5_sigma(xy, ROWS[est]), (est, t, err)
        assert m.frame_id == "world"


@pytest.fixture
def robot(tmp_path):
    p = tmp_path / "robot.toml"
    p.write_text(planar_robot_toml(SIGMA_L, SIGMA_A))
    return p


def test_poses_over_websocket_and_the_recording(cdpm_bin, robot, tmp_path):
    lines, truth = samples()
    rec = tmp_path / "live.mcap"
    live = Live(cdpm_bin, robot, "--record", str(rec))
    topics = [f"/cdpm/{e}/foxglove" for e in ["lengths", "fusion"]]
    # A bad line among the samples: warned about with its number, skipped.
    bad = lines[:10] + ['{"lengths": [1.0]}'] + lines[10:]
    subs, by_topic = run_client(live, live.send, topics, bad, truth)
    assert [name for _, name, _ in subs.values()] == ["foxglove.PoseInFrame"] * 2
    for est in ["lengths", "fusion"]:
        check_poses(by_topic[f"/cdpm/{est}/foxglove"], truth, est)
    code, err = live.close()
    assert code == 0, err
    # Lines are numbered from the first (the probes, then the samples).
    probes = len(truth) - N
    assert f"line {probes + 11}: `lengths` has 1 entries, the robot has 2 cables" in err, err
    assert f"({N + probes} samples, 1 lines skipped)" in err, err
    assert re.search(r"latency, sample read to messages out: median \d+ µs", err), err
    # The recording: what was served, read by the official reader, every Foxglove message
    # decoded with the published classes.
    rec_poses = {}
    with open(rec, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding == "protobuf":
                foxglove_msgs.check_schema(schema, channel)
                msg = foxglove_msgs.decode(schema, channel, message.data)
                rec_poses.setdefault(channel.topic, []).append(msg)
    for est in ESTIMATORS:
        check_poses(rec_poses[f"/cdpm/{est}/foxglove"], truth, est)
    for est in ["lengths", "fusion"]:
        # The client saw the poses that were recorded (the probes before its subscription
        # took effect aside).
        served = {foxglove_msgs.stamp_ns(m.timestamp): m.pose
                  for m in by_topic[f"/cdpm/{est}/foxglove"]}
        recorded = {foxglove_msgs.stamp_ns(m.timestamp): m.pose
                    for m in rec_poses[f"/cdpm/{est}/foxglove"]}
        assert len(recorded) == N + probes
        assert all(recorded[t] == p for t, p in served.items())
    # The scene at 30 Hz of the samples' 100 Hz.
    assert len(rec_poses["/cdpm/scene"]) == pytest.approx(N * 0.3, abs=2)


def test_udp_input(cdpm_bin, robot):
    lines, truth = samples(seed=4)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    live = Live(cdpm_bin, robot, "--udp", f"127.0.0.1:{port}", "--estimators", "fusion")
    assert f"reading UDP datagrams on 127.0.0.1:{port}" in live.stderr()

    def send(batch):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for line in batch:
                s.sendto(line.encode(), ("127.0.0.1", port))

    _, got = run_client(live, send, ["/cdpm/fusion/foxglove"], lines, truth)
    check_poses(got["/cdpm/fusion/foxglove"], truth, "fusion")
    # UDP has no end: a stop signal ends the run, cleanly.
    live.proc.terminate()
    code, err = live.close()
    assert code == 0, err
    assert f"stopped ({len(truth)} samples, 0 lines skipped)" in err, err


def test_sigterm_finishes_the_recording(cdpm_bin, robot, tmp_path):
    lines, truth = samples(seed=5)
    rec = tmp_path / "stopped.mcap"
    live = Live(cdpm_bin, robot, "--record", str(rec), "--estimators", "fusion")
    # The run has taken every sample once the client has received every pose.
    run_client(live, live.send, ["/cdpm/fusion/foxglove"], lines, truth)
    live.proc.terminate()
    code = live.proc.wait(TIMEOUT)
    assert code == 0, live.stderr()
    with open(rec, "rb") as f:
        poses = [foxglove_msgs.decode(s, c, m.data) for s, c, m in make_reader(f).iter_messages(
            topics=["/cdpm/fusion/foxglove"])]
    check_poses(poses, truth, "fusion")


def test_only_bad_lines_is_an_error_and_records_nothing(cdpm_bin, robot, tmp_path):
    rec = tmp_path / "none.mcap"
    r = subprocess.run([str(cdpm_bin), "live", "--robot", str(robot), "--bind", "127.0.0.1:0",
                        "--record", str(rec)], input="not json\n{}\n\n", capture_output=True,
                       text=True, timeout=TIMEOUT)
    assert r.returncode == 1, r.stderr
    assert "line 1: not a cdpm.CableSample JSON object" in r.stderr
    assert "line 2: no measurement in it" in r.stderr
    assert "no sample estimated (2 lines skipped)" in r.stderr
    assert not rec.exists() and list(tmp_path.iterdir()) == [robot]


def test_an_address_in_use_is_a_usage_error(cdpm_bin, robot):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = subprocess.run([str(cdpm_bin), "live", "--robot", str(robot), "--bind",
                            f"127.0.0.1:{port}"], input="", capture_output=True, text=True,
                           timeout=TIMEOUT)
    assert r.returncode == 2, r.stderr
    assert f"--bind 127.0.0.1:{port}: cannot serve" in r.stderr, r.stderr


def test_the_live_filter_is_the_library_filter(cdpm_bin, robot, tmp_path):
    """`--estimators fusion,filter`: the tracking filter updated line by line gives, in the
    recording, the poses and twists of `Robot.filter` over the same samples (times from the
    first sample, the same start)."""
    import cdpm
    from mcap_ros2.decoder import DecoderFactory

    lines, _ = samples(seed=6)
    rec = tmp_path / "filter.mcap"
    r = subprocess.run([str(cdpm_bin), "live", "--robot", str(robot), "--bind", "127.0.0.1:0",
                        "--estimators", "fusion,filter", "--initial", "0.5,-0.5",
                        "--process-noise", "2,1", "--record", str(rec)],
                       input="\n".join(lines) + "\n", capture_output=True, text=True,
                       timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    decode = DecoderFactory()
    got = {}
    with open(rec, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(
                topics=["/cdpm/filter", "/cdpm/filter/twist"]):
            m = decode.decoder_for("cdr", schema)(message.data)
            t = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            if channel.topic == "/cdpm/filter":
                got.setdefault(t, {})["pose"] = [m.pose.pose.position.x, m.pose.pose.position.y]
            else:
                got.setdefault(t, {})["twist"] = [m.twist.twist.linear.x, m.twist.twist.linear.y]
    rows = [json.loads(line) for line in lines]
    times = [row["timestamp_ns"] for row in rows]
    lengths = np.array([row["lengths"] for row in rows])
    phi = np.array([row["phi"] for row in rows])
    lib = cdpm.Robot.from_toml(robot).filter(
        lengths, phi, times=[(t - times[0]) * 1e-9 for t in times], x0=[0.5, -0.5],
        process_noise=(2.0, 1.0))
    assert sorted(got) == times
    for k, t in enumerate(times):
        np.testing.assert_allclose(got[t]["pose"], lib["poses"][k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(got[t]["twist"], lib["velocities"][k], rtol=0, atol=1e-12)
    # The smoother needs the whole log: not a live estimator.
    r = subprocess.run([str(cdpm_bin), "live", "--robot", str(robot), "--estimators", "smoother"],
                       input="", capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 2 and "smoother" in r.stderr, r.stderr
