"""The box-pushing family's ``prepare``: one query's shared work on the lattice, done once for all seven.

For a :class:`~planlab.core.problem.Problem` on a C-space, :func:`prepare`

1. anchors the asked start and goal on voxels by verified connecting moves
   (:func:`planlab.core.anchoring.anchor`); a query that cannot be connected is refused
   for every planner of the family, with the reason;
2. computes the goal's fields that the requested planners need (spec ``needs``):
   ``wavefront`` (moves to the goal over the 6-neighbourhood) and ``links`` (fewest
   straight segments to the goal, A*RR's exact turn bound), through the pipeline's
   per-goal cache, so every planner of a query, every query to the same goal and the
   next job in the same process share them.

The planners read only the :class:`LatticeQuery` it returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable, Iterable

import numpy as np

from ...core.anchoring import Connection, anchor, connected
from ...core.cspace import CSpace
from ...core.lattice import VOXEL
from ...core.problem import Problem
from ...core.result import PlanResult
from ...core.search import wavefront
from ...core.verify import PathVerifier
from .links import link_distance

#: ``cache(name, space, goal_flat, compute) -> array``: a per-goal field, computed by
#: ``compute(name, space, goal_flat)`` on a miss (the pipeline's LRU; or no cache at all).
FieldCache = Callable[[str, CSpace, int, Callable], np.ndarray]


def compute_goal_field(name: str, space: CSpace, goal_flat: int) -> np.ndarray:
    """A per-goal field of ``space``, computed (no cache).

    * ``wavefront``: int32 moves to the goal over the 6-neighbourhood, -1 where unreachable;
    * ``links``: the fewest straight segments to the goal (A*RR's exact turn bound), -1 where unreachable.
    """
    grid = space.grid
    if name == "wavefront":
        return wavefront(space.flat, goal_flat, grid.nt, grid.ny, grid.nx)
    if name == "links":
        return link_distance(space.flat, goal_flat, grid.nt, grid.ny, grid.nx)
    raise KeyError(f"unknown goal field {name!r}")


#: Names of the per-goal fields :func:`compute_goal_field` knows.
GOAL_FIELDS = ("wavefront", "links")


def uncached(name: str, space: CSpace, goal_flat: int, compute: Callable) -> np.ndarray:
    return compute(name, space, goal_flat)


@dataclass
class LatticeQuery:
    """One query on the lattice as the family's searches see it: anchors, connecting moves, goal fields."""

    space: CSpace
    connection: Connection
    cache: FieldCache = field(default=uncached, repr=False)
    fields: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def refusal(self) -> str | None:
        """Why no planner of the family can answer (the query does not connect to the grid), or None."""
        return self.connection.reason

    @property
    def start_voxel(self) -> tuple[int, int, int]:
        return self.connection.start_voxel

    @property
    def goal_voxel(self) -> tuple[int, int, int]:
        return self.connection.goal_voxel

    @property
    def start_flat(self) -> int:
        return self.space.flat_index(self.start_voxel)

    @property
    def goal_flat(self) -> int:
        return self.space.flat_index(self.goal_voxel)

    def field(self, name: str) -> np.ndarray:
        """The goal's field ``name`` (see :func:`compute_goal_field`), from the cache, once per query."""
        if name not in self.fields:
            self.fields[name] = self.cache(name, self.space, self.goal_flat, compute_goal_field)
        return self.fields[name]

    @property
    def wavefront(self) -> np.ndarray:
        """Flat int32 distances (moves) to the goal voxel; -1 where unreachable."""
        return self.field("wavefront")

    @property
    def links(self) -> np.ndarray:
        """Flat int32 fewest straight segments to the goal voxel; -1 where unreachable."""
        return self.field("links")

    @cached_property
    def unreachable_reason(self) -> str | None:
        """Why no path can exist on this grid, or None when the start reaches the goal.

        Connectivity is read from whichever goal field is already there (both are -1
        exactly where the goal is unreachable), the wavefront when neither is.
        """
        grid = self.space.grid
        for name, voxel in (("start", self.start_voxel), ("goal", self.goal_voxel)):
            if self.space.bits[voxel] & VOXEL:
                x, y, theta = grid.configuration_of(voxel)
                return (f"the {name} voxel {list(voxel)} (centre ({x:g}, {y:g}, {theta:g}°)) is blocked at "
                        f"resolution {grid.resolution:g} with {grid.nt} θ-layers; try a finer grid")
        reach = self.links if "links" in self.fields and "wavefront" not in self.fields else self.wavefront
        if reach[self.start_flat] < 0:
            return "start and goal lie in different free components of the C-space"
        return None

    def complete(self, result: PlanResult) -> PlanResult:
        """``result`` with the connecting moves from the asked start and to the asked goal."""
        return connected(result, self.connection)


def voxel_query(space: CSpace, start_voxel, goal_voxel, *, cache: FieldCache = uncached) -> LatticeQuery:
    """A query between two voxels, with no connecting moves (for tests and benchmarks on the grid alone)."""
    return LatticeQuery(space, Connection(start_voxel=tuple(start_voxel), goal_voxel=tuple(goal_voxel)), cache)


def prepare(problem: Problem, space: CSpace, needs: Iterable[str], *, verifier: PathVerifier,
            cache: FieldCache = uncached) -> LatticeQuery:
    """Anchor ``problem`` on ``space`` and compute the goal fields ``needs`` (before any search)."""
    query = LatticeQuery(space, anchor(space, problem.start, problem.goal, verifier), cache)
    if query.refusal is None:
        for name in dict.fromkeys(needs):
            query.field(name)
    return query
