"""A planning problem: an environment, its C-space, and one start/goal query.

Start and goal are the configurations asked for, ``(x, y, theta_deg)`` anywhere in
the free space.  The grid planners search between two voxels, the *anchors*:
by default the voxel whose cell holds the position and whose layer is the nearest
orientation; :func:`planlab.pipeline.anchor` may choose a neighbouring one when the
move from the asked configuration to that voxel's centre collides, and the pipeline
adds those connecting moves to the path, so a path begins at the asked start and
ends at the asked goal.

Per-goal work shared by several planners (the goal's wavefront, its link distances)
comes from :meth:`Problem.goal_field`, computed on first use by ``field_provider``;
the pipeline passes one that caches per (C-space, goal voxel).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import numpy as np

from .lattice import VOXEL
from .search import wavefront
from .cspace import CSpace
from .environment import Environment, PolygonRobot, check_configuration
from .errors import InvalidInput
from .geometry import obstacle_geometry

#: ``provider(name, space, goal_flat) -> array``: a per-goal field of the C-space.
GoalFieldProvider = Callable[[str, CSpace, int], np.ndarray]


def compute_goal_field(name: str, space: CSpace, goal_flat: int) -> np.ndarray:
    """A per-goal field, computed (no cache).

    * ``wavefront``: int32 moves to the goal over the 6-neighbourhood, -1 where unreachable;
    * ``links``: the fewest straight segments to the goal (A*RR's exact turn bound), -1 where unreachable.
    """
    grid = space.grid
    if name == "wavefront":
        return wavefront(space.flat, goal_flat, grid.nt, grid.ny, grid.nx)
    if name == "links":
        from ..planners.box_pushing.astar import link_distance  # moves to the family's prepare

        return link_distance(space.flat, goal_flat, grid.nt, grid.ny, grid.nx)
    raise KeyError(f"unknown goal field {name!r}")


#: Names of the per-goal fields :func:`compute_goal_field` knows.
GOAL_FIELDS = ("wavefront", "links")


@dataclass
class Problem:
    env: Environment
    space: CSpace
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    #: Anchor voxels ``(k, j, i)``; None: the voxel holding the configuration.
    start_anchor: tuple[int, int, int] | None = None
    goal_anchor: tuple[int, int, int] | None = None
    field_provider: GoalFieldProvider = field(default=compute_goal_field, repr=False)
    _fields: dict = field(default_factory=dict, repr=False)

    @property
    def start_voxel(self) -> tuple[int, int, int]:
        return self.start_anchor or self.space.grid.voxel_of(self.start)

    @property
    def goal_voxel(self) -> tuple[int, int, int]:
        return self.goal_anchor or self.space.grid.voxel_of(self.goal)

    @property
    def start_flat(self) -> int:
        return self.space.flat_index(self.start_voxel)

    @property
    def goal_flat(self) -> int:
        return self.space.flat_index(self.goal_voxel)

    def goal_field(self, name: str) -> np.ndarray:
        """The per-goal field ``name`` (see :func:`compute_goal_field`), computed once per problem."""
        if name not in self._fields:
            self._fields[name] = self.field_provider(name, self.space, self.goal_flat)
        return self._fields[name]

    def has_field(self, name: str) -> bool:
        return name in self._fields

    @property
    def wavefront(self) -> np.ndarray:
        """Flat int32 distances (moves) to the goal voxel; -1 where unreachable."""
        return self.goal_field("wavefront")

    @property
    def links(self) -> np.ndarray:
        """Flat int32 fewest straight segments to the goal voxel; -1 where unreachable."""
        return self.goal_field("links")

    @cached_property
    def unreachable_reason(self) -> str | None:
        """Why no path can exist on this grid, or None when the start reaches the goal.

        Connectivity is read from whichever goal field is already there (both are -1
        exactly where the goal is unreachable), the wavefront when neither is.
        """
        grid = self.space.grid
        for name, voxel in (("start", self.start_voxel), ("goal", self.goal_voxel)):
            if self.space.bits[voxel] & VOXEL:
                return (
                    f"the {name} voxel {list(voxel)} (centre {_fmt(grid.configuration_of(voxel))}) is blocked at "
                    f"resolution {grid.resolution:g} with {grid.nt} θ-layers; try a finer grid"
                )
        reach = self.links if self.has_field("links") and not self.has_field("wavefront") else self.wavefront
        if reach[self.start_flat] < 0:
            return "start and goal lie in different free components of the C-space"
        return None


def _fmt(configuration) -> str:
    x, y, theta = configuration
    return f"({x:g}, {y:g}, {theta:g}°)"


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


def make_problem(env: Environment, space: CSpace, start=None, goal=None, *, obstacles=None) -> Problem:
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
