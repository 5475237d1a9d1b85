"""Type stubs of the compiled extension ``cdpm._cdpm``."""

import os
from typing import Any, Literal, Optional, Union, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "CdpmError",
    "DEFAULT_SIGMA_ANGLE",
    "DEFAULT_SIGMA_LENGTH",
    "Estimate",
    "GeometryError",
    "InfeasiblePoseError",
    "InvalidValueError",
    "LogError",
    "Robot",
    "RobotError",
    "RobotFileError",
    "ShapeError",
    "STANDARD_GRAVITY",
    "SolveError",
    "UnboundedRegionError",
    "__version__",
    "calibrate",
    "euler_rate_map",
    "fuse_log",
    "read_log",
    "simulate",
    "workspace_map",
]

__version__: str
DEFAULT_SIGMA_LENGTH: float
DEFAULT_SIGMA_ANGLE: float
STANDARD_GRAVITY: float

_ArrayLike = npt.ArrayLike
_F64 = npt.NDArray[np.float64]
_Method = Literal["fusion", "lengths", "angles"]
_OnError = Literal["raise", "nan"]
_Path = Union[str, "os.PathLike[str]"]
_Bound = Union[float, tuple[float, float], _ArrayLike]
_Loss = Literal["huber", "cauchy", "squared"]
_BoxMethod = Literal["auto", "lp"]
# One value for every cable, or one per cable.
_TensionLimit = Union[float, _ArrayLike, None]
# One sigma of the acceleration, or (linear, angular).
_ProcessNoise = Union[None, float, tuple[float, float]]
# A Robot, or the path of a robot file (or "builtin:<name>").
_RobotArg = Union["Robot", _Path]
# What Robot.filter and Robot.smooth return (keys in Robot.filter's docstring).
_Tracked = dict[str, Any]

class CdpmError(Exception):
    """Base class of every error raised by cdpm."""

class ShapeError(CdpmError, ValueError):
    """An array argument has the wrong shape or cannot be read as floats."""

class InvalidValueError(CdpmError, ValueError):
    """An argument has a value out of range (NaN pose, sigma <= 0, unknown name)."""

class RobotError(CdpmError, ValueError):
    """The robot description is invalid."""

class RobotFileError(CdpmError, OSError):
    """A robot file cannot be read or written."""

class GeometryError(CdpmError, ValueError):
    """The pose or geometry is degenerate (zero-length cable, undefined angle)."""

class SolveError(CdpmError, ValueError):
    """A sample cannot be solved (too few measurements, singular, no closed form)."""

class UnboundedRegionError(CdpmError, ValueError):
    """The error region is unbounded: too few or linearly dependent measurements."""

class LogError(CdpmError, OSError):
    """A log cannot be read or holds nothing usable, or an output cannot be written."""

class InfeasiblePoseError(CdpmError, ValueError):
    """No admissible cable tensions hold the platform at this pose; `reason` says why."""

    reason: Literal["wrench_not_in_span", "below_minimum", "above_maximum"]

def euler_rate_map(e: _ArrayLike) -> _F64:
    """S(e) of eq. (18) for ZYX angles [yaw, pitch, roll]: (3,) -> (3, 3), (N, 3) -> (N, 3, 3)."""

@final
class Estimate:
    """Result of :meth:`Robot.estimate`, one entry per sample."""

    @property
    def poses(self) -> _F64: ...
    @property
    def converged(self) -> npt.NDArray[np.bool_]: ...
    @property
    def iterations(self) -> npt.NDArray[np.int64]: ...
    @property
    def cost(self) -> _F64: ...
    @property
    def covariance(self) -> _F64: ...
    @property
    def consistent(self) -> npt.NDArray[np.bool_]:
        """Converged to a cost the robot's sigma explain (chi-squared test at p = 0.999)."""
    @property
    def residuals(self) -> _F64:
        """(N, M, 3) normalised residuals w (z - h(x)), [length, theta, phi] per cable; NaN if unused."""
    @property
    def attitude_residuals(self) -> _F64:
        """(N, 3) normalised attitude residuals about the platform's x, y, z axes; NaN if unused."""
    @property
    def tilt_residuals(self) -> _F64:
        """(N, 2) normalised tilt residuals (roll, pitch); NaN if unused."""
    @property
    def weights(self) -> _F64:
        """(N, M, 3) final weights psi(e)/e of the loss, laid out as residuals; 1 for squared."""
    @property
    def flagged(self) -> npt.NDArray[np.bool_]:
        """(N, M, 3) measurements the loss flags (weight below a 5 sigma residual's)."""
    @property
    def attitude_weights(self) -> _F64: ...
    @property
    def tilt_weights(self) -> _F64: ...
    @property
    def minima(self) -> npt.NDArray[np.int64]:
        """(N,) distinct fitting minima of a sample solved from nothing (> 1: ambiguous); 0 if warm-started."""
    @property
    def loss(self) -> _Loss: ...
    def fits(self, p: float = 0.999) -> npt.NDArray[np.bool_]:
        """Cost at most the p-quantile of chi-squared with (measurements - dof) degrees of freedom."""
    @property
    def method(self) -> str: ...
    @property
    def termination(self) -> list[str]: ...
    @property
    def errors(self) -> list[Optional[str]]: ...
    def __len__(self) -> int: ...

