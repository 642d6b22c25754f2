"""The 2-D occupancy grid of a point or disc robot: free cells and the free moves between them.

A disc of radius ``r`` among polygon obstacles is a point among the obstacles grown by
``r`` (a point robot is ``r = 0``; :class:`~planlab.core.environment.PointRobot`'s
``margin`` is such a radius).  Its configuration space is the θ-free special case of
the box's: :func:`build_occupancy` builds it with :func:`planlab.core.cspace.build` on
a one-layer :class:`~planlab.core.grid.Grid` for a point robot of margin ``r``, which
gives the box's exact cell test and its exact ±x / ±y edge test, and adds the four
diagonal moves.

Readings (exact mode of the C-space build, see :mod:`planlab.core.cspace`):

* The disc is the regular 32-gon *circumscribed* about it (``geometry.DISC_SIDES``), so
  the grid errs on the blocked side by at most 0.5 % of ``r``; with ``r = 0`` every test
  below is exact.
* Cell ``(j, i)`` is free iff its centre lies outside every grown obstacle and the disc
  centred there stays inside the bounds (the bounds are walls).
* The axis move to the E / N neighbour is free iff the segment between the two centres
  misses every grown obstacle (the box's ``EDGE_X`` / ``EDGE_Y``); W / S are the same
  edges seen from the other end.
* A diagonal move is free iff both end cells are free and the segment between the two
  centres misses every grown obstacle.  The segment's midpoint is the cell corner
  they share, so the test is the box's translation-edge test moved to the corners:
  the corner lies outside ``C ⊕ [-h, h]·(1, ±1)`` (``h`` half a cell), rasterised by
  scanline at the corners.  Nothing is asked of the two side cells: a thin wall
  across the diagonal blocks it, a blocked side cell whose grown obstacle the segment
  misses does not.  The bounds need no test of their own: the set of centres whose
  disc stays inside the bounds is a box, and a box holds the segment between two of
  its points.

The moves are numbered as in :data:`MOVE_NAMES` / :data:`MOVE_OFFSETS`: 0 E, 1 N,
2 W, 3 S (the axis moves) and 4 NE, 5 NW, 6 SW, 7 SE (the diagonals); the opposite of
move ``d`` is ``d ^ 2``.  ``moves[j, i]`` has bit ``d`` set iff the move from cell
``(j, i)`` to cell ``(j + dj, i + di)`` is free; a move off the grid is never free,
and a move is free from one end iff it is free from the other.  On a 4-connected
grid the diagonal bits are all clear.  A move costs :data:`MOVE_COSTS` ``[d]`` cells
(1 along an axis, √2 along a diagonal): times ``resolution`` for a world length.

>>> import numpy as np
>>> grid = OccupancyGrid.from_array(np.array([[1, 1], [1, 0]], bool), resolution=1.0)
>>> grid.nx, grid.ny, grid.connectivity
(2, 2, 8)
>>> [MOVE_NAMES[d] for d in range(8) if grid.moves[0, 0] >> d & 1]  # the NE diagonal cuts the blocked corner
['E', 'N']
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .environment import Environment, PointRobot
from .errors import InvalidInput
from .geometry import DISC_SIDES, disc_polygon
from .grid import make_grid

from .cspace_kernels import minkowski_merge, minkowski_sum, raster_convex
from .lattice import EDGE_X, EDGE_Y, VOXEL

#: Move names, indexed by the bit of ``moves`` that says the move is free.
MOVE_NAMES = ("E", "N", "W", "S", "NE", "NW", "SW", "SE")
#: ``(dj, di)`` of each move: the cell ``(j, i)`` moves to ``(j + dj, i + di)``; N is +y.
MOVE_OFFSETS = np.array([(0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, -1), (-1, 1)], dtype=np.int64)
#: Cost of each move in cells (times the resolution for a world length).
MOVE_COSTS = np.array([1.0] * 4 + [math.sqrt(2.0)] * 4)
#: The bits of the four axis moves and of the four diagonals.
AXIS_MOVES = np.uint8(0x0F)
DIAGONAL_MOVES = np.uint8(0xF0)
CONNECTIVITIES = (4, 8)

# Bits of the corner raster: the diagonal through the corner blocked, "/" (SW-NE) or "\" (SE-NW).
_RISING = np.uint8(1)
_FALLING = np.uint8(2)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """Free cells and free moves of a point (or disc) robot on a 2-D grid.

    ``free[j, i]`` is True where the robot may stand; ``moves[j, i]`` holds bit ``d``
    when move ``d`` (see :data:`MOVE_NAMES`) from that cell is free.  Cell ``(j, i)``
    has its centre at ``bounds_min + (i + 0.5, j + 0.5) * resolution``.
    """

    bounds: tuple[float, float, float, float]
    resolution: float
    nx: int
    ny: int
    free: np.ndarray
    moves: np.ndarray
    connectivity: int = 8

    def __post_init__(self):
        if self.connectivity not in CONNECTIVITIES:
            raise InvalidInput("connectivity", f"must be 4 or 8, got {self.connectivity!r}")
        if self.free.shape != (self.ny, self.nx) or self.moves.shape != (self.ny, self.nx):
            raise InvalidInput("grid", f"free {self.free.shape} and moves {self.moves.shape} must both be {(self.ny, self.nx)}")
        if self.free.dtype != np.bool_ or self.moves.dtype != np.uint8:
            raise InvalidInput("grid", f"free must be bool and moves uint8, got {self.free.dtype} and {self.moves.dtype}")
        _check_moves(self.free, self.moves, self.connectivity)

    @classmethod
    def from_array(cls, free, resolution: float = 1.0, connectivity: int = 8, *, bounds=None) -> "OccupancyGrid":
        """The grid of a boolean ``free[j, i]`` array whose blocked cells are solid squares.

        An axis move is free iff both its cells are; a diagonal also needs both side
        cells free, since the segment between the centres passes through the corner
        that all four cells share ("no corner cutting").  ``bounds`` defaults to
        ``(0, 0, nx * resolution, ny * resolution)``.
        """
        free = np.ascontiguousarray(free, dtype=bool)
        if free.ndim != 2 or free.size == 0:
            raise InvalidInput("free", f"must be a non-empty 2-D array, got shape {free.shape}")
        if not (math.isfinite(resolution) and resolution > 0):
            raise InvalidInput("resolution", f"must be a positive finite number, got {resolution!r}")
        ny, nx = free.shape
        if bounds is None:
            bounds = (0.0, 0.0, nx * resolution, ny * resolution)
        moves = np.zeros((ny, nx), dtype=np.uint8)
        for d in range(4):
            moves |= np.where(free & _shifted(free, d), np.uint8(1 << d), np.uint8(0))
        if connectivity == 8:
            for d in range(4, 8):
                dj, di = MOVE_OFFSETS[d]
                sides = _shifted(free, _axis_move(dj, 0)) & _shifted(free, _axis_move(0, di))
                moves |= np.where(free & _shifted(free, d) & sides, np.uint8(1 << d), np.uint8(0))
        return cls(tuple(float(b) for b in bounds), float(resolution), nx, ny, free, moves, connectivity)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    def centres(self, cells) -> np.ndarray:
        """World ``(x, y)`` of the centres of ``cells`` (``[n, 2]`` as ``(j, i)``), ``[n, 2]``."""
        cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        x = self.bounds[0] + (cells[:, 1] + 0.5) * self.resolution
        y = self.bounds[1] + (cells[:, 0] + 0.5) * self.resolution
        return np.column_stack([x, y])

    def cell_of(self, point) -> tuple[int, int]:
        """The cell ``(j, i)`` whose square holds the world point ``(x, y)`` (clamped to the grid)."""
        x, y = float(point[0]), float(point[1])
        i = min(max(int(math.floor((x - self.bounds[0]) / self.resolution)), 0), self.nx - 1)
        j = min(max(int(math.floor((y - self.bounds[1]) / self.resolution)), 0), self.ny - 1)
        return (j, i)

    def flat_moves(self) -> np.ndarray:
        """``moves`` as the 1-D array (index ``j * nx + i``) the search kernels take."""
        return np.ascontiguousarray(self.moves).reshape(-1)

    def flat_offsets(self) -> np.ndarray:
        """The flat index step of each move: ``dj * nx + di``."""
        return MOVE_OFFSETS[:, 0] * self.nx + MOVE_OFFSETS[:, 1]

    def to_csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The move graph as CSR ``(indptr, indices, weights)`` over the flat cell index.

        A cell's edges come in the order of :data:`MOVE_NAMES`; weights are in cells.
        """
        flat = self.flat_moves()
        bits = ((flat[:, None] >> np.arange(8, dtype=np.uint8)) & 1).astype(bool)
        sources, directions = np.nonzero(bits)
        indptr = np.zeros(flat.size + 1, dtype=np.int64)
        np.cumsum(bits.sum(axis=1), out=indptr[1:])
        indices = sources + self.flat_offsets()[directions]
        return indptr, indices.astype(np.int64), MOVE_COSTS[directions]


