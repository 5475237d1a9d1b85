"""No Python input crashes the interpreter: every public call, fed arbitrary shapes, dtypes
(ints, float32, bool, object, complex, strings), NaN/inf/±1e300, empty and 0-d arrays,
strided and Fortran-order views, lists, scalars and None, either returns a result that is
finite where it claims success or raises a cdpm exception (`CdpmError`, whose subclasses
also derive from `ValueError`/`OSError`). A pyo3 `PanicException` (a `BaseException`) or
any other exception fails the test.

`CDPM_FUZZ_EXAMPLES` raises the number of examples per test (default: a CI-sized run).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cdpm

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = int(os.environ.get("CDPM_FUZZ_EXAMPLES", "150"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize="CDPM_FUZZ_EXAMPLES" not in os.environ,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                           HealthCheck.filter_too_much],
)

PAPER = [[0.0, 0.0], [1.0, 0.0]]
P = cdpm.Robot.planar_point(PAPER)
P_POSE = np.array([0.5, -0.5])
COGIRO = cdpm.Robot.from_toml(REPO / "robots/cogiro.toml")
S_POSE = np.array([0.0, 0.0, 2.5, 0.0, 0.0, 0.0])
ROBOTS = {"planar": (P, P_POSE), "cogiro": (COGIRO, S_POSE)}

SPECIAL = [0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf]
DTYPES = ["float64", "float32", "int32", "int64", "bool", "object", "complex128", "U3"]


# pyo3's messages for an argument of the wrong Python type.
PYO3_TYPE_ERRORS = ("must be real number", "is not an instance of", "cannot be interpreted as")


def typed_error(e: BaseException) -> bool:
    """A cdpm exception, or the TypeError pyo3 raises when a scalar or string parameter
    (`mass: float`, a σ, `method: str`) gets a value of another Python type; arrays go
    through numpy and raise cdpm's `ShapeError` instead."""
    if isinstance(e, cdpm.CdpmError):
        return True
    return type(e) is TypeError and any(s in str(e) for s in PYO3_TYPE_ERRORS)


def call(f: Callable[[], Any]) -> Any:
    """`f()`, or None if it raised a typed error; any other exception fails the test."""
    try:
        return f()
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as e:  # PanicException derives from BaseException
        assert typed_error(e), f"{type(e).__module__}.{type(e).__name__}: {e}"
        return None


def layouts(draw: st.DrawFn, a: np.ndarray) -> Any:
    """`a` as given, Fortran-order, a strided view of the same values, or a list."""
    layout = draw(st.sampled_from(["c", "fortran", "strided", "list"]))
    if layout == "fortran":
        return np.asfortranarray(a)
    if layout == "strided" and a.ndim > 0:
        return np.repeat(a, 2, axis=-1)[..., ::2]  # same values, non-contiguous
    if layout == "list":
        return a.tolist()
    return a


