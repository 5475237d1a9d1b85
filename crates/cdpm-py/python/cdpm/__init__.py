"""cdpm: pose estimation of cable-driven parallel robots by fusing cable lengths and
cable angles (Fortin-Côté, Cardou, Campeau-Lecours, IROS 2016).

>>> import cdpm
>>> robot = cdpm.Robot.planar_point([[0, 0], [1, 0]])   # the paper's robot
>>> z_l, z_a = robot.measure([0.4, -0.6])
>>> est = robot.estimate(lengths=z_l, angles=z_a)
>>> bool(est.converged), est.poses.round(6).tolist()
(True, [0.4, -0.6])
"""

from ._cdpm import (
    DEFAULT_SIGMA_ANGLE,
    DEFAULT_SIGMA_LENGTH,
    STANDARD_GRAVITY,
    CdpmError,
    Estimate,
    GeometryError,
    InfeasiblePoseError,
    InvalidValueError,
    LogError,
    Robot,
    RobotError,
    RobotFileError,
    ShapeError,
    SolveError,
    UnboundedRegionError,
    __version__,
    calibrate,
    euler_rate_map,
    fuse_log,
    read_log,
    simulate,
    workspace_map,
)

__all__ = [
    "DEFAULT_SIGMA_ANGLE",
    "DEFAULT_SIGMA_LENGTH",
    "STANDARD_GRAVITY",
    "CdpmError",
    "Estimate",
    "GeometryError",
    "InfeasiblePoseError",
    "InvalidValueError",
    "LogError",
    "Robot",
    "RobotError",
    "RobotFileError",
    "ShapeError",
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