def _check_moves(free: np.ndarray, moves: np.ndarray, connectivity: int) -> None:
    """What the search kernels trust (they do not check bounds): no free move leaves the
    grid or touches a blocked cell, each is free from both ends, and a 4-connected grid
    has no diagonals."""
    if connectivity == 4 and np.any(moves & DIAGONAL_MOVES):
        raise InvalidInput("moves", "a 4-connected grid has no diagonal moves")
    if np.any(moves[~free]):
        raise InvalidInput("moves", "a blocked cell has a free move")
    edges = {"first row": (moves[0], (3, 6, 7)), "last row": (moves[-1], (1, 4, 5)),
             "first column": (moves[:, 0], (2, 5, 6)), "last column": (moves[:, -1], (0, 4, 7))}
    for where, (line, outward) in edges.items():
        if np.any(line & np.uint8(sum(1 << d for d in outward))):
            raise InvalidInput("moves", f"a move of the {where} leaves the grid")
    for move in (0, 1, 4, 5):  # and their opposites move ^ 2
        here = (moves >> move & 1).astype(bool)
        there = _shifted((moves >> (move ^ 2) & 1).astype(bool), move)
        if np.any(here != there):
            j, i = np.argwhere(here != there)[0]
            raise InvalidInput("moves", f"move {MOVE_NAMES[move]} of cell {(int(j), int(i))} is free from one end only")


