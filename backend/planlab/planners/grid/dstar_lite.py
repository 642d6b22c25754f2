"""D* Lite: incremental replanning on an occupancy grid whose cells change.

Paper: S. Koenig and M. Likhachev, *D* Lite*, AAAI 2002 — the optimised version
(figure 4).  The search runs backwards, from the goal: ``g(s)`` and the one-step
look-ahead ``rhs(s) = min over s' of c(s, s') + g(s')`` estimate the cost from ``s``
to the goal, and only the cells made inconsistent (``g != rhs``) by a change are
repaired, in order of the key ``[min(g, rhs) + h(start, s) + km; min(g, rhs)]``.
When the start moves, ``km`` grows by ``h(last start, start)`` instead of every key
being recomputed (keys stay lower bounds and are refreshed when popped).

Readings:

* The graph is the grid's moves; a blocked move costs ∞.  h is the octile distance on
  an 8-connected grid and the Manhattan distance on a 4-connected one: both are
  consistent and obey the triangle inequality, as the paper needs.
* :meth:`DStarLite.update` compares the moves of the search's grid with the new grid's
  around the cells said to have changed — their 3 × 3 neighbourhoods, which hold
  every move a cell's state decides on a grid of solid cells (its own eight and the
  diagonals it is a side cell of; :meth:`OccupancyGrid.from_array`).  On a grid
  rebuilt from polygons a change can block a move far from any cell that changed:
  pass ``cells_changed=None`` to compare every move.  Each directed move that changed
  is then handled as in the paper's main loop, one at a time.
* Keys are compared as the paper says, lexicographically, except that first
  components within a relative 1e-10 count as equal (:func:`_kernels.key_less`): they
  are sums of 1s and √2s, and values equal in exact arithmetic may differ in their
  last bits — which, compared exactly, stopped the search early when the start and a
  cell behind it on a straight octile line tied.  Ties in the whole key go to the
  heap's order.
* The search may stop with the start overconsistent (the optimised version's test is
  ``rhs(start) > g(start)``), so the cost is ``rhs(start)``, and the path is read as
  in the paper: from the start, the successor minimising ``c + g`` (ties: move order
  E, N, W, S, NE, NW, SW, SE) until the goal.
* ``expanded`` counts the cells whose g was set (made consistent, or raised to ∞ to
  be repaired), one entry per :meth:`plan` / :meth:`replan`; refreshing a stale key
  is not an expansion (``rekeyed`` counts those).

>>> import numpy as np
>>> from planlab.core.occupancy import OccupancyGrid
>>> free = np.ones((5, 5), bool)
>>> planner = DStarLite(OccupancyGrid.from_array(free), (2, 0), (2, 4))
>>> round(planner.plan().cost, 6)
4.0
>>> free[2, 2] = False
>>> planner.update([(2, 2)], OccupancyGrid.from_array(free))
24
>>> round(planner.replan().cost, 6), len(planner.expanded)
(4.828427, 2)
"""

from __future__ import annotations

import numpy as np

from planlab.core.errors import InvalidInput
from planlab.core.occupancy import OccupancyGrid

from . import _kernels
from ._common import COSTS, GridPath, flat_cell, found_path, not_found


