"""`Robot` pickles: every way of building one survives `pickle` and a worker process unchanged.

Equality (`==` compares the whole robot description) is checked together with behaviour: the
unpickled robot's measurements and estimates are bit-identical to the original's, so a field
lost on the way (a pulley, an offset, a platform sensor) shows up even if `==` missed it.
"""

import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import cdpm

REPO = Path(__file__).resolve().parents[2]
RNG = np.random.default_rng(17)


def _full_precision(shape):
    """Floats that use all 53 bits, so a lossy text round trip would change them."""
    return RNG.uniform(-1, 1, shape) + np.pi / 1e3


# A spatial rigid robot file with every optional field: pulleys, per-cable σ, sensor lists,
# joint names, offsets, a length scale, attitude and tilt sensors and a log mapping.
FULL_TOML = f"""
name = "every field"
model = "spatial_rigid"
sigma_length = {0.01 + 1e-3 * np.e!r}
sigma_angle = 0.0349
alpha_length = 0.75
alpha_angle = 1.25
length_scale = {1 + 1e-4 * np.pi!r}
attitude = {{ sigma = [0.0087, 0.0091, 0.0113], mount = [0.01, -0.02, {np.pi / 7!r}] }}
tilt = {{ sigma = 0.0017 }}

[[cable]]
anchor = [{-7.11966 + 1e-9 * np.pi!r}, 5.47261, 5.41063]
attachment = [0.49605, 0.35613, 0.99961]
pulley_radius = {0.03 + 1e-5 * np.e!r}
length_offset = 0.0123
theta_offset = -0.002
phi_offset = 0.004
sigma_length = 0.005
sigma_theta = 0.02
sigma_phi = 0.03
joint_length = "w1"
joint_theta = "t1"
joint_phi = "p1"

[[cable]]
anchor = [7.50556, 5.07892, 5.4182]
attachment = [0.49983, -0.34038, 0.99913]
pulley_radius = 0.05
sensors = ["length", "phi"]

[[cable]]
anchor = [7.14351, -5.54158, 5.39749]
attachment = [-0.50453, -0.34632, 0.99765]
frame = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]

[[cable]]
anchor = [-7.47855, -5.1544, 5.40093]
attachment = [-0.50968, 0.3508, 0.99759]
sensors = ["length"]

[[cable]]
anchor = [-7.4083, 5.19141, 5.39874]
attachment = [-0.50316, -0.26997, 0.0]

[[cable]]
anchor = [7.22425, 5.36889, 5.40799]
attachment = [-0.50316, 0.49282, 0.0]

[[cable]]
anchor = [7.42883, -5.26133, 5.38777]
attachment = [0.50214, 0.27502, -0.00067]

[[cable]]
anchor = [-7.19673, -5.43978, 5.39277]
attachment = [0.50316, -0.49282, 0.0]

[log]
joint_states = ["/a", "/b"]
ground_truth = "/mocap"
frame_id = "map"
pairing_tolerance_ns = 1234567
"""


