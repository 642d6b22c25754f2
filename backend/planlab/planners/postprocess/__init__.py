"""Post-processing of any planner's 2-D path ``[n, 2]``: PSO shortening, splines, quintic timing.

From *Path Planning in Static and Dynamic Environments* (sections 12.7-12.10):

* :func:`pso_smooth` (:mod:`.pso_smooth`): PSO over the path's via points, shorter and
  with fewer corners; returns the input when it finds nothing better;
* :func:`spline` (:mod:`.spline`): a cubic spline through via points chosen from the path,
  refined where it collides, else the input;
* :func:`quintic` (:mod:`.quintic`): fifth-order time parameterisation through via points,
  at rest at both ends, under a speed limit.

Every function takes the path, the raw obstacle polygons, the bounds and the robot's
``radius``, refuses a colliding input, never returns a colliding path, and reports the
length before and after and its own shapely verification (``collision_free``,
``min_clearance``).  :mod:`planlab.core.workspace` holds the geometry that the
continuous planners share (:class:`~planlab.core.workspace.Workspace`: exact
clearances, compiled and shapely), :mod:`planlab.core.swarm` the particle swarm.
"""

from .pso_smooth import SmoothResult, pso_smooth
from .quintic import QuinticResult, quintic
from .spline import SplineResult, spline
from ...core.workspace import PathCheck, Workspace, path_length

__all__ = ["PathCheck", "QuinticResult", "SmoothResult", "SplineResult", "Workspace", "path_length",
           "pso_smooth", "quintic", "spline"]
