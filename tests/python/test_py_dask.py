"""docs/scale-out.md's code on a Dask `LocalCluster` of two worker processes: each worker
receives the pickled `Robot`, fuses its logs with `cdpm.fuse_log`, and the outputs are the
`cdpm fuse` command's, byte for byte."""

import json
import subprocess

import pytest

import cdpm
from conftest import REPO

distributed = pytest.importorskip("distributed")


def fuse_one(log, robot, output):
    """The task each worker runs (docs/scale-out.md)."""
    return cdpm.fuse_log(log, robot, output)


def test_fleet_on_a_local_cluster(cdpm_bin, tmp_path):
    logs = []
    for seed in (1, 2, 3, 4):
        log = tmp_path / f"robot{seed}.mcap"
        r = subprocess.run([str(cdpm_bin), "simulate", "--robot", "builtin:paper_planar", "-o",
                            str(log), "--samples", "300", "--seed", str(seed)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        logs.append(log)
    robot_toml = REPO / "robots/paper_planar.toml"
    robot = cdpm.Robot.from_toml(robot_toml)
    outputs = [tmp_path / f"fused{i}.mcap" for i in range(len(logs))]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        futures = client.map(fuse_one, logs, [robot] * len(logs), outputs)
        reports = client.gather(futures)
    for log, out, rep in zip(logs, outputs, reports):
        cli_out, cli_rep = tmp_path / f"{log.stem}.cli.mcap", tmp_path / f"{log.stem}.cli.json"
        r = subprocess.run([str(cdpm_bin), "fuse", str(log), "--robot", str(robot_toml), "-o",
                            str(cli_out), "--report", str(cli_rep)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert out.read_bytes() == cli_out.read_bytes()
        want = json.loads(cli_rep.read_text())
        for d in (rep, want):
            d.pop("seconds"), d.pop("output")
        assert rep == want
