"""`Robot.estimate(warm_start=False)` solves samples on every core: the results are the same
bits with one thread (`RAYON_NUM_THREADS=1`, in a fresh interpreter) and sample by sample."""

import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import cdpm


def problem():
    """A 6-DOF robot, 400 noisy samples (every 17th without lengths), starts near the truth."""
    a = np.array([[0, 0, 2], [2, 0, 2], [2, 2, 2], [0, 2, 2]], dtype=float)
    r = np.array([[0.1, 0.1, 0], [-0.1, 0.1, 0], [-0.1, -0.1, 0], [0.1, -0.1, 0]])
    robot = cdpm.Robot.spatial(a, r, sigma_length=1e-3, sigma_angle=1e-3)
    rng = np.random.default_rng(5)
    n = 400
    truth = np.column_stack([1 + 0.3 * rng.standard_normal((n, 2)), 1 + 0.1 * rng.random(n),
                             0.05 * rng.standard_normal((n, 3))])
    lengths, angles = robot.measure(truth)
    lengths = lengths + rng.normal(0, 1e-3, lengths.shape)
    angles = angles + rng.normal(0, 1e-3, angles.shape)
    lengths[::17] = np.nan
    return robot, lengths, angles, truth + 0.02


def solve():
    robot, lengths, angles, x0 = problem()
    est = robot.estimate(lengths, angles, x0=x0, warm_start=False, on_error="nan")
    return np.concatenate([est.poses.ravel(), est.cost.ravel(), est.covariance.ravel(),
                           est.iterations.ravel()])


SCRIPT = f"""
import sys
import numpy as np
sys.path.insert(0, {str(Path(__file__).parent)!r})
from test_py_parallel import solve
np.save(sys.stdout.buffer, solve())
"""


def run(threads):
    env = dict(os.environ)
    env.pop("RAYON_NUM_THREADS", None)
    if threads:
        env["RAYON_NUM_THREADS"] = str(threads)
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, env=env,
                         timeout=120, check=True).stdout
    return np.load(io.BytesIO(out))


def test_one_thread_and_every_core_give_the_same_bits():
    one, every, four = run(1), run(None), run(4)
    assert one.tobytes() == every.tobytes() == four.tobytes()
    assert one.tobytes() == solve().tobytes()
    assert np.isfinite(one).mean() > 0.9


def test_parallel_batch_equals_sample_by_sample():
    robot, lengths, angles, x0 = problem()
    est = robot.estimate(lengths, angles, x0=x0, warm_start=False)
    for k in range(0, len(x0), 7):
        one = robot.estimate(lengths[k], angles[k], x0=x0[k])
        assert one.poses.tobytes() == est.poses[k].tobytes()
        assert one.covariance.tobytes() == est.covariance[k].tobytes()