def _robots(tmp_path):
    """(label, robot, a pose inside it) for every constructor."""
    planar_anchors = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]) + _full_precision((3, 2)) * 1e-3
    spatial_anchors = np.array(
        [[0, 0, 2], [2, 0, 2], [2, 2, 2], [0, 2, 2]], dtype=float
    ) + _full_precision((4, 3)) * 1e-3
    frames = np.array([np.eye(3), np.diag([1.0, -1, -1]), np.eye(3)])
    full = tmp_path / "full.toml"
    full.write_text(FULL_TOML)
    out = [
        ("planar_point", cdpm.Robot.planar_point(planar_anchors[:2], name="p"), [0.4, -0.6]),
        ("planar_point frames", cdpm.Robot.planar_point(planar_anchors, anchor_frames=frames,
                                                        sigma_length=0.0123456789, sigma_angle=0.01),
         [0.4, 0.3]),
        ("planar", cdpm.Robot.planar(planar_anchors, _full_precision((3, 2)) * 0.05),
         [0.5, 0.4, 0.1]),
        ("spatial point", cdpm.Robot.spatial(spatial_anchors), [1.0, 1.1, 0.5]),
        ("spatial rigid", cdpm.Robot.spatial(spatial_anchors, _full_precision((4, 3)) * 0.1),
         [1.0, 1.1, 0.5, 0.05, -0.02, 0.1]),
        ("from_toml full", cdpm.Robot.from_toml(full), [0.1, -0.2, 2.5, 0.02, 0.01, -0.03]),
        ("from_toml_str full", cdpm.Robot.from_toml_str(FULL_TOML), [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]),
        ("from_dict", cdpm.Robot.from_dict(cdpm.Robot.from_toml_str(FULL_TOML).to_dict()),
         [0.3, 0.2, 2.0, 0.0, 0.05, 0.0]),
        ("with_sigmas", cdpm.Robot.from_toml_str(FULL_TOML).with_sigmas(0.0031415926, 0.0271828),
         [0.3, 0.2, 2.0, 0.0, 0.05, 0.0]),
    ]
    for f in sorted((REPO / "robots").glob("*.toml")):
        r = cdpm.Robot.from_toml(f)
        out.append((f.name, r, r.default_x0))
    return out


def _behaviour(robot, pose):
    """What the robot computes at `pose`: its measurements (platform sensors' too) and an
    estimate from them."""
    lengths, angles, *platform = robot.measure(pose)
    est = robot.estimate(
        lengths, angles, x0=np.asarray(pose) + 0.01, **dict(zip(["attitude", "tilt"], platform))
    )
    return np.concatenate([lengths.ravel(), angles.ravel(), *(p.ravel() for p in platform),
                           est.poses.ravel()])


def test_pulleys_change_the_lengths():
    """The fixture's pulleys matter, so a round trip that dropped them would be seen."""
    robot = cdpm.Robot.from_toml_str(FULL_TOML)
    d = robot.to_dict()
    for c in d["cable"]:
        c.pop("pulley_radius", None)
    pose = [0.1, -0.2, 2.5, 0.02, 0.01, -0.03]
    assert not np.array_equal(robot.lengths(pose), cdpm.Robot.from_dict(d).lengths(pose))


def test_every_constructor_round_trips(tmp_path):
    for label, robot, pose in _robots(tmp_path):
        for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1):
            back = pickle.loads(pickle.dumps(robot, protocol=protocol))
            assert back == robot, label
            assert back.to_dict() == robot.to_dict(), label
            assert repr(back) == repr(robot), label
            np.testing.assert_array_equal(_behaviour(back, pose), _behaviour(robot, pose), label)
            np.testing.assert_array_equal(back.anchor_frames, robot.anchor_frames, label)


def test_different_robots_are_not_equal():
    robot = cdpm.Robot.from_toml_str(FULL_TOML)
    other = robot.with_sigmas(sigma_length=robot.sigma_length * (1 + 2**-52))
    assert pickle.loads(pickle.dumps(other)) != robot


def _worker(robot, pose):
    return _behaviour(robot, pose)


def test_worker_processes_receive_robots(tmp_path):
    """What multiprocessing, Dask and Ray do: pickle to a fresh interpreter and compute there."""
    robots = _robots(tmp_path)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        results = list(pool.map(_worker, [r for _, r, _ in robots], [p for _, _, p in robots]))
    for (label, robot, pose), got in zip(robots, results):
        np.testing.assert_array_equal(got, _behaviour(robot, pose), label)


def test_corrupt_pickle_is_a_typed_error():
    data = pickle.dumps(cdpm.Robot.planar_point([[0, 0], [1, 0]]))
    bad = data.replace(b"planar_point", b"planar_poinx")
    with pytest.raises(cdpm.RobotError):
        pickle.loads(bad)
