"""Dijkstra's shortest paths over an occupancy grid.

Paper: *A survey of obstacle avoidance algorithms* (``obstacle-avoidance-algorithms-survey``),
section "Path planning to avoid obstacles", A: distances start at 0 at the source and
∞ elsewhere; the unvisited cell of smallest tentative distance is taken next and its
neighbours relaxed, ``d(u) = min(d(u), d(v) + w(v, u))``, until the goal is taken.

Readings: the graph is the grid's free moves (4 or 8 of them, 1 per axis move and √2
per diagonal), and the search stops when the goal is taken from the queue.  The
priority queue is a bucket queue over the whole part of the distance (Dial 1969) with
buckets one cell wide, the cost of the cheapest move: every cell in the lowest bucket
then already has its final distance (Dinitz 1978), so "the unvisited node with the
smallest tentative distance" may be any cell of that bucket.  The distances are
Dijkstra's; the order of expansion is Dijkstra's to within a cell's cost, and a heap's
log factor is gone.  Within a bucket, the cell queued last goes first; neighbours
are relaxed in move order (E, N, W, S, NE, NW, SW, SE) and the first predecessor to
reach a distance keeps it, so the same input always gives the same path.

>>> import numpy as np
>>> from planlab.core.occupancy import OccupancyGrid
>>> grid = OccupancyGrid.from_array(np.ones((3, 3), bool))
>>> path = dijkstra(grid, (0, 0), (2, 2))
>>> path.cells.tolist(), round(path.cost, 6)
([[0, 0], [1, 1], [2, 2]], 2.828427)
"""

from __future__ import annotations

import numpy as np

from planlab.core.occupancy import OccupancyGrid

from . import _kernels
from ._common import GridPath, flat_cell, found_path, kernel_args, not_found


def dijkstra(grid: OccupancyGrid, start, goal) -> GridPath:
    """The shortest path from cell ``start`` to cell ``goal`` (``(j, i)`` each).

    Not found (``found`` False, ``cost`` ∞) when either cell is blocked or the goal is
    not reachable; ``expanded`` counts the cells taken from the queue.
    """
    source = flat_cell(grid, start, "start")
    target = flat_cell(grid, goal, "goal")
    if not (grid.free.flat[source] and grid.free.flat[target]):
        return not_found()
    g, parent, expanded, found = _search(grid, source, target)
    if not found:
        return not_found(expanded)
    return found_path(grid, _kernels.trace(parent, source, target), g[target], expanded)


def dijkstra_distances(grid: OccupancyGrid, source) -> np.ndarray:
    """The cost (cells) of the shortest path from ``source`` to every cell: ``float [ny, nx]``, ∞ where unreachable."""
    flat = flat_cell(grid, source, "source")
    if not grid.free.flat[flat]:
        return np.full(grid.shape, np.inf)
    g, _, _, _ = _search(grid, flat, -1)
    return g.reshape(grid.shape)


def _search(grid: OccupancyGrid, source: int, target: int):
    moves, offsets, costs = kernel_args(grid)
    g = np.empty(moves.shape[0])
    parent = np.empty(moves.shape[0], dtype=np.int64)
    expanded, found = _kernels.dijkstra_buckets(moves, offsets, costs, source, target, g, parent)
    return g, parent, expanded, found
