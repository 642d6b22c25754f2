"""The grid family as registered planners: Dijkstra, Bellman-Ford, A* and D* Lite (space ``grid2d``).

Paper: *A survey of obstacle avoidance algorithms* (``obstacle-avoidance-algorithms-
survey``) for Dijkstra, Bellman-Ford and A*; Koenig & Likhachev (AAAI 2002) for D* Lite.

**Space.** ``grid2d`` is the map's :class:`~planlab.core.occupancy.OccupancyGrid` at the
run's resolution for a point robot of ``margin`` r (a disc of radius r): cells and axis
moves exactly as the box's layer, diagonals where the swept segment is free;
8-connected by default.

**Anchoring** (the family's ``prepare``, once per query): the asked start and goal are
joined to the centre of the cell that holds them by a straight connecting move, checked
by the verifier; when it collides or the cell is blocked, the neighbouring cells are
tried, nearest first; when none connects, the query is refused with the reason.  The
connecting moves are part of the path (its length counts them).

**D* Lite** as a planner plans once (Koenig & Likhachev's first search, from the goal);
its replanning after changes is measured by ``planlab bench --family classic`` and
:class:`~.dstar_lite.DStarLite` against a fresh A*.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import Field

from ...core.occupancy import OccupancyGrid, build_occupancy
from ...core.result import PlanResult, from_path, not_found
from ...core.verify import PathVerifier
from ..registry import PlannerParams, PlannerSpec, register, register_space
from .astar import astar
from .bellman_ford import bellman_ford
from .dijkstra import dijkstra
from .dstar_lite import DStarLite

SPACE = "grid2d"
FAMILY = "grid"
PAPER = "obstacle-avoidance-algorithms-survey"
ROBOTS = ("point",)


def build_grid2d(env, grid, mode=None) -> OccupancyGrid:
    """The run's occupancy grid: the C-space grid's resolution, the point robot's margin as its radius."""
    return build_occupancy(env, grid.resolution, radius=env.robot.margin, connectivity=8)


register_space(SPACE, build_grid2d)


@dataclass
class GridQuery:
    """One query on the occupancy grid: the anchor cells and the connecting moves to them."""

    start_cell: tuple[int, int] | None = None
    goal_cell: tuple[int, int] | None = None
    start_moves: list = field(default_factory=list)  # asked start, start cell centre
    goal_moves: list = field(default_factory=list)  # goal cell centre, asked goal
    refusal: str | None = None

    def complete(self, result: PlanResult) -> PlanResult:
        """``result`` with the connecting moves; length and segments recomputed over the whole path."""
        if not result.found or not (self.start_moves or self.goal_moves):
            return result
        path = [*self.start_moves[:-1], *result.path, *self.goal_moves[1:]]
        whole = from_path(result.planner, path, time_ms=result.metrics.time_ms, expanded=result.metrics.expanded,
                          cost=result.metrics.cost, **(result.metrics.model_extra or {}))
        whole.extra = result.extra
        return whole


def _anchor(grid: OccupancyGrid, asked, verifier: PathVerifier):
    """``(cell, [asked, centre])`` for the nearest free cell whose centre the asked point reaches, else the reason."""
    j0, i0 = grid.cell_of(asked)
    candidates = []
    for j in range(max(j0 - 1, 0), min(j0 + 2, grid.ny)):
        for i in range(max(i0 - 1, 0), min(i0 + 2, grid.nx)):
            x, y = grid.centres([(j, i)])[0]
            candidates.append((round(math.hypot(x - asked[0], y - asked[1]), 9), (j, i) != (j0, i0), (j, i)))
    candidates.sort()
    hit = None
    for *_, cell in candidates:
        if not grid.free[cell]:
            continue
        x, y = (round(float(v), 9) for v in grid.centres([cell])[0])
        if (x, y) == (asked[0], asked[1]):
            return cell, []
        moves = [(asked[0], asked[1], 0.0), (x, y, 0.0)]
        check = verifier.verify(moves)
        if check.ok:
            return cell, moves
        hit = hit or f"the move to the nearest free cell centre ({x:g}, {y:g}) hits {check.failure['hits']}"
    return hit or f"no free cell next to it at resolution {grid.resolution:g}; try a finer grid"


