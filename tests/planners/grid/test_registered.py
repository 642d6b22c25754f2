"""The grid family through the pipeline, on every shipped map with a point robot and on random maps.

Promises (issue 10): ``dijkstra``, ``bellman_ford``, ``astar`` (admissible heuristic) and
``dstar_lite`` return the same optimal length; it equals an independent shortest path on
the same graph (``scipy.sparse.csgraph``, between the anchor cells, plus the connecting
moves); it is never below the continuous Euclidean shortest path (a visibility graph over
the obstacles grown by an *inscribed* polygon of the disc, so a lower bound); every path
is verified by the independent verifier and runs from the asked start to the asked goal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph
import shapely
from shapely.geometry import LineString

from planlab.core.environment import load_environment, parse_environment
from planlab.core.errors import InvalidInput
from planlab.core.geometry import obstacle_geometry
from planlab.core.grid import make_grid
from planlab.core.problem import make_problem
from planlab.core.verify import PathVerifier
from planlab.pipeline import run_plan
from planlab.planners.grid.planners import build_grid2d, prepare

OPTIMAL = ("dijkstra", "bellman_ford", "astar", "dstar_lite")


def grid_optimum(env, document_grid_resolution):
    """The csgraph shortest length between the anchor cells, plus the connecting moves (world units)."""
    grid = make_grid(env, document_grid_resolution)
    space = build_grid2d(env, grid)
    problem = make_problem(env, space)
    query = prepare(problem, space, verifier=PathVerifier(env))
    assert query.refusal is None, query.refusal
    indptr, indices, weights = space.to_csr()
    graph = scipy.sparse.csr_matrix((weights, indices, indptr), shape=(space.nx * space.ny,) * 2)
    (sj, si), (gj, gi) = query.start_cell, query.goal_cell
    cells = scipy.sparse.csgraph.dijkstra(graph, indices=sj * space.nx + si)[gj * space.nx + gi]
    connect = sum(math.dist(a[:2], b[:2]) for moves in (query.start_moves, query.goal_moves) for a, b in zip(moves, moves[1:]))
    return cells * space.resolution + connect


def euclidean_lower_bound(env) -> float:
    """Shortest start-goal polyline avoiding the obstacles grown by an inscribed polygon of the disc."""
    radius = env.robot.margin
    grown = [p.buffer(radius, quad_segs=8, join_style="round") if radius > 0 else p for p in obstacle_geometry(env)]
    nodes = [tuple(env.start[:2]), tuple(env.goal[:2])]
    for polygon in grown:
        nodes += [tuple(c) for c in np.asarray(polygon.exterior.coords)[:-1]]
    interiors = shapely.union_all([p.buffer(-1e-7) for p in grown]) if grown else None
    n = len(nodes)
    pairs = [(a, b) for a in range(n) for b in range(a + 1, n)]
    lines = [LineString([nodes[a], nodes[b]]) for a, b in pairs]
    blocked = shapely.intersects(lines, interiors) if interiors is not None else np.zeros(len(lines), bool)
    rows, cols, weights = [], [], []
    for (a, b), line, hit in zip(pairs, lines, blocked):
        if not hit:
            rows.append(a)
            cols.append(b)
            weights.append(max(line.length, 1e-12))
    graph = scipy.sparse.csr_matrix((weights, (rows, cols)), shape=(n, n))
    return float(scipy.sparse.csgraph.dijkstra(graph, directed=False, indices=0)[1])


def check_map(env, resolution=None):
    document = run_plan(env, ["all"], family="grid", resolution=resolution)
    lengths = {}
    for entry in document["results"]:
        assert entry["found"] and entry["verified"] is True, (entry["planner"], entry.get("reason"), entry.get("verification"))
        assert entry["path"][0][:2] == pytest.approx(list(env.start[:2]))
        assert entry["path"][-1][:2] == pytest.approx(list(env.goal[:2]))
        lengths[entry["planner"]] = entry["metrics"]["length"]
    assert set(lengths) == set(OPTIMAL)
    optimum = grid_optimum(env, document["grid"]["resolution"])
    for planner, length in lengths.items():
        assert length == pytest.approx(optimum, rel=1e-9, abs=1e-9), planner
    assert optimum >= euclidean_lower_bound(env) - 1e-9
    return optimum


POINT_MAPS = ["survey-square", "chapter-map-1", "chapter-map-2", "maze", "u-trap"]


@pytest.mark.parametrize("name", POINT_MAPS)
def test_every_optimal_grid_planner_agrees_with_csgraph_and_beats_no_continuous_path(name, environment_files):
    path = next(p for p in environment_files if p.stem == name)
    env = load_environment(path)
    assert env.robot.kind == "point"
    check_map(env)


def test_the_shipped_point_maps_are_all_checked(environment_files):
    point = {p.stem for p in environment_files if load_environment(p).robot.kind == "point"}
    assert point - {"enclosed-goal"} == set(POINT_MAPS)


@pytest.mark.parametrize("seed", range(6))
def test_random_maps(seed):
    rng = np.random.default_rng(seed)
    obstacles = []
    for index in range(int(rng.integers(2, 6))):
        x, y = rng.uniform(1.5, 7.5, 2)
        w, h = rng.uniform(0.3, 1.5, 2)
        obstacles.append({"id": f"b{index}", "polygon": [[x, y], [x + w, y], [x + w, y + h], [x, y + h]]})
    env = None
    for _ in range(50):
        start, goal = rng.uniform(0.4, 9.6, 2).round(3), rng.uniform(0.4, 9.6, 2).round(3)
        candidate = {"bounds": [0, 0, 10, 10], "obstacles": obstacles, "robot": {"kind": "point", "margin": 0.15},
                     "start": start.tolist(), "goal": goal.tolist()}
        try:
            env = parse_environment(candidate)  # refuses a start or goal in collision
        except InvalidInput:
            continue
        if math.dist(start, goal) > 3:
            break
        env = None
    assert env is not None
    document = run_plan(env, ["all"], family="grid", resolution=0.1)
    if all(entry["found"] for entry in document["results"]):
        check_map(env, 0.1)
    else:  # a start walled off at this grid: every planner says so
        assert not any(entry["found"] for entry in document["results"])
