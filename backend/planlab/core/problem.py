"""A planning problem: an environment, the space a planner plans in, and one start/goal query.

:class:`Problem` is frozen and holds nothing precomputed: start and goal are the
configurations asked for, ``(x, y, theta_deg)`` anywhere in the free space.  Work a
family's planners share within a query (anchoring on a lattice, a goal's wavefront)
is that family's ``prepare`` step (see :mod:`planlab.planners.registry`), which the
pipeline runs once per query and caches per goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .environment import Environment, PolygonRobot, check_configuration
from .errors import InvalidInput
from .geometry import obstacle_geometry


@dataclass(frozen=True)
class Problem:
    """One query: ``start`` to ``goal`` in ``env``, planned in ``space`` (None until the space is built)."""

    env: Environment
    space: Any
    start: tuple[float, ...]
    goal: tuple[float, ...]


def parse_configuration(env: Environment, value, name: str) -> tuple[float, float, float]:
    """``value`` as ``(x, y, theta_deg)``; θ may be left out only where it does not matter.

    A polygon robot's orientation is part of its configuration, so ``(x, y)`` alone is
    refused for it rather than read as 0°; a point or disc robot takes θ = 0.
    """
    value = tuple(float(v) for v in value)
    if len(value) == 2:
        if isinstance(env.robot, PolygonRobot):
            raise InvalidInput(name, "a polygon robot's configuration needs its orientation: give x,y,theta (degrees)")
        value = (*value, 0.0)
    if len(value) != 3:
        raise InvalidInput(name, f"expected x,y,theta (3 numbers), got {len(value)}")
    return value


def make_problem(env: Environment, space=None, start=None, goal=None, *, obstacles=None) -> Problem:
    """A problem on ``space`` for ``start``/``goal`` (default the environment's).

    Raises :class:`InvalidInput` when a configuration is missing, lacks θ for a polygon
    robot, lies outside the bounds or in collision (naming the obstacle).  ``obstacles``:
    the environment's shapely obstacles, when the caller checks many queries.
    """
    obstacles = obstacle_geometry(env) if obstacles is None else obstacles
    configurations = {}
    for name, given, default in (("start", start, env.start), ("goal", goal, env.goal)):
        value = given if given is not None else default
        if value is None:
            raise InvalidInput(name, "missing: the environment has no default and none was given")
        value = parse_configuration(env, value, name)
        check_configuration(env, value, name, obstacles=obstacles)
        configurations[name] = value
    return Problem(env=env, space=space, start=configurations["start"], goal=configurations["goal"])
