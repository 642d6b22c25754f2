"""Every planner keeps its promise, on every shipped environment and on random maps."""

from __future__ import annotations

import heapq
import json

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planlab.bench import draw_queries
from planlab.core import cspace_kernels
from planlab.core import lattice
from planlab.planners.box_pushing import wavefront_descent
from planlab.core.cspace import build
from planlab.core.environment import load_environment, parse_environment
from planlab.core.grid import make_grid
from planlab.core.problem import make_problem
from planlab.core.verify import PathVerifier
from planlab.pipeline import plan_and_verify
from planlab.planners.box_pushing._query import GOAL_FIELDS, prepare
from planlab.planners import BOX_PUSHING, PLANNERS, get_planner
from planlab.planners.box_pushing.wavefront_descent import privileged_layers

GREEDY = ("wrn", "wpn", "tcmr", "tclv", "rg")


def query_of(problem, verifier=None):
    """The box family's prepared query of ``problem`` (anchors and both goal fields)."""
    return prepare(problem, problem.space, GOAL_FIELDS, verifier=verifier or PathVerifier(problem.env))


def run_all(problem, space, verifier, params=None):
    params = params or {}
    query = query_of(problem, verifier)
    return query, {pid: plan_and_verify(pid, problem, space, get_planner(pid).parse_params(params.get(pid)), verifier, query)
                   for pid in BOX_PUSHING}


def problem_of(env, space, query):
    """The problem between the centres of a drawn query's voxels."""
    grid = space.grid
    return make_problem(env, space, grid.configuration_of(query.start_voxel), grid.configuration_of(query.goal_voxel))


def check_promises(problem, space, prepared):
    query, results = prepared
    dist = query.wavefront
    optimum = dist[query.start_flat]
    for pid, result in results.items():
        assert result.found, (pid, result.reason)
        assert result.verified is True, (pid, result.verification)
        voxels = result.voxels
        assert voxels[0] == query.start_flat and voxels[-1] == query.goal_flat
        assert lattice.edges_free(voxels, space.flat, *space.grid.shape)
        if pid in GREEDY:
            assert np.all(np.diff(dist[voxels]) < 0), pid  # strictly downhill at every step
            assert result.metrics.moves == optimum
    assert results["astar_c"].metrics.moves == optimum  # unit weights: the wavefront distance
    fewest = results["astar_rr"].metrics.reconfigurations
    assert all(fewest <= r.metrics.reconfigurations for r in results.values())
    assert results["rg"].metrics.reconfigurations == results["rg"].extra["route_graph_depth"] - 1 or optimum == 0


@pytest.fixture(scope="module")
def coarse_spaces(environment_files):
    out = []
    for path in environment_files:
        env = load_environment(path)
        grid = make_grid(env, 1.0 if env.robot.kind == "polygon" else None, 36)
        out.append((env, build(env, grid)))
    return out


#: Shipped maps whose goal no path reaches, by design (the planners must say so).
NO_PATH = {"enclosed-goal"}


def test_every_environment_has_a_path_for_every_planner_at_its_own_grid(environment_files):
    assert NO_PATH <= {path.stem for path in environment_files}
    for path in environment_files:
        env = load_environment(path)
        space = build(env, make_grid(env))
        problem = make_problem(env, space)
        query, results = run_all(problem, space, PathVerifier(env))
        if path.stem in NO_PATH:
            for pid, result in results.items():
                assert not result.found and result.reason == "start and goal lie in different free components of the C-space", pid
            continue
        check_promises(problem, space, (query, results))


def test_random_queries_on_every_environment(coarse_spaces):
    rng = np.random.default_rng(7)
    for env, space in coarse_spaces:
        verifier = PathVerifier(env)
        for query, _ in draw_queries(space, rng, 4):
            problem = problem_of(env, space, query)
            check_promises(problem, space, run_all(problem, space, verifier))


def small_maps():
    return st.fixed_dictionaries({
        "boxes": st.lists(st.tuples(st.floats(0.5, 8), st.floats(0.5, 8), st.floats(0.5, 3), st.floats(0.5, 3)), max_size=4),
        "seed": st.integers(0, 2**31 - 1),
    })


def small_space(spec, theta_steps=6):
    env = parse_environment({
        "bounds": [0, 0, 10, 10],
        "obstacles": [{"polygon": [[x, y], [x + w, y], [x + w, y + h], [x, y + h]]} for x, y, w, h in spec["boxes"]],
        "robot": {"kind": "polygon", "footprint": [[-0.9, -0.4], [0.9, -0.4], [0.9, 0.4], [-0.9, 0.4]], "margin": 0.1},
    })
    return env, build(env, make_grid(env, 0.5, theta_steps))


def edge_graph(space, w_move=1.0, w_turn=1.0):
    bits = space.flat
    nt, ny, nx = space.grid.shape
    rows, cols, weights = [], [], []
    for v in np.flatnonzero((bits & lattice.VOXEL) == 0):
        for d in range(6):
            nb = lattice.step(v, bits, d, nt, ny, nx)
            if nb >= 0:
                rows.append(v)
                cols.append(nb)
                weights.append(w_move if d < 4 else w_turn)
    return scipy.sparse.csr_matrix((weights, (rows, cols)), shape=(bits.size, bits.size))


