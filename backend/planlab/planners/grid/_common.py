"""What the grid planners share: the result type and the checks of a query's cells."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planlab.core.errors import InvalidInput
from planlab.core.occupancy import MOVE_COSTS, MOVE_OFFSETS, OccupancyGrid

#: Kernel arguments of every grid: the cost and the ``(dj, di)`` of each move.
COSTS = np.ascontiguousarray(MOVE_COSTS, dtype=np.float64)
STEPS = np.ascontiguousarray(MOVE_OFFSETS, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class GridPath:
    """A path over an :class:`~planlab.core.occupancy.OccupancyGrid`'s free moves.

    ``cells`` is ``int64 [n, 2]`` of ``(j, i)`` from start to goal (``[0, 2]`` when not
    found); ``cost`` is in cells (1 per axis move, √2 per diagonal; times the grid's
    resolution for a world length), ∞ when not found; ``expanded`` counts the cells
    the search expanded; ``bound`` is what the search guarantees:
    ``cost <= bound * optimal`` (1: optimal).
    """

    cells: np.ndarray
    cost: float
    expanded: int
    found: bool
    bound: float = 1.0

    def length(self, resolution: float) -> float:
        """The path's world length at ``resolution`` (world units per cell)."""
        return self.cost * resolution


def not_found(expanded: int = 0, bound: float = 1.0) -> GridPath:
    return GridPath(np.zeros((0, 2), dtype=np.int64), math.inf, int(expanded), False, bound)


def found_path(grid: OccupancyGrid, flat: np.ndarray, cost: float, expanded: int, bound: float = 1.0) -> GridPath:
    cells = np.column_stack([flat // grid.nx, flat % grid.nx]).astype(np.int64)
    return GridPath(cells, float(cost), int(expanded), True, bound)


def flat_cell(grid: OccupancyGrid, cell, field: str) -> int:
    """The flat index of ``cell`` ``(j, i)``; :class:`InvalidInput` naming ``field`` if off the grid."""
    try:
        j, i = (int(c) for c in cell)
    except (TypeError, ValueError):
        raise InvalidInput(field, f"must be a cell (j, i) of two integers, got {cell!r}") from None
    if not (0 <= j < grid.ny and 0 <= i < grid.nx):
        raise InvalidInput(field, f"cell {(j, i)} is off the {grid.ny} x {grid.nx} grid")
    return j * grid.nx + i


def kernel_args(grid: OccupancyGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(moves, offsets, costs)`` as the kernels take them."""
    return grid.flat_moves(), grid.flat_offsets(), COSTS
