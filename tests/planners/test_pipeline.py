"""The planning pipeline: grids that cover the bounds, paths from the asked start to the
asked goal, per-goal work done once, and timings reported apart."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

import planlab
from planlab import pipeline
from planlab.bench import SMALL_ENVIRONMENT
from planlab.core._verify_reference import ReferenceVerifier
from planlab.core.cspace import build
from planlab.core.environment import load_environment, parse_environment
from planlab.core.errors import InvalidInput
from planlab.core.grid import Grid, make_grid
from planlab.core.problem import make_problem
from planlab.planners import BOX_PUSHING
from planlab.planners.box_pushing import _query
from planlab.planners.box_pushing._query import compute_goal_field

ENVIRONMENTS = Path(__file__).resolve().parents[2] / "environments"


def test_the_grid_covers_the_bounds_with_a_partial_last_cell():
    assert Grid(bounds=(0, 0, 10.5, 5), resolution=1.0, theta_steps=4).shape == (4, 5, 11)
    assert Grid(bounds=(0, 0, 10, 5), resolution=1.0, theta_steps=4).shape == (4, 5, 10)  # whole cells: none added
    env = load_environment(ENVIRONMENTS / "survey-square.json")
    assert make_grid(env, 1.0).shape == (1, 11, 11)


def test_survey_square_at_resolution_one_ends_at_the_asked_goal_not_a_voxel_centre():
    # Regression: the goal (10, 10) was snapped to (9.25, 9.25), 1.06 m away, silently.
    env = load_environment(ENVIRONMENTS / "survey-square.json")
    document = pipeline.run_plan(env, ["all"], resolution=1.0)
    box = [entry for entry in document["results"] if entry["planner"] in BOX_PUSHING]
    assert len(box) == 7
    for entry in document["results"]:
        if entry["planner"] in BOX_PUSHING:
            assert entry["found"], entry["planner"]
            assert entry["segments"][0]["direction"] == "connect" and entry["segments"][-1]["direction"] == "connect"
            assert entry["segments"][-1]["end"] == [10.0, 10.0, 0.0]
        if entry["found"]:  # the continuous planners start and end where asked too (APF may stop in a minimum)
            assert entry["verified"] is True, entry["planner"]
            assert entry["path"][0] == [0.0, 0.0, 0.0] and entry["path"][-1] == [10.0, 10.0, 0.0], entry["planner"]


def _free_configurations(env, rng, count):
    out = []
    while len(out) < count:
        x = rng.uniform(env.bounds[0], env.bounds[2])
        y = rng.uniform(env.bounds[1], env.bounds[3])
        theta = float(rng.uniform(0, 360))
        try:
            make_problem(env, None, (x, y, theta), (x, y, theta))
        except InvalidInput:
            continue
        out.append((x, y, theta))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_path_runs_from_the_asked_start_to_the_asked_goal_and_verifies(seed):
    env = parse_environment(SMALL_ENVIRONMENT)
    rng = np.random.default_rng(seed)
    configurations = _free_configurations(env, rng, 8)
    queries = list(zip(configurations[::2], configurations[1::2]))
    document = pipeline.run_plan(env, ["all"], resolution=0.5, theta_steps=36, queries=queries)
    reference = ReferenceVerifier(env)
    found = 0
    for entry in document["results"]:
        start, goal = queries[entry["query"]]
        if not entry["found"]:
            assert "connected to the grid" in entry["reason"] or "components" in entry["reason"]
            continue
        found += 1
        assert entry["path"][0] == pytest.approx(list(start)) and entry["path"][-1] == pytest.approx(list(goal))
        assert entry["verified"] is True
        assert reference.verify(entry["path"]).ok, entry["planner"]  # the slow, independent check agrees
    assert found >= len(BOX_PUSHING) * 3


def test_a_connection_that_would_cross_a_wall_uses_the_next_voxel():
    # A thin wall between the asked start (4.2, 5) and its cell's centre (5, 5): the
    # connection goes to the neighbouring centre (3, 5) instead, on the same side.
    env = parse_environment({"bounds": [0, 0, 10, 10], "robot": {"kind": "point"},
                             "obstacles": [{"id": "wall", "polygon": [[4.45, 2], [4.55, 2], [4.55, 8], [4.45, 8]]}],
                             "start": [4.2, 5, 0], "goal": [9, 9, 0]})
    result = planlab.plan(env, "rg", space=build(env, make_grid(env, 2.0)))
    assert result.found and result.verified
    assert result.path[0] == [4.2, 5.0, 0.0] and result.path[1] == [3.0, 5.0, 0.0]


def test_a_start_that_reaches_no_voxel_centre_is_refused_naming_the_obstacle():
    # The start sits in a pocket 0.6 wide, walled in; no cell centre of a 2 m grid is inside it.
    ring = [
        {"id": "ring-south", "polygon": [[3.5, 3.5], [5.1, 3.5], [5.1, 4.0], [3.5, 4.0]]},
        {"id": "ring-north", "polygon": [[3.5, 4.6], [5.1, 4.6], [5.1, 5.1], [3.5, 5.1]]},
        {"id": "ring-west", "polygon": [[3.5, 4.0], [4.0, 4.0], [4.0, 4.6], [3.5, 4.6]]},
        {"id": "ring-east", "polygon": [[4.6, 4.0], [5.1, 4.0], [5.1, 4.6], [4.6, 4.6]]},
    ]
    env = parse_environment({"bounds": [0, 0, 10, 10], "robot": {"kind": "point"}, "obstacles": ring,
                             "start": [4.3, 4.3, 0], "goal": [9, 9, 0]})
    document = pipeline.run_plan(env, ["rg", "astar_rr"], resolution=2.0)
    for entry in document["results"]:
        assert not entry["found"]
        assert entry["reason"].startswith("the start (4.3, 4.3, 0°) cannot be connected to the grid")
        assert "ring-" in entry["reason"]


def test_a_polygon_robot_needs_its_orientation_a_point_robot_does_not():
    env = parse_environment(SMALL_ENVIRONMENT)
    with pytest.raises(InvalidInput) as error:
        make_problem(env, None, (2, 2), None)
    assert error.value.field == "start" and "orientation" in str(error.value)
    point = parse_environment({**SMALL_ENVIRONMENT, "robot": {"kind": "point"}})
    assert make_problem(point, None, (2, 2), None).start == (2.0, 2.0, 0.0)


@pytest.fixture
def counted(monkeypatch):
    calls = []

    def counting(name, space, goal_flat):
        calls.append(name)
        return compute_goal_field(name, space, goal_flat)

    monkeypatch.setattr(_query, "compute_goal_field", counting)
    return calls


def test_goal_fields_are_computed_once_per_goal_for_every_planner_query_and_job(counted):
    env = parse_environment(SMALL_ENVIRONMENT)
    cache = pipeline.GoalFieldCache()
    same_goal = [((2, 2, 0), (18, 18, 90)), ((2, 18, 0), (18, 18, 90)), ((18, 2, 90), (18, 18, 90))]
    pipeline.run_plan(env, ["all"], resolution=0.5, theta_steps=36, queries=same_goal, goal_fields=cache)
    assert sorted(counted) == ["links", "wavefront"]
    pipeline.run_plan(env, ["all"], resolution=0.5, theta_steps=36, queries=same_goal[:1], goal_fields=cache)
    assert sorted(counted) == ["links", "wavefront"]  # the next job to the same goal: nothing computed
    assert cache.stats()["hits"] >= 3


def test_no_wavefront_is_computed_for_a_planner_that_does_not_use_it(counted):
    env = parse_environment(SMALL_ENVIRONMENT)
    document = pipeline.run_plan(env, ["astar_rr"], resolution=0.5, theta_steps=36, goal_fields=pipeline.GoalFieldCache())
    assert document["results"][0]["found"]
    assert counted == ["links"]


def test_the_goal_cache_is_bounded_in_bytes():
    env = parse_environment(SMALL_ENVIRONMENT)
    space = build(env, make_grid(env, 0.5, 36))
    one = compute_goal_field("wavefront", space, 5).nbytes
    cache = pipeline.GoalFieldCache(max_bytes=int(one * 1.5))
    first = cache("wavefront", space, 5, compute_goal_field)
    cache("wavefront", space, 6, compute_goal_field)
    assert cache.stats()["items"] == 1 and cache.stats()["bytes"] <= cache.max_bytes
    assert cache("wavefront", space, 5, compute_goal_field) is not first  # evicted, computed again
    assert not first.flags.writeable  # shared arrays cannot be changed by a planner


def test_a_planners_time_does_not_include_the_goal_fields(monkeypatch):
    # Regression: planlab.plan() put the wavefront's time into the planner's time_ms.
    def slow(name, space, goal_flat):
        time.sleep(0.5)
        return compute_goal_field(name, space, goal_flat)

    monkeypatch.setattr(_query, "compute_goal_field", slow)
    monkeypatch.setattr(pipeline, "GOAL_FIELDS", pipeline.GoalFieldCache())
    env = parse_environment(SMALL_ENVIRONMENT)
    space = build(env, make_grid(env, 1.0, 8))
    result = planlab.plan(env, "wrn", space=space)
    assert result.found and result.metrics.time_ms < 500.0
    document = pipeline.run_plan(env, ["wrn"], resolution=1.0, theta_steps=8,
                                 goal_fields=pipeline.GoalFieldCache())
    assert document["timings_ms"]["prepare"] >= 500.0 > document["results"][0]["metrics"]["time_ms"]


def test_astar_c_with_the_wavefront_expands_only_optimal_voxels_and_keeps_the_cost():
    env = load_environment(ENVIRONMENTS / "c-two-gaps.json")
    space = build(env, make_grid(env, 1.0, 36))
    guided = planlab.plan(env, "astar_c", space=space)
    paper = planlab.plan(env, "astar_c", space=space, heuristic="manhattan")
    assert guided.found and guided.verified and paper.found
    assert guided.metrics.cost == paper.metrics.cost == guided.metrics.moves
    assert guided.metrics.expanded == guided.metrics.moves + 1  # the exact cost-to-go: no detour expanded
    assert paper.metrics.expanded > 10 * guided.metrics.expanded


def test_astar_c_with_dear_rotations_detours_rather_than_turning_through_the_gap():
    # Through the gap the box must turn to 90° and back (few moves, dear); around the
    # wall's end it never turns (many cheap moves).  The wavefront counts moves, so it
    # is admissible only scaled by the cheaper move: scaled by the dearer one, A* would
    # follow the fewest moves through the gap.
    env = parse_environment({
        "bounds": [0, 0, 40, 40],
        "obstacles": [{"id": "wall-west", "polygon": [[0, 19], [13.5, 19], [13.5, 21], [0, 21]]},
                      {"id": "wall-east", "polygon": [[16.5, 19], [30, 19], [30, 21], [16.5, 21]]}],
        "robot": {"kind": "polygon", "footprint": [[-2, -0.5], [2, -0.5], [2, 0.5], [-2, 0.5]], "margin": 0.0},
        "start": [15, 10, 0], "goal": [15, 30, 0]})
    space = build(env, make_grid(env, 1.0, 24))
    gap = planlab.plan(env, "astar_c", space=space)
    assert gap.metrics.rotation_deg > 0  # with unit costs the fewest moves turn through the gap
    dear = {"translation_cost": 0.2, "rotation_cost": 5.0}
    guided = planlab.plan(env, "astar_c", space=space, **dear)
    paper = planlab.plan(env, "astar_c", space=space, heuristic="manhattan", **dear)
    assert guided.verified and guided.metrics.rotation_deg == 0  # the detour
    assert guided.metrics.cost == pytest.approx(paper.metrics.cost, rel=1e-12)


@pytest.mark.parametrize("translation_cost, rotation_cost", [(0.2, 5.0), (5.0, 0.2), (1.0, 3.0)])
def test_astar_c_guided_by_the_wavefront_stays_optimal_under_any_weights(translation_cost, rotation_cost):
    # The wavefront counts moves: scaled by the cheaper move it is admissible; scaled by
    # the dearer one it would not be (and A* would return dearer paths).
    env = load_environment(ENVIRONMENTS / "c-two-gaps.json")
    space = build(env, make_grid(env, 2.0, 24))
    rng = np.random.default_rng(7)
    weights = {"translation_cost": translation_cost, "rotation_cost": rotation_cost}
    for start, goal in zip(*[iter(_free_configurations(env, rng, 12))] * 2):
        try:
            guided = planlab.plan(env, "astar_c", space=space, start=start, goal=goal, **weights)
        except InvalidInput:
            continue
        paper = planlab.plan(env, "astar_c", space=space, start=start, goal=goal, heuristic="manhattan", **weights)
        assert guided.found == paper.found
        if guided.found:
            assert guided.metrics.cost == pytest.approx(paper.metrics.cost, rel=1e-12)


def test_all_means_every_planner_of_the_robot_kind_and_a_family_narrows_it(monkeypatch):
    from planlab.planners import PLANNERS
    from planlab.planners.registry import PlannerSpec

    env = parse_environment(SMALL_ENVIRONMENT)
    assert pipeline.resolve_planners(env, ["all"]) == list(BOX_PUSHING)
    assert pipeline.resolve_planners(env, None, "box_pushing") == list(BOX_PUSHING)
    # a planner of another family, for point robots only
    other = PlannerSpec(id="zz_point", title="t", paper="p", section="s", robot_kinds=("point",), optimises="o",
                        params_model=PLANNERS["rg"].params_model, plan=lambda *a: None, family="zz_family")
    monkeypatch.setitem(PLANNERS, "zz_point", other)
    point = parse_environment({**SMALL_ENVIRONMENT, "robot": {"kind": "point"}})
    for_points = [pid for pid, spec in PLANNERS.items() if "point" in spec.robot_kinds]
    assert for_points[:7] == list(BOX_PUSHING) and for_points[-1] == "zz_point" and "bug2" in for_points
    assert pipeline.resolve_planners(point, ["all"]) == for_points
    assert pipeline.resolve_planners(point, ["all"], "zz_family") == ["zz_point"]
    assert pipeline.resolve_planners(env, ["all"]) == list(BOX_PUSHING)  # the polygon robot: not zz_point
    with pytest.raises(InvalidInput) as error:
        pipeline.resolve_planners(point, ["rg"], "zz_family")
    assert error.value.field == "planners" and "of the family 'box_pushing', not 'zz_family'" in str(error.value)
    with pytest.raises(InvalidInput) as error:
        pipeline.resolve_planners(env, ["all"], "zz_family")
    assert error.value.field == "planners" and "no planner of 'zz_family' supports polygon robots" in str(error.value)
    with pytest.raises(InvalidInput) as error:
        pipeline.resolve_planners(env, ["all"], "nope")
    assert error.value.field == "family" and "unknown planner family 'nope'" in str(error.value)


def test_the_family_reaches_the_pipeline_from_the_cli():
    import json
    import subprocess
    import sys

    env = ENVIRONMENTS / "survey-square.json"
    run = lambda *args: subprocess.run([sys.executable, "-m", "planlab.cli", "plan", str(env), "--resolution", "1", *args],
                                       capture_output=True, text=True, timeout=240)
    proc = run("--family", "box_pushing", "--json")
    assert proc.returncode == 0, proc.stderr
    assert [entry["planner"] for entry in json.loads(proc.stdout)["results"]] == list(BOX_PUSHING)
    proc = run("--family", "nope", "--json")
    assert proc.returncode == 2 and proc.stdout == "" and "family: unknown planner family 'nope'" in proc.stderr
