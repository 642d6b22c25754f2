"""A planning problem: an environment, its C-space, and one start/goal query.

Start and goal are given as world configurations ``(x, y, theta_deg)``; the
planners search between the voxels whose centres are nearest to them, so the path
they return runs from the start voxel's centre to the goal voxel's centre.  The
wavefront of the goal is computed once per problem and shared by every planner.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import kernels
from .cspace import CSpace
from .environment import Environment, check_configuration
from .errors import InvalidInput


@dataclass
class Problem:
    env: Environment
    space: CSpace
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    _wavefront: np.ndarray | None = field(default=None, repr=False)

    @property
    def start_voxel(self) -> tuple[int, int, int]:
        return self.space.grid.voxel_of(self.start)

    @property
    def goal_voxel(self) -> tuple[int, int, int]:
        return self.space.grid.voxel_of(self.goal)

    @property
    def start_flat(self) -> int:
        return self.space.flat_index(self.start_voxel)

    @property
    def goal_flat(self) -> int:
        return self.space.flat_index(self.goal_voxel)

    @property
    def wavefront(self) -> np.ndarray:
        """Flat int32 distances (moves) to the goal voxel; -1 where unreachable."""
        if self._wavefront is None:
            grid = self.space.grid
            self._wavefront = kernels.wavefront(self.space.flat, self.goal_flat, grid.nt, grid.ny, grid.nx)
        return self._wavefront

    @cached_property
    def unreachable_reason(self) -> str | None:
        """Why no path can exist on this grid, or None when the start reaches the goal."""
        grid = self.space.grid
        for name, voxel in (("start", self.start_voxel), ("goal", self.goal_voxel)):
            if self.space.bits[voxel] & kernels.VOXEL:
                return (
                    f"the {name} voxel {list(voxel)} (centre {_fmt(grid.configuration_of(voxel))}) is blocked at "
                    f"resolution {grid.resolution:g} with {grid.nt} θ-layers; try a finer grid"
                )
        if self.wavefront[self.start_flat] < 0:
            return "start and goal lie in different free components of the C-space"
        return None


def _fmt(configuration) -> str:
    x, y, theta = configuration
    return f"({x:g}, {y:g}, {theta:g}°)"


def make_problem(env: Environment, space: CSpace, start=None, goal=None) -> Problem:
    """A problem on ``space`` for ``start``/``goal`` (default the environment's).

    Raises :class:`InvalidInput` when a configuration is missing, outside the bounds
    or in collision (naming the obstacle).
    """
    configurations = {}
    for name, given, default in (("start", start, env.start), ("goal", goal, env.goal)):
        value = given if given is not None else default
        if value is None:
            raise InvalidInput(name, "missing: the environment has no default and none was given")
        value = tuple(float(v) for v in value)
        if len(value) == 2:
            value = (*value, 0.0)
        if len(value) != 3:
            raise InvalidInput(name, f"expected x,y,theta (3 numbers), got {len(value)}")
        check_configuration(env, value, name)
        configurations[name] = value
    return Problem(env=env, space=space, start=configurations["start"], goal=configurations["goal"])
