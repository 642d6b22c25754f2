"""D* Lite repairs its search after cells change (and the start moves) to what a fresh search finds.

After every change the replanned cost is compared with a fresh A* (octile, optimal)
on the new grid and with scipy's Dijkstra on a graph built here from the new grid's
moves; the path is checked move by move on the new grid.  The changes: cells blocked
and freed at random, an obstacle block moved, the goal walled in and freed again,
obstacles of a polygon map moved (every move compared), and a robot that walks its
path and meets an obstacle ahead — where D* Lite must expand fewer cells in total
than a fresh A* after each change.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse.csgraph as csgraph
from gridtools import check_path, moves_graph, random_environment

from planlab.core.environment import parse_environment
from planlab.core.errors import InvalidInput
from planlab.core.occupancy import OccupancyGrid, build_occupancy
from planlab.planners.grid import DStarLite, astar


def optimal(grid: OccupancyGrid, start, goal) -> float:
    return float(csgraph.dijkstra(moves_graph(grid), indices=start[0] * grid.nx + start[1])[goal[0] * grid.nx + goal[1]])


def assert_same_as_fresh(planner: DStarLite, path, grid: OccupancyGrid):
    start, goal = planner.start, planner.goal
    fresh = astar(grid, start, goal)
    expected = optimal(grid, start, goal)
    assert path.found == fresh.found == math.isfinite(expected), (start, goal)
    if path.found:
        assert math.isclose(path.cost, expected, rel_tol=1e-12, abs_tol=1e-9) and math.isclose(fresh.cost, expected, rel_tol=1e-12)
        check_path(grid, path, start, goal)
    return fresh


def random_change(rng, free: np.ndarray, kind: str, keep) -> np.ndarray:
    """A changed copy of ``free``: ``block`` / ``free`` a few cells, or ``move`` a 3 x 3 block."""
    changed = free.copy()
    ny, nx = free.shape
    if kind == "block":
        for j, i in np.argwhere(free)[rng.choice(int(free.sum()), size=12, replace=False)]:
            changed[j, i] = False
    elif kind == "free":
        blocked = np.argwhere(~free)
        for j, i in blocked[rng.choice(len(blocked), size=min(12, len(blocked)), replace=False)]:
            changed[j, i] = True
    else:
        j, i = rng.integers(1, ny - 4), rng.integers(1, nx - 4)
        dj, di = rng.integers(-2, 3, size=2)
        changed[j : j + 3, i : i + 3] = True
        changed[np.clip(j + dj, 0, ny - 3) : np.clip(j + dj, 0, ny - 3) + 3, np.clip(i + di, 0, nx - 3) : np.clip(i + di, 0, nx - 3) + 3] = False
    for cell in keep:
        changed[cell] = True
    return changed


@pytest.mark.parametrize("seed, connectivity", [(0, 8), (1, 8), (2, 4), (3, 8), (4, 4)])
def test_replanning_after_random_changes_matches_a_fresh_search(seed, connectivity):
    rng = np.random.default_rng(seed)
    free = rng.random((36, 44)) >= 0.25
    start, goal = (1, 2), (33, 40)
    free[start] = free[goal] = True
    grid = OccupancyGrid.from_array(free, connectivity=connectivity)
    planner = DStarLite(grid, start, goal)
    assert_same_as_fresh(planner, planner.plan(), grid)
    for step, kind in enumerate(["block", "free", "move", "block", "move", "free", "block", "move", "block", "free"]):
        changed = random_change(rng, free, kind, keep=(planner.start, goal))
        cells = np.argwhere(changed != free)
        free = changed
        grid = OccupancyGrid.from_array(free, connectivity=connectivity)
        planner.update(cells, grid)
        path = planner.replan()
        assert_same_as_fresh(planner, path, grid)
        if step % 3 == 2 and path.found and len(path.cells) > 4:
            planner.move_start(tuple(path.cells[3]))  # the robot walks three cells along its path
            assert_same_as_fresh(planner, planner.replan(), grid)
    assert len(planner.expanded) == len(planner.rekeyed) >= 11
    assert planner.km > 0


def test_a_walled_in_goal_is_not_found_until_the_wall_opens():
    free = np.ones((12, 12), dtype=bool)
    grid = OccupancyGrid.from_array(free)
    planner = DStarLite(grid, (0, 0), (9, 9))
    assert planner.plan().cost == pytest.approx(9 * math.sqrt(2))
    walled = free.copy()
    walled[7:12, 7] = walled[7, 7:12] = False
    planner.update(np.argwhere(walled != free), OccupancyGrid.from_array(walled))
    blocked = planner.replan()
    assert not blocked.found and blocked.cost == math.inf and blocked.cells.shape == (0, 2)
    opened = walled.copy()
    opened[7, 10] = True
    planner.update([(7, 10)], OccupancyGrid.from_array(opened))
    path = planner.replan()
    assert_same_as_fresh(planner, path, OccupancyGrid.from_array(opened))
    assert (7, 10) in {tuple(c) for c in path.cells}


def test_every_move_is_compared_when_no_cells_are_named():
    document = random_environment(6)
    env = parse_environment(document)
    grid = build_occupancy(env, 0.25, radius=0.2)
    cells = np.argwhere(grid.free)
    start, goal = tuple(cells[0]), tuple(cells[-1])
    planner = DStarLite(grid, start, goal)
    assert_same_as_fresh(planner, planner.plan(), grid)
    for shift in (0.3, -0.55, 0.8):
        moved = {**document, "obstacles": [{"polygon": [[x + shift, y + shift / 2] for x, y in o["polygon"]]}
                                           for o in document["obstacles"]]}
        new_grid = build_occupancy(parse_environment(moved), 0.25, radius=0.2)
        assert new_grid.free[start] and new_grid.free[goal]
        assert planner.update(None, new_grid) > 0
        assert_same_as_fresh(planner, planner.replan(), new_grid)


def test_the_robot_meets_obstacles_ahead_and_replans_with_fewer_expansions_than_fresh_searches():
    """200 x 200, 20 % random obstacles; the robot walks its path and 1 % of the map (a 20 x 20 block)
    appears across it ahead, four times.  D* Lite's repairs expand fewer cells in total than fresh A*
    (511, 822, 677, 575 against 11569, 8842, 6278, 6042 when written)."""
    rng = np.random.default_rng(42)
    free = rng.random((200, 200)) >= 0.2
    goal = (199, 199)
    free[0, 0] = free[goal] = True
    grid = OccupancyGrid.from_array(free)
    planner = DStarLite(grid, (0, 0), goal)
    path = planner.plan()
    assert_same_as_fresh(planner, path, grid)
    replans, fresh_searches = [], []
    for _ in range(4):
        planner.move_start(tuple(path.cells[min(25, len(path.cells) - 1)]))
        ahead = path.cells[min(55, len(path.cells) - 1)]
        changed = free.copy()
        j, i = np.clip(ahead - 10, 0, 180)
        changed[j : j + 20, i : i + 20] = False
        changed[planner.start] = changed[goal] = True
        planner.update(np.argwhere(changed != free), OccupancyGrid.from_array(changed))
        free = changed
        grid = OccupancyGrid.from_array(free)
        path = planner.replan()
        fresh = assert_same_as_fresh(planner, path, grid)
        replans.append(planner.expanded[-1])
        fresh_searches.append(fresh.expanded)
    assert sum(replans) < sum(fresh_searches), (replans, fresh_searches)
    # counts, not times, and the map is seeded: the target (<= 20 %) holds here (about 8 %)
    assert sum(replans) <= 0.2 * sum(fresh_searches), (replans, fresh_searches)


def test_refusals():
    grid = OccupancyGrid.from_array(np.ones((4, 4), dtype=bool))
    planner = DStarLite(grid, (0, 0), (3, 3))
    with pytest.raises(InvalidInput, match="new_grid"):
        planner.update([(0, 1)], OccupancyGrid.from_array(np.ones((4, 5), dtype=bool)))
    with pytest.raises(InvalidInput, match="new_grid"):
        planner.update([(0, 1)], OccupancyGrid.from_array(np.ones((4, 4), dtype=bool), connectivity=4))
    with pytest.raises(InvalidInput, match="cells_changed"):
        planner.update([(0, 4)], grid)
    with pytest.raises(InvalidInput, match="goal"):
        DStarLite(grid, (0, 0), (4, 0))
    with pytest.raises(InvalidInput, match="start"):
        planner.move_start((-1, 0))
