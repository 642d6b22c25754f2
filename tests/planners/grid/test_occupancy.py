"""The occupancy grid of a point or disc robot, checked cell by cell and move by move against shapely.

The reference here shares no code with :mod:`planlab.core.occupancy` or the C-space
build: the moves' bits are read with the tests' own table (``gridtools``) of the documented
numbering (bit d, E N W S NE NW SW SE, N is +y), cells and segments are tested with
shapely against the obstacles as given (a point robot, ``r = 0``: exact), and a disc's
grid is checked both ways — against the polygon the grid is documented to use (each
obstacle grown by the regular 32-gon circumscribed about the disc, built here from
shapely's triangulation) for agreement, and against the true disc (distance >= r) for
safety.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, MultiPoint, Point, Polygon, box

from gridtools import MOVES, random_environment
from planlab.core.environment import parse_environment
from planlab.core.errors import InvalidInput
from planlab.core.occupancy import OccupancyGrid, build_occupancy

#: Sides of the polygon the grid stands a disc by (documented: ``geometry.DISC_SIDES``).
SIDES = 32


def centre(bounds, res, j, i):
    return (bounds[0] + (i + 0.5) * res, bounds[1] + (j + 0.5) * res)


def grown_by_polygon(env, r: float):
    """Each obstacle ⊕ the regular 32-gon circumscribed about the disc of r (vertices at half steps)."""
    radius = r / math.cos(math.pi / SIDES)
    angles = (np.arange(SIDES) + 0.5) * (2 * math.pi / SIDES)
    gon = np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])
    pieces = []
    for obstacle in env.obstacles:
        for triangle in shapely.get_parts(shapely.constrained_delaunay_triangles(Polygon(obstacle.polygon))):
            corners = np.asarray(triangle.exterior.coords)[:-1]
            pieces.append(MultiPoint((corners[:, None, :] + gon[None, :, :]).reshape(-1, 2)).convex_hull)
    return shapely.union_all(pieces)


def reference(env, res: float, r: float, obstacles):
    """``free[j, i]`` and the free moves ``{(j, i, d)}`` by shapely: a cell is free iff its centre is
    outside ``obstacles`` and at least ``r`` inside the bounds, a move iff both ends are free and
    the segment misses ``obstacles``."""
    bounds = env.bounds
    nx = math.ceil((bounds[2] - bounds[0]) / res - 1e-9)
    ny = math.ceil((bounds[3] - bounds[1]) / res - 1e-9)
    shapely.prepare(obstacles)
    free = np.zeros((ny, nx), dtype=bool)
    for j in range(ny):
        for i in range(nx):
            x, y = centre(bounds, res, j, i)
            inside = bounds[0] + r < x < bounds[2] - r and bounds[1] + r < y < bounds[3] - r
            free[j, i] = inside and not obstacles.intersects(Point(x, y))
    moves = set()
    for j in range(ny):
        for i in range(nx):
            for d, (dj, di) in MOVES.items():
                jj, ii = j + dj, i + di
                if 0 <= jj < ny and 0 <= ii < nx and free[j, i] and free[jj, ii]:
                    segment = LineString([centre(bounds, res, j, i), centre(bounds, res, jj, ii)])
                    if not obstacles.intersects(segment):
                        moves.add((j, i, d))
    return free, moves


def grid_moves(grid: OccupancyGrid) -> set:
    return {(j, i, d) for j in range(grid.ny) for i in range(grid.nx) for d in MOVES if grid.moves[j, i] >> d & 1}


# --------------------------------------------------------------------------- against shapely


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_point_robot_cells_and_moves_are_exact(seed):
    env = parse_environment(random_environment(seed))
    obstacles = shapely.union_all([Polygon(o.polygon) for o in env.obstacles])
    grid = build_occupancy(env, 0.5, radius=0.0)
    free, moves = reference(env, 0.5, 0.0, obstacles)
    assert grid.shape == free.shape == (17, 21)  # the last partial cells exist: 8.2 / 0.5 and 10.3 / 0.5 round up
    np.testing.assert_array_equal(grid.free, free)
    assert grid_moves(grid) == moves
    assert sum(d >= 4 for _, _, d in moves) > 100, "the map should have diagonal moves to check"
    assert (~free).sum() > 20 and free.sum() > 200


def test_the_partial_last_row_is_blocked_when_its_centres_leave_the_bounds():
    env = parse_environment({"bounds": [0, 0, 4.2, 3.2], "robot": {"kind": "point"}, "obstacles": []})
    grid = build_occupancy(env, 0.5, radius=0.0)
    assert grid.shape == (7, 9)  # centres of the last row and column at 3.25 and 4.25: outside
    assert not grid.free[-1].any() and not grid.free[:, -1].any()
    assert grid.free[:-1, :-1].all()
    assert not (grid.moves[-2] & 0b0011_0010).any()  # nothing from the row below it goes N, NE or NW


@pytest.mark.parametrize("seed, r", [(3, 0.3), (4, 0.4)])
def test_disc_robot_grid_agrees_with_its_polygon_and_is_safe_for_the_disc(seed, r):
    env = parse_environment(random_environment(seed))
    grid = build_occupancy(env, 0.5, radius=r)
    free, moves = reference(env, 0.5, r, grown_by_polygon(env, r))
    np.testing.assert_array_equal(grid.free, free)
    assert grid_moves(grid) == moves
    # the true disc: every free cell and move keeps at least r from every obstacle
    raw = shapely.union_all([Polygon(o.polygon) for o in env.obstacles])
    for j, i, d in moves:
        dj, di = MOVES[d]
        segment = LineString([centre(env.bounds, 0.5, j, i), centre(env.bounds, 0.5, j + dj, i + di)])
        assert segment.distance(raw) >= r - 1e-9
    assert free.sum() > 100 and sum(d >= 4 for _, _, d in moves) > 50


# --------------------------------------------------------------------------- the diagonal moves


def one_obstacle(polygon, r: float = 0.0):
    env = parse_environment({"bounds": [0, 0, 4, 4], "robot": {"kind": "point"}, "obstacles": [{"polygon": polygon}]})
    return build_occupancy(env, 1.0, radius=r)


def thin_wall(cx, cy, direction, length=0.2, width=0.02):
    """A thin rectangle centred at (cx, cy) along ``direction``."""
    ux, uy = np.asarray(direction, float) / np.hypot(*direction)
    px, py = -uy, ux
    return [[cx + sx * length / 2 * ux + sy * width / 2 * px, cy + sx * length / 2 * uy + sy * width / 2 * py]
            for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


def test_a_thin_wall_across_one_diagonal_blocks_that_move_only():
    # across the NE diagonal (1, 1) -> (2, 2), at (2.2, 2.2): clear of the other diagonal and of the axis moves
    grid = one_obstacle(thin_wall(2.2, 2.2, (1, -1)))
    assert grid.free.all()
    assert not grid.moves[1, 1] >> 4 & 1 and not grid.moves[2, 2] >> 6 & 1  # NE, and SW back
    assert grid.moves[1, 2] >> 5 & 1 and grid.moves[2, 1] >> 7 & 1  # the other diagonal through the corner
    assert grid.moves[1, 1] & 0b1111 == 0b1111 and grid.moves[2, 2] & 0b1111 == 0b1111
    open_room = grid_moves(OccupancyGrid.from_array(np.ones((4, 4), bool)))
    assert grid_moves(grid) == open_room - {(1, 1, 4), (2, 2, 6)}


def test_the_diagonal_is_free_when_the_wall_is_clear_of_it():
    blocked = one_obstacle(thin_wall(2.2, 2.2, (1, -1)))
    clear = one_obstacle(thin_wall(2.2, 2.55, (1, -1), length=0.3))  # moved up: misses the diagonal (y = x at 2.375)
    assert not blocked.moves[1, 1] >> 4 & 1
    assert clear.moves[1, 1] >> 4 & 1 and clear.moves[2, 2] >> 6 & 1
    assert not LineString([(1.5, 1.5), (2.5, 2.5)]).intersects(Polygon(thin_wall(2.2, 2.55, (1, -1), length=0.3)))


def test_a_wall_on_the_corner_blocks_both_diagonals_but_no_axis_move():
    grid = one_obstacle(thin_wall(2.0, 2.0, (1, -1)))
    assert grid.free.all()
    for cell, d in (((1, 1), 4), ((2, 2), 6), ((1, 2), 5), ((2, 1), 7)):
        assert not grid.moves[cell] >> d & 1
    for cell in ((1, 1), (1, 2), (2, 1), (2, 2)):
        assert grid.moves[cell] & 0b1111 == 0b1111


def test_a_disc_is_stopped_by_what_a_point_passes():
    wall = thin_wall(2.2, 2.3, (1, 1), length=0.14)  # beside the NE diagonal, 0.06 from it
    assert 0.05 < LineString([(1.5, 1.5), (2.5, 2.5)]).distance(Polygon(wall)) < 0.1
    assert one_obstacle(wall).moves[1, 1] >> 4 & 1
    assert not one_obstacle(wall, r=0.1).moves[1, 1] >> 4 & 1


def test_four_connectivity_has_no_diagonals_and_the_same_axis_moves():
    env = parse_environment(random_environment(5))
    eight = build_occupancy(env, 0.5, radius=0.2)
    four = build_occupancy(env, 0.5, radius=0.2, connectivity=4)
    assert four.connectivity == 4 and not (four.moves & 0xF0).any()
    np.testing.assert_array_equal(four.moves, eight.moves & 0x0F)
    np.testing.assert_array_equal(four.free, eight.free)


# --------------------------------------------------------------------------- from_array and the dataclass


def test_from_array_cells_are_solid_squares():
    free = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], dtype=bool)
    grid = OccupancyGrid.from_array(free, resolution=2.0)
    assert grid.bounds == (0.0, 0.0, 6.0, 6.0) and grid.resolution == 2.0
    assert grid.moves[1, 1] == 0
    assert grid.moves[0, 0] == 0b0000_0011  # E and N; NE cuts the blocked centre cell's corner
    assert grid.moves[0, 1] == 0b0000_0101  # E and W
    # against the reference: blocked cells as closed squares, segments between centres
    squares = shapely.union_all([box(2 * i, 2 * j, 2 * i + 2, 2 * j + 2) for j, i in np.argwhere(~free)])
    assert grid_moves(grid) == {(j, i, d) for j in range(3) for i in range(3) for d, (dj, di) in MOVES.items()
                                if 0 <= j + dj < 3 and 0 <= i + di < 3 and free[j, i] and free[j + dj, i + di]
                                and not LineString([(2 * i + 1, 2 * j + 1), (2 * (i + di) + 1, 2 * (j + dj) + 1)]).intersects(squares)}


@pytest.mark.parametrize("seed", range(4))
def test_from_array_agrees_with_closed_squares_on_random_arrays(seed):
    rng = np.random.default_rng(seed)
    free = rng.random((9, 11)) > 0.3
    grid = OccupancyGrid.from_array(free, connectivity=8)
    squares = shapely.union_all([box(i, j, i + 1, j + 1) for j, i in np.argwhere(~free)])
    expected = {(j, i, d) for j in range(9) for i in range(11) for d, (dj, di) in MOVES.items()
                if 0 <= j + dj < 9 and 0 <= i + di < 11 and free[j, i] and free[j + dj, i + di]
                and not LineString([(i + .5, j + .5), (i + di + .5, j + dj + .5)]).intersects(squares)}
    assert grid_moves(grid) == expected
    four = OccupancyGrid.from_array(free, connectivity=4)
    assert grid_moves(four) == {m for m in expected if m[2] < 4}


def test_to_csr_lists_every_free_move_with_its_cost():
    rng = np.random.default_rng(7)
    grid = OccupancyGrid.from_array(rng.random((6, 7)) > 0.25)
    indptr, indices, weights = grid.to_csr()
    arcs = {(u, int(indices[e]), float(weights[e])) for u in range(42) for e in range(indptr[u], indptr[u + 1])}
    expected = {(j * 7 + i, (j + MOVES[d][0]) * 7 + i + MOVES[d][1], math.sqrt(2) if d >= 4 else 1.0)
                for j, i, d in grid_moves(grid)}
    assert arcs == expected


def test_centres_and_cell_of():
    grid = OccupancyGrid.from_array(np.ones((4, 5), bool), resolution=0.5, bounds=(1.0, 2.0, 3.5, 4.0))
    np.testing.assert_allclose(grid.centres([[0, 0], [3, 4]]), [[1.25, 2.25], [3.25, 3.75]])
    assert grid.cell_of((3.3, 2.1)) == (0, 4) and grid.cell_of((-9, 99)) == (3, 0)


def test_refusals():
    env = parse_environment(random_environment(0))
    with pytest.raises(InvalidInput, match="radius"):
        build_occupancy(env, 0.5, radius=-1.0)
    with pytest.raises(InvalidInput, match="connectivity"):
        build_occupancy(env, 0.5, radius=0.0, connectivity=6)
    with pytest.raises(InvalidInput, match="grid.resolution"):
        build_occupancy(env, 0.0, radius=0.0)
    grid = OccupancyGrid.from_array(np.ones((3, 3), bool))
    bad = grid.moves.copy()
    bad[0, 0] |= 1 << 3  # S, off the grid
    with pytest.raises(InvalidInput, match="first row leaves the grid"):
        OccupancyGrid(grid.bounds, 1.0, 3, 3, grid.free, bad)
    bad = grid.moves.copy()
    bad[1, 1] &= ~np.uint8(1)  # E of the centre cell but not W of its neighbour
    with pytest.raises(InvalidInput, match=r"move E of cell \(1, 1\) is free from one end only"):
        OccupancyGrid(grid.bounds, 1.0, 3, 3, grid.free, bad)
    with pytest.raises(InvalidInput, match="no diagonal"):
        OccupancyGrid(grid.bounds, 1.0, 3, 3, grid.free, grid.moves, connectivity=4)
    blocked = grid.free.copy()
    blocked[1, 1] = False
    with pytest.raises(InvalidInput, match="blocked cell has a free move"):
        OccupancyGrid(grid.bounds, 1.0, 3, 3, blocked, grid.moves)
    with pytest.raises(InvalidInput, match="connectivity"):
        OccupancyGrid.from_array(np.ones((2, 2), bool), connectivity=3)