def _axis_move(dj: int, di: int) -> int:
    """The index of the axis move ``(dj, di)``."""
    return {(0, 1): 0, (1, 0): 1, (0, -1): 2, (-1, 0): 3}[(int(dj), int(di))]


def _shifted(array: np.ndarray, d: int) -> np.ndarray:
    """``out[j, i] = array[j + dj, i + di]`` for move ``d``, False off the grid."""
    dj, di = MOVE_OFFSETS[d]
    ny, nx = array.shape
    out = np.zeros_like(array)
    out[max(-dj, 0) : ny - max(dj, 0), max(-di, 0) : nx - max(di, 0)] = array[
        max(dj, 0) : ny + min(dj, 0), max(di, 0) : nx + min(di, 0)
    ]
    return out


def build_occupancy(env: Environment, resolution: float, *, radius: float, connectivity: int = 8) -> OccupancyGrid:
    """The occupancy grid of a disc of ``radius`` (0: a point) in ``env`` at ``resolution``.

    ``env``'s own robot is ignored: the robot is the disc.  Cells and axis moves come
    from :func:`planlab.core.cspace.build` (exact mode) on one θ-layer; diagonals from
    the corner raster described in the module docstring.  Raises :class:`InvalidInput`
    for a bad radius, resolution or connectivity, or a grid over the voxel limit.

    >>> from planlab.core.environment import parse_environment
    >>> env = parse_environment({"bounds": [0, 0, 4, 4], "robot": {"kind": "point"},
    ...     "obstacles": [{"polygon": [[1.9, 1.9], [2.1, 1.9], [2.1, 2.1], [1.9, 2.1]]}]})
    >>> grid = build_occupancy(env, 1.0, radius=0.0)
    >>> bool(grid.free.all()), [MOVE_NAMES[d] for d in range(8) if grid.moves[1, 1] >> d & 1]
    (True, ['E', 'N', 'W', 'S', 'NW', 'SW', 'SE'])
    """
    from .cspace import build, obstacle_pieces

    if not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius >= 0):
        raise InvalidInput("radius", f"must be a finite number >= 0, got {radius!r}")
    if connectivity not in CONNECTIVITIES:
        raise InvalidInput("connectivity", f"must be 4 or 8, got {connectivity!r}")
    disc_env = env.model_copy(update={"robot": PointRobot(margin=float(radius))})
    grid = make_grid(disc_env, resolution, 1)
    bits = build(disc_env, grid, "exact").bits[0]
    free = (bits & VOXEL) == 0
    east = (bits & EDGE_X) == 0  # close_edges: blocked at a blocked end and at the last column
    north = (bits & EDGE_Y) == 0
    moves = np.zeros(bits.shape, dtype=np.uint8)
    moves |= np.where(east, np.uint8(1), np.uint8(0))
    moves |= np.where(north, np.uint8(2), np.uint8(0))
    moves |= np.where(_shifted(east, 2), np.uint8(4), np.uint8(0))
    moves |= np.where(_shifted(north, 3), np.uint8(8), np.uint8(0))
    if connectivity == 8:
        moves |= _diagonal_moves(free, obstacle_pieces(disc_env), disc_polygon(float(radius), DISC_SIDES),
                                 grid.bounds, grid.resolution)
    return OccupancyGrid(grid.bounds, grid.resolution, grid.nx, grid.ny, free, moves, connectivity)


