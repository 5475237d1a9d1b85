"""CSV logs through `cdpm fuse`: a CSV written by Python's csv module (in ms, mm and degrees),
fused to CSV and to MCAP; the MCAP output is decoded by the official reader and decoder."""

import csv
import math

import pytest

from conftest import planar_measure, planar_robot_toml
from test_cli_fuse import read_all, stamp_ns

ROBOT = planar_robot_toml(sigma_length=0.01, sigma_angle=0.0349) + """
[log.csv]
time = "t_ms"
time_unit = "ms"
length_unit = "mm"
angle_unit = "deg"
ground_truth = ["mocap_x", "mocap_y", "mocap_z"]
"""

T0_MS = 1_700_000_000_000


def truth_xy(i):
    return 0.5 + 0.2 * math.sin(i / 40), -0.5 + 0.1 * math.cos(i / 25)


def write_csv(path, n=200):
    """Exact measurements of the planar robot, with a missing angle, an extra column and a
    text cell."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_ms", "mode", "cable1_length", "cable2_length", "cable1_phi", "cable2_phi",
                    "mocap_x", "mocap_y", "mocap_z"])
        for i in range(n):
            x, y = truth_xy(i)
            l1, l2, p1, p2 = planar_measure(x, y)
            row = [f"{T0_MS + 10 * i}.5", "auto", 1e3 * l1, 1e3 * l2, math.degrees(p1),
                   math.degrees(p2), 1e3 * x, 1e3 * y, 0.0]
            if i == 7:
                row[4] = ""
            if i == 9:
                row[5] = "overflow"
            w.writerow(row)


@pytest.fixture
def log(robot_file, tmp_path):
    path = tmp_path / "log.csv"
    write_csv(path)
    return robot_file(ROBOT), path


def test_csv_log_fuses_to_csv_and_mcap(run_cdpm, log, tmp_path):
    robot, path = log
    out_csv, out_mcap = tmp_path / "fused.csv", tmp_path / "fused.mcap"
    r = run_cdpm("fuse", path, "--robot", robot, "-o", out_csv)
    assert r.returncode == 0, r.stderr
    assert "1 cells are not numbers" in r.stderr and "line 11, column cable2_phi" in r.stderr
    assert "position error" in r.stdout
    r = run_cdpm("fuse", path, "--robot", robot, "-o", out_mcap)
    assert r.returncode == 0, r.stderr

    with open(out_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 200
    # The fused estimate of exact measurements is the truth (Python's geometry).
    for i, row in enumerate(rows):
        assert row["time"] == f"{(T0_MS + 10 * i) // 1000}.{(T0_MS + 10 * i) % 1000:03d}500000"
        x, y = truth_xy(i)
        assert row["fusion_converged"] == "1" and row["fusion_error"] == ""
        assert abs(float(row["fusion_x"]) - x) < 1e-6, i
        assert abs(float(row["fusion_y"]) - y) < 1e-6, i
        assert float(row["fusion_sd_x"]) > 0 and row["fusion_sd_z"] == "0"

    # The same poses as the MCAP output's, read by the official reader; the CSV's samples
    # are copied into it as JointState, in SI units.
    by_topic = read_all(out_mcap)
    assert len(by_topic["/joint_states"]) == 200 and len(by_topic["/ground_truth"]) == 200
    js = by_topic["/joint_states"][3][3]
    assert js.name == ["cable1_length", "cable2_length", "cable1_phi", "cable2_phi"]
    assert js.position == pytest.approx(list(planar_measure(*truth_xy(3))), abs=1e-12)
    assert "cable1_phi" not in by_topic["/joint_states"][7][3].name
    for est in ["lengths", "angles", "fusion"]:
        poses = by_topic[f"/cdpm/{est}"]
        got = [r for r in rows if r[f"{est}_x"] != ""]
        assert len(got) == len(poses), est
        for row, (_, _, _, msg) in zip(got, poses):
            t = row["time"].split(".")
            assert int(t[0]) * 10**9 + int(t[1]) == stamp_ns(msg)
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            assert [float(row[f"{est}_{c}"]) for c in ["x", "y", "z"]] == [p.x, p.y, p.z]
            assert [float(row[f"{est}_q{c}"]) for c in "xyzw"] == [q.x, q.y, q.z, q.w]
            assert float(row[f"{est}_sd_x"]) == math.sqrt(msg.pose.covariance[0])


def test_csv_without_the_columns_is_a_clear_error(run_cdpm, robot_file, tmp_path):
    robot = robot_file(planar_robot_toml(0.01, 0.0349))
    path = tmp_path / "log.csv"
    path.write_text("time,winch1,winch2\n0.0,1.0,1.0\n")
    out = tmp_path / "out.csv"
    r = run_cdpm("fuse", path, "--robot", robot, "-o", out)
    assert r.returncode == 1
    assert "no column is named as a measurement" in r.stderr and "winch1" in r.stderr
    assert not out.exists()
    path.write_text("stamp,cable1_length\n0.0,1.0\n")
    r = run_cdpm("fuse", path, "--robot", robot, "-o", out)
    assert r.returncode == 1 and "no time column" in r.stderr and not out.exists()
