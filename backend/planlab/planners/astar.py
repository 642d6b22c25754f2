"""A* on the C-space grid: classical (A*C) and reconfiguration-minimising (A*RR).

Paper: *Object Path Planner for the Box Pushing Problem*, section 4.4.4 and 5.1;
A* after Hart, Nilsson and Raphael (1968).

**A*C** minimises the cost of the moves: ``translation_cost`` per cell in x or y and
``rotation_cost`` per θ-layer step (both 1 by default, so the cost is the number of
moves and equals the wavefront distance).  Heuristic (``heuristic``):

* ``"wavefront"`` (default): ``max(manhattan, min(costs)·wavefront)``, where
  ``manhattan = translation_cost·(|Δi|+|Δj|) + rotation_cost·|Δk|`` (θ wrapped) and
  the goal's wavefront counts the fewest moves on the same graph.  Every move costs at
  least ``min(costs)`` and changes the wavefront by at most one, so both terms are
  consistent and so is their maximum; with unit costs the wavefront *is* the exact
  cost-to-go and A* expands only voxels of optimal paths.  The wavefront is shared
  with the other planners of the query (cached per goal by the pipeline).
* ``"manhattan"``: the first term alone, the paper's distance heuristic, for
  comparing expansions with its Table 2.

Either way the cost found is optimal; ties in f go to the larger g.

**A*RR**: the paper replaces g by "an additional cost associated to the amount of
changes of direction".  Reading chosen: the cost is lexicographic — first the number
of reconfigurations, then the number of moves as a tie-break — over states
(voxel, direction of the incoming move), so the search may move the box away from
the goal when that saves turns.  The first move is free.  It runs in two phases:

1. ``link_distance`` from the goal: the fewest straight segments from each voxel to
   the goal (a breadth-first search over straight rays).  The optimum is exactly
   ``links[start] - 1`` turns.
2. ``astar_turns``: Dijkstra's order on (turns, moves) over (voxel, direction) states,
   with A*'s pruning by the admissible bound ``max(links - 1, axes still to correct)``
   against that optimum and dominance between a voxel's states; only the states
   touched are stored.

So A*RR returns the fewest reconfigurations of any path on the grid — never more
than any of the other six heuristics — and, among those, the fewest moves.
"""

from __future__ import annotations

import time
from typing import Literal

import numpy as np
from pydantic import Field

from ..core import kernels
from ..core.result import PlanResult, from_voxels, not_found
from ._common import PAPER, grid_args
from .registry import PlannerParams, PlannerSpec, register


class AstarCParams(PlannerParams):
    translation_cost: float = Field(1.0, gt=0.0, le=1e6, description="Cost of one move of one cell in x or y.")
    rotation_cost: float = Field(1.0, gt=0.0, le=1e6, description="Cost of one θ-layer step.")
    heuristic: Literal["wavefront", "manhattan"] = Field(
        "wavefront", description="'wavefront': the goal's wavefront scaled by the cheaper move (exact with unit costs); "
                                 "'manhattan': the paper's distance heuristic.")
    record_expansion: int = Field(0, ge=0, le=5_000_000, description="Keep the first N expanded voxels, in order, for replay.")


class AstarRRParams(PlannerParams):
    record_expansion: int = Field(0, ge=0, le=5_000_000, description="Keep the first N expanded voxels, in order, for replay.")


NO_FIELD = np.empty(0, dtype=np.int32)


def _blocked(problem) -> str | None:
    """Why no path exists; A* does not need the wavefront, but shares its diagnosis."""
    return problem.unreachable_reason


def plan_astar_c(problem, space, params: AstarCParams) -> PlanResult:
    started = time.perf_counter()
    if reason := _blocked(problem):
        return not_found("astar_c", reason)
    bits, nt, ny, nx = grid_args(space)
    hfield = problem.wavefront if params.heuristic == "wavefront" else NO_FIELD
    voxels, cost, expanded, order = kernels.astar_distance(
        bits, problem.start_flat, problem.goal_flat, nt, ny, nx,
        params.translation_cost, params.rotation_cost, params.record_expansion,
        hfield, min(params.translation_cost, params.rotation_cost), kernels.sparse_index("astar_c", nt * ny * nx),
    )
    elapsed = (time.perf_counter() - started) * 1000.0
    if len(voxels) == 0:
        return not_found("astar_c", "no path on the grid", time_ms=elapsed, expanded=int(expanded))
    return from_voxels("astar_c", space, voxels, time_ms=elapsed, expanded=int(expanded), cost=float(cost),
                       expansion=order if params.record_expansion else None)


def plan_astar_rr(problem, space, params: AstarRRParams) -> PlanResult:
    started = time.perf_counter()
    if reason := _blocked(problem):
        return not_found("astar_rr", reason)
    bits, nt, ny, nx = grid_args(space)
    links = problem.links  # fewest straight segments to the goal: the exact turn count, and the pruning bound
    voxels, turns, moves, expanded, order = kernels.astar_turns(
        bits, problem.start_flat, problem.goal_flat, nt, ny, nx, params.record_expansion, links,
        kernels.sparse_index("astar_rr_states", 6 * nt * ny * nx), kernels.sparse_index("astar_rr_voxels", nt * ny * nx),
    )
    elapsed = (time.perf_counter() - started) * 1000.0
    if len(voxels) == 0:
        return not_found("astar_rr", "no path on the grid", time_ms=elapsed, expanded=int(expanded))
    result = from_voxels("astar_rr", space, np.asarray(voxels), time_ms=elapsed, expanded=int(expanded),
                         cost=float(turns), expansion=order if params.record_expansion else None)
    return result


register(PlannerSpec(id="astar_c", title="Classical A* (A*C)", paper=PAPER, section="4.4.4, 5.1",
                     robot_kinds=("point", "polygon"), optimises="cost of moves (translation and rotation weights)",
                     params_model=AstarCParams, plan=plan_astar_c, family="astar", needs=("wavefront",)))
register(PlannerSpec(id="astar_rr", title="A* reducing reconfigurations (A*RR)", paper=PAPER, section="4.4.4",
                     robot_kinds=("point", "polygon"), optimises="reconfigurations (optimal), then moves",
                     params_model=AstarRRParams, plan=plan_astar_rr, family="astar", needs=("links",)))
