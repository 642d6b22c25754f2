"""Potential fields: the chapter's potentials, local minima found and reported, PSO never worse than the defaults."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, box

from planlab.planners.fields import FieldFactors, apf, apf_pso, potential_field
from planlab.planners.fields.apf import DEFAULT_K_A, DEFAULT_K_REP, DEFAULT_STEP, _field, descend
from planlab.planners.fields.apf_pso import FAIL_PENALTY
from planlab.core.workspace import Workspace


def assert_reached(result, m, kit):
    assert result.found and result.reason == "reached the goal", result.reason
    assert result.local_minimum is None
    assert np.array_equal(result.path[0], m.start) and np.array_equal(result.path[-1], m.goal)
    kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)
    assert np.hypot(*np.diff(result.path, axis=0).T).max() <= DEFAULT_STEP + 1e-12
    assert result.collision_free


# --------------------------------------------------------------------------- the formulas


def test_the_potential_is_the_chapters_12_6_plus_12_9():
    square = box(4, 4, 6, 6)
    k_a, k_rep, d0, n, radius = 0.7, 0.3, 1.5, 2, 0.2
    grid = potential_field([square], (0, 0, 10, 10), (9, 9), radius=radius, k_a=k_a, k_rep=k_rep, d0=d0, n=n, cells=40)
    for j, i in [(10, 10), (26, 27), (30, 5), (35, 35), (2, 38)]:
        q = (grid.x[i], grid.y[j])
        g = math.dist(q, (9, 9))
        d = square.distance(Point(q)) - radius  # to the obstacle grown by the radius
        expected = 0.5 * k_a * g**2 + (0.5 * k_rep * (1 / d - 1 / d0) ** 2 * g**n if d < d0 else 0.0)
        assert grid.potential[j, i] == pytest.approx(expected, rel=1e-12), q
    inside = (grid.x[None, :] > 4 - radius) & (grid.x[None, :] < 6 + radius) & (grid.y[:, None] > 4) & (grid.y[:, None] < 6)
    assert np.isnan(grid.potential[inside]).all()  # in collision: no value
    assert np.isfinite(grid.potential[~np.isnan(grid.potential)]).all()


@pytest.mark.parametrize("n", [0, 1, 2])
def test_the_force_is_minus_the_gradient_of_the_potential(n):
    ws = Workspace((box(4, 4, 6, 6), box(1, 7, 2, 9)), (0, 0, 10, 10), 0.2)
    factors = FieldFactors(0.8, 0.5, 1.5, n, (0.1, -0.2)).array()
    vertices, offsets, _, radius, _ = ws.kernel_args
    goal = (8.5, 8.0)
    for q in [(3.5, 5.0), (5.0, 6.9), (2.7, 8.1), (7.0, 2.0)]:
        fx, fy, _ = _field(*q, *goal, vertices, offsets, radius, factors, False)
        h = 1e-6
        u = lambda x, y: _field(x, y, *goal, vertices, offsets, radius, factors, True)[2]  # noqa: E731
        gradient = ((u(q[0] + h, q[1]) - u(q[0] - h, q[1])) / (2 * h), (u(q[0], q[1] + h) - u(q[0], q[1] - h)) / (2 * h))
        assert (fx, fy) == pytest.approx((-gradient[0], -gradient[1]), rel=1e-5, abs=1e-6), q


def test_n_zero_is_the_printed_force_12_10():
    ws = Workspace((box(4, 4, 6, 6),), (0, 0, 10, 10), 0.0)
    vertices, offsets, _, radius, _ = ws.kernel_args
    k_rep, d0 = 0.5, 2.0
    q, goal = np.array([3.0, 5.0]), np.array([9.0, 9.0])
    fx, fy, _ = _field(*q, *goal, vertices, offsets, radius, FieldFactors(1.0, k_rep, d0, 0).array(), False)
    obstacle_point, d = np.array([4.0, 5.0]), 1.0
    printed = k_rep * (1 / d - 1 / d0) * (q - obstacle_point) / d**3  # (12.10)
    assert (fx, fy) == pytest.approx(tuple(-(q - goal) + printed))


# --------------------------------------------------------------------------- descent


def test_the_u_trap_is_a_local_minimum_inside_the_cup(chapter_maps, kit):
    m = chapter_maps["u-trap"]
    result = apf(*m.args, radius=m.radius)
    assert not result.found
    x, y = result.local_minimum
    assert result.reason == f"local minimum at ({x:.4g}, {y:.4g})"
    assert 8 < x < 11.4 - m.radius and 4 + m.radius < y < 8 - m.radius  # in the cup, facing the start
    assert result.steps < 1000  # stopped soon after getting stuck
    kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)


@pytest.mark.parametrize("name", ["chapter-map-1", "chapter-map-2"])
def test_the_chapter_maps_are_descended_with_the_default_factors(name, chapter_maps, kit):
    m = chapter_maps[name]
    assert_reached(apf(*m.args, radius=m.radius), m, kit)


@pytest.mark.parametrize("seed", range(8))
def test_open_maps_are_descended_to_the_goal(seed, kit):
    """Small obstacles away from the straight line: nothing to trap the robot."""
    rng = np.random.default_rng(seed)
    start, goal = (1.0, float(rng.uniform(2, 18))), (19.0, float(rng.uniform(2, 18)))
    obstacles = []
    while len(obstacles) < 5:
        centre = rng.uniform(2, 18, 2)
        polygon = kit.star_polygon(rng, centre, rng.uniform(0.4, 1.2))
        line = LineString([start, goal])
        if polygon.distance(line) > 1.5 and all(polygon.distance(o) > 1 for o in obstacles):
            obstacles.append(polygon)
    m = kit.Map(f"open-{seed}", tuple(obstacles), (0, 0, 20, 20), start, goal, 0.3)
    assert_reached(apf(*m.args, radius=m.radius), m, kit)


def test_a_goal_next_to_an_obstacle_is_reached_with_n_above_zero(kit):
    """Ge and Cui's reason for the goal factor gⁿ of (12.9): the repulsion vanishes at the goal."""
    m = kit.Map("goal-by-a-wall", (box(5, 2, 6, 8),), (0, 0, 10, 10), (1, 3), (4.5, 5), 0.2)
    assert_reached(apf(*m.args, radius=m.radius, k_rep=0.5, d0=2.0, n=2), m, kit)
    classic = apf(*m.args, radius=m.radius, k_rep=0.5, d0=2.0, n=0)
    assert not classic.found and classic.reason.startswith("local minimum at")


