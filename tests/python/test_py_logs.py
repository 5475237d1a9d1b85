"""`cdpm.read_log` and `cdpm.fuse_log` on logs written by the official ROS 2 writer: the values
are the ones written, the pairing and the fused output are the `cdpm` binary's (`$CDPM_BIN`)."""

import json
import subprocess

import numpy as np
import pytest

import cdpm
from conftest import T0, planar_measure, planar_robot_toml
from test_cli_fuse import read_all, stamp_ns, truth_xy, write_planar_bag

ROBOT = planar_robot_toml(sigma_length=0.01, sigma_angle=0.0349)
N = 300


@pytest.fixture
def robot_path(robot_file):
    return robot_file(ROBOT)


def written(i):
    """(lengths, phi, truth) written for sample i."""
    x, y = truth_xy(i)
    l1, l2, p1, p2 = planar_measure(x, y)
    return [l1, l2], [p1, p2], [x, y, 0.0]


def test_read_log_gives_the_values_written(robot_path, tmp_path):
    bag = write_planar_bag(tmp_path / "in.mcap", n=N)
    d = cdpm.read_log(bag, cdpm.Robot.from_toml(robot_path))
    assert d["lengths"].shape == (N, 2) and d["angles"].shape == (N, 2)
    np.testing.assert_array_equal(d["times_ns"], T0 + 10_000_000 * np.arange(N))
    np.testing.assert_allclose(d["times"], d["times_ns"] * 1e-9)
    for i in range(N):
        lengths, phi, truth = written(i)
        np.testing.assert_array_equal(d["ground_truth"][i], truth)
        if i == 70:      # fewer positions than names: the names without one are missing
            np.testing.assert_array_equal(d["lengths"][i], lengths)
            assert d["angles"][i, 0] == phi[0] and np.isnan(d["angles"][i, 1])
            continue
        np.testing.assert_array_equal(d["lengths"][i], lengths)
        if i == 50:      # a NaN in the log is a missing value
            assert np.isnan(d["angles"][i, 0]) and d["angles"][i, 1] == phi[1]
        else:
            np.testing.assert_array_equal(d["angles"][i], phi)
    assert d["counts"]["nan_values"] == 1 and d["counts"]["joint_count_mismatches"] == 1
    assert d["counts"]["unknown_joints"] == ["gripper"]
    assert d["ground_truth_positions"].shape == (N, 3) and d["ground_truth_topic"] == "/ground_truth"


def test_read_log_feeds_estimate(robot_path, tmp_path):
    """Exact measurements: the estimates are the truth written."""
    bag = write_planar_bag(tmp_path / "in.mcap", n=N, extras=False)
    robot = cdpm.Robot.from_toml(robot_path)
    d = cdpm.read_log(bag, str(robot_path))
    est = robot.estimate(d["lengths"], d["angles"])
    assert est.converged.all()
    np.testing.assert_allclose(est.poses, d["ground_truth"][:, :2], atol=1e-9)