@final
class Robot:
    """A cable-driven parallel robot (anchors, anchor frames, attachments, sensors)."""

    @staticmethod
    def planar_point(
        anchors: _ArrayLike,
        anchor_frames: Optional[_ArrayLike] = None,
        sigma_length: float = ...,
        sigma_angle: float = ...,
        name: Optional[str] = None,
    ) -> Robot: ...
    @staticmethod
    def planar(
        anchors: _ArrayLike,
        attachments: _ArrayLike,
        anchor_frames: Optional[_ArrayLike] = None,
        sigma_length: float = ...,
        sigma_angle: float = ...,
        name: Optional[str] = None,
    ) -> Robot: ...
    @staticmethod
    def spatial(
        anchors: _ArrayLike,
        attachments: Optional[_ArrayLike] = None,
        anchor_frames: Optional[_ArrayLike] = None,
        sigma_length: float = ...,
        sigma_angle: float = ...,
        name: Optional[str] = None,
        *,
        pulley_radius: Optional[_ArrayLike] = None,
    ) -> Robot:
        """``pulley_radius`` [m]: one value or one per cable, swivel pulleys at the anchors."""
    @staticmethod
    def from_toml(path: _Path) -> Robot:
        """A robot file, or ``"builtin:<name>"`` for a built-in robot."""
    @staticmethod
    def builtin(name: Literal["paper_planar", "cogiro", "four_cable_pulleys"]) -> Robot:
        """A built-in robot (the CLI's ``builtin:<name>``)."""
    @staticmethod
    def builtin_names() -> list[str]: ...
    @staticmethod
    def from_toml_str(text: str) -> Robot: ...
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Robot: ...
    def to_toml(self, path: _Path) -> None: ...
    def to_toml_str(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def with_sigmas(
        self, sigma_length: Optional[float] = None, sigma_angle: Optional[float] = None
    ) -> Robot: ...
    @property
    def model(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def cables(self) -> int: ...
    @property
    def name(self) -> Optional[str]: ...
    @property
    def sigma_length(self) -> float: ...
    @property
    def sigma_angle(self) -> float: ...
    @property
    def anchors(self) -> _F64: ...
    @property
    def attachments(self) -> _F64: ...
    @property
    def anchor_frames(self) -> _F64: ...
    @property
    def pulley_radius(self) -> _F64: ...
    @property
    def has_attitude(self) -> bool: ...
    @property
    def has_tilt(self) -> bool: ...
    @property
    def default_x0(self) -> _F64: ...
    def lengths(self, poses: _ArrayLike) -> _F64: ...
    def angles(self, poses: _ArrayLike) -> _F64: ...
    def measure(self, poses: _ArrayLike) -> tuple[_F64, ...]:
        """``(lengths, angles)``; ``(lengths, angles, attitude, tilt)`` for a robot with an
        attitude sensor or an inclinometer (NaN for the one it does not have)."""
    def jacobian(self, pose: _ArrayLike, method: _Method = "fusion") -> _F64: ...
    def estimate(
        self,
        lengths: Optional[_ArrayLike] = None,
        angles: Optional[_ArrayLike] = None,
        *,
        attitude: Optional[_ArrayLike] = None,
        tilt: Optional[_ArrayLike] = None,
        x0: Optional[_ArrayLike] = None,
        method: _Method = "fusion",
        sigma_length: Optional[float] = None,
        sigma_angle: Optional[float] = None,
        sigma_attitude: Optional[_ArrayLike] = None,
        sigma_tilt: Optional[_ArrayLike] = None,
        max_iter: int = 50,
        tol: Optional[float] = None,
        cost_tol: Optional[float] = None,
        newton: bool = True,
        warm_start: bool = True,
        on_error: _OnError = "raise",
        loss: _Loss = "squared",
        loss_scale: Optional[float] = None,
    ) -> Estimate: ...
    def filter(
        self,
        lengths: Optional[_ArrayLike] = None,
        angles: Optional[_ArrayLike] = None,
        *,
        times: _ArrayLike,
        attitude: Optional[_ArrayLike] = None,
        tilt: Optional[_ArrayLike] = None,
        x0: Optional[_ArrayLike] = None,
        method: _Method = "fusion",
        sigma_length: Optional[float] = None,
        sigma_angle: Optional[float] = None,
        sigma_attitude: Optional[_ArrayLike] = None,
        sigma_tilt: Optional[_ArrayLike] = None,
        process_noise: _ProcessNoise = None,
        gate_probability: Optional[float] = 0.9999,
        reinit_after: int = 5,
        on_error: _OnError = "raise",
    ) -> _Tracked:
        """Tracking filter (docs/conventions.md, Tracking filter): a dict of ``poses`` (N, dof),
        ``velocities`` (N, dof), ``covariances`` (N, 2 dof, 2 dof) of [pose error; velocity],
        ``rejected`` (N, M, 3) bool [length, theta, phi], ``rejected_attitude`` and
        ``rejected_tilt`` (N,) bool, ``used`` (N,) int64, ``status`` and ``errors`` (lists of N)."""
    def time_offset(
        self,
        lengths: _ArrayLike,
        angles: _ArrayLike,
        *,
        length_times: _ArrayLike,
        angle_times: _ArrayLike,
        max_offset: float = 0.1,
    ) -> dict[str, Any]:
        """The constant offset τ [s] between the length and the angle stream (an angle
        stamped t was read at length time t − τ): ``offset``, ``sigma``, ``cost``,
        ``samples``, ``evaluations``. Raises ``SolveError`` when the log cannot tell it
        (platform at rest, τ at the edge of ±``max_offset``)."""
    def smooth(
        self,
        lengths: Optional[_ArrayLike] = None,
        angles: Optional[_ArrayLike] = None,
        *,
        times: _ArrayLike,
        attitude: Optional[_ArrayLike] = None,
        tilt: Optional[_ArrayLike] = None,
        x0: Optional[_ArrayLike] = None,
        method: _Method = "fusion",
        sigma_length: Optional[float] = None,
        sigma_angle: Optional[float] = None,
        sigma_attitude: Optional[_ArrayLike] = None,
        sigma_tilt: Optional[_ArrayLike] = None,
        process_noise: _ProcessNoise = None,
        gate_probability: Optional[float] = 0.9999,
        reinit_after: int = 5,
        on_error: _OnError = "raise",
    ) -> _Tracked:
        """Fixed-interval smoother (docs/conventions.md, Tracking filter): ``filter`` forwards,
        then one Rauch–Tung–Striebel pass backwards; the same arguments and dict as ``filter``,
        each estimate given every sample of its segment."""
    def closed_form(
        self,
        lengths: Optional[_ArrayLike] = None,
        angles: Optional[_ArrayLike] = None,
        *,
        prior: Optional[_ArrayLike] = None,
        on_error: _OnError = "raise",
    ) -> _F64: ...
    def error_box(
        self,
        pose: _ArrayLike,
        length_bound: _Bound = 0.02,
        angle_bound: _Bound = ...,
        method: _Method = "fusion",
        *,
        box_method: _BoxMethod = "auto",
    ) -> _F64: ...
    def error_polygon(
        self,
        pose: _ArrayLike,
        length_bound: _Bound = 0.02,
        angle_bound: _Bound = ...,
        method: _Method = "fusion",
    ) -> _F64: ...
    def tensions(
        self,
        pose: _ArrayLike,
        mass: float,
        t_min: _TensionLimit = None,
        t_max: _TensionLimit = None,
        com: Optional[_ArrayLike] = None,
        external: Optional[_ArrayLike] = None,
        gravity: float = ...,
    ) -> _F64: ...
    def is_feasible(
        self,
        pose: _ArrayLike,
        mass: float,
        t_min: _TensionLimit = None,
        t_max: _TensionLimit = None,
        com: Optional[_ArrayLike] = None,
        external: Optional[_ArrayLike] = None,
        gravity: float = ...,
    ) -> bool: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __reduce__(self) -> tuple[Any, tuple[str]]: ...

def workspace_map(
    robot: Robot,
    poses: _ArrayLike,
    length_bound: _Bound = 0.02,
    angle_bound: _Bound = ...,
    *,
    box_method: _BoxMethod = "auto",
) -> dict[str, npt.NDArray[Any]]:
    """Error regions of lengths, angles and fusion at every pose (Fig. 5), as arrays."""

def calibrate(
    robot: Robot,
    lengths: Optional[_ArrayLike] = None,
    angles: Optional[_ArrayLike] = None,
    *,
    length_offsets: bool = True,
    angle_offsets: bool = True,
    anchors: bool = False,
    anchor_frames: bool = False,
    length_scale: bool = False,
    loss: _Loss = "huber",
    loss_threshold: float = 3.0,
    max_iterations: int = 50,
    cost_tolerance: float = 1e-10,
    rank_tolerance: Optional[float] = None,
    on_unobservable: Optional[Literal["fix", "raise"]] = None,
    x0: Optional[_ArrayLike] = None,
    reference: Optional[_ArrayLike] = None,
    reference_times: Optional[_ArrayLike] = None,
    times: Optional[_ArrayLike] = None,
    attitude: Optional[_ArrayLike] = None,
    attitude_mount: bool = True,
    marker_orientation: bool = True,
    marker_position: bool = True,
    clock_offset: bool = True,
    fit_fraction: float = 0.7,
    max_clock_offset: float = 0.2,
    max_reference_gap: float = 0.1,
) -> tuple[Robot, dict[str, Any]]:
    """Self-calibration from raw readings: (calibrated robot, report dict).

    With ``reference`` ((R, 7) marker poses ``x y z qx qy qz qw`` in the reference frame at
    ``reference_times`` (R,), seconds) and ``times`` (S,) the samples' times: calibration
    against the reference. Estimates the sensor offsets, the attitude mount (``attitude``
    (S, 3) readings, robots with an attitude sensor), the reference-to-F transform, the
    marker's pose on the platform and the clock offset (robot time t is reference time
    t + τ, |τ| ≤ ``max_clock_offset``); fits the first ``fit_fraction`` of the samples by
    time and reports residual rms on both parts (``report["fit"]``, ``report["held_out"]``).
    ``rank_tolerance`` defaults to 1e-5 (self-calibration) or 1e-9 (reference);
    ``on_unobservable`` to "fix" (self-calibration) or "raise" (reference)."""

def read_log(
    path: _Path,
    robot: _RobotArg,
    *,
    topics: Optional[list[str]] = None,
    ground_truth: Optional[str] = None,
    pairing_tolerance_ms: Optional[float] = None,
    length_joint: Optional[str] = None,
    theta_joint: Optional[str] = None,
    phi_joint: Optional[str] = None,
) -> dict[str, Any]:
    """An MCAP or CSV log's samples as `cdpm fuse` reads them: times, lengths, angles, the paired
    ``attitude`` (S, 3) and ``tilt`` (S, 2) readings (NaN = none), ground truth, counts."""

def fuse_log(
    input: _Path,
    robot: _RobotArg,
    output: _Path,
    *,
    estimators: Optional[list[Literal["lengths", "angles", "fusion", "filter", "smoother"]]] = None,
    topics: Optional[list[str]] = None,
    ground_truth: Optional[str] = None,
    pairing_tolerance_ms: Optional[float] = None,
    length_joint: Optional[str] = None,
    theta_joint: Optional[str] = None,
    phi_joint: Optional[str] = None,
    initial: Optional[list[float]] = None,
    align_samples: int = 1,
    copy: bool = True,
    strict: bool = False,
    newton: bool = True,
    sequential: bool = False,
) -> dict[str, Any]:
    """`cdpm fuse` in-process (GIL released): writes `output`, returns the report."""

def simulate(
    robot: Robot,
    *,
    samples: int = 6000,
    rate: float = 100.0,
    trajectory: Literal["lissajous", "circle", "steps"] = "lissajous",
    period: float = 30.0,
    amplitude: Optional[float] = None,
    seed: int = 1,
    errors: Union[None, Literal["none"], dict[str, float]] = None,
) -> dict[str, Any]:
    """A simulated log, what `cdpm simulate` writes, as arrays (GIL released): ``times`` (S,),
    the true ``poses`` (S, dof), ``lengths`` (S, m), ``angles`` (S, m, 2) or (S, m) planar,
    ``attitude`` (S, 3) (NaN = missing, dropped or lost), ``ground_truth`` (S, 3) positions
    with the reference's noise, ``lost`` (S,), the constant sensor ``offsets`` drawn and
    ``dropped_joints``. ``errors``: None for the paper's error model, "none" for exact
    readings, or a dict overriding its fields (``length_offset``, ``backlash``,
    ``length_noise``, ``length_resolution``, ``angle_offset``, ``angle_noise``,
    ``angle_resolution``, ``joint_dropout``, ``message_dropout``, ``truth_noise``,
    ``attitude_noise``: default the attitude sensor's σ)."""

def _cli_main(argv: list[str]) -> int: ...
def _json_default(o: Any) -> Any: ...
def _robot_from_json(text: str) -> Robot: ...
