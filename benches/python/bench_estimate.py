"""Throughput of `Robot.estimate` (fused, warm-started, one batch call) on one core.

    python benches/python/bench_estimate.py            # full sizes
    python benches/python/bench_estimate.py --quick    # 10x smaller batches

Each case is a smooth trajectory sampled at 1 kHz with Gaussian noise at the robot's
sigma on every length and angle, solved as one batch (the way a log is post-processed).
Build the extension with `maturin develop --release` (or pip install) first: a debug
build is ~30x slower.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import cdpm


def cogiro_like() -> cdpm.Robot:
    anchors, attach = [], []
    for sx, sy in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
        anchors += [[sx * 7.5, sy * 5.1, 5.5], [sx * 7.1, sy * 5.5, 5.5]]
        attach += [[sx * 0.5, -sy * 0.5, 0.5], [-sx * 0.5, sy * 0.5, -0.5]]
    return cdpm.Robot.spatial(anchors, attach)


def trajectory(robot: cdpm.Robot, n: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    t = np.arange(n) / 1000.0
    if robot.model == "planar_point":
        truth = np.column_stack([0.5 + 0.3 * np.sin(0.5 * t), -0.6 + 0.25 * np.sin(0.7 * t)])
    else:
        truth = np.column_stack([
            3 * np.sin(0.05 * t), 2 * np.sin(0.07 * t), 2.5 + 0.8 * np.sin(0.09 * t),
            0.1 * np.sin(0.11 * t), 0.1 * np.sin(0.13 * t), 0.2 * np.sin(0.03 * t),
        ])
    lengths, angles = robot.measure(truth)
    lengths = lengths + rng.normal(0, robot.sigma_length, lengths.shape)
    angles = angles + rng.normal(0, robot.sigma_angle, angles.shape)
    return truth, lengths, angles


def bench(name: str, robot: cdpm.Robot, n: int, repeats: int, tol: float | None, newton: bool = True) -> float:
    rng = np.random.default_rng(0)
    truth, lengths, angles = trajectory(robot, n, rng)
    best = best_cpu = float("inf")
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        est = robot.estimate(lengths, angles, x0=truth[0], method="fusion", tol=tol, newton=newton)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.thread_time() - c0)
    # CPU time of this thread: what one core delivers, even on a machine shared with others.
    rate = n / best_cpu
    err = np.sqrt(np.mean(np.sum((est.poses[:, :3] - truth[:, :3]) ** 2, axis=1)))
    print(
        f"{name:<38} {n:>8} samples  wall {best * 1e3:7.1f} ms  cpu {best_cpu * 1e3:7.1f} ms  "
        f"{rate:11,.0f} solves/s (cpu)  "
        f"{est.iterations.mean():.2f} it/solve  converged {est.converged.mean():.1%}  "
        f"rms position error {err * 1e3:.2f} mm"
    )
    return rate


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--tol", type=float, default=None, help="step tolerance (default: the core's)")
    ap.add_argument("--gauss-newton", action="store_true", help="plain Gauss-Newton (newton=False)")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    scale = 10 if args.quick else 1
    print(f"cdpm {cdpm.__version__}, Python {sys.version.split()[0]}, numpy {np.__version__}, one core")
    bench("planar point, 2 cables, fused", cdpm.Robot.planar_point([[0, 0], [1, 0]]), 1_000_000 // scale, args.repeats, args.tol, not args.gauss_newton)
    bench("6-DOF, 8 cables (CoGiRo-like), fused", cogiro_like(), 200_000 // scale, args.repeats, args.tol, not args.gauss_newton)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
