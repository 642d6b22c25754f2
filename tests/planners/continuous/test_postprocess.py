"""Post-processing never returns a colliding path; PSO shortens, splines pass their via points, quintics rest at the ends."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon, box

from planlab.planners.bug import bug2
from planlab.core.workspace import Workspace, path_length
from planlab.planners.postprocess import pso_smooth, quintic, spline

SQUARE = (box(4, 4, 6, 6),)
ROOM = (0, 0, 10, 10)


def random_walk(m, rng, vertices: int) -> np.ndarray:
    """A collision-free polyline of random moves from the map's start (checked with shapely)."""
    path = [np.array(m.start)]
    grown = [o.buffer(m.radius + 1e-6, quad_segs=32) for o in m.obstacles]
    x0, y0, x1, y1 = m.bounds
    inside = box(x0 + m.radius, y0 + m.radius, x1 - m.radius, y1 - m.radius)
    while len(path) < vertices:
        step = rng.uniform(0.3, 4.0) * np.array([np.cos(a := rng.uniform(0, 2 * np.pi)), np.sin(a)])
        segment = LineString([path[-1], path[-1] + step])
        if inside.covers(segment) and not any(g.intersects(segment) for g in grown):
            path.append(path[-1] + step)
    return np.array(path)


def check_result(result, path_in, m, kit):
    """Independent verdict on what a post-processing step returned."""
    kit.assert_collision_free(result.path, m.obstacles, m.radius, m.bounds)
    assert result.collision_free and result.min_clearance >= -1e-9
    assert np.allclose(result.path[0], path_in[0]) and np.allclose(result.path[-1], path_in[-1])
    assert result.length_before == pytest.approx(path_length(path_in))
    assert result.length_after == pytest.approx(path_length(result.path))
    assert result.shortening == pytest.approx(result.length_before - result.length_after)


# --------------------------------------------------------------------------- never a colliding path


@pytest.mark.parametrize("seed", range(10))
def test_no_post_processing_returns_a_colliding_path(seed, kit):
    m = kit.random_map(seed, count=7)
    rng = np.random.default_rng(seed)
    paths = [random_walk(m, rng, int(rng.integers(3, 14))), bug2(*m.args, radius=m.radius).path]
    for path in paths:
        smooth = pso_smooth(path, m.obstacles, m.bounds, radius=m.radius, particles=15, iterations=30, seed=seed)
        check_result(smooth, path, m, kit)
        assert smooth.length_after <= smooth.length_before
        room = pso_smooth(path, m.obstacles, m.bounds, radius=m.radius, clearance=0.2, particles=15, iterations=30)
        check_result(room, path, m, kit)
        for source in (path, room.path):
            check_result(spline(source, m.obstacles, m.bounds, radius=m.radius), source, m, kit)
        for source in (paths[0], room.path):
            timed = quintic(source, m.obstacles, m.bounds, radius=m.radius, dt=0.05)
            check_result(timed, source, m, kit)


@pytest.mark.parametrize("name", ["chapter-map-1", "chapter-map-2", "maze", "u-trap"])
def test_the_chapters_pipeline_on_the_shipped_maps(name, chapter_maps, kit):
    """Bug2's path, shortened by PSO with room to spare, splined, then timed: free at every stage."""
    m = chapter_maps[name]
    path = bug2(*m.args, radius=m.radius).path
    smooth = pso_smooth(path, m.obstacles, m.bounds, radius=m.radius, clearance=0.1)
    check_result(smooth, path, m, kit)
    assert smooth.improved and smooth.length_after < 0.95 * smooth.length_before
    curve = spline(smooth.path, m.obstacles, m.bounds, radius=m.radius)
    check_result(curve, smooth.path, m, kit)
    assert not curve.fell_back, curve.message
    timed = quintic(smooth.path, m.obstacles, m.bounds, radius=m.radius)
    check_result(timed, smooth.path, m, kit)


def test_a_colliding_input_is_refused():
    through = [[1, 5], [9, 5]]
    for function in (pso_smooth, spline, quintic):
        with pytest.raises(ValueError, match="the input path collides"):
            function(through, SQUARE, ROOM, radius=0.1)
    with pytest.raises(ValueError, match="the input path collides"):  # a radius of 0 touches, never enters
        pso_smooth([[1, 1], [5, 5], [9, 9]], SQUARE, ROOM)


