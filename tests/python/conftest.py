"""Shared fixtures: the cdpm binary, the example that writes a Rust fixture, ROS 2 msgdefs, and
the builders of the CLI tests' logs and robot files.

The tests run what the current source builds: `$CDPM_BIN` and `$CDPM_WRITE_FIXTURE` when set
(`scripts/test-all.sh` sets them to the executables that its `cargo test` build just wrote),
else the executables that `cargo build -p cdpm-cli` reports, run once per session (cargo
rebuilds whatever the source changed since the last build, and does nothing otherwise).
"""

import json
import math
import os
import subprocess
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SEP = "=" * 80

TIME = "int32 sec\nuint32 nanosec\n"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
# The definitions as ROS 2 ships them (comments shortened), dependencies in rosbag2's layout.
JOINT_STATE = (
    "# Joint positions (m or rad), velocities and efforts, one entry per name.\n"
    "std_msgs/Header header\n\nstring[] name\n\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n"
    f"\n{SEP}\nMSG: std_msgs/Header\n# Standard metadata.\n{HEADER}"
    f"\n{SEP}\nMSG: builtin_interfaces/Time\n{TIME}"
)
POSE_STAMPED = (
    "# A Pose with reference coordinate frame and timestamp\n"
    "std_msgs/Header header\nPose pose\n"
    f"\n{SEP}\nMSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n"
    f"\n{SEP}\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
    f"\n{SEP}\nMSG: geometry_msgs/Quaternion\n"
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    f"\n{SEP}\nMSG: std_msgs/Header\n{HEADER}"
    f"\n{SEP}\nMSG: builtin_interfaces/Time\n{TIME}"
)

# The first stamp of the test logs [ns].
T0 = 1_700_000_000_000_000_000


def assert_releases_gil(call):
    """Runs `call()` on a thread and asserts that the main thread kept running meanwhile:
    with the GIL held it would be frozen for the whole call."""
    ticks = 0
    t = threading.Thread(target=call)
    t.start()
    start = time.perf_counter()
    while t.is_alive():
        ticks += 1
        time.sleep(0)
    t.join()
    elapsed = time.perf_counter() - start
    assert elapsed < 1e-3 or ticks > 10, (ticks, elapsed)


def stamp(t):
    """builtin_interfaces/Time of a stamp in ns."""
    return {"sec": t // 10**9, "nanosec": t % 10**9}


def register_msgdefs(w):
    """Registers JointState and PoseStamped on a mcap_ros2 writer; returns their schema ids."""
    return (w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE),
            w.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_STAMPED))


def joint_state(t, names, positions, frame_id=""):
    """A sensor_msgs/msg/JointState of positions only, stamped `t`."""
    return {"header": {"stamp": stamp(t), "frame_id": frame_id},
            "name": names, "position": positions, "velocity": [], "effort": []}


def planar_pose_stamped(t, x, y):
    """A geometry_msgs/msg/PoseStamped at (x, y, 0) in frame "world", stamped `t`."""
    return {"header": {"stamp": stamp(t), "frame_id": "world"},
            "pose": {"position": {"x": x, "y": y, "z": 0.0},
                     "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}


def planar_robot_toml(sigma_length, sigma_angle):
    """The robot file of the CLI tests' planar point robot: two cables, anchors (0, 0), (1, 0)."""
    return f"""
name = "test planar"
model = "planar_point"
sigma_length = {sigma_length}
sigma_angle = {sigma_angle}

[[cable]]
anchor = [0.0, 0.0]

[[cable]]
anchor = [1.0, 0.0]
"""


# The joints of `planar_measure`'s values, in its order.
PLANAR_JOINTS = ["cable1_length", "cable1_phi", "cable2_length", "cable2_phi"]


def planar_measure(x, y):
    """(length1, length2, phi1, phi2) of `planar_robot_toml`'s robot at (x, y).

    Anchor frames z down (-Y), x toward the centroid: phi1 = atan(x/-y), phi2 = atan((1-x)/-y).
    """
    return (math.hypot(x, y), math.hypot(1 - x, y), math.atan2(x, -y), math.atan2(1 - x, -y))


def _cargo_built(env: str, cargo_args: list, kind: str, name: str) -> Path:
    """`$env` if set, else the executable `name` (a target of `kind`) that `cargo build
    -p cdpm-cli *cargo_args` builds from the current source."""
    if env in os.environ:
        path = Path(os.environ[env])
        assert path.is_file(), f"${env} = {path} is not a file"
        return path
    out = subprocess.run(
        ["cargo", "build", "-p", "cdpm-cli", *cargo_args, "--message-format=json-render-diagnostics"],
        cwd=REPO, check=True, stdout=subprocess.PIPE, text=True,
    ).stdout
    found = [m["executable"] for m in map(json.loads, out.splitlines())
             if m.get("reason") == "compiler-artifact" and m.get("executable")
             and m["target"]["name"] == name and kind in m["target"]["kind"]]
    assert found, f"cargo build -p cdpm-cli {' '.join(cargo_args)} built no {kind} {name}"
    return Path(found[-1])


@pytest.fixture(scope="session")
def cdpm_bin() -> Path:
    return _cargo_built("CDPM_BIN", ["--bin", "cdpm"], "bin", "cdpm")


@pytest.fixture(scope="session")
def write_fixture_bin() -> Path:
    return _cargo_built("CDPM_WRITE_FIXTURE", ["--example", "write_fixture"], "example",
                        "write_fixture")


@pytest.fixture
def robot_file(tmp_path):
    """`robot_file(text, name="robot.toml")`: writes a robot file into `tmp_path`, returns its path."""
    def write(text, name="robot.toml"):
        p = tmp_path / name
        p.write_text(text)
        return p

    return write


@pytest.fixture
def run_cdpm(cdpm_bin):
    def run(*args):
        return subprocess.run(
            [str(cdpm_bin), *map(str, args)], capture_output=True, text=True, timeout=120
        )

    return run
