"""Bug1 and Bug2: they reach reachable goals, report unreachable ones, stop, and keep their length bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from planlab.planners.bug import bug1, bug2, offset_boundaries
from planlab.planners.bug.bug import DEFAULT_STEP

BUGS = (bug1, bug2)
RANDOM_SEEDS = range(12)


def boundaries_met(result, m, offset=DEFAULT_STEP):
    """The offset curves the bug followed (one per distinct boundary), as shapely rings."""
    rings = [shapely.LinearRing(r) for r in offset_boundaries(m.obstacles, m.bounds, radius=m.radius, offset=offset)]
    met = {int(np.argmin([ring.distance(Point(h)) for ring in rings])) for h in result.hit_points}
    return rings, met


def assert_reached(result, m, kit):
    assert result.found, (m.name, result.reason)
    assert result.reason == "reached the goal"
    assert np.array_equal(result.path[0], m.start) and np.allclose(result.path[-1], m.goal)
    kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)
    steps = np.hypot(*np.diff(result.path, axis=0).T)
    assert steps.max() <= DEFAULT_STEP + 1e-9  # the survey's steps Δs
    assert result.steps == len(result.path) - 1
    assert result.length == pytest.approx(steps.sum())
    assert result.collision_free and result.min_clearance >= 0


def bug1_bound(result, m):
    """Lumelsky's bound for Bug1: D + 1.5 Σ p_i over the boundaries met."""
    rings, met = boundaries_met(result, m)
    return math.dist(m.start, m.goal) + 1.5 * sum(rings[i].length for i in met)


def bug2_bound(result, m):
    """Lumelsky's bound for Bug2: D + ½ Σ n_i p_i, n_i the m-line's crossings of boundary i."""
    rings, _ = boundaries_met(result, m)
    m_line = LineString([m.start, m.goal])
    crossings = [len(shapely.get_coordinates(ring.intersection(m_line))) for ring in rings]
    return math.dist(m.start, m.goal) + 0.5 * sum(n * ring.length for n, ring in zip(crossings, rings))


# --------------------------------------------------------------------------- small exact cases


def test_a_free_line_is_walked_straight_in_steps():
    result = bug1([box(4, 6, 6, 8)], (0, 0, 10, 10), (1, 1), (9, 1), radius=0.3)
    assert result.found and result.hits == 0 and result.obstacles_met == 0 and result.boundary_length == 0
    assert result.length == pytest.approx(8.0)
    assert result.steps == math.ceil(8.0 / DEFAULT_STEP)
    assert np.allclose(result.path[:, 1], 1.0)


@pytest.mark.parametrize("bug", BUGS)
def test_one_square_one_hit_at_the_offset(bug, kit):
    radius, offset = 0.2, DEFAULT_STEP
    m = kit.Map("square", (box(4, 4, 6, 6),), (0, 0, 10, 10), (1, 5), (9, 5), radius)
    result = bug(*m.args, radius=radius)
    assert_reached(result, m, kit)
    assert result.hits == 1 and result.obstacles_met == 1
    assert np.allclose(result.hit_points, [[4 - radius - offset, 5]])  # where the offset curve crosses the line
    perimeter = 8 + 2 * math.pi * (radius + offset)  # the rounded square the bug follows
    boundary = result.boundary_length
    if bug is bug1:  # once round, then half way back to the far side, the closest point to the goal
        assert boundary == pytest.approx(1.5 * perimeter, rel=2e-3)
        assert np.allclose(result.leave_points, [[6 + radius + offset, 5]], atol=1e-6)
    else:  # half way round, to the m-line on the far side
        assert boundary == pytest.approx(0.5 * perimeter, rel=2e-3)
        assert np.allclose(result.leave_points, [[6 + radius + offset, 5]], atol=1e-9)
    assert result.length == pytest.approx(2 * (3 - radius - offset) + boundary, rel=1e-6)


@pytest.mark.parametrize("hand", ["left", "right"])
def test_the_hand_picks_the_side(hand, kit):
    m = kit.Map("square", (box(4, 3, 6, 6),), (0, 0, 10, 10), (1, 5), (9, 5), 0.1)
    result = bug2(*m.args, radius=0.1, hand=hand)
    assert_reached(result, m, kit)
    # left hand on the obstacle: round it counter-clockwise, i.e. below it, from the west
    below = result.path[:, 1].min() < 3
    assert below == (hand == "left")


def test_a_goal_near_a_wall_is_reached_through_the_offset_band(kit):
    radius = 0.25
    m = kit.Map("near-wall", (box(4, 0, 5, 6),), (0, 0, 10, 10), (1, 1), (5 + radius + DEFAULT_STEP / 3, 1), radius)
    for bug in BUGS:
        assert_reached(bug(*m.args, radius=radius), m, kit)