# --------------------------------------------------------------------------- PSO smoothing


STAIRS = np.array([[1, 1], [1, 2], [2, 2], [2, 3], [3, 3], [3, 7], [4, 7], [4, 8], [7, 8], [7, 9], [9, 9]], dtype=float)


def test_pso_shortens_stairs_and_cuts_their_corners(kit):
    m = kit.Map("stairs", SQUARE, ROOM, (1, 1), (9, 9), 0.2)
    result = pso_smooth(STAIRS, *m.args[:2], radius=m.radius)
    check_result(result, STAIRS, m, kit)
    assert result.improved and result.length_after < 0.8 * result.length_before
    assert len(result.path) - 2 == result.via_points <= 3  # the ten corners of the stairs are gone
    assert result.message.startswith("PSO:")
    assert np.all(np.diff(result.cost_curve) <= 0) and len(result.cost_curve) == 101


def test_pso_is_seeded():
    one = pso_smooth(STAIRS, SQUARE, ROOM, radius=0.2, seed=5)
    two = pso_smooth(STAIRS, SQUARE, ROOM, radius=0.2, seed=5)
    assert np.array_equal(one.path, two.path) and np.array_equal(one.cost_curve, two.cost_curve)


def test_pso_returns_the_input_when_nothing_is_shorter():
    straight = np.array([[1.0, 1.0], [9.0, 1.0]])
    result = pso_smooth(straight, SQUARE, ROOM, radius=0.2)
    assert not result.improved and result.path is not straight and np.array_equal(result.path, straight)  # a copy
    assert result.length_after == result.length_before and "the input is returned" in result.message
    # nor has a straight line cut in pieces (the shortcut keeps its ends: as long, so not better)
    pieces = np.array([[1.0, 1.0], [3.0, 1.0], [6.0, 1.0], [9.0, 1.0]])
    result = pso_smooth(pieces, SQUARE, ROOM, radius=0.2)
    assert not result.improved and np.array_equal(result.path, pieces)


def test_pso_with_clearance_keeps_away_from_corners():
    tight = pso_smooth(STAIRS, SQUARE, ROOM, radius=0.2)
    roomy = pso_smooth(STAIRS, SQUARE, ROOM, radius=0.2, clearance=0.3)
    assert roomy.min_clearance > tight.min_clearance + 0.1
    assert roomy.length_after >= tight.length_after - 1e-9


# --------------------------------------------------------------------------- spline


def test_the_spline_passes_through_its_via_points(chapter_maps):
    m = chapter_maps["chapter-map-1"]
    path = bug2(*m.args, radius=m.radius).path
    result = spline(path, m.obstacles, m.bounds, radius=m.radius)
    assert not result.fell_back and result.collision_free
    gaps = np.abs(result.path[None, :, :] - result.via_points[:, None, :]).max(axis=2).min(axis=1)
    assert gaps.max() < 1e-9  # every via point is a sample of the curve
    assert np.array_equal(result.via_points[[0, -1]], path[[0, -1]])
    assert result.message.startswith("cubic spline through")


def test_the_spline_adds_via_points_where_it_collides(kit):
    """A path that hugs the square: the first curve cuts the corners; via points are added until it does not."""
    m = kit.Map("hug", SQUARE, ROOM, (1, 3.6), (9, 6.4), 0.2)
    corner = [[1, 3.6], [6.4, 3.6], [6.4, 6.4], [9, 6.4]]
    path = np.vstack([np.linspace(a, b, 20, endpoint=False) for a, b in zip(corner[:-1], corner[1:])] + [corner[-1:]])
    result = spline(path, m.obstacles, m.bounds, radius=m.radius, via_spacing=2.0)
    check_result(result, path, m, kit)
    assert result.added_via_points > 0 and result.refinements > 0 and not result.fell_back


def test_the_spline_falls_back_when_it_cannot_be_free(kit):
    """Touching the grown corner, a smooth curve must cut into it: the input comes back, and the message says so."""
    m = kit.Map("taut", SQUARE, ROOM, (1, 3.8), (9, 9), 0.2)
    taut = np.array([[1.0, 3.8], [6.2, 3.8], [9.0, 9.0]])
    result = spline(taut, m.obstacles, m.bounds, radius=m.radius)
    check_result(result, taut, m, kit)
    assert result.fell_back and np.array_equal(result.path, taut)
    assert "the input path is returned" in result.message