def prepare(problem, space: OccupancyGrid, needs=(), *, verifier: PathVerifier, cache=None) -> GridQuery:
    query = GridQuery()
    for name, asked in (("start", problem.start), ("goal", problem.goal)):
        found = _anchor(space, asked, verifier)
        if isinstance(found, str):
            query.refusal = f"the {name} ({asked[0]:g}, {asked[1]:g}) cannot be connected to the grid: {found}"
            return query
        cell, moves = found
        setattr(query, f"{name}_cell", cell)
        setattr(query, f"{name}_moves", moves if name == "start" else moves[::-1])
    return query


def _result(planner: str, space: OccupancyGrid, path, started: float, **metrics) -> PlanResult:
    elapsed = (time.perf_counter() - started) * 1000.0
    if not path.found:
        return not_found(planner, "start and goal lie in different free components of the grid", time_ms=elapsed,
                         expanded=path.expanded)
    points = np.column_stack([space.centres(path.cells).round(9), np.zeros(len(path.cells))])
    return from_path(planner, points, time_ms=elapsed, expanded=path.expanded, cost=round(path.cost * space.resolution, 9),
                     bound=path.bound, **metrics)


class GridParams(PlannerParams):
    pass


class AstarParams(PlannerParams):
    heuristic: Literal["octile", "euclidean", "manhattan", "zero"] = Field(
        "octile", description="Distance to the goal: octile and euclidean are admissible on the 8-connected grid; "
                              "manhattan is not (its bound is √2·weight); zero is Dijkstra.")
    weight: float = Field(1.0, ge=1.0, le=100.0, description="Weighted A* (ε): the cost is at most bound × the optimum.")


def plan_dijkstra(problem, space, params, query: GridQuery):
    started = time.perf_counter()
    return _result("dijkstra", space, dijkstra(space, query.start_cell, query.goal_cell), started)


def plan_bellman_ford(problem, space, params, query: GridQuery):
    started = time.perf_counter()
    return _result("bellman_ford", space, bellman_ford(space, query.start_cell, query.goal_cell), started)


def plan_astar(problem, space, params: AstarParams, query: GridQuery):
    started = time.perf_counter()
    path = astar(space, query.start_cell, query.goal_cell, heuristic=params.heuristic, weight=params.weight)
    return _result("astar", space, path, started)


def plan_dstar_lite(problem, space, params, query: GridQuery):
    started = time.perf_counter()
    return _result("dstar_lite", space, DStarLite(space, query.start_cell, query.goal_cell).plan(), started)


for _id, _title, _section, _optimises, _params, _plan in (
    ("dijkstra", "Dijkstra", "Dijkstra's algorithm", "length over the 8-connected grid (optimal)", GridParams, plan_dijkstra),
    ("bellman_ford", "Bellman-Ford (queue-based)", "Bellman-Ford algorithm", "length over the 8-connected grid (optimal)",
     GridParams, plan_bellman_ford),
    ("astar", "A* (grid)", "A* algorithm", "length (optimal with an admissible heuristic; ≤ bound × optimal)",
     AstarParams, plan_astar),
    ("dstar_lite", "D* Lite", "Koenig & Likhachev 2002", "length (optimal), replanning after changes", GridParams,
     plan_dstar_lite),
):
    register(PlannerSpec(id=_id, title=_title, paper=PAPER if _id != "dstar_lite" else "koenig-likhachev-2002",
                         section=_section, robot_kinds=ROBOTS, optimises=_optimises, params_model=_params, plan=_plan,
                         family=FAMILY, group=FAMILY, space=SPACE, prepare=prepare, metrics=("bound",)))
