"""Potential fields: the chapter's potentials, local minima found and reported, PSO never worse than the defaults.

Convex obstacles: a stop in front of one is right only where U has a minimum, which
:func:`minima_in_front` predicts independently of the planner (the goal behind a flat face,
its foot on the face); everywhere else the descent must slide round and reach the goal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

from planlab.planners.fields import FieldFactors, apf, apf_pso, potential_field
from planlab.planners.fields.apf import DEFAULT_K_A, DEFAULT_K_REP, DEFAULT_STEP, DEFAULT_WINDOW, _field, descend
from planlab.planners.fields.apf_pso import FAIL_PENALTY
from planlab.core.workspace import Workspace


def assert_reached(result, m, kit, step=DEFAULT_STEP):
    assert result.found and result.reason == "reached the goal", result.reason
    assert result.local_minimum is None
    assert np.array_equal(result.path[0], m.start) and np.array_equal(result.path[-1], m.goal)
    kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)
    assert np.hypot(*np.diff(result.path, axis=0).T).max() <= step + 1e-12
    assert result.collision_free


def potential(q, obstacles, goal, radius, k_a=DEFAULT_K_A, k_rep=DEFAULT_K_REP, d0=1.0, n=2):
    """U of (12.6) + (12.9) at q, from shapely distances (independent of the kernels)."""
    g = math.dist(q, goal)
    u = 0.5 * k_a * g**2
    for polygon in obstacles:
        d = polygon.distance(Point(q)) - radius
        if d <= 0:
            return math.inf
        if d < d0:
            u += 0.5 * k_rep * (1 / d - 1 / d0) ** 2 * g**n
    return u


def faces(polygon):
    """(a, b, unit tangent, outward unit normal, length) of each edge, counter-clockwise."""
    ring = np.asarray(polygon.exterior.coords)[:-1]
    if not polygon.exterior.is_ccw:
        ring = ring[::-1]
    for a, b in zip(ring, np.roll(ring, -1, axis=0)):
        length = float(np.hypot(*(b - a)))
        t = (b - a) / length
        yield a, b, t, np.array([t[1], -t[0]]), length


def balance(behind, radius, k_a=DEFAULT_K_A, k_rep=DEFAULT_K_REP, d0=1.0, n=2):
    """Distance from a face of the point on the goal's line normal to it where U is least (goal ``behind`` it)."""
    def along(s):
        return 0.5 * k_a * (behind + s) ** 2 + 0.5 * k_rep * (1 / (s - radius) - 1 / d0) ** 2 * (behind + s) ** n

    return minimize_scalar(along, bounds=(radius + 1e-12, radius + d0), method="bounded", options={"xatol": 1e-12}).x


def minima_in_front(polygon, goal, radius):
    """The local minima of U (default factors) a single convex polygon makes: one per face the goal is behind,
    with its foot strictly between the face's ends, on the foot's normal where the repulsion balances the attraction."""
    goal = np.asarray(goal, dtype=float)
    out = []
    for a, b, t, normal, length in faces(polygon):
        foot, behind = np.dot(goal - a, t) / length, -np.dot(goal - a, normal)
        if behind > 0 and 0 < foot < 1:
            out.append(a + foot * (b - a) + balance(behind, radius) * normal)
    return out


#: Convex obstacles in [0, 20]²: a square pillar, a triangle, a long wall segment at 20°.
CONVEX = {"square": box(8, 8, 12, 12), "triangle": Polygon([(7, 7.5), (13, 8), (9.5, 13)]),
          "wall": affinity.rotate(box(5, 9.7, 15, 10.3), 20)}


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


PILLAR_OPTIONS = {"step 0.07": {}, "step 0.02": {"step": 0.02}, "window 400": {"window": 400},
                  "k_rep 0.1": {"k_rep": 0.1}, "k_rep 0.001": {"k_rep": 0.001}, "d0 3": {"d0": 3.0}}


