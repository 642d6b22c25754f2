"""A* (and weighted A*) over an occupancy grid.

Paper: *A survey of obstacle avoidance algorithms* (``obstacle-avoidance-algorithms-survey``),
section "Path planning to avoid obstacles", D: cells are taken in order of
``f(n) = g(n) + h(n)``, g the cost from the start and h an estimate of the cost to
the goal ("often calculated as the Manhattan distance").

Readings:

* ``weight`` ε ≥ 1 scales the heuristic, ``f = g + ε h`` (weighted A*).  A closed cell
  is never reopened.  With a consistent h this still guarantees ``cost <= ε * optimal``
  (Likhachev, Gordon & Thrun, ARA*, NIPS 2003), and ε = 1 is plain, optimal A*.
* The heuristics, in cells (see :data:`HEURISTICS`): ``octile`` (the obstacle-free
  8-connected distance, ``max + (√2 - 1) min`` of |Δi|, |Δj|), ``euclidean``,
  ``manhattan`` and ``zero`` (Dijkstra).  Octile and Euclidean are consistent on both
  connectivities.  Manhattan is consistent, and exact in open space, on a 4-connected
  grid only: on an 8-connected one it overestimates a diagonal (2 for √2), so it is
  **inadmissible** there, as the survey's choice would be.  It is allowed, and what
  can still be promised is reported: Manhattan is √2 times the consistent heuristic
  Manhattan / √2, so the search is weighted A* with ε = √2 · weight over it, and the
  bound is ``√2 * weight`` rather than ``weight``.  The bound is
  :func:`suboptimality_bound`, returned as the path's ``bound``.
* The queue: with ε = 1 and a consistent h (every admissible heuristic here is
  consistent), f never falls along the search, so a monotone queue serves — a radix
  heap over the bits of f, ties (equal f) to the cell queued last.  Otherwise (ε > 1, or Manhattan on 8 neighbours) f may fall, and the
  queue is a lazy binary heap, ties in f to the larger g.  Neighbours are relaxed in
  move order (E, N, W, S, NE, NW, SW, SE).

>>> import numpy as np
>>> from planlab.core.occupancy import OccupancyGrid
>>> free = np.ones((5, 5), bool); free[1:4, 2] = False
>>> path = astar(OccupancyGrid.from_array(free), (2, 0), (2, 4))
>>> round(path.cost, 6), path.bound
(6.828427, 1.0)
>>> astar(OccupancyGrid.from_array(free), (2, 0), (2, 4), heuristic="manhattan", weight=2.0).bound  # 8-connected
2.8284271247461903
"""

from __future__ import annotations

import math

import numpy as np

from planlab.core.errors import InvalidInput
from planlab.core.occupancy import OccupancyGrid

from . import _kernels
from ._common import STEPS, GridPath, flat_cell, found_path, kernel_args, not_found

#: Heuristic names and the kernels' codes for them.
HEURISTICS = {"zero": _kernels.ZERO, "manhattan": _kernels.MANHATTAN, "euclidean": _kernels.EUCLIDEAN, "octile": _kernels.OCTILE}


def is_admissible(heuristic: str, connectivity: int) -> bool:
    """Whether ``heuristic`` never overestimates the cost to the goal on a grid of ``connectivity``."""
    _check_heuristic(heuristic)
    return not (heuristic == "manhattan" and connectivity == 8)


def suboptimality_bound(heuristic: str, weight: float, connectivity: int) -> float:
    """The ε that weighted A* guarantees, ``cost <= ε * optimal`` (see the module's readings)."""
    _check_heuristic(heuristic)
    if heuristic == "zero":
        return 1.0
    return weight if is_admissible(heuristic, connectivity) else math.sqrt(2.0) * weight


def astar(grid: OccupancyGrid, start, goal, heuristic: str = "octile", weight: float = 1.0) -> GridPath:
    """The path from cell ``start`` to cell ``goal`` by (weighted) A*; its ``bound`` is ε.

    Not found (``found`` False, ``cost`` ∞) when either cell is blocked or the goal is
    not reachable; ``expanded`` counts the cells closed.
    """
    _check_heuristic(heuristic)
    if not (isinstance(weight, (int, float)) and math.isfinite(weight) and weight >= 1.0):
        raise InvalidInput("weight", f"must be a finite number >= 1, got {weight!r}")
    source = flat_cell(grid, start, "start")
    target = flat_cell(grid, goal, "goal")
    bound = suboptimality_bound(heuristic, float(weight), grid.connectivity)
    if not (grid.free.flat[source] and grid.free.flat[target]):
        return not_found(bound=bound)
    moves, offsets, costs = kernel_args(grid)
    g = np.empty(moves.shape[0])
    parent = np.empty(moves.shape[0], dtype=np.int64)
    code = HEURISTICS[heuristic]
    if weight == 1.0 and is_admissible(heuristic, grid.connectivity):  # consistent: f never falls
        expanded, found = _kernels.astar_radix(moves, offsets, STEPS, costs, grid.nx, source, target, code, g, parent)
    else:
        expanded, found = _kernels.astar_heap(moves, offsets, STEPS, costs, grid.nx, source, target, code,
                                              float(weight), g, parent)
    if not found:
        return not_found(expanded, bound)
    return found_path(grid, _kernels.trace(parent, source, target), g[target], expanded, bound)


def _check_heuristic(heuristic: str) -> None:
    if heuristic not in HEURISTICS:
        raise InvalidInput("heuristic", f"must be one of {', '.join(HEURISTICS)}, got {heuristic!r}")
