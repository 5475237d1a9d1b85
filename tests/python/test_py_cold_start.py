"""`robot.estimate` without `x0`: a solve from nothing (no prior pose), on CoGiRo and on the
paper's planar robot, checked against the poses that made the measurements."""

from pathlib import Path

import numpy as np

import cdpm

REPO = Path(__file__).resolve().parents[2]


def _euler_zyx(yaw, pitch, roll):
    cy, sy, cp, sp, cr, sr = (np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch),
                              np.cos(roll), np.sin(roll))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def _rotvec(m):
    angle = np.arccos(np.clip((np.trace(m) - 1) / 2, -1, 1))
    axis = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    return axis / (2 * np.sin(angle)) * angle


def test_cogiro_lengths_only_from_nothing():
    robot = cdpm.Robot.from_toml(REPO / "robots/cogiro.toml")
    rng = np.random.default_rng(3)
    poses = []
    for _ in range(60):
        p = [rng.uniform(-4, 4), rng.uniform(-3, 3), rng.uniform(0.5, 3.0)]
        r = _euler_zyx(*rng.uniform(-0.3, 0.3, 3))
        poses.append(np.concatenate([p, _rotvec(r)]))
    poses = np.array(poses)
    lengths = robot.lengths(poses)
    # Independent samples: every one is solved from nothing.
    est = robot.estimate(lengths, method="lengths", warm_start=False)
    assert est.converged.all()
    np.testing.assert_allclose(est.poses[:, :3], poses[:, :3], atol=1e-6)
    # The default start of earlier versions sits in the anchors' plane, where the lengths
    # cannot tell up from down: from there most of these solves end elsewhere.
    old = robot.estimate(lengths, method="lengths", warm_start=False, x0=robot.default_x0)
    wrong = np.linalg.norm(old.poses[:, :3] - poses[:, :3], axis=1) > 0.1
    assert wrong.sum() > len(poses) // 2


def test_planar_lengths_choose_the_pose_below_the_anchors():
    robot = cdpm.Robot.planar_point([[0.0, 0.0], [1.0, 0.0]])
    truth = np.array([[0.3, -0.8], [0.7, -0.2], [-0.5, -1.1]])
    lengths, angles = robot.measure(truth)
    est = robot.estimate(lengths, method="lengths", warm_start=False)
    np.testing.assert_allclose(est.poses, truth, atol=1e-9)
    fused = robot.estimate(lengths, angles, warm_start=False)
    np.testing.assert_allclose(fused.poses, truth, atol=1e-9)


def test_minima_tell_an_ambiguous_sample():
    """Lengths of the paper's robot: the mirror image above the anchors fits exactly as well,
    and the solve from nothing says so (minima 2, the pose below kept: gravity); with the
    angles, one minimum. A warm-started sample searched nothing: 0."""
    robot = cdpm.Robot.planar_point([[0.0, 0.0], [1.0, 0.0]])
    truth = np.array([[0.3, -0.8], [0.35, -0.8]])
    lengths, angles = robot.measure(truth)
    est = robot.estimate(lengths, method="lengths")
    assert est.minima.tolist() == [2, 0]
    np.testing.assert_allclose(est.poses, truth, atol=1e-9)
    fused = robot.estimate(lengths, angles, warm_start=False)
    assert fused.minima.tolist() == [1, 1]
