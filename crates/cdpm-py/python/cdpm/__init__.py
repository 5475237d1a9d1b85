"""cdpm: pose estimation of cable-driven parallel robots by fusing cable lengths and
cable angles (Fortin-Côté, Cardou, Campeau-Lecours, IROS 2016).

>>> import cdpm
>>> robot = cdpm.Robot.planar_point([[0, 0], [1, 0]])   # the paper's robot
>>> z_l, z_a = robot.measure([0.4, -0.6])
>>> est = robot.estimate(lengths=z_l, angles=z_a)
>>> bool(est.converged), est.poses.round(6).tolist()
(True, [0.4, -0.6])
"""

# The extension's __all__ is the public API: its names, re-exported.
from ._cdpm import *  # noqa: F403
from ._cdpm import __all__ as __all__