def lexicographic_turns(space, start, goal):
    """Brute-force Dijkstra over (voxel, incoming direction) with cost (turns, moves)."""
    bits = space.flat
    nt, ny, nx = space.grid.shape
    best = {}
    heap = [((0, 0), start, -1)]
    while heap:
        cost, v, din = heapq.heappop(heap)
        if (v, din) in best:
            continue
        best[(v, din)] = cost
        if v == goal:
            return cost
        for d in range(6):
            nb = lattice.step(v, bits, d, nt, ny, nx)
            if nb >= 0 and (nb, d) not in best:
                heapq.heappush(heap, ((cost[0] + (din >= 0 and d != din), cost[1] + 1), nb, d))
    return None


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_maps(), st.floats(0.2, 5.0), st.floats(0.2, 5.0))
def test_astar_c_is_optimal_under_its_weights_and_astar_rr_is_lexicographically_optimal(spec, w_move, w_turn):
    env, space = small_space(spec)
    rng = np.random.default_rng(spec["seed"])
    graph = edge_graph(space, w_move, w_turn)
    verifier = PathVerifier(env)
    for query, _ in draw_queries(space, rng, 3):
        problem = problem_of(env, space, query)
        expected = scipy.sparse.csgraph.dijkstra(graph, indices=query.start_flat)[query.goal_flat]
        params = get_planner("astar_c").parse_params({"translation_cost": w_move, "rotation_cost": w_turn})
        result = plan_and_verify("astar_c", problem, space, params, verifier, query)
        assert result.verified and result.metrics.cost == pytest.approx(expected, rel=1e-9)
        rr = plan_and_verify("astar_rr", problem, space, get_planner("astar_rr").parse_params({}), verifier, query)
        assert rr.verified
        assert (rr.metrics.reconfigurations, rr.metrics.moves) == lexicographic_turns(space, query.start_flat, query.goal_flat)


def maximal_run_depth(query, space):
    """Brute-force BFS over maximal decreasing runs: the depth RG must find."""
    bits, dist = space.flat, query.wavefront
    nt, ny, nx = space.grid.shape
    frontier, seen, depth = [query.start_flat], {query.start_flat}, 0
    while frontier:
        if query.goal_flat in frontier:
            return depth
        nxt = []
        for node in frontier:
            for d in range(6):
                cur = node
                while True:
                    nb = lattice.step(cur, bits, d, nt, ny, nx)
                    if nb < 0 or not (0 <= dist[nb] < dist[cur]):
                        break
                    cur = nb
                if cur != node and cur not in seen:
                    seen.add(cur)
                    nxt.append(cur)
        frontier, depth = nxt, depth + 1
    return None


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_maps())
def test_route_graph_finds_the_smallest_depth(spec):
    env, space = small_space(spec)
    rng = np.random.default_rng(spec["seed"])
    for query, _ in draw_queries(space, rng, 3):
        rg = get_planner("rg").plan(problem_of(env, space, query), space, get_planner("rg").parse_params({}), query)
        assert rg.extra["route_graph_depth"] == maximal_run_depth(query, space)


def test_wrn_is_reproducible_with_a_seed(coarse_spaces):
    env, space = coarse_spaces[0]
    problem = make_problem(env, space)
    query = query_of(problem)
    spec = get_planner("wrn")
    paths = {seed: spec.plan(problem, space, spec.parse_params({"seed": seed}), query).path for seed in (1, 1, 2, 3)}
    again = spec.plan(problem, space, spec.parse_params({"seed": 1}), query).path
    assert again == paths[1]
    assert len({tuple(map(tuple, p)) for p in paths.values()}) > 1  # other seeds, other choices


def test_tclv_prefers_a_route_through_a_privileged_layer_as_in_the_paper():
    """The paper's example: north 21, west 19, up 11 through a privileged layer (11·2 = 22)."""
    nt, ny, nx = 24, 30, 30
    bits = np.zeros((nt, ny, nx), dtype=np.uint8)
    cspace_kernels.close_edges(bits)
    flat = bits.reshape(-1)
    dist = np.full(flat.size, 1000, dtype=np.int32)
    start = (0 * ny + 5) * nx + 25
    dist[start] = 100
    for d, run in ((2, 21), (1, 19), (4, 11)):
        cur = start
        for t in range(1, run + 1):
            cur = lattice.step(cur, flat, d, nt, ny, nx)
            dist[cur] = 100 - t
    order = np.array([2, 3, 0, 1, 4, 5])
    tcmr = wavefront_descent.reach_descent(flat, dist, start, nt, ny, nx, order, np.zeros(nt, dtype=np.bool_), 1.0)
    assert lattice.directions_of(tcmr, nt, ny, nx)[0] == 2 and len(tcmr) == 22  # north, all 21 cells
    privileged = privileged_layers(nt, [60.0])  # layer 4 of 24 (15° steps)
    tclv = wavefront_descent.reach_descent(flat, dist, start, nt, ny, nx, order, privileged, 2.0)
    assert lattice.directions_of(tclv, nt, ny, nx)[0] == 4  # up, through the privileged layer
    assert tclv[4] // (ny * nx) == 4  # it stops at the privileged layer to measure again


