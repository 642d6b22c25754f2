"""Dijkstra, Bellman-Ford and A* on occupancy grids, against scipy's Dijkstra on the same graph.

The reference graph is built here from ``grid.moves`` with the documented table
(``gridtools.moves_graph``) and solved by ``scipy.sparse.csgraph.dijkstra``; each
path is checked move by move against ``grid.moves`` and, on polygon maps, as a
polyline against the obstacles with shapely (distance >= r).  The maps: random
arrays (both connectivities, two densities), random polygon maps for a point and a
disc, and a few drawn by hand (a maze, a wall with no way through, a corridor one
cell wide, a single cell).
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph as csgraph
from gridtools import check_clear, check_path, moves_graph, random_environment

from planlab.core.environment import parse_environment
from planlab.core.errors import InvalidInput
from planlab.core.occupancy import OccupancyGrid, build_occupancy
from planlab.planners.grid import (
    astar, bellman_ford, bellman_ford_csr, dijkstra, dijkstra_distances, is_admissible, suboptimality_bound,
)

QUERIES_PER_MAP = 6


def drawn(rows: list[str], connectivity: int = 8) -> OccupancyGrid:
    """A grid from a drawing: ``#`` blocked, the first line the top row (the largest j)."""
    return OccupancyGrid.from_array(np.array([[c != "#" for c in row] for row in rows[::-1]]), connectivity=connectivity)


MAZE = [
    ".....#.........",
    ".###.#.#######.",
    ".#...#.#.....#.",
    ".#.###.#.###.#.",
    ".#.....#.#...#.",
    ".#######.#.###.",
    ".........#.....",
]
SPLIT = ["...#...", "...#...", "...#...", "...#..."]
CORRIDOR = ["#########", "........#", "#########"]


def random_grids():
    for seed, (shape, density, connectivity) in enumerate([((23, 31), 0.2, 8), ((23, 31), 0.35, 8), ((19, 27), 0.2, 4),
                                                          ((19, 27), 0.35, 4), ((1, 40), 0.03, 8), ((40, 1), 0.03, 4)]):
        rng = np.random.default_rng(seed)
        yield f"random-{seed}", None, 0.0, OccupancyGrid.from_array(rng.random(shape) >= density, 1.0, connectivity)
    for name, rows in (("maze", MAZE), ("split", SPLIT), ("corridor", CORRIDOR), ("one-cell", ["."])):
        for connectivity in (4, 8):
            yield f"{name}-{connectivity}", None, 0.0, drawn(rows, connectivity)
    for seed, radius in ((0, 0.0), (1, 0.0), (2, 0.3), (3, 0.45)):
        env = parse_environment(random_environment(seed))
        yield f"polygons-{seed}-r{radius}", env, radius, build_occupancy(env, 0.25, radius=radius)
    env = parse_environment(random_environment(4))
    yield "polygons-4-r0.2-4", env, 0.2, build_occupancy(env, 0.25, radius=0.2, connectivity=4)


GRIDS = list(random_grids())


def queries(grid: OccupancyGrid, seed: int, count: int = QUERIES_PER_MAP):
    """``count`` (start, goal) pairs of free cells, seeded; the first pair the two farthest apart in index."""
    cells = np.argwhere(grid.free)
    rng = np.random.default_rng(seed)
    pairs = [(tuple(cells[0]), tuple(cells[-1]))]
    for _ in range(count - 1):
        a, b = rng.integers(len(cells), size=2)
        pairs.append((tuple(cells[a]), tuple(cells[b])))
    return pairs


def reference_costs(grid: OccupancyGrid, start) -> np.ndarray:
    return csgraph.dijkstra(moves_graph(grid), indices=start[0] * grid.nx + start[1]).reshape(grid.shape)


@pytest.mark.parametrize("name, env, radius, grid", GRIDS, ids=[g[0] for g in GRIDS])
def test_every_algorithm_finds_scipys_shortest_cost(name, env, radius, grid):
    heuristics = ["octile", "euclidean", "zero"] + (["manhattan"] if grid.connectivity == 4 else [])
    found = 0
    for start, goal in queries(grid, zlib.crc32(name.encode())):
        expected = reference_costs(grid, start)[goal]
        results = {"dijkstra": dijkstra(grid, start, goal), "bellman_ford": bellman_ford(grid, start, goal)}
        results.update({f"astar-{h}": astar(grid, start, goal, heuristic=h) for h in heuristics})
        for label, path in results.items():
            assert path.found == np.isfinite(expected), (label, start, goal)
            if not path.found:
                assert path.cost == math.inf and path.cells.shape == (0, 2)
                continue
            assert math.isclose(path.cost, expected, rel_tol=1e-12, abs_tol=1e-9), (label, start, goal, path.cost, expected)
            assert path.bound == 1.0
            check_path(grid, path, start, goal)
            if env is not None:
                check_clear(env, grid, path, radius)
            found += 1
    assert found > 0
    if name.startswith("split"):
        assert not dijkstra(grid, (0, 0), (3, 6)).found  # across the wall