@pytest.mark.parametrize("options", PILLAR_OPTIONS.values(), ids=PILLAR_OPTIONS.keys())
def test_a_square_pillar_approached_off_axis_is_passed(options, kit):
    """The report: the fixed-length steps chattered against the face, stopped as "local minimum at (7.296, 11.91)"."""
    options = {"step": 0.07, **options}
    m = kit.Map("pillar", (box(8, 8, 12, 12),), (0, 0, 20, 20), (2, 9), (18, 12), 0.3)
    result = apf(*m.args, radius=m.radius, **options)
    assert_reached(result, m, kit, step=options["step"])


def test_where_the_pillar_run_stopped_is_a_saddle_and_is_stepped_off(kit):
    """The goal (18, 12) lies on the normal at the face's end (8, 12): the flow along the face converges to the
    stationary point on y = 12, where U rises along the face and falls beyond the corner."""
    square, radius, goal = box(8, 8, 12, 12), 0.3, (18.0, 12.0)
    saddle = (8 - balance(10.0, radius), 12.0)
    u = potential(saddle, [square], goal, radius)
    for h in (1e-3, 0.05):
        assert potential((saddle[0], 12 - h), [square], goal, radius) > u  # up along the face
        assert potential((saddle[0] - h, 12), [square], goal, radius) > u  # and across it
        assert potential((saddle[0] + h, 12), [square], goal, radius) > u
        assert potential((saddle[0], 12 + h), [square], goal, radius) < u  # down beyond the corner
    m = kit.Map("on-the-saddle", (square,), (0, 0, 20, 20), saddle, goal, radius)
    assert_reached(apf(*m.args, radius=m.radius), m, kit)


def test_started_on_a_minimum_in_front_of_a_face_it_stops_there():
    square, radius, goal = box(8, 8, 12, 12), 0.3, (18.0, 10.0)
    (minimum,) = minima_in_front(square, goal, radius)
    u = potential(minimum, [square], goal, radius)
    ring = [(minimum[0] + h * math.cos(a), minimum[1] + h * math.sin(a))
            for h in (1e-3, 0.05) for a in np.linspace(0, 2 * math.pi, 32, endpoint=False)]
    assert all(potential(q, [square], goal, radius) > u for q in ring)  # a strict minimum
    result = apf([square], (0, 0, 20, 20), tuple(minimum), goal, radius=radius)
    assert not result.found and result.steps <= DEFAULT_WINDOW + 1
    assert math.dist(result.local_minimum, minimum) < 1e-3


def ring_of_starts(polygon, offset_degrees, *, radius=7.0, phase=0.1):
    """24 starts on a circle round the polygon's centroid, each goal opposite, turned by ``offset_degrees``."""
    centre = np.array(polygon.centroid.coords[0])
    for k in range(24):
        angle = 2 * math.pi * k / 24 + phase
        back = angle + math.pi + math.radians(offset_degrees)
        yield (tuple(centre + radius * np.array([math.cos(angle), math.sin(angle)])),
               tuple(centre + radius * np.array([math.cos(back), math.sin(back)])))


def assert_reached_or_in_a_predicted_minimum(result, m, kit, counts):
    """Where U has no minimum in front of the obstacle the goal is reached; where it has, the run may stop in it."""
    minima = minima_in_front(m.obstacles[0], m.goal, m.radius)
    if not minima:
        assert_reached(result, m, kit)
        counts["reached, no minimum"] += 1
    elif result.found:
        assert_reached(result, m, kit)
        counts["reached past a minimum"] += 1
    else:
        kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)
        assert np.hypot(*np.diff(result.path, axis=0).T).max() <= DEFAULT_STEP + 1e-12
        assert result.reason.startswith("local minimum at"), result.reason
        assert min(math.dist(result.local_minimum, q) for q in minima) < DEFAULT_STEP, (result.local_minimum, minima)
        counts["stopped in a minimum"] += 1


