"""The fast C-space against the paper's per-voxel method and against exact swept geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planlab.core import lattice
from planlab.core.cspace import build, build_reference, content_key
from planlab.core.environment import parse_environment
from planlab.core.geometry import DISC_SIDES
from planlab.core.grid import make_grid
from planlab.core.problem import make_problem
from planlab.core.verify import PathVerifier

# the grid's margin polygon is circumscribed: it blocks at most this much more than the true disc
LOOSE = 1.0 / math.cos(math.pi / DISC_SIDES) * 1.005


def obstacle(cx, cy, r, n, phase):
    return [[cx + r * math.cos(phase + 2 * math.pi * k / n), cy + r * math.sin(phase + 2 * math.pi * k / n)] for k in range(n)]


maps = st.fixed_dictionaries({
    "obstacles": st.lists(
        st.tuples(st.floats(1, 9), st.floats(1, 9), st.floats(0.4, 2.5), st.integers(3, 6), st.floats(0, 6.3)),
        min_size=1, max_size=3,
    ),
    "w": st.floats(0.3, 2.0),
    "h": st.floats(0.2, 1.0),
    "dx": st.floats(-0.5, 0.5),
    "margin": st.sampled_from([0.0, 0.1, 0.35]),
    "point": st.booleans(),
})


def make_env(spec):
    robot = {"kind": "point", "margin": spec["margin"]} if spec["point"] else {
        "kind": "polygon", "margin": spec["margin"],
        "footprint": [[-spec["w"] + spec["dx"], -spec["h"]], [spec["w"] + spec["dx"], -spec["h"]],
                      [spec["w"] + spec["dx"], spec["h"]], [-spec["w"] + spec["dx"], spec["h"]]],
    }
    return parse_environment({
        "bounds": [0, 0, 10, 10],
        "obstacles": [{"polygon": obstacle(*o)} for o in spec["obstacles"]],
        "robot": robot,
    })


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(maps)
def test_fast_build_is_the_reference_up_to_the_margin_polygon(spec):
    env = make_env(spec)
    grid = make_grid(env, 0.5, 8)
    fast = build(env, grid).occupancy
    reference = build_reference(env, grid)
    # every voxel the reference calls colliding is colliding in the fast build ...
    assert not np.any(reference & ~fast)
    # ... and the fast build blocks nothing that a slightly larger margin would not
    looser = build_reference(env, grid, margin=env.robot.margin * LOOSE + 1e-6)
    assert not np.any(fast & ~looser)
    paper = build(env, grid, "paper").occupancy
    assert np.array_equal(paper, fast)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(maps, st.integers(0, 2**31 - 1))
def test_free_edges_are_free_in_continuous_space_and_blocked_ones_are_tight(spec, seed):
    env = make_env(spec)
    grid = make_grid(env, 0.5, 8)
    space = build(env, grid)
    bits = space.flat
    verifier = PathVerifier(env)
    looser_env = env.model_copy(update={"robot": env.robot.model_copy(update={"margin": env.robot.margin * LOOSE + 1e-5})})
    looser = PathVerifier(looser_env, epsilon=0.0)
    rng = np.random.default_rng(seed)
    nt, ny, nx = grid.shape
    free = np.flatnonzero((bits & lattice.VOXEL) == 0)
    for flat in rng.choice(free, size=min(150, free.size), replace=False) if free.size else []:
        for d in (0, 2, 4):
            nb = lattice.unsafe_step(flat, d, nt, ny, nx)
            if d == 0 and flat % nx == nx - 1 or d == 2 and (flat // nx) % ny == ny - 1:
                continue
            if d == 4 and nt == 1:
                continue
            a = grid.configuration_of(space.voxel(flat))
            b = grid.configuration_of(space.voxel(nb))
            if lattice.step(flat, bits, d, nt, ny, nx) >= 0:
                assert verifier.collision(verifier.swept(a, b)) is None, (a, b)
            elif d < 4 and not (bits[nb] & lattice.VOXEL):
                assert looser.collision(looser.swept(a, b)) is not None, (a, b)


def corridor_env(gap: float):
    """A wall across the map with a gap ``gap`` wide; the box with its margins is 5 wide."""
    half = gap / 2
    return parse_environment({
        "bounds": [0, 0, 20, 20],
        "obstacles": [
            {"id": "west", "polygon": [[0, 9], [10 - half, 9], [10 - half, 11], [0, 11]]},
            {"id": "east", "polygon": [[10 + half, 9], [20, 9], [20, 11], [10 + half, 11]]},
        ],
        "robot": {"kind": "polygon", "footprint": [[-2, -3], [2, -3], [2, 3], [-2, 3]], "margin": 0.5},
        "start": [10, 3.5, 0], "goal": [10, 16.4, 0],
    })


def test_a_corridor_slightly_wider_than_the_box_stays_open_at_a_fine_grid():
    from planlab.planners import get_planner
    from planlab.planners.box_pushing._query import prepare

    env = corridor_env(5.1)
    space = build(env, make_grid(env, 0.05, 36))
    problem = make_problem(env, space)
    query = prepare(problem, space, ["wavefront"], verifier=PathVerifier(env))
    assert query.refusal is None and query.unreachable_reason is None
    result = get_planner("rg").plan(problem, space, get_planner("rg").parse_params({}), query)
    assert result.found and PathVerifier(env).verify(result.path).ok
    # and one narrower than the box is closed
    env = corridor_env(4.9)
    space = build(env, make_grid(env, 0.05, 36))
    query = prepare(make_problem(env, space), space, ["wavefront"], verifier=PathVerifier(env))
    assert query.unreachable_reason == "start and goal lie in different free components of the C-space"


def thin_wall_env():
    return parse_environment({
        "bounds": [0, 0, 10, 10],
        "obstacles": [{"id": "sheet", "polygon": [[5.05, 0], [5.15, 0], [5.15, 10], [5.05, 10]]}],
        "robot": {"kind": "point"}, "start": [1.5, 5.5, 0], "goal": [8.5, 5.5, 0],
    })


def test_paper_mode_walks_through_a_wall_between_voxel_centres_and_is_reported_unverified():
    from planlab.pipeline import run_plan

    env = thin_wall_env()
    exact = run_plan(env, ["wpn"], resolution=1.0)
    assert exact["results"][0]["found"] is False
    paper = run_plan(env, ["wpn", "astar_c"], resolution=1.0, mode="paper")
    for result in paper["results"]:
        assert result["found"] and result["verified"] is False
        assert result["verification"]["failure"]["hits"] == 'obstacles[0] (id "sheet")'


def test_content_key_follows_geometry_grid_and_mode():
    env = corridor_env(5.1)
    grid = make_grid(env, 0.5, 36)
    key = content_key(env, grid)
    assert key == content_key(corridor_env(5.1), make_grid(corridor_env(5.1), 0.5, 36))
    assert key != content_key(env, make_grid(env, 0.25, 36))
    assert key != content_key(env, grid, "paper")
    assert key != content_key(corridor_env(5.2), grid)
    renamed = env.model_copy(update={"name": "other"})
    assert key == content_key(renamed, grid)  # the name is not geometry


def test_stats_count_voxels_decided_by_bounding_boxes():
    env = corridor_env(5.1)
    space = build(env, make_grid(env, 0.5, 36), stats=True)
    stats = space.stats
    assert 0 < stats["voxels_decided_by_bbox"] < stats["voxels"]
    assert stats["paper_intersection_tests"] == stats["voxels"] * 2
    assert space.bits.dtype == np.uint8 and space.bits.shape == (36, 40, 40)


@pytest.mark.parametrize("theta_steps", [1, 2, 3])
def test_tiny_theta_counts_wrap_correctly(theta_steps):
    # A small box in an open room: it turns freely away from the block and the walls, so
    # rotation edges exist (the corridor map had none at this grid: nothing was checked).
    env = parse_environment({
        "bounds": [0, 0, 10, 10],
        "obstacles": [{"id": "block", "polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}],
        "robot": {"kind": "polygon", "footprint": [[-0.6, -0.2], [0.6, -0.2], [0.6, 0.2], [-0.6, 0.2]]},
    })
    space = build(env, make_grid(env, 1.0, theta_steps))
    nt, ny, nx = space.grid.shape
    assert nt == theta_steps
    plane = ny * nx
    free = np.flatnonzero((space.flat & lattice.VOXEL) == 0)
    assert len(free) > 0
    turns = {}  # voxel -> the voxel one layer up, over a free rotation edge
    for flat in free:
        up = lattice.step(flat, space.flat, 4, nt, ny, nx)
        down = lattice.step(flat, space.flat, 5, nt, ny, nx)
        k, cell = divmod(int(flat), plane)
        if theta_steps == 1:  # no rotation edge at all: the only layer is not its own neighbour
            assert up == -1 and down == -1
            continue
        assert up in (-1, (k + 1) % nt * plane + cell)  # the same cell, one layer up, wrapping at the top
        assert down in (-1, (k - 1) % nt * plane + cell)  # and down, wrapping at the bottom
        if up >= 0:
            assert lattice.step(up, space.flat, 5, nt, ny, nx) == flat
            turns[int(flat)] = int(up)
        if down >= 0:
            assert lattice.step(down, space.flat, 4, nt, ny, nx) == flat
    if theta_steps == 1:
        return
    wraps = [flat for flat in turns if flat // plane == nt - 1]
    assert wraps and all(turns[flat] // plane == 0 for flat in wraps)  # the top layer turns on into layer 0
    # and some turns are refused between two free voxels: the edge is the sweep's, not the layers'
    refused = [flat for flat in free if int(flat) not in turns
               and not space.flat[((flat // plane + 1) % nt) * plane + flat % plane] & lattice.VOXEL]
    assert refused


def test_non_convex_footprint_and_obstacle_match_the_reference():
    env = parse_environment({
        "bounds": [0, 0, 10, 10],
        "obstacles": [{"id": "u", "polygon": [[3, 3], [4, 3], [4, 6], [6, 6], [6, 3], [7, 3], [7, 7], [3, 7]]}],
        "robot": {"kind": "polygon", "margin": 0.15,
                  "footprint": [[-1, -1], [1, -1], [1, -0.4], [-0.4, -0.4], [-0.4, 1], [-1, 1]]},  # an L, clockwise below
    })
    grid = make_grid(env, 0.25, 12)
    fast = build(env, grid).occupancy
    assert not np.any(build_reference(env, grid) & ~fast)
    assert not np.any(fast & ~build_reference(env, grid, margin=env.robot.margin * LOOSE + 1e-6))


def test_progress_builds_in_chunks_with_the_same_result():
    env = corridor_env(5.1)
    grid = make_grid(env, 0.5, 36)
    reports = []
    chunked = build(env, grid, progress=lambda fraction, message: reports.append(fraction))
    assert np.array_equal(chunked.bits, build(env, grid).bits)
    assert reports == sorted(reports) and reports[-1] == 1.0 and len(reports) == 9  # chunks of 4 layers


def test_a_footprint_touching_a_wall_to_within_rounding_is_blocked():
    # Regression (found by the reference comparison): at 90° the 2 x 1.8 box with margin
    # 0.35 centred at x = 1.25 reaches x = 1.25 - 0.9 - 0.35, zero up to the last bit; the
    # reference called it colliding while the fast build let it through.
    env = parse_environment({"bounds": [0, 0, 10, 10], "obstacles": [{"polygon": obstacle(1.0, 1.0, 1.0, 3, 0.0)}],
                             "robot": {"kind": "polygon", "margin": 0.35,
                                       "footprint": [[-1, -0.9], [1, -0.9], [1, 0.9], [-1, 0.9]]}})
    grid = make_grid(env, 0.5, 8)
    assert not np.any(build_reference(env, grid) & ~build(env, grid).occupancy)