@pytest.mark.parametrize("seed", range(10))
def test_every_descent_stops_collision_free_with_a_reason(seed, kit):
    m = kit.random_map(seed, count=8, size=(1.0, 3.0))
    result = apf(*m.args, radius=m.radius, k_rep=float(np.random.default_rng(seed).uniform(0.001, 1)))
    assert result.reason == "reached the goal" or result.reason.startswith(("local minimum at", "blocked at", "step cap"))
    kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)


def test_steps_that_would_collide_are_shrunk_never_taken(kit):
    """No repulsion at all: the attraction drives the robot onto the wall, whose steps are halved, then it stops."""
    m = kit.Map("wall", (box(4, 0.5, 5, 9.5),), (0, 0, 10, 10), (1, 5), (9, 5), 0.3)
    result = apf(*m.args, radius=m.radius, k_rep=0.0)
    assert not result.found and result.reason.startswith(("blocked at", "local minimum at"))
    assert result.path[-1][0] == pytest.approx(4 - m.radius, abs=DEFAULT_STEP)
    kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)


def test_the_step_cap_is_reported(chapter_maps):
    m = chapter_maps["chapter-map-1"]
    result = apf(*m.args, radius=m.radius, max_steps=25)
    assert not result.found and result.reason == "step cap reached (25 steps)" and result.steps == 25


def test_the_chapters_bias_is_a_constant_force():
    ws = Workspace((), (0, 0, 10, 10), 0.0)
    vertices, offsets, _, radius, _ = ws.kernel_args
    fx, fy, _ = _field(2.0, 3.0, 2.0, 3.0, vertices, offsets, radius, FieldFactors(bias=(-0.75, 0.5)).array(), False)
    assert (fx, fy) == (-0.75, 0.5)  # (12.18)-(12.19) at the goal, where the attraction is 0


# --------------------------------------------------------------------------- PSO


@pytest.mark.parametrize("name", ["chapter-map-1", "chapter-map-2"])
def test_pso_improves_on_or_equals_the_default_factors(name, chapter_maps, kit):
    m = chapter_maps[name]
    default = apf(*m.args, radius=m.radius)
    tuned = apf_pso(*m.args, radius=m.radius, seed=3)
    assert tuned.result.found and default.found
    assert tuned.result.length <= default.length + 1e-12
    assert tuned.default_cost == pytest.approx(default.length)
    assert tuned.cost_curve[-1] == pytest.approx(tuned.result.length)
    assert np.all(np.diff(tuned.cost_curve) <= 0)  # the global best never gets worse
    assert len(tuned.cost_curve) == 16 and tuned.evaluations == 12 * 16
    assert tuned.result.factors.k_a == tuned.k_a and tuned.result.factors.k_rep == tuned.k_rep
    assert_reached(tuned.result, m, kit)


def test_pso_strictly_improves_the_first_chapter_map(chapter_maps):
    m = chapter_maps["chapter-map-1"]
    assert apf_pso(*m.args, radius=m.radius).result.length < apf(*m.args, radius=m.radius).length - 0.1


def test_pso_is_seeded(chapter_maps):
    m = chapter_maps["chapter-map-2"]
    one = apf_pso(*m.args, radius=m.radius, particles=5, iterations=4, seed=11)
    two = apf_pso(*m.args, radius=m.radius, particles=5, iterations=4, seed=11)
    assert (one.k_a, one.k_rep) == (two.k_a, two.k_rep) and np.array_equal(one.cost_curve, two.cost_curve)
    assert np.array_equal(one.result.path, two.result.path)


def test_pso_without_the_defaults_draws_every_particle(chapter_maps):
    m = chapter_maps["chapter-map-1"]
    tuned = apf_pso(*m.args, radius=m.radius, particles=4, iterations=2, include_defaults=False, seed=1)
    assert tuned.default_cost is None and (tuned.k_a, tuned.k_rep) != (DEFAULT_K_A, DEFAULT_K_REP)


def test_pso_cannot_tune_the_u_trap_away_and_says_so(chapter_maps):
    m = chapter_maps["u-trap"]
    tuned = apf_pso(*m.args, radius=m.radius, particles=6, iterations=3)
    assert not tuned.result.found and tuned.result.reason.startswith("local minimum at")
    diagonal = math.dist(m.bounds[:2], m.bounds[2:])
    assert tuned.cost_curve.min() >= FAIL_PENALTY * diagonal  # every run failed: penalised


def test_descend_on_a_workspace_is_apf(chapter_maps):
    m = chapter_maps["chapter-map-2"]
    ws = Workspace(m.obstacles, m.bounds, m.radius)
    direct = apf(*m.args, radius=m.radius, k_rep=0.005)
    prepared = descend(ws, m.start, m.goal, FieldFactors(k_rep=0.005))
    assert np.array_equal(direct.path, prepared.path) and direct.reason == prepared.reason