def test_no_path_is_a_result_with_a_reason():
    env = parse_environment({
        "bounds": [0, 0, 10, 10],
        "obstacles": [{"id": "wall", "polygon": [[4.8, 0], [5.2, 0], [5.2, 10], [4.8, 10]]}],
        "robot": {"kind": "point"}, "start": [2, 5], "goal": [8, 5],
    })
    space = build(env, make_grid(env, 0.5))
    problem = make_problem(env, space)
    query = query_of(problem)
    for pid in BOX_PUSHING:
        result = get_planner(pid).plan(problem, space, get_planner(pid).parse_params({}), query)
        assert not result.found and "different free components" in result.reason


#: Each box-pushing planner's group within the family and the parameters its schema offers (GET /planners serves these).
REGISTERED = {
    "wrn": ("wavefront_descent", {"order", "seed"}),
    "wpn": ("wavefront_descent", {"order"}),
    "astar_c": ("astar", {"translation_cost", "rotation_cost", "heuristic", "record_expansion"}),
    "astar_rr": ("astar", {"record_expansion"}),
    "tcmr": ("wavefront_descent", {"order"}),
    "tclv": ("wavefront_descent", {"order", "privileged_deg", "bonus"}),
    "rg": ("route_graph", {"order"}),
}


def test_registry_describes_every_planner_with_a_schema():
    assert list(BOX_PUSHING) == list(REGISTERED)  # the paper's planners, in the order of "all"
    assert set(BOX_PUSHING) <= set(PLANNERS)
    for pid in BOX_PUSHING:
        described = PLANNERS[pid].describe()
        group, params = REGISTERED[pid]
        assert (described["id"], described["family"], described["group"]) == (pid, "box_pushing", group)
        assert described["space"] == "se2_lattice"
        assert described["title"].endswith(f"({pid.upper().replace('ASTAR_', 'A*')})"), described["title"]
        assert described["paper"] == "box-pushing-object-path-planner" and described["section"].startswith("4.")
        assert described["robot_kinds"] == ["point", "polygon"]
        assert set(described["params_schema"]["properties"]) == params, pid
    for pid, spec in PLANNERS.items():  # what every planner's description holds
        described = spec.describe()
        assert set(described) == {"id", "title", "family", "group", "space", "paper", "section", "robot_kinds",
                                  "optimises", "metrics", "params_schema"}, pid
        assert described["id"] == pid and all(isinstance(described[key], str) and described[key]
                                              for key in ("title", "family", "paper", "section", "optimises")), pid
        assert described["robot_kinds"] and set(described["robot_kinds"]) <= {"point", "polygon"}, pid
        schema = described["params_schema"]
        assert schema == spec.params_model.model_json_schema() and json.loads(json.dumps(schema)) == schema
        assert schema["type"] == "object" and schema["additionalProperties"] is False, pid  # unknown keys refused
        defaults = spec.parse_params({})  # no params at all is valid, and gives the schema's defaults
        for name, prop in schema.get("properties", {}).items():
            if "default" in prop:
                assert getattr(defaults, name) == prop["default"], (pid, name)


def test_bad_params_name_the_planner_and_field():
    from planlab.core.errors import InvalidInput

    def refusal(pid, params):
        with pytest.raises(InvalidInput) as info:
            get_planner(pid).parse_params(params)
        return info.value.field, info.value.reason

    assert refusal("astar_c", {"rotation_cost": -1}) == ("params.astar_c.rotation_cost", "Input should be greater than 0")
    assert refusal("tclv", {"bonus": 0.5}) == ("params.tclv.bonus", "Input should be greater than or equal to 1")
    assert refusal("wpn", {"bogus": 1}) == ("params.wpn.bogus", "Extra inputs are not permitted")
    assert refusal("wpn", {"order": ["+x", "-x", "+y", "-y", "+theta", "up"]}) == (
        "params.wpn.order.5", "Input should be '+x', '-x', '+y', '-y', '+theta' or '-theta'")
    # a move twice: refused when the params are parsed, so before any job is accepted
    assert refusal("wpn", {"order": ["+x", "+x", "+y", "-y", "+theta", "-theta"]}) == (
        "params.wpn.order", "must name each of the six moves exactly once")


def test_survey_square_point_robot_shortest_path():
    env = load_environment(__import__("pathlib").Path(__file__).parents[2] / "environments" / "survey-square.json")
    space = build(env, make_grid(env))
    problem = make_problem(env, space)
    result = plan_and_verify("astar_c", problem, space, get_planner("astar_c").parse_params({}), PathVerifier(env),
                             query_of(problem))
    assert result.path[0][:2] == [0.0, 0.0] and result.path[-1][:2] == [10.0, 10.0]
    assert result.metrics.length == pytest.approx(20.0)  # 4-connected: |dx| + |dy| around the square
