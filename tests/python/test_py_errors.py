"""Every bad input raises a typed, ValueError-compatible cdpm exception whose message
names the argument (and the sample, for batches); nothing panics into Python."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
from test_py_reference import PAPER, cogiro_like

import cdpm

P = cdpm.Robot.planar_point(PAPER)
A8, R8 = cogiro_like()
S = cdpm.Robot.spatial(A8, R8)
L, ANG = P.measure([[0.3, -0.6], [0.5, -0.4]])


def check(exc: type, match: str, f: Callable[[], Any]) -> None:
    with pytest.raises(exc, match=match) as e:
        f()
    assert isinstance(e.value, cdpm.CdpmError)
    assert "panicked" not in str(e.value)


BAD_CONSTRUCTION = [
    ("planar anchors 3-D", cdpm.ShapeError, r"anchors: expected shape \(m, 2\), got \(2, 3\)",
     lambda: cdpm.Robot.planar_point([[0, 0, 0], [1, 0, 0]])),
    ("anchors 1-D", cdpm.ShapeError, r"anchors: expected shape", lambda: cdpm.Robot.planar_point([0, 1])),
    ("anchors ragged", cdpm.ShapeError, r"anchors: cannot be read", lambda: cdpm.Robot.planar_point([[0, 0], [1]])),
    ("anchors strings", cdpm.ShapeError, r"anchors: cannot be read", lambda: cdpm.Robot.planar_point([["a", "b"], ["c", "d"]])),
    ("anchors None", cdpm.ShapeError, r"anchors", lambda: cdpm.Robot.planar_point(None)),
    ("anchors NaN", cdpm.InvalidValueError, r"anchors\[1, 0\]: must be finite", lambda: cdpm.Robot.planar_point([[0, 0], [np.nan, 0]])),
    ("one cable", cdpm.RobotError, r"1 cables given", lambda: cdpm.Robot.planar_point([[0, 0]])),
    ("17 cables", cdpm.RobotError, r"17 cables given", lambda: cdpm.Robot.planar_point([[i, 0] for i in range(17)])),
    ("coincident anchors", cdpm.RobotError, r"coincident", lambda: cdpm.Robot.planar_point([[0, 0], [0, 0]])),
    ("attachments count", cdpm.ShapeError, r"attachments: expected shape \(8, 3\)", lambda: cdpm.Robot.spatial(A8, R8[:7])),
    ("frames shape", cdpm.ShapeError, r"anchor_frames: expected shape \(2, 3, 3\)", lambda: cdpm.Robot.planar_point(PAPER, anchor_frames=np.eye(3))),
    ("frames not rotations", cdpm.RobotError, r"not a rotation", lambda: cdpm.Robot.planar_point(PAPER, anchor_frames=[2 * np.eye(3)] * 2)),
    ("sigma <= 0", cdpm.InvalidValueError, r"sigma_length: must be finite and > 0", lambda: cdpm.Robot.planar_point(PAPER, sigma_length=0)),
    ("sigma NaN", cdpm.InvalidValueError, r"sigma_angle", lambda: cdpm.Robot.planar_point(PAPER, sigma_angle=float("nan"))),
    ("with_sigmas", cdpm.InvalidValueError, r"sigma_length", lambda: P.with_sigmas(sigma_length=-1)),
    ("dict without model", cdpm.RobotError, r"model", lambda: cdpm.Robot.from_dict({"cable": [{"anchor": [0, 0]}]})),
    ("dict bad model", cdpm.RobotError, r"unknown variant", lambda: cdpm.Robot.from_dict({"model": "hexapod", "cable": []})),
    ("dict unknown field", cdpm.RobotError, r"unknown field", lambda: cdpm.Robot.from_dict({"model": "planar_point", "cable": [], "x": 1})),
    ("toml syntax", cdpm.RobotError, r"robot", lambda: cdpm.Robot.from_toml_str("model = ")),
    ("toml theta on planar", cdpm.RobotError, r"cable\[0\].sensors", lambda: cdpm.Robot.from_toml_str(
        'model = "planar_point"\n[[cable]]\nanchor = [0, 0]\nsensors = ["theta"]\n[[cable]]\nanchor = [1, 0]\n')),
]


@pytest.mark.parametrize("case", BAD_CONSTRUCTION, ids=[c[0] for c in BAD_CONSTRUCTION])
def test_bad_construction(case: tuple) -> None:
    _, exc, match, f = case
    check(exc, match, f)
    if exc is not cdpm.RobotFileError:
        with pytest.raises(ValueError):
            f()


def test_missing_robot_file_is_an_oserror(tmp_path: Path) -> None:
    with pytest.raises(cdpm.RobotFileError, match="nope.toml") as e:
        cdpm.Robot.from_toml(tmp_path / "nope.toml")
    assert isinstance(e.value, OSError)
    with pytest.raises(cdpm.RobotFileError):
        P.to_toml(tmp_path / "no" / "such" / "dir" / "r.toml")


def test_robot_has_no_public_constructor() -> None:
    with pytest.raises(TypeError):
        cdpm.Robot()  # type: ignore[call-arg]


BAD_CALLS = [
    ("poses shape", cdpm.ShapeError, r"poses: expected shape \(2,\) or \(N, 2\)", lambda: P.lengths([[1, 2, 3]])),
    ("poses 3-D", cdpm.ShapeError, r"poses: expected shape", lambda: P.angles(np.zeros((2, 2, 2)))),
    ("poses NaN", cdpm.InvalidValueError, r"poses\[1, 0\]: must be finite", lambda: P.lengths([[0.5, -0.5], [np.nan, 0]])),
    ("6-DOF pose shape", cdpm.ShapeError, r"spatial_rigid poses", lambda: S.lengths(np.zeros(3))),
    ("zero-length cable", cdpm.GeometryError, r"poses\[1\]: degenerate geometry at cable 0", lambda: P.angles([[0.5, -0.5], [0, 0]])),
    ("jacobian batch", cdpm.ShapeError, r"pose: expected shape \(2,\)", lambda: P.jacobian([[0.5, -0.5]])),
    ("jacobian method", cdpm.InvalidValueError, r"method: expected 'fusion', 'lengths' or 'angles'", lambda: P.jacobian([0.5, -0.5], method="both")),
    ("jacobian at anchor", cdpm.GeometryError, r"pose: degenerate", lambda: P.jacobian([1, 0])),
    ("euler shape", cdpm.ShapeError, r"e: expected shape \(3,\) or \(N, 3\)", lambda: cdpm.euler_rate_map([1, 2])),
    ("no measurements", cdpm.InvalidValueError, r"lengths, angles: give at least one", lambda: P.estimate()),
    ("lengths shape", cdpm.ShapeError, r"lengths: expected shape \(2,\) or \(N, 2\)", lambda: P.estimate(lengths=np.zeros((3, 3)))),
    ("spatial angles shape", cdpm.ShapeError, r"angles: expected shape \(8, 2\) or \(N, 8, 2\)", lambda: S.estimate(angles=np.zeros((4, 8)))),
    ("sample counts differ", cdpm.ShapeError, r"angles: 1 samples given but lengths has 2", lambda: P.estimate(L, ANG[:1])),
    ("single vs batch", cdpm.ShapeError, r"angles: a single sample", lambda: P.estimate(L, ANG[0])),
    ("inf length", cdpm.InvalidValueError, r"lengths\[1, 1\]: must be finite or NaN", lambda: P.estimate(np.where([[0, 0], [0, 1]], np.inf, L), ANG)),
    ("x0 shape", cdpm.ShapeError, r"x0: expected shape \(2,\) or \(2, 2\)", lambda: P.estimate(L, ANG, x0=[0, 0, 0])),
    ("x0 NaN", cdpm.InvalidValueError, r"x0\[1\]: must be finite", lambda: P.estimate(L, ANG, x0=[0.5, np.nan])),
    ("method", cdpm.InvalidValueError, r"method", lambda: P.estimate(L, ANG, method="kalman")),
    ("on_error", cdpm.InvalidValueError, r"on_error: expected 'raise' or 'nan'", lambda: P.estimate(L, ANG, on_error="warn")),
    ("max_iter 0", cdpm.InvalidValueError, r"max_iter", lambda: P.estimate(L, ANG, max_iter=0)),
    ("tol <= 0", cdpm.InvalidValueError, r"tol: must be finite and > 0", lambda: P.estimate(L, ANG, tol=-1.0)),
    ("cost_tol NaN", cdpm.InvalidValueError, r"cost_tol", lambda: P.estimate(L, ANG, cost_tol=float("nan"))),
    ("estimate sigma", cdpm.InvalidValueError, r"sigma_angle: must be finite and > 0", lambda: P.estimate(L, ANG, sigma_angle=0.0)),
    ("lengths method without lengths", cdpm.InvalidValueError, r"lengths: method='lengths' needs lengths", lambda: P.estimate(angles=ANG, method="lengths")),
    ("angles method without angles", cdpm.InvalidValueError, r"angles: method='angles' needs angles", lambda: P.estimate(L, method="angles")),
    ("all missing", cdpm.SolveError, r"lengths \(sample 1\): 0 measurements in use", lambda: P.estimate(np.where([[0, 0], [1, 1]], np.nan, L))),
    ("start at anchor", cdpm.GeometryError, r"sample 0\): degenerate geometry", lambda: P.estimate(L, ANG, x0=[0, 0])),
    ("closed form on 6-DOF", cdpm.InvalidValueError, r"closed forms exist for planar_point", lambda: S.closed_form(lengths=np.ones(8))),
    ("closed form no solution", cdpm.SolveError, r"sample 1\): the closed form has no solution", lambda: P.closed_form(lengths=[[0.5, 0.6], [0.1, 0.1]])),
    ("closed form all NaN", cdpm.SolveError, r"lengths/angles: no sample", lambda: P.closed_form(lengths=[np.nan, 1])),
    ("closed form prior shape", cdpm.ShapeError, r"x0", lambda: P.closed_form(lengths=L, prior=[1, 2, 3])),
    ("measure wrong type", cdpm.ShapeError, r"poses: cannot be read", lambda: P.measure("pose")),
]


@pytest.mark.parametrize("case", BAD_CALLS, ids=[c[0] for c in BAD_CALLS])
def test_bad_calls(case: tuple) -> None:
    _, exc, match, f = case
    check(exc, match, f)
    with pytest.raises(ValueError):
        f()


def test_exception_hierarchy() -> None:
    assert issubclass(cdpm.CdpmError, Exception) and not issubclass(cdpm.CdpmError, ValueError)
    for e in (cdpm.ShapeError, cdpm.InvalidValueError, cdpm.RobotError, cdpm.GeometryError, cdpm.SolveError):
        assert issubclass(e, cdpm.CdpmError) and issubclass(e, ValueError)
        assert e.__module__ == "cdpm"
    assert issubclass(cdpm.RobotFileError, OSError) and issubclass(cdpm.RobotFileError, cdpm.CdpmError)


def test_integer_and_list_inputs_are_accepted() -> None:
    assert P.lengths([[0, -1]]).dtype == np.float64
    assert np.allclose(P.lengths(np.array([0, -1], dtype=np.int32)), [1, np.sqrt(2)])
    # Non-contiguous views are read correctly.
    poses = np.array([[0.5, -0.5, 9], [0.2, -0.3, 9]])[:, :2]
    assert np.allclose(P.lengths(poses), [P.lengths(poses[0]), P.lengths(poses[1])])


ONE_ANCHOR = """model = "spatial_rigid"
""" + "".join(
    f"\n[[cable]]\nanchor = [0.0, 0.0, 3.0]\nattachment = [{x}, {y}, {z}]\n{extra}"
    for (x, y, z) in [(-0.2, -0.2, -0.1), (0.2, -0.2, -0.1), (-0.2, 0.2, -0.1), (0.2, 0.2, -0.1),
                      (-0.2, -0.2, 0.1), (0.2, -0.2, 0.1), (-0.2, 0.2, 0.1), (0.2, 0.2, 0.1)]
    for extra in ["{sensors}"]
)


def test_geometry_no_estimator_can_use_is_a_robot_error(tmp_path: Path) -> None:
    path = tmp_path / "one_anchor.toml"
    path.write_text(ONE_ANCHOR.format(sensors='sensors = ["length"]\n'))
    # All anchors at one point and lengths only: the file, the field and the line.
    with pytest.raises(cdpm.RobotError, match=rf"^{path}:3: cable\[0\]: no estimator"):
        cdpm.Robot.from_toml(path)


def test_geometry_some_estimators_cannot_use_is_a_warning() -> None:
    # With angle sensors each cable's vector is measured: fusion works, lengths alone do not.
    with pytest.warns(UserWarning, match="lengths only cannot determine the pose"):
        robot = cdpm.Robot.from_toml_str(ONE_ANCHOR.format(sensors=""))
    assert robot.cables == 8