class DStarLite:
    """D* Lite from ``start`` to ``goal`` (cells ``(j, i)``) on ``grid``; see the module's readings."""

    def __init__(self, grid: OccupancyGrid, start, goal):
        self.grid = grid
        self._start = flat_cell(grid, start, "start")
        self._goal = flat_cell(grid, goal, "goal")
        self._last = self._start
        self._code = _kernels.OCTILE if grid.connectivity == 8 else _kernels.MANHATTAN
        self._moves = grid.flat_moves().copy()  # the search's own edge costs, changed edge by edge
        self._offsets = grid.flat_offsets()
        n = self._moves.shape[0]
        self._g = np.empty(n)
        self._rhs = np.empty(n)
        self._heap = np.empty(n, dtype=np.int64)
        self._pos = np.empty(n, dtype=np.int64)
        self._k1 = np.empty(n)
        self._k2 = np.empty(n)
        self._state = np.array([0, self._start, self._goal], dtype=np.int64)
        self.km = 0.0
        #: Cells expanded by each plan() / replan(), in order.
        self.expanded: list[int] = []
        #: Stale keys refreshed by each plan() / replan().
        self.rekeyed: list[int] = []
        _kernels.dstar_initialize(self._g, self._rhs, self._heap, self._pos, self._k1, self._k2, self._state,
                                  self.km, self._code, grid.nx)

    @property
    def start(self) -> tuple[int, int]:
        return divmod(self._start, self.grid.nx)

    @property
    def goal(self) -> tuple[int, int]:
        return divmod(self._goal, self.grid.nx)

    def plan(self) -> GridPath:
        """ComputeShortestPath() and the path it gives from the start (the first search)."""
        return self._search()

    def replan(self) -> GridPath:
        """The path after :meth:`update` / :meth:`move_start`, repairing the previous search."""
        self._shift_start()
        return self._search()

    def move_start(self, cell) -> None:
        """The robot is now at ``cell``: the next search plans from there (``km`` grows)."""
        self._start = flat_cell(self.grid, cell, "start")

    def update(self, cells_changed, new_grid: OccupancyGrid) -> int:
        """Take ``new_grid``'s moves, around ``cells_changed`` (``(j, i)`` cells, or None: everywhere).

        Returns the number of directed moves whose cost changed; :meth:`replan` then
        repairs the search.
        """
        if new_grid.shape != self.grid.shape or new_grid.connectivity != self.grid.connectivity:
            raise InvalidInput("new_grid", f"must be {self.grid.ny} x {self.grid.nx} and {self.grid.connectivity}-connected "
                                           f"like the planner's, got {new_grid.ny} x {new_grid.nx}, {new_grid.connectivity}")
        self._shift_start()
        new_moves = new_grid.flat_moves()
        if cells_changed is None:
            cells = np.flatnonzero(self._moves != new_moves)
        else:
            cells = self._neighbourhoods(cells_changed)
            cells = cells[self._moves[cells] != new_moves[cells]]
        changed = _kernels.dstar_update_edges(self._moves, new_moves, cells, self._offsets, COSTS, self._g, self._rhs,
                                              self._heap, self._pos, self._k1, self._k2, self._state, self.km,
                                              self._code, self.grid.nx)
        self.grid = new_grid
        return int(changed)

    def _neighbourhoods(self, cells_changed) -> np.ndarray:
        """The flat cells of the 3 x 3 blocks around ``cells_changed``, each once."""
        cells = np.asarray(cells_changed, dtype=np.int64).reshape(-1, 2)
        ny, nx = self.grid.shape
        if (cells < 0).any() or (cells[:, 0] >= ny).any() or (cells[:, 1] >= nx).any():
            raise InvalidInput("cells_changed", f"every cell must be on the {ny} x {nx} grid")
        dj, di = np.meshgrid(np.arange(-1, 2), np.arange(-1, 2), indexing="ij")
        j = (cells[:, 0, None] + dj.reshape(1, -1)).reshape(-1)
        i = (cells[:, 1, None] + di.reshape(1, -1)).reshape(-1)
        inside = (j >= 0) & (j < ny) & (i >= 0) & (i < nx)
        return np.unique(j[inside] * nx + i[inside])

    def _shift_start(self) -> None:
        if self._start != self._last:
            self.km += _kernels.heuristic(self._code, self._last, self._start, self.grid.nx)
            self._last = self._start
            self._state[1] = self._start

    def _search(self) -> GridPath:
        expanded, rekeyed = _kernels.dstar_compute(self._moves, self._offsets, COSTS, self._g, self._rhs, self._heap,
                                                   self._pos, self._k1, self._k2, self._state, self.km, self._code,
                                                   self.grid.nx)
        self.expanded.append(int(expanded))
        self.rekeyed.append(int(rekeyed))
        cost = self._rhs[self._start]  # the optimised version may stop with the start overconsistent: its g is not read
        if not np.isfinite(cost) or not self.grid.free.flat[self._start]:
            return not_found(expanded)
        flat = _kernels.greedy_path(self._moves, self._offsets, COSTS, self._g, self._start, self._goal)
        if flat.shape[0] == 0:
            return not_found(expanded)
        return found_path(self.grid, flat, cost, expanded)