@pytest.mark.parametrize("name, env, radius, grid", GRIDS[:4] + GRIDS[-3:], ids=[g[0] for g in GRIDS[:4] + GRIDS[-3:]])
def test_distance_fields_equal_scipys(name, env, radius, grid):
    start = queries(grid, 1)[1][0]
    np.testing.assert_allclose(dijkstra_distances(grid, start), reference_costs(grid, start), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("name, env, radius, grid", [g for g in GRIDS if g[0].startswith(("random-0", "random-2", "maze"))],
                         ids=lambda value: value if isinstance(value, str) else "")
def test_weighted_astar_stays_within_its_bound(name, env, radius, grid):
    for start, goal in queries(grid, 5, count=10):
        optimal = reference_costs(grid, start)[goal]
        if not np.isfinite(optimal):
            continue
        for heuristic in ("octile", "euclidean", "manhattan"):
            for weight in (1.0, 1.5, 3.0):
                path = astar(grid, start, goal, heuristic=heuristic, weight=weight)
                bound = weight if is_admissible(heuristic, grid.connectivity) else math.sqrt(2) * weight
                assert path.bound == suboptimality_bound(heuristic, weight, grid.connectivity) == pytest.approx(bound)
                assert path.cost <= bound * optimal + 1e-9, (heuristic, weight, start, goal)
                assert path.cost >= optimal - 1e-9
                check_path(grid, path, start, goal)


def test_manhattan_is_inadmissible_on_eight_neighbours_and_says_so():
    grid = OccupancyGrid.from_array(np.ones((5, 5), bool))
    assert is_admissible("manhattan", 4) and not is_admissible("manhattan", 8)
    assert all(is_admissible(h, c) for h in ("octile", "euclidean", "zero") for c in (4, 8))
    path = astar(grid, (0, 0), (4, 4), heuristic="manhattan")
    assert path.bound == pytest.approx(math.sqrt(2)) and path.cost == pytest.approx(4 * math.sqrt(2))
    # a map where Manhattan's overestimate costs optimality: the diagonal detour it does not see
    rows = ["..........",
            ".########.",
            ".#......#.",
            ".#......#.",
            "..........",
            ]
    detour = drawn(rows)
    start, goal = (0, 0), (4, 9)
    optimal = reference_costs(detour, start)[goal]
    for weight in (1.0, 2.0):
        path = astar(detour, start, goal, heuristic="manhattan", weight=weight)
        assert optimal - 1e-9 <= path.cost <= math.sqrt(2) * weight * optimal + 1e-9


def test_dijkstra_expands_more_than_astar_and_ties_are_deterministic():
    free = np.random.default_rng(11).random((60, 60)) >= 0.2
    start, goal = (0, 0), (59, 59)
    free[start] = free[goal] = True
    grid = OccupancyGrid.from_array(free)
    a, b = astar(grid, start, goal), astar(grid, start, goal)
    d = dijkstra(grid, start, goal)
    np.testing.assert_array_equal(a.cells, b.cells)
    assert a.expanded < d.expanded and a.cost == pytest.approx(d.cost)
    assert bellman_ford(grid, start, goal).expanded >= int(np.isfinite(reference_costs(grid, start)).sum())


def test_blocked_or_equal_ends_and_bad_cells():
    grid = drawn(["..#", "..."])
    assert not dijkstra(grid, (1, 2), (0, 0)).found and not astar(grid, (0, 0), (1, 2)).found
    assert not bellman_ford(grid, (1, 2), (0, 0)).found
    same = dijkstra(grid, (0, 1), (0, 1))
    assert same.found and same.cost == 0.0 and same.cells.tolist() == [[0, 1]]
    assert astar(grid, (0, 1), (0, 1)).cells.tolist() == [[0, 1]]
    assert np.isinf(dijkstra_distances(grid, (1, 2))).all()
    with pytest.raises(InvalidInput, match="goal"):
        dijkstra(grid, (0, 0), (5, 0))
    with pytest.raises(InvalidInput, match="start"):
        astar(grid, (0, -1), (0, 0))
    with pytest.raises(InvalidInput, match="start"):
        bellman_ford(grid, "ab", (0, 0))
    with pytest.raises(InvalidInput, match="heuristic"):
        astar(grid, (0, 0), (0, 1), heuristic="chebyshev")
    with pytest.raises(InvalidInput, match="weight"):
        astar(grid, (0, 0), (0, 1), weight=0.5)


# --------------------------------------------------------------------------- Bellman-Ford on any graph


def csr(n: int, arcs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    arcs = sorted(arcs)
    indptr = np.searchsorted([u for u, _, _ in arcs], np.arange(n + 1)) if arcs else np.zeros(n + 1, dtype=int)
    return indptr, np.array([v for _, v, _ in arcs], dtype=int), np.array([w for _, _, w in arcs], dtype=float)


def cycle_weight(arcs, cycle) -> float:
    weight = {(u, v): w for u, v, w in arcs}
    steps = list(zip(cycle, list(cycle[1:]) + [cycle[0]]))
    assert all(step in weight for step in steps), f"{cycle} is not a cycle of the graph"
    return sum(weight[step] for step in steps)


def test_a_negative_cycle_is_found_and_returned():
    #  0 -> 1 -> 2 -> 3 -> 1 (1 + -4 + 2 = -1 around 1, 2, 3), 3 -> 4
    arcs = [(0, 1, 2.0), (1, 2, 1.0), (2, 3, -4.0), (3, 1, 2.0), (3, 4, 1.0)]
    indptr, indices, weights = csr(5, arcs)
    paths = bellman_ford_csr(indptr, indices, weights, 0)
    assert paths.negative_cycle is not None and sorted(paths.negative_cycle.tolist()) == [1, 2, 3]
    assert cycle_weight(arcs, paths.negative_cycle.tolist()) == pytest.approx(-1.0)
    with pytest.raises(csgraph.NegativeCycleError):  # scipy agrees there is one
        csgraph.bellman_ford(scipy.sparse.csr_matrix((weights, indices, indptr), shape=(5, 5)), indices=0)


def test_cycles_that_are_not_negative_or_not_reachable_are_not_reported():
    zero = [(0, 1, 1.0), (1, 0, -1.0), (1, 2, 3.0)]
    paths = bellman_ford_csr(*csr(3, zero), 0)
    assert paths.negative_cycle is None and paths.distances.tolist() == [0.0, 1.0, 4.0]
    assert paths.predecessors.tolist() == [-1, 0, 1]
    unreachable = [(0, 1, 1.0), (2, 3, -1.0), (3, 2, -1.0)]
    paths = bellman_ford_csr(*csr(4, unreachable), 0)
    assert paths.negative_cycle is None and paths.distances.tolist() == [0.0, 1.0, math.inf, math.inf]
    loop = bellman_ford_csr(*csr(2, [(0, 1, 1.0), (1, 1, -0.5)]), 0)
    assert loop.negative_cycle.tolist() == [1]


@pytest.mark.parametrize("seed", range(12))
def test_random_graphs_agree_with_scipys_bellman_ford(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 40))
    count = int(rng.integers(1, 4 * n))
    heads, tails = rng.integers(n, size=count), rng.integers(n, size=count)
    keep = heads != tails
    arcs = {(int(u), int(v)): float(w) for u, v, w in zip(heads[keep], tails[keep], rng.uniform(-2.0, 10.0, keep.sum()))}
    arcs = [(u, v, w if abs(w) > 1e-6 else 1.0) for (u, v), w in arcs.items()]  # scipy: no zero weights
    indptr, indices, weights = csr(n, arcs)
    source = int(rng.integers(n))
    paths = bellman_ford_csr(indptr, indices, weights, source)
    matrix = scipy.sparse.csr_matrix((weights, indices, indptr), shape=(n, n))
    try:
        expected = csgraph.bellman_ford(matrix, indices=source)
    except csgraph.NegativeCycleError:
        assert paths.negative_cycle is not None, "scipy finds a negative cycle reachable from the source"
        assert cycle_weight(arcs, paths.negative_cycle.tolist()) < 0
        reach = csgraph.breadth_first_order(matrix, source, return_predecessors=False)
        assert set(paths.negative_cycle.tolist()) <= set(reach.tolist())
        return
    assert paths.negative_cycle is None
    np.testing.assert_allclose(paths.distances, expected, rtol=1e-12, atol=1e-9)
    weight = {(u, v): w for u, v, w in arcs}
    for v, p in enumerate(paths.predecessors):
        if v == source or not np.isfinite(paths.distances[v]):
            assert p == -1
        else:
            assert paths.distances[v] == pytest.approx(paths.distances[p] + weight[(int(p), v)])


def test_bellman_ford_csr_refusals():
    indptr, indices, weights = csr(3, [(0, 1, 1.0), (1, 2, 1.0)])
    with pytest.raises(InvalidInput, match="source"):
        bellman_ford_csr(indptr, indices, weights, 3)
    with pytest.raises(InvalidInput, match="indices"):
        bellman_ford_csr(indptr, np.array([1, 7]), weights, 0)
    with pytest.raises(InvalidInput, match="indptr"):
        bellman_ford_csr(np.array([0, 2, 1, 2]), indices, weights, 0)
    with pytest.raises(InvalidInput, match="weights"):
        bellman_ford_csr(indptr, indices, np.array([1.0, np.nan]), 0)
    with pytest.raises(InvalidInput, match="weights"):
        bellman_ford_csr(indptr, indices, np.array([1.0]), 0)