@st.composite
def arrays(draw: st.DrawFn, near: tuple[int, ...] | None = None,
           valid: Any = None) -> Any:
    """An array-like: `valid` (if given) in another dtype that holds its values exactly
    (float32 only if it does), layout or list a quarter of the time; else near `near` (the
    valid shape, or one axis off) half the time, or any small shape; any dtype; values
    normal, zero or specials; possibly strided or Fortran-order; possibly a list, a
    scalar or None instead."""
    if valid is not None and draw(st.integers(0, 3)) == 0:
        v = np.asarray(valid, dtype=float)
        dtypes = ["float64", "object"] + (["float32"] if np.all(v.astype("float32") == v) else [])
        if np.all(v == np.round(v)):
            dtypes += ["int32", "int64"]
        return layouts(draw, v.astype(draw(st.sampled_from(dtypes))))
    kind = draw(st.sampled_from(["array", "array", "array", "list", "scalar", "none", "ragged"]))
    if kind == "none":
        return None
    if kind == "scalar":
        return draw(st.one_of(st.floats(), st.integers(-2**70, 2**70), st.booleans(),
                              st.complex_numbers(), st.text(max_size=3)))
    if kind == "ragged":
        return [[1.0, 2.0], [3.0]] * draw(st.integers(1, 3))
    if near is not None and draw(st.booleans()):
        shape = list(near)
        if draw(st.booleans()) and shape:
            i = draw(st.integers(0, len(shape) - 1))
            shape[i] = max(0, shape[i] + draw(st.sampled_from([-1, 1])))
        if draw(st.integers(0, 5)) == 0:
            shape = [draw(st.integers(0, 3))] + shape
    else:
        shape = draw(st.lists(st.integers(0, 5), max_size=4))
    if draw(st.integers(0, 20)) == 0 and shape:
        shape[0] = 4000  # a long batch, still small in memory
    size = int(np.prod(shape)) if shape else 1
    fill = draw(st.sampled_from(["normal", "normal", "special", "zeros"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if fill == "normal":
        data = rng.normal(0.0, 1.0, size)
    elif fill == "zeros":
        data = np.zeros(size)
    else:
        data = rng.choice(SPECIAL, size)
    a = data.reshape(shape)
    dtype = draw(st.sampled_from(DTYPES))
    with np.errstate(all="ignore"):
        if dtype.startswith("int"):
            a = np.nan_to_num(a, nan=0, posinf=1, neginf=-1).clip(-1e9, 1e9).astype(dtype)
        elif dtype == "U3":
            a = a.astype("U3")
        else:
            a = a.astype(dtype)
    if kind == "list":
        return a.tolist()
    return layouts(draw, a)


def finite(*xs: Any) -> bool:
    return all(np.all(np.isfinite(np.asarray(x, dtype=float))) for x in xs)


def scalars() -> st.SearchStrategy:
    return st.one_of(st.sampled_from(SPECIAL), st.floats(-10, 10), st.integers(-3, 3),
                     st.none(), st.text(max_size=2), st.just([1.0]))


# ---- constructors -----------------------------------------------------------------------


@FUZZ
@given(m=st.integers(0, 8), data=st.data())
def test_constructors(m: int, data: st.DataObject) -> None:
    which = data.draw(st.sampled_from(["planar_point", "planar", "spatial"]))
    dim = 2 if which != "spatial" else 3
    valid_anchors = (COGIRO.anchors if dim == 3 else np.array(PAPER + [[1.0, 1.0], [0.0, 1.0]]))
    valid_anchors = valid_anchors[: max(m, 2)]
    m = len(valid_anchors)
    anchors = data.draw(arrays((m, dim), valid_anchors), "anchors")
    kw: dict[str, Any] = {}
    if which in ("planar", "spatial") and data.draw(st.booleans()):
        att = COGIRO.attachments[:m] if dim == 3 else 0.05 * valid_anchors
        kw["attachments"] = data.draw(arrays((m, dim), att), "attachments")
    elif which == "planar":
        kw["attachments"] = np.zeros((m, 2))
    if data.draw(st.booleans()):
        kw["anchor_frames"] = data.draw(arrays((m, 3, 3), np.tile(np.eye(3), (m, 1, 1))),
                                        "anchor_frames")
    for s in ("sigma_length", "sigma_angle"):
        if data.draw(st.booleans()):
            kw[s] = data.draw(scalars(), s)
    if which == "spatial" and data.draw(st.booleans()):
        kw["pulley_radius"] = data.draw(st.one_of(arrays((m,), np.full(m, 0.05)), scalars()),
                                        "pulley_radius")
    ctor = getattr(cdpm.Robot, which)
    r = call(lambda: ctor(anchors, **kw))
    if r is not None:
        assert isinstance(r, cdpm.Robot)
        assert finite(r.anchors, r.attachments, r.anchor_frames, r.pulley_radius,
                      r.sigma_length, r.sigma_angle)
        assert r.sigma_length > 0 and r.sigma_angle > 0
        assert r.cables == np.asarray(r.anchors).shape[0]


# ---- models -----------------------------------------------------------------------------


@FUZZ
@given(name=st.sampled_from(sorted(ROBOTS)), n=st.one_of(st.none(), st.integers(0, 4)),
       fn=st.sampled_from(["lengths", "angles", "measure", "jacobian"]), data=st.data())
def test_models(name: str, n: int | None, fn: str, data: st.DataObject) -> None:
    robot, pose = ROBOTS[name]
    valid = pose if fn == "jacobian" or n is None else np.tile(pose, (n, 1))
    poses = data.draw(arrays(valid.shape, valid), "poses")
    if fn == "jacobian":
        method = data.draw(st.sampled_from(["fusion", "lengths", "angles", "bogus", 3]))
        out = call(lambda: robot.jacobian(poses, method))
    else:
        out = call(lambda: getattr(robot, fn)(poses))
    if out is None:
        return
    # A pose accepted is finite, so every model value of it is finite or a typed error.
    parts = out if isinstance(out, tuple) else (out,)
    for p in parts[:2]:
        assert finite(p), (fn, poses, p)


# ---- estimate ---------------------------------------------------------------------------


@FUZZ
@given(name=st.sampled_from(sorted(ROBOTS)), n=st.one_of(st.none(), st.integers(0, 4)),
       data=st.data())
def test_estimate(name: str, n: int | None, data: st.DataObject) -> None:
    robot, pose = ROBOTS[name]
    lengths, angles = robot.measure(pose if n is None else np.tile(pose, (n, 1)))
    kw: dict[str, Any] = {}
    for arg, valid in (("lengths", lengths), ("angles", angles)):
        if data.draw(st.booleans()):
            kw[arg] = data.draw(arrays(valid.shape, valid), arg)
        else:
            kw[arg] = valid
    for arg, shape, v in (("x0", pose.shape, pose), ("attitude", (3,), None), ("tilt", (2,), None)):
        if data.draw(st.integers(0, 2)) == 0:
            kw[arg] = data.draw(arrays(shape, v), arg)
    kw["method"] = data.draw(st.sampled_from(["fusion", "lengths", "angles"]))
    kw["on_error"] = data.draw(st.sampled_from(["raise", "nan"]))
    est = call(lambda: robot.estimate(**kw))
    if est is None:
        return
    poses = np.asarray(est.poses).reshape(-1, robot.dof)
    conv = np.asarray(est.converged).reshape(-1)
    cost = np.asarray(est.cost).reshape(-1)
    assert poses.shape[0] == conv.shape[0] == cost.shape[0]
    assert finite(poses[conv], cost[conv]), (kw, est.poses, est.cost)


# ---- analysis ---------------------------------------------------------------------------


def not_tiny(v: Any) -> bool:
    """No bound in (0, 1e-9): those are `test_error_box_of_a_tiny_bound`'s open fault."""
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return True
    return not np.any((a != 0) & (np.abs(a) < 1e-9))


def test_error_box_of_a_tiny_bound() -> None:
    """Found by this fuzz: a box of LP round-off (1e-24, unordered) for a bound of 1e-178.
    The box scales with its bounds: it must be the 1 cm box scaled down."""
    tiny = 4.791233709328131e-178
    box = np.asarray(COGIRO.error_box(S_POSE, tiny, 0.01, "lengths"))
    ref = np.asarray(COGIRO.error_box(S_POSE, 0.01, 0.01, "lengths"))
    np.testing.assert_allclose(box, ref * (tiny / 0.01), rtol=1e-6)
    # Fused with 1 cm angle bounds: the tiny length rows alone bound the region.
    fused = np.asarray(COGIRO.error_box(S_POSE, tiny, 0.01, "fusion"))
    np.testing.assert_allclose(fused, box, rtol=1e-6)


@FUZZ
@given(name=st.sampled_from(sorted(ROBOTS)), data=st.data())
def test_error_box(name: str, data: st.DataObject) -> None:
    robot, pose = ROBOTS[name]
    p = data.draw(arrays(pose.shape, pose), "pose")
    lb = data.draw(st.one_of(st.just(0.02), scalars(), arrays((robot.cables,)),
                             arrays((robot.cables, 2))).filter(not_tiny), "length_bound")
    ab = data.draw(st.one_of(st.just(0.01), scalars(), arrays((robot.cables,))).filter(not_tiny),
                   "angle_bound")
    method = data.draw(st.sampled_from(["fusion", "lengths", "angles"]))
    box = call(lambda: robot.error_box(p, lb, ab, method))
    if box is not None:
        box = np.asarray(box)
        assert box.shape == (robot.dof, 2)
        assert finite(box) and np.all(box[:, 0] <= box[:, 1]), (p, lb, ab, box)


@FUZZ
@given(name=st.sampled_from(sorted(ROBOTS)), fn=st.sampled_from(["tensions", "is_feasible"]),
       data=st.data())
def test_statics(name: str, fn: str, data: st.DataObject) -> None:
    robot, pose = ROBOTS[name]
    p = data.draw(arrays(pose.shape, pose), "pose")
    mass = data.draw(st.one_of(st.just(10.0), scalars()), "mass")
    kw: dict[str, Any] = {}
    for arg, valid in (("t_min", (robot.cables,)), ("t_max", (robot.cables,))):
        if data.draw(st.booleans()):
            kw[arg] = data.draw(st.one_of(scalars(), arrays(valid, np.full(valid, 1.0))), arg)
    for arg, valid in (("com", (3,)), ("external", (robot.dof,))):
        if data.draw(st.integers(0, 2)) == 0:
            kw[arg] = data.draw(arrays(valid), arg)
    if data.draw(st.integers(0, 3)) == 0:
        kw["gravity"] = data.draw(scalars(), "gravity")
    out = call(lambda: getattr(robot, fn)(p, mass, **kw))
    if out is None:
        return
    if fn == "is_feasible":
        assert isinstance(out, bool)
    else:
        t = np.asarray(out)
        assert t.shape == (robot.cables,) and finite(t), (p, mass, kw, t)


# ---- calibrate --------------------------------------------------------------------------


@FUZZ
@given(name=st.sampled_from(sorted(ROBOTS)), data=st.data())
def test_calibrate(name: str, data: st.DataObject) -> None:
    robot, pose = ROBOTS[name]
    rng = np.random.default_rng(0)
    poses = pose + rng.uniform(-0.1, 0.1, (12, robot.dof))
    lengths, angles = robot.measure(poses)
    kw: dict[str, Any] = {"lengths": lengths, "angles": angles}
    for arg, valid in (("lengths", lengths), ("angles", angles), ("x0", pose)):
        if data.draw(st.booleans()):
            kw[arg] = data.draw(arrays(valid.shape, valid), arg)
    if data.draw(st.integers(0, 3)) == 0:
        kw["max_iterations"] = 5
    if data.draw(st.integers(0, 3)) == 0:
        kw["loss_threshold"] = data.draw(scalars(), "loss_threshold")
    out = call(lambda: cdpm.calibrate(robot, **kw))
    if out is None:
        return
    cal, report = out
    assert isinstance(cal, cdpm.Robot)
    assert finite(cal.anchors, cal.attachments, cal.anchor_frames)
    if report["converged"]:
        assert math.isfinite(report["final_cost"]), report


# Found by this fuzz: a tension limit of another shape than () or (m,) raised pyo3's
# `TypeError: failed to extract enum TensionLimit` instead of a ShapeError naming it.
@pytest.mark.parametrize("fn", ["tensions", "is_feasible"])
@pytest.mark.parametrize("arg", ["t_min", "t_max"])
@pytest.mark.parametrize("value", [np.zeros((2, 2)), [[1.0], [2.0]], "ab", [[1.0, 2.0], [3.0]]])
def test_tension_limit_of_another_shape_is_a_shape_error(fn: str, arg: str, value: Any) -> None:
    with pytest.raises(cdpm.ShapeError, match=arg):
        getattr(P, fn)(P_POSE, 1.0, **{arg: value})


def test_tension_limits_one_or_per_cable() -> None:
    """The accepted forms give the same tensions as the default limits where those hold."""
    t = P.tensions(P_POSE, 1.0)
    for kw in ({"t_min": 0.0}, {"t_min": np.float32(0.0)}, {"t_min": [0.0, 0.0]},
               {"t_max": np.array([1e3, 1e3])[::1]}, {"t_min": None, "t_max": None}):
        np.testing.assert_allclose(P.tensions(P_POSE, 1.0, **kw), t, rtol=1e-12)
    with pytest.raises(cdpm.InfeasiblePoseError):
        P.tensions(P_POSE, 1.0, t_max=[1.0, 1.0])


# Found by this fuzz: a finite pose beyond the robot's reach (1e300 m) gave cable lengths
# of inf from `lengths` / `measure` / `jacobian`, where `estimate` already refused it.
@pytest.mark.parametrize("fn", ["lengths", "angles", "measure", "jacobian"])
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_pose_beyond_reach_is_an_error(fn: str, name: str) -> None:
    robot, pose = ROBOTS[name]
    far = pose.copy()
    far[1] = 1e300
    with pytest.raises(cdpm.InvalidValueError, match="beyond the robot's reach"):
        getattr(robot, fn)(far)
    assert finite(getattr(robot, fn)(pose)[0])
