"""Bellman-Ford shortest paths, queue-based (Bellman-Ford-Moore), with negative-cycle detection.

Paper: *A survey of obstacle avoidance algorithms* (``obstacle-avoidance-algorithms-survey``),
section "Path planning to avoid obstacles", B: every vertex's distance is relaxed,
``d(v) = min(d(v), d(u) + w(u, v))``, for |V| - 1 rounds, and a distance that still
drops afterwards shows a negative cycle; O(|V| |E|).

Readings:

* Instead of |V| - 1 sweeps over every edge, a FIFO queue holds the vertices whose
  distance dropped since they were last scanned (Moore's rule, also called SPFA): the
  same rounds, without rescanning what did not change.  The bound is still
  O(|V| |E|); on a grid it is in practice a few scans per cell.
* Negative cycles are detected in the parent graph (each vertex points at the vertex
  its distance came through), searched every |V| relaxations: a cycle there is always
  negative, and one appears after finitely many relaxations when a negative cycle is
  reachable (Cherkassky, Goldberg & Radzik 1999), so the search always ends, and it
  returns the cycle.  The survey's test — a drop after |V| - 1 rounds — says that
  there is a cycle but not which.
* The maps' moves have positive costs, so :func:`bellman_ford` on a grid never meets a
  cycle; :func:`bellman_ford_csr` takes any graph, negative weights included.  Neither
  stops early at a goal: Bellman-Ford's distances are final only when the queue is
  empty.  Ties: the first predecessor to reach a distance keeps it; a grid's moves are
  scanned in move order (E, N, W, S, NE, NW, SW, SE).

>>> import numpy as np
>>> paths = bellman_ford_csr(np.array([0, 1, 2, 3]), np.array([1, 2, 0]), np.array([1.0, -3.0, 1.0]), 0)
>>> paths.negative_cycle.tolist()
[1, 2, 0]
>>> paths = bellman_ford_csr(np.array([0, 2, 3, 3]), np.array([1, 2, 2]), np.array([4.0, 1.0, -2.0]), 0)
>>> paths.distances.tolist(), paths.predecessors.tolist(), paths.negative_cycle
([0.0, 4.0, 1.0], [-1, 0, 0], None)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planlab.core.errors import InvalidInput
from planlab.core.occupancy import OccupancyGrid

from . import _kernels
from ._common import GridPath, flat_cell, found_path, not_found


@dataclass(frozen=True, eq=False)
class ShortestPaths:
    """Single-source shortest paths over a CSR graph.

    ``distances`` (float64 ``[n]``, ∞ where unreachable) and ``predecessors`` (int64
    ``[n]``, -1 at the source and where unreachable), ``scans`` (vertices taken from
    the queue) and ``negative_cycle``: ``None``, or the vertices of a negative cycle
    reachable from the source in arc order (``v[k] -> v[k + 1]``, the last back to the
    first); then ``distances`` are those reached when it was found, not shortest paths.
    """

    distances: np.ndarray
    predecessors: np.ndarray
    scans: int
    negative_cycle: np.ndarray | None


def bellman_ford_csr(indptr, indices, weights, source: int) -> ShortestPaths:
    """Shortest paths from ``source`` over the graph whose vertex ``u``'s arcs are
    ``indices[indptr[u]:indptr[u + 1]]`` with ``weights`` (scipy.sparse's CSR layout)."""
    indptr = np.ascontiguousarray(indptr, dtype=np.int64)
    indices = np.ascontiguousarray(indices, dtype=np.int64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    n = indptr.shape[0] - 1
    if indptr.ndim != 1 or n < 1 or indptr[0] != 0 or np.any(np.diff(indptr) < 0) or indptr[-1] != indices.shape[0]:
        raise InvalidInput("indptr", "must rise from 0 to len(indices), one entry per vertex and one more")
    if weights.shape != indices.shape:
        raise InvalidInput("weights", f"must have one weight per arc ({indices.shape[0]}), got {weights.shape}")
    if indices.size and (indices.min() < 0 or indices.max() >= n):
        raise InvalidInput("indices", f"must name vertices 0 to {n - 1}")
    if not np.all(np.isfinite(weights)):
        raise InvalidInput("weights", "must be finite numbers")
    if not 0 <= int(source) < n:
        raise InvalidInput("source", f"must be a vertex from 0 to {n - 1}, got {source!r}")
    dist = np.empty(n)
    parent = np.empty(n, dtype=np.int64)
    scans, on_cycle = _kernels.bellman_ford_moore(indptr, indices, weights, int(source), dist, parent)
    cycle = _kernels.cycle_from(parent, on_cycle) if on_cycle >= 0 else None
    return ShortestPaths(dist, parent, int(scans), cycle)


def bellman_ford(grid: OccupancyGrid, start, goal) -> GridPath:
    """The shortest path from cell ``start`` to cell ``goal`` by Bellman-Ford-Moore over the grid's moves.

    ``expanded`` counts the scans (a cell may be scanned more than once); not found when
    either cell is blocked or the goal is not reachable.
    """
    source = flat_cell(grid, start, "start")
    target = flat_cell(grid, goal, "goal")
    if not (grid.free.flat[source] and grid.free.flat[target]):
        return not_found()
    paths = bellman_ford_csr(*grid.to_csr(), source)
    if not np.isfinite(paths.distances[target]):
        return not_found(paths.scans)
    return found_path(grid, _kernels.trace(paths.predecessors, source, target), paths.distances[target], paths.scans)
