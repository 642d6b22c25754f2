"""Bug algorithms (Bug1, Bug2) in continuous space for point and disc robots.

From the obstacle-avoidance survey (``obstacle-avoidance-algorithms-survey``, section
"C. BUG Algorithm"): straight toward the goal, wall following at a distance threshold
when blocked.  :mod:`.bug` states the readings chosen; each function takes raw polygons,
bounds, start, goal and the robot's radius and returns a :class:`~.bug.BugResult`.
:mod:`.planners` registers ``bug1`` and ``bug2`` (space ``continuous``).
"""

from . import planners  # noqa: F401  (registration of bug1, bug2)
from .bug import BugResult, bug1, bug2, offset_boundaries

__all__ = ["BugResult", "bug1", "bug2", "offset_boundaries"]