def test_a_start_inside_the_offset_band_steps_out_first(kit):
    radius = 0.25
    m = kit.Map("start-near-wall", (box(4, 2, 5, 8),), (0, 0, 10, 10), (4 - radius - DEFAULT_STEP / 2, 5), (9, 5), radius)
    for bug in BUGS:
        assert_reached(bug(*m.args, radius=radius), m, kit)


def test_start_or_goal_in_collision_is_refused():
    with pytest.raises(ValueError, match="start"):
        bug1([box(4, 4, 6, 6)], (0, 0, 10, 10), (5, 5), (9, 9))
    with pytest.raises(ValueError, match="goal"):
        bug2([box(4, 4, 6, 6)], (0, 0, 10, 10), (1, 1), (3.9, 5), radius=0.2)


# --------------------------------------------------------------------------- maps


@pytest.mark.parametrize("name", ["chapter-map-1", "chapter-map-2", "maze", "u-trap"])
@pytest.mark.parametrize("bug", BUGS)
def test_shipped_maps_are_solved(bug, name, chapter_maps, kit):
    m = chapter_maps[name]
    result = bug(*m.args, radius=m.radius)
    assert_reached(result, m, kit)
    assert result.hits >= 1
    bound = bug1_bound(result, m) if bug is bug1 else bug2_bound(result, m)
    assert result.length <= bound + 1e-6


@pytest.mark.parametrize("seed", RANDOM_SEEDS)
def test_random_maps_of_disjoint_polygons(seed, kit):
    m = kit.random_map(seed)
    assert len(m.obstacles) >= 3
    one, two = bug1(*m.args, radius=m.radius), bug2(*m.args, radius=m.radius)
    assert_reached(one, m, kit)
    assert_reached(two, m, kit)
    # what the algorithms guarantee (not that one is shorter than the other)
    assert one.length <= bug1_bound(one, m) + 1e-6
    assert two.length <= bug2_bound(two, m) + 1e-6
    assert one.obstacles_met == one.hits  # Bug1 never meets a boundary twice


@pytest.mark.parametrize("seed", range(4))
def test_random_maps_with_the_other_hand_and_a_larger_robot(seed, kit):
    m = kit.random_map(100 + seed, radius=0.5, gap=1.6)
    for bug in BUGS:
        result = bug(*m.args, radius=m.radius, hand="right", step=0.1)
        assert result.found, result.reason
        kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)


# --------------------------------------------------------------------------- unreachable goals, caps


@pytest.mark.parametrize("bug", BUGS)
def test_the_enclosed_goal_is_reported_unreachable(bug, chapter_maps, kit):
    m = chapter_maps["enclosed-goal"]
    result = bug(*m.args, radius=m.radius)
    assert not result.found
    assert result.reason.startswith("goal unreachable")
    expected = "the way toward the goal is blocked" if bug is bug1 else "without a leave point on the m-line"
    assert expected in result.reason
    assert result.hits == 1 and result.steps < 5000
    kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)
    ring = Polygon([(10, 9), (18, 9), (18, 17), (10, 17)])
    assert ring.exterior.distance(Point(result.path[-1])) == pytest.approx(m.radius + DEFAULT_STEP, abs=DEFAULT_STEP / 4)


@pytest.mark.parametrize("bug", BUGS)
def test_an_enclosed_start_is_reported_unreachable(bug, kit):
    ring = [box(2, 2, 8, 2.5), box(2, 7.5, 8, 8), box(2, 2, 2.5, 8), box(7.5, 2, 8, 8)]
    result = bug(ring, (0, 0, 10, 10), (5, 5), (9, 9), radius=0.2)
    assert not result.found and result.reason.startswith("goal unreachable")
    assert result.hits == 1


@pytest.mark.parametrize("bug", BUGS)
def test_the_step_cap_stops_a_run(bug, chapter_maps):
    m = chapter_maps["maze"]
    result = bug(*m.args, radius=m.radius, max_steps=300)
    assert not result.found and result.reason == "step cap reached (300 steps)"
    assert result.steps == 300 and len(result.path) == 301


def test_offset_boundaries_are_closed_and_keep_obstacles_on_the_left():
    rings = offset_boundaries([box(4, 4, 6, 6)], (0, 0, 10, 10), radius=0.2, offset=0.1)
    assert len(rings) == 2  # the square's, and the walls' (a hole of the frame)
    for ring in rings:
        assert np.array_equal(ring[0], ring[-1])
    square = min(rings, key=lambda r: np.ptp(r[:, 0]))
    assert shapely.LinearRing(square).is_ccw  # counter-clockwise round an obstacle: the obstacle on the left
    distances = [box(4, 4, 6, 6).distance(Point(p)) for p in square]
    assert np.allclose(distances, 0.3)