# --------------------------------------------------------------------------- quintic


def test_quintic_rests_at_the_ends_and_passes_the_via_points():
    via = np.array([[1.0, 1.0], [3.0, 1.5], [5.0, 3.0], [5.5, 6.0], [8.0, 8.0]])
    result = quintic(via, (), ROOM, max_speed=0.8, dt=0.01)
    assert np.allclose(result.velocities[[0, -1]], 0.0) and np.allclose(result.accelerations[[0, -1]], 0.0)
    at = np.searchsorted(result.times, result.via_times)
    assert np.allclose(result.times[at], result.via_times) and np.allclose(result.positions[at], via)
    assert result.times[0] == 0 and np.all(np.diff(result.times) > 0) and result.duration == result.via_times[-1]
    speeds = np.hypot(*result.velocities.T)
    assert speeds.max() <= 0.8 + 1e-9 and speeds.max() > 0.7  # the limit is used, not exceeded
    assert speeds[at[1:-1]].min() > 0  # it does not stop at the via points
    # velocities and accelerations are the derivatives of the positions (and continuous through the via points)
    assert np.allclose(np.gradient(result.positions, result.times, axis=0), result.velocities, atol=2e-3)
    assert np.allclose(np.gradient(result.velocities, result.times, axis=0)[1:-1], result.accelerations[1:-1], atol=5e-2)
    assert result.stops == 0 and result.collision_free


def test_quintic_stops_where_its_curve_would_collide(kit):
    """Found among random walks: between via points 3 and 4 the curve swings into the obstacle."""
    obstacle = Polygon([(6.79, 16.404), (6.697, 16.41), (6.537, 16.522), (6.277, 16.064), (6.333, 15.959), (7.142, 15.477)])
    m = kit.Map("swing", (obstacle,), (0, 0, 20, 20), (2.875, 17.15), (6.721, 12.174), 0.2)
    via = np.array([[2.875, 17.15], [2.997, 17.471], [4.664, 17.51], [5.606, 16.629], [6.859, 14.838], [6.721, 12.174]])
    result = quintic(via, m.obstacles, m.bounds, radius=m.radius)
    check_result(result, via, m, kit)
    assert result.stops == 2 and "stopped at 2 via points" in result.message
    at = np.searchsorted(result.times, result.via_times)
    speeds = np.hypot(*result.velocities[at].T)
    assert np.array_equal(speeds == 0, [True, False, False, True, True, True])
    # at rest at both ends, the move from via point 3 to 4 runs along their chord
    between = result.positions[at[3]:at[4] + 1]
    offset, chord = between - via[3], via[4] - via[3]
    assert np.allclose(offset[:, 0] * chord[1] - offset[:, 1] * chord[0], 0.0, atol=1e-9)


def test_quintic_of_one_point_and_of_repeats():
    assert quintic([[2.0, 2.0]], (), ROOM).duration == 0.0
    result = quintic([[1.0, 1.0], [1.0, 1.0], [4.0, 1.0]], (), ROOM, max_speed=2.0)
    assert len(result.via_points) == 2 and result.duration == pytest.approx(1.875 * 3 / 2.0)  # rest-to-rest peak 15/8


def test_workspace_kernels_agree_with_shapely(kit):
    rng = np.random.default_rng(4)
    for seed in range(6):
        m = kit.random_map(seed, radius=0.0 if seed == 0 else float(rng.uniform(0, 0.5)))
        ws = Workspace(m.obstacles, m.bounds, m.radius)
        path = rng.uniform(-1, 21, size=(300, 2))
        path[::7] = path[1::7][: len(path[::7])]  # some zero-length moves
        compiled, checked = ws.segment_clearances(path), ws.check(path).clearances
        independent = kit.segment_clearances(path, m.obstacles, m.radius, m.bounds)
        # the same verdicts; the same clearances where free (in collision the kernels stop at the first obstacle)
        assert np.array_equal(compiled < -1e-9, checked < -1e-9) and np.array_equal(checked < -1e-9, independent < -1e-9)
        free = checked >= 0
        assert free.sum() > 20 and np.allclose(compiled[free], checked[free], atol=1e-9)
        assert np.allclose(checked[free], independent[free], atol=1e-9)
