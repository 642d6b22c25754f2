"""The grid family's test helpers: the documented move table and the checks made with it.

Everything here is written from the documentation of :mod:`planlab.core.occupancy`
(bit d of ``moves`` is the move by ``(dj, di)`` below, E N W S NE NW SW SE, N is +y;
1 per axis move and √2 per diagonal), not from its code, and uses shapely for geometry.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse
from shapely.geometry import LineString, Point, Polygon, box

#: The documented numbering of the moves: bit d of ``moves`` is the move by (dj, di).
MOVES = {0: (0, 1), 1: (1, 0), 2: (0, -1), 3: (-1, 0), 4: (1, 1), 5: (1, -1), 6: (-1, -1), 7: (-1, 1)}


def move_cost(d: int) -> float:
    return math.sqrt(2.0) if d >= 4 else 1.0


def random_environment(seed: int, bounds=(0.0, 0.0, 10.3, 8.2), count: int = 6) -> dict:
    """Rotated rectangles and triangles at random inside the bounds, and an L."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for k in range(count):
        cx, cy = rng.uniform(bounds[0] + 1, bounds[2] - 1), rng.uniform(bounds[1] + 1, bounds[3] - 1)
        if k % 2:
            angles = np.sort(rng.uniform(0, 2 * np.pi, 3))
            radii = rng.uniform(0.4, 1.5, 3)
            ring = [(cx + r * math.cos(a), cy + r * math.sin(a)) for r, a in zip(radii, angles)]
        else:
            w, h, a = rng.uniform(0.1, 2.0), rng.uniform(0.1, 1.2), rng.uniform(0, np.pi)
            c, s = math.cos(a), math.sin(a)
            ring = [(cx + c * x - s * y, cy + s * x + c * y) for x, y in ((-w, -h), (w, -h), (w, h), (-w, h))]
        obstacles.append({"polygon": [list(p) for p in ring]})
    # a non-convex one: an L (no vertex on a line of centres: x, y, x + y or x - y a multiple of 0.25)
    obstacles.append({"polygon": [[6.13, 1.07], [8.31, 1.07], [8.31, 1.62], [6.63, 1.62], [6.63, 3.41], [6.13, 3.41]]})
    return {"bounds": list(bounds), "robot": {"kind": "point"}, "obstacles": obstacles}


def moves_graph(grid) -> scipy.sparse.csr_matrix:
    """The move graph of ``grid``, read from ``grid.moves`` with the documented table."""
    rows, cols, weights = [], [], []
    for d, (dj, di) in MOVES.items():
        j, i = np.nonzero(grid.moves >> d & 1)
        rows.append(j * grid.nx + i)
        cols.append((j + dj) * grid.nx + i + di)
        weights.append(np.full(j.size, move_cost(d)))
    n = grid.nx * grid.ny
    return scipy.sparse.csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def check_path(grid, path, start, goal) -> None:
    """``path`` goes from start to goal by free moves, and its cost is theirs."""
    cells = np.asarray(path.cells)
    assert path.found and cells.ndim == 2 and cells.shape[1] == 2 and cells.dtype.kind == "i"
    assert tuple(cells[0]) == tuple(start) and tuple(cells[-1]) == tuple(goal)
    total = 0.0
    for (j, i), (jj, ii) in zip(cells[:-1], cells[1:]):
        d = next((d for d, step in MOVES.items() if step == (jj - j, ii - i)), None)
        assert d is not None, f"{(j, i)} -> {(jj, ii)} is not a move"
        assert grid.moves[j, i] >> d & 1, f"the move {(j, i)} -> {(jj, ii)} is not free"
        total += move_cost(d)
    assert math.isclose(total, path.cost, rel_tol=1e-12, abs_tol=1e-9)


def check_clear(env, grid, path, radius: float) -> None:
    """The path's polyline through the cell centres keeps ``radius`` from every obstacle and the bounds."""
    cells = np.asarray(path.cells, dtype=float)
    points = np.column_stack([env.bounds[0] + (cells[:, 1] + 0.5) * grid.resolution,
                              env.bounds[1] + (cells[:, 0] + 0.5) * grid.resolution])
    line = LineString(points) if len(points) > 1 else Point(points[0])
    for obstacle in env.obstacles:
        assert line.distance(Polygon(obstacle.polygon)) >= radius - 1e-9
    room = box(*env.bounds)
    assert room.contains(line) and line.distance(room.exterior) >= radius - 1e-9