def _diagonal_moves(free: np.ndarray, pieces: list[np.ndarray], disc: np.ndarray, bounds, resolution: float) -> np.ndarray:
    """The diagonal bits of ``moves`` (see the module docstring)."""
    ny, nx = free.shape
    moves = np.zeros((ny, nx), dtype=np.uint8)
    if nx < 2 or ny < 2:
        return moves
    corners = np.zeros((ny - 1, nx - 1), dtype=np.uint8)
    if pieces:
        offsets = np.cumsum([0] + [len(p) for p in pieces]).astype(np.int64)
        points = np.ascontiguousarray(np.concatenate(pieces), dtype=np.float64)
        _raster_diagonals(points, offsets, np.ascontiguousarray(disc, dtype=np.float64),
                          float(bounds[0]), float(bounds[1]), float(resolution), corners)
    # corner (b, a) of the raster is the one shared by cells (b, a), (b, a+1), (b+1, a), (b+1, a+1)
    rising = (corners & _RISING) == 0
    falling = (corners & _FALLING) == 0
    ne = free[:-1, :-1] & free[1:, 1:] & rising
    nw = free[:-1, 1:] & free[1:, :-1] & falling
    moves[:-1, :-1] |= np.where(ne, np.uint8(1 << 4), np.uint8(0))
    moves[1:, 1:] |= np.where(ne, np.uint8(1 << 6), np.uint8(0))  # SW, the same edge from its other end
    moves[:-1, 1:] |= np.where(nw, np.uint8(1 << 5), np.uint8(0))
    moves[1:, :-1] |= np.where(nw, np.uint8(1 << 7), np.uint8(0))  # SE
    return moves


@njit(cache=True)
def _raster_diagonals(obs_pts, obs_off, disc, x0, y0, res, corners):
    """Mark the corners whose diagonals' segments meet an obstacle piece grown by ``disc``.

    The corners sit at ``(x0 + (a + 1) res, y0 + (b + 1) res)`` (``corners[b, a]``).  A
    diagonal's segment is its corner ± ``h (1, ±1)``; it meets the grown piece ``P`` iff
    the corner lies in ``P ⊕ [-h, h] (1, ±1)``, which is what gets rasterised.
    """
    ny, nx = corners.shape
    h = 0.5 * res
    rising = np.array([[-h, -h], [h, h]])
    falling = np.array([[h, -h], [-h, h]])
    for kind in range(2):
        seg = rising if kind == 0 else falling
        bit = _RISING if kind == 0 else _FALLING
        term = minkowski_sum(disc, seg)
        for o in range(obs_off.shape[0] - 1):
            grown = minkowski_merge(obs_pts[obs_off[o] : obs_off[o + 1]], term)
            raster_convex(grown, x0 + res, y0 + res, res, nx, ny, corners, bit)