def test_read_log_pairs_split_topics_as_the_cli(robot_path, tmp_path, cdpm_bin):
    bag = write_planar_bag(tmp_path / "in.mcap", n=N, split=True, extras=False)
    d = cdpm.read_log(bag, robot_path, topics=["/lengths", "/angles"])
    assert d["counts"]["paired_messages"] == N and d["counts"]["samples"] == N
    for i in range(N):
        lengths, phi, _ = written(i)
        np.testing.assert_array_equal(d["lengths"][i], lengths)
        np.testing.assert_array_equal(d["angles"][i], phi)
    # The CLI's samples: one pose per sample, stamped with the sample time.
    out, rep = tmp_path / "out.mcap", tmp_path / "r.json"
    r = subprocess.run([str(cdpm_bin), "fuse", str(bag), "--robot", str(robot_path), "-o", str(out),
                        "--topic", "/lengths", "--topic", "/angles", "--report", str(rep)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    cli = json.loads(rep.read_text())["input_counts"]
    assert d["counts"] == cli
    stamps = [stamp_ns(m) for *_, m in read_all(out)["/cdpm/fusion"]]
    np.testing.assert_array_equal(d["times_ns"], stamps)


def test_read_log_spatial_angles(tmp_path, cdpm_bin):
    sim = tmp_path / "sim.mcap"
    r = subprocess.run([str(cdpm_bin), "simulate", "--robot", "builtin:cogiro", "-o", str(sim),
                        "--samples", "40", "--seed", "2"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    d = cdpm.read_log(sim, "builtin:cogiro")
    assert d["lengths"].shape == (40, 8) and d["angles"].shape == (40, 8, 2)
    assert np.isfinite(d["ground_truth"]).all()


def report(r):
    """A report (a dict, or a report file) without its wall time."""
    r = dict(r) if isinstance(r, dict) else json.loads(r.read_text())
    assert r.pop("seconds") > 0
    return r


@pytest.mark.parametrize("as_object", [True, False])
def test_fuse_log_is_the_cli(robot_path, tmp_path, cdpm_bin, as_object):
    bag = write_planar_bag(tmp_path / "in.mcap", n=N)
    robot = cdpm.Robot.from_toml(robot_path) if as_object else robot_path
    py_out, cli_out, cli_rep = tmp_path / "py.mcap", tmp_path / "cli.mcap", tmp_path / "cli.json"
    got = cdpm.fuse_log(bag, robot, py_out, estimators=["lengths", "fusion"])
    r = subprocess.run([str(cdpm_bin), "fuse", str(bag), "--robot", str(robot_path), "-o",
                        str(cli_out), "--estimators", "lengths,fusion", "--report", str(cli_rep)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    want = report(cli_rep)
    got = report(got)
    assert got.pop("output") == str(py_out) and want.pop("output") == str(cli_out)
    assert got == want
    assert py_out.read_bytes() == cli_out.read_bytes()
    assert [e["estimator"] for e in got["estimators"]] == ["lengths", "fusion"]


def test_fuse_log_runs_the_filter_and_smoother_as_the_cli(robot_path, tmp_path, cdpm_bin):
    bag = write_planar_bag(tmp_path / "in.mcap", n=N)
    py_out, cli_out = tmp_path / "py.mcap", tmp_path / "cli.mcap"
    got = cdpm.fuse_log(bag, robot_path, py_out, estimators=["fusion", "filter", "smoother"])
    r = subprocess.run([str(cdpm_bin), "fuse", str(bag), "--robot", str(robot_path), "-o",
                        str(cli_out), "--estimators", "fusion,filter,smoother"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert py_out.read_bytes() == cli_out.read_bytes()
    assert [e["estimator"] for e in got["estimators"]] == ["fusion", "filter", "smoother"]
    with pytest.raises(cdpm.InvalidValueError, match="unknown estimator"):
        cdpm.fuse_log(bag, robot_path, tmp_path / "o.mcap", estimators=["kalman"])


def test_fuse_log_options(robot_path, tmp_path):
    bag = write_planar_bag(tmp_path / "in.mcap", n=50, split=True, extras=False)
    rep = cdpm.fuse_log(bag, robot_path, tmp_path / "o.mcap", topics=["/lengths", "/angles"],
                        copy=False, sequential=True, newton=False, initial=[0.5, -0.5])
    assert rep["copied"] is None and rep["input_counts"]["paired_messages"] == 50
    fusion = rep["estimators"][2]
    assert fusion["converged"] == 50 and fusion["errors"]["raw"]["max_cm"] < 1e-4


def test_bad_input_raises_typed_errors(robot_path, tmp_path):
    bag = write_planar_bag(tmp_path / "in.mcap", n=20)
    before = bag.read_bytes()
    with pytest.raises(cdpm.LogError, match="missing.mcap"):
        cdpm.read_log(tmp_path / "missing.mcap", robot_path)
    with pytest.raises(cdpm.LogError, match="missing.mcap"):
        cdpm.fuse_log(tmp_path / "missing.mcap", robot_path, tmp_path / "o.mcap")
    assert issubclass(cdpm.LogError, OSError) and issubclass(cdpm.LogError, cdpm.CdpmError)
    with pytest.raises(cdpm.LogError, match="/nope"):
        cdpm.read_log(bag, robot_path, topics=["/nope"])
    with pytest.raises(cdpm.LogError, match="/nope"):
        cdpm.fuse_log(bag, robot_path, tmp_path / "o.mcap", topics=["/nope"])
    with pytest.raises(cdpm.InvalidValueError, match="unknown estimator"):
        cdpm.fuse_log(bag, robot_path, tmp_path / "o.mcap", estimators=["kalman"])
    with pytest.raises(cdpm.InvalidValueError, match="same file"):
        cdpm.fuse_log(bag, robot_path, bag)
    with pytest.raises(cdpm.InvalidValueError, match="pairing"):
        cdpm.read_log(bag, robot_path, pairing_tolerance_ms=-1.0)
    with pytest.raises(cdpm.InvalidValueError, match="robot"):
        cdpm.read_log(bag, 3)
    with pytest.raises(cdpm.RobotFileError):
        cdpm.read_log(bag, tmp_path / "no-robot.toml")
    with pytest.raises(cdpm.InvalidValueError, match="--initial"):
        cdpm.fuse_log(bag, robot_path, tmp_path / "o.mcap", initial=[0.5])
    assert bag.read_bytes() == before and not (tmp_path / "o.mcap").exists()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(before[: len(before) // 2])
    with pytest.raises(cdpm.LogError):
        cdpm.read_log(cut, robot_path)