@pytest.mark.parametrize("offset", [10, 30])
@pytest.mark.parametrize("shape", sorted(CONVEX))
def test_a_convex_obstacle_from_24_off_axis_starts(shape, offset, kit):
    """24 starts round each obstacle, goals opposite and turned by 10 or 30 degrees: every goal that leaves no minimum
    in front of the obstacle is reached; the others are reached or stop in the predicted minimum."""
    counts = {"reached, no minimum": 0, "reached past a minimum": 0, "stopped in a minimum": 0}
    for k, (start, goal) in enumerate(ring_of_starts(CONVEX[shape], offset)):
        m = kit.Map(f"{shape}-{k}", (CONVEX[shape],), (0, 0, 20, 20), start, goal, 0.3)
        assert_reached_or_in_a_predicted_minimum(apf(*m.args, radius=m.radius), m, kit, counts)
    assert counts["reached, no minimum"] >= 10, counts  # most goals leave no minimum


@pytest.mark.parametrize("shape", sorted(CONVEX))
def test_a_goal_on_the_normal_at_a_faces_end(shape, kit):
    """The report's geometry for every face of each obstacle: the goal beyond the obstacle on the normal at one end
    of a face (or 0.05 outside it), six starts in front of that face.  That face makes only a saddle; a goal behind
    another face (the triangle's third side, the wall's far end) may make a minimum there, so a run either reaches
    the goal or stops in a predicted minimum, never elsewhere (the fixed-length steps stopped at no minimum in 65
    of these 256 runs)."""
    polygon = CONVEX[shape]
    counts = {"reached, no minimum": 0, "reached past a minimum": 0, "stopped in a minimum": 0}
    for a, b, t, normal, length in faces(polygon):
        for outside in (0.0, 0.05):
            for end, sign in ((b, 1), (a, -1)):
                behind = next(h for h in np.arange(0.5, 30, 0.25) if polygon.distance(Point(end - h * normal)) >= 1.5)
                goal = end - behind * normal + sign * outside * t
                for k in range(6):
                    start = (a + b) / 2 + 5 * normal + (k - 2.5) * 0.25 * length * t
                    if not all(0.5 < v < 19.5 for v in (*goal, *start)) or polygon.distance(Point(start)) < 0.5:
                        continue
                    m = kit.Map(f"{shape}-graze", (polygon,), (0, 0, 20, 20), tuple(start), tuple(goal), 0.3)
                    assert_reached_or_in_a_predicted_minimum(apf(*m.args, radius=m.radius), m, kit, counts)
    assert sum(counts.values()) >= 72, counts


@pytest.mark.parametrize("shape", sorted(CONVEX))
def test_the_exactly_symmetric_approach(shape, kit):
    """Start, centroid and goal collinear (24 directions, the square's axes and diagonals among them): reached where U
    has no minimum in front.  Head-on to a face (the square's axes) the robot meets the face in front of the goal's
    foot, where the force along the face points to that foot, and stops in the face's minimum; head-on to the
    square's vertex it meets a saddle, which the probes step off."""
    counts = {"reached, no minimum": 0, "reached past a minimum": 0, "stopped in a minimum": 0}
    for k, (start, goal) in enumerate(ring_of_starts(CONVEX[shape], 0, phase=0.0)):
        m = kit.Map(f"{shape}-{k}", (CONVEX[shape],), (0, 0, 20, 20), start, goal, 0.3)
        result = apf(*m.args, radius=m.radius)
        assert_reached_or_in_a_predicted_minimum(result, m, kit, counts)
        if shape == "square" and k % 6 == 0:
            assert not result.found, k  # along an axis: the face's minimum
        if shape == "square" and k % 6 == 3:
            assert result.found, k  # along a diagonal: the vertex's saddle
    assert counts["reached, no minimum"] >= 8, counts


@pytest.mark.parametrize("name", ["chapter-map-1", "chapter-map-2", "u-trap"])
def test_the_potential_never_rises_along_a_path(name, chapter_maps):
    m = chapter_maps[name]
    result = apf(*m.args, radius=m.radius)
    u = np.array([potential(q, m.obstacles, m.goal, m.radius) for q in result.path])
    rises = np.diff(u) > 1e-12 * u[:-1]  # beyond rounding (near a minimum the last steps lower U by ~1e-15)
    assert not rises.any(), np.flatnonzero(rises)
    assert u[-1] < u[0] - 1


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
