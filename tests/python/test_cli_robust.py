"""`cdpm fuse --loss`: a simulated CoGiRo CSV log where one cable slips by 5 cm for a third of
the run. The robust fusion stays near the ground truth on the slipped samples where least
squares is pulled away, and the summary and report count the flagged measurements."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import cdpm
from conftest import REPO

N = 300
SLIP = slice(100, 200)
SLIPPED_CABLE = 3


def robot_toml() -> str:
    text = (Path(REPO) / "robots/cogiro.toml").read_text()
    text = text.replace("sigma_length = 0.01", "sigma_length = 0.001")
    text = text.replace("sigma_angle = 0.0349", f"sigma_angle = {math.radians(0.1)}")
    return text + '\n[log.csv]\ntime = "time"\n'


def truth(i: int) -> np.ndarray:
    return np.array([0.5 * math.sin(i / 50), 0.4 * math.cos(i / 70), 1.6 + 0.2 * math.sin(i / 90),
                     0.02, -0.01, 0.1])


def write_log(path: Path, robot: cdpm.Robot) -> None:
    rng = np.random.default_rng(3)
    names = [f"cable{i + 1}_{m}" for i in range(8) for m in ("length", "theta", "phi")]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", *names, "truth_x", "truth_y", "truth_z"])
        for i in range(N):
            x = truth(i)
            l, a = robot.measure(x)
            l = l + rng.normal(0, 0.001, 8)
            a = a + rng.normal(0, math.radians(0.1), (8, 2))
            if SLIP.start <= i < SLIP.stop:
                l[SLIPPED_CABLE] += 0.05
            row = [v for k in range(8) for v in (l[k], a[k, 0], a[k, 1])]
            w.writerow([f"{i * 0.01:.2f}", *row, *x[:3]])


def fusion_errors(path: Path) -> np.ndarray:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == N
    assert all(r["fusion_converged"] == "1" for r in rows)
    est = np.array([[float(r[f"fusion_{c}"]) for c in "xyz"] for r in rows])
    return np.linalg.norm(est - np.array([truth(i)[:3] for i in range(N)]), axis=1)


@pytest.mark.parametrize("loss", ["huber", "cauchy"])
def test_robust_fuse_is_closer_to_the_truth_on_slipped_samples(run_cdpm, robot_file, tmp_path, loss):
    text = robot_toml()
    robot = robot_file(text)
    log = tmp_path / "log.csv"
    write_log(log, cdpm.Robot.from_toml_str(text))
    ls_out, rb_out, report = tmp_path / "ls.csv", tmp_path / "robust.csv", tmp_path / "report.json"
    r = run_cdpm("fuse", log, "--robot", robot, "-o", ls_out)
    assert r.returncode == 0, r.stderr
    assert "loss" not in r.stdout
    r = run_cdpm("fuse", log, "--robot", robot, "-o", rb_out, "--loss", loss, "--report", report)
    assert r.returncode == 0, r.stderr
    ls, rb = fusion_errors(ls_out), fusion_errors(rb_out)
    rms = lambda e: float(np.sqrt(np.mean(e**2)))
    assert rms(rb[SLIP]) < 0.3 * rms(ls[SLIP]), (rms(rb[SLIP]), rms(ls[SLIP]))
    # Away from the slip both are at the noise level.
    clean = np.r_[ls[:SLIP.start], ls[SLIP.stop:]], np.r_[rb[:SLIP.start], rb[SLIP.stop:]]
    assert rms(clean[1]) < 1.5 * rms(clean[0])
    rep = json.loads(report.read_text())
    assert rep["loss"] == loss and rep["loss_scale"] == {"huber": 1.345, "cauchy": 2.385}[loss]
    fusion = next(e for e in rep["estimators"] if e["estimator"] == "fusion")
    # Every slipped sample flags the slip (Huber may flag a second length in a few).
    assert SLIP.stop - SLIP.start <= fusion["samples_loss_flagged"] <= SLIP.stop - SLIP.start + 3
    assert fusion["loss_flagged"] >= SLIP.stop - SLIP.start
    assert f"fusion: {loss} loss" in r.stdout and "flagged" in r.stdout


@pytest.mark.parametrize("args", [["--loss", "tukey"], ["--loss", "huber", "--loss-scale", "0"],
                                  ["--loss", "cauchy", "--loss-scale", "nan"]])
def test_bad_losses_are_usage_errors(run_cdpm, robot_file, tmp_path, args):
    text = robot_toml()
    robot = robot_file(text)
    log = tmp_path / "log.csv"
    write_log(log, cdpm.Robot.from_toml_str(text))
    out = tmp_path / "out.csv"
    r = run_cdpm("fuse", log, "--robot", robot, "-o", out, *args)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "loss" in r.stderr and not out.exists()
