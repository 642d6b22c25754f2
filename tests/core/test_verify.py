"""The independent verifier catches collisions a grid could miss."""

from __future__ import annotations

import math

from planlab.core.environment import parse_environment
from planlab.core.geometry import VERIFY_EPSILON
from planlab.core.verify import PathVerifier, verify

BAR = {"kind": "polygon", "footprint": [[-3, -0.25], [3, -0.25], [3, 0.25], [-3, 0.25]], "margin": 0.2}


def env_with(obstacles, robot=BAR):
    return parse_environment({"bounds": [0, 0, 20, 20], "obstacles": obstacles, "robot": robot})


POST = [{"id": "post", "polygon": [[9.5, 13], [10.5, 13], [10.5, 14], [9.5, 14]]}]


def test_translation_through_an_obstacle_fails_even_when_samples_are_far_apart():
    env = env_with(POST)
    result = verify(env, [[10, 4, 90], [10, 16, 90]])  # one long move straight through the post
    assert not result.ok and result.failure["hits"] == 'obstacles[0] (id "post")'


def test_clearance_just_above_the_margin_passes_and_just_below_fails():
    env = env_with(POST)
    # the bar's top edge at y = 12.75 + 0.25 = 13 - clearance
    assert verify(env, [[4, 12.75 - 0.201, 0], [16, 12.75 - 0.201, 0]]).ok
    assert not verify(env, [[4, 12.75 - 0.19, 0], [16, 12.75 - 0.19, 0]]).ok


def test_a_rotation_that_sweeps_through_an_obstacle_fails_though_both_ends_are_free():
    env = env_with([{"id": "nub", "polygon": [[12.2, 12.2], [12.6, 12.2], [12.6, 12.6], [12.2, 12.6]]}])
    ends = [[10, 10, 0], [10, 10, 90]]
    assert verify(env, [ends[0]]).ok and verify(env, [ends[1]]).ok
    result = verify(env, ends)
    assert not result.ok and result.failure["hits"] == 'obstacles[0] (id "nub")'


def test_leaving_the_bounds_is_a_failure():
    env = env_with([])
    assert verify(env, [[10, 10, 0], [10, 19.9, 0]]).failure["hits"] == "bounds"


def test_point_robot_with_zero_margin_may_touch_nothing():
    env = env_with(POST, robot={"kind": "point"})
    assert verify(env, [[5, 13.5, 0], [9.49, 13.5, 0]]).ok
    assert not verify(env, [[5, 13.5, 0], [9.5, 13.5, 0]]).ok


def test_empty_path_is_not_verified():
    assert not verify(env_with([]), []).ok


# --------------------------------------------------------------------------- targeted guarantees

THIN_WALL = [{"id": "sheet", "polygon": [[9.95, 2], [10.05, 2], [10.05, 18], [9.95, 18]]}]


def test_a_diagonal_translation_across_a_thin_wall_fails_though_both_end_poses_are_free():
    env = env_with(THIN_WALL)
    a, b = [5, 4, 30], [15, 9, 30]  # 5 units either side of a wall 0.1 thick, moving at 26.6°
    assert verify(env, [a]).ok and verify(env, [b]).ok
    result = verify(env, [a, b])
    assert not result.ok and result.failure == {"move": 0, "from": a, "to": b, "hits": 'obstacles[0] (id "sheet")'}


def test_a_turn_clipping_a_corner_between_samples_fails():
    """The bar's tip passes the obstacle's vertex closer than the margin only between two samples.

    A turn of ``Δφ`` with ``ρ·Δφ`` under a tenth of the margin is one sample interval; at its
    middle the tip is ``r·(1 - cos(Δφ/2))`` beyond the chord of the two end poses, and the
    vertex is put half of that inside the margin: the hull of the end poses alone keeps the
    margin, the true sweep does not.
    """
    half, margin = 3.0, 2.0
    robot = {"kind": "polygon", "footprint": [[-half, -0.01], [half, -0.01], [half, 0.01], [-half, 0.01]], "margin": margin}
    tip = math.hypot(half, 0.01)
    turn = 0.9 * (margin / 10) / (tip + margin)  # radians: one sample
    sagitta = tip * (1 - math.cos(turn / 2))
    centre, direction = (10.0, 10.0), math.atan2(0.01, half) + turn / 2  # the tip's angle at mid-turn
    reach = tip + margin - sagitta / 2
    ux, uy = math.cos(direction), math.sin(direction)
    vertex = (centre[0] + reach * ux, centre[1] + reach * uy)
    nub = [list(vertex), [vertex[0] + ux - 0.2 * uy, vertex[1] + uy + 0.2 * ux], [vertex[0] + ux + 0.2 * uy, vertex[1] + uy - 0.2 * ux]]
    env = parse_environment({"bounds": [0, 0, 20, 20], "obstacles": [{"id": "nub", "polygon": nub}], "robot": robot})
    ends = [[*centre, 0.0], [*centre, math.degrees(turn)]]
    assert verify(env, [ends[0]]).ok and verify(env, [ends[1]]).ok
    assert verify(env, ends).failure["hits"] == 'obstacles[0] (id "nub")'


def test_a_clearance_of_exactly_the_margin_passes_and_two_epsilons_less_fails():
    env = env_with(POST)
    # the bar's top edge at y + 0.25, the post's bottom at 13, the margin 0.2 (all exact in binary but 0.2)
    exact = 13 - 0.25 - 0.2
    assert verify(env, [[4, exact, 0], [16, exact, 0]]).ok
    assert not verify(env, [[4, exact + 2 * VERIFY_EPSILON, 0], [16, exact + 2 * VERIFY_EPSILON, 0]]).ok
    # the same along a diagonal: the post's corner (9.5, 13) is passed at exactly the margin
    d = (1 / math.sqrt(2), -1 / math.sqrt(2))  # the bar at 45° moves along its own length
    corner_gap = 0.25 + 0.2  # the bar's upper long side keeps 0.45 from its axis
    x0, y0 = 9.5 - corner_gap / math.sqrt(2) - 6 * d[0], 13 - corner_gap / math.sqrt(2) - 6 * d[1]
    along = [[x0, y0, -45], [x0 + 12 * d[0], y0 + 12 * d[1], -45]]
    assert verify(env, along).ok
    closer = [[x + 2 * VERIFY_EPSILON / math.sqrt(2), y + 2 * VERIFY_EPSILON / math.sqrt(2), t] for x, y, t in along]
    assert verify(env, closer).failure["hits"] == 'obstacles[0] (id "post")'
    # and the bounds: the bar's bottom edge at y - 0.25 keeps exactly the margin from y = 0
    low = 0.25 + 0.2
    assert verify(env, [[4, low, 0], [8, low, 0]]).ok
    assert verify(env, [[4, low - 2 * VERIFY_EPSILON, 0], [8, low - 2 * VERIFY_EPSILON, 0]]).failure["hits"] == "bounds"


def test_leaving_the_bounds_in_the_middle_of_a_turn_fails():
    square = {"kind": "polygon", "footprint": [[-2, -2], [2, -2], [2, 2], [-2, 2]], "margin": 0.2}
    env = env_with([], robot=square)
    ends = [[10, 2.5, 0], [10, 2.5, 90]]  # 0.3 above y = 0 at both ends, 2.8 deep at 45° (half-diagonal 2.83)
    assert verify(env, [ends[0]]).ok and verify(env, [ends[1]]).ok
    assert verify(env, ends).failure == {"move": 0, "from": ends[0], "to": ends[1], "hits": "bounds"}


def test_the_first_failing_move_is_reported_with_its_obstacle():
    obstacles = [
        {"id": "far", "polygon": [[16, 2], [18, 2], [18, 4], [16, 4]]},
        {"id": "near", "polygon": [[9, 9], [11, 9], [11, 11], [9, 11]]},
        {"polygon": [[10, 13.5], [11, 13.5], [11, 14.5], [10, 14.5]]},
    ]
    env = env_with(obstacles)
    path = [[4, 16, 0], [4, 14, 0],               # free
            [5, 14, 0], [7, 14, 0], [16, 14, 0],  # with the move before, one straight run through the unnamed post
            [16, 14, 90], [16, 6, 90],            # a free turn, then down through "far" (a lower index)
            [12, 6, 90], [12, 10, 90]]
    result = verify(env, path)
    assert result.failure == {"move": 1, "from": [4, 14, 0], "to": [16, 14, 0], "hits": "obstacles[2]"}
    assert result.moves_checked == 1
    # with the post gone, the first failure is the move down through "far"
    assert verify(env_with(obstacles[:2]), path).failure == {
        "move": 5, "from": [16, 14, 90], "to": [16, 6, 90], "hits": 'obstacles[0] (id "far")'}
    # one move touching two obstacles names the lower index
    both = verify(env_with(obstacles), [[13, 10, 90], [13, 14, 90], [9, 14, 90]])
    assert both.failure == {"move": 1, "from": [13, 14, 90], "to": [9, 14, 90], "hits": 'obstacles[1] (id "near")'}
    # a start pose in collision is move 0, "at"
    assert verify(env, [[10, 10, 0], [4, 4, 0]]).failure == {"move": 0, "at": [10, 10, 0], "hits": 'obstacles[1] (id "near")'}


def test_a_disc_robot_keeps_its_margin_on_any_heading():
    env = env_with(POST, robot={"kind": "point", "margin": 0.5})
    assert verify(env, [[5, 12.5, 0], [15, 12.5, 0]]).ok  # exactly 0.5 below the post
    assert not verify(env, [[5, 12.5 + 2 * VERIFY_EPSILON, 0], [15, 12.5 + 2 * VERIFY_EPSILON, 0]]).ok
    # a diagonal past the corner (9.5, 14), at exactly the margin from it, then 4·10⁻⁶ closer
    r = 0.5 / math.sqrt(2)
    assert verify(env, [[9.5 - r - 3, 14 + r - 3, 0], [9.5 - r + 3, 14 + r + 3, 0]]).ok
    assert not verify(env, [[9.5 - r - 3 + 3e-6, 14 + r - 3 - 3e-6, 0], [9.5 - r + 3 + 3e-6, 14 + r + 3 - 3e-6, 0]]).ok


# --------------------------------------------------------------------------- sweeps, not poses (issue 9)
# Each move below has both end poses free and collides only on its way: a verifier that checks
# the poses alone (or the two ends of a translation) passes them, and must not.

SHEET_Y = [{"id": "shelf", "polygon": [[8, 9.95], [12, 9.95], [12, 10.05], [8, 10.05]]}]


def test_a_translation_across_a_thin_sheet_fails_though_both_end_poses_are_free():
    env = env_with(SHEET_Y)
    a, b = [10, 8, 0], [10, 12, 0]  # the bar (half-height 0.25, margin 0.2) 1.5 below, then 1.5 above the sheet
    verifier = PathVerifier(env)
    assert verifier.verify([a]).ok and verifier.verify([b]).ok
    assert verifier.verify([a, b]).failure == {"move": 0, "from": a, "to": b, "hits": 'obstacles[0] (id "shelf")'}
    assert verifier.collision(verifier.swept(a, b)) == 'obstacles[0] (id "shelf")'
    # the same move cut into collinear parts whose every configuration is free is one run, reported whole
    parts = [a, [10, 8.5, 0], [10, 11.5, 0], b]
    assert all(verifier.verify([q]).ok for q in parts)
    assert verifier.verify(parts).failure == {"move": 0, "from": a, "to": b, "hits": 'obstacles[0] (id "shelf")'}
    # and beside the sheet the same move is free: the failure is the sheet's, not the move's length
    assert verifier.verify([[4.5, 8, 0], [4.5, 12, 0]]).ok


def test_a_point_crossing_a_thin_wall_fails_though_both_end_points_are_free():
    env = env_with(THIN_WALL, robot={"kind": "point"})
    verifier = PathVerifier(env)
    a, b = [9.9, 10, 0], [10.1, 10, 0]  # 0.05 either side of a wall 0.1 thick
    assert verifier.verify([a]).ok and verifier.verify([b]).ok
    assert verifier.verify([a, b]).failure["hits"] == 'obstacles[0] (id "sheet")'
    assert verifier.collision(verifier.swept(a, b)) == 'obstacles[0] (id "sheet")'
    # and a disc robot whose disc clears the wall at both ends
    disc = PathVerifier(env_with(THIN_WALL, robot={"kind": "point", "margin": 0.3}))
    a, b = [9.5, 10, 0], [10.5, 10, 0]
    assert disc.verify([a]).ok and disc.verify([b]).ok
    assert disc.verify([a, b]).failure["hits"] == 'obstacles[0] (id "sheet")'
    assert disc.collision(disc.swept(a, b)) == 'obstacles[0] (id "sheet")'


SQUARE = {"kind": "polygon", "footprint": [[-1, -1], [1, -1], [1, 1], [-1, 1]], "margin": 0.1}
#: A nub 0.25 right of the square's right side at 0° and 90°, inside the corner's reach (√2) at 45°.
NUB = [{"id": "nub", "polygon": [[11.25, 9.95], [11.35, 9.95], [11.35, 10.05], [11.25, 10.05]]}]


def test_a_rotation_that_clips_a_corner_only_mid_turn_fails_though_both_end_poses_are_free():
    env = env_with(NUB, robot=SQUARE)
    verifier = PathVerifier(env)
    a, b = [10, 10, 0], [10, 10, 90]
    assert verifier.verify([a]).ok and verifier.verify([b]).ok
    assert not verifier.verify([[10, 10, 45]]).ok  # the pose half-way through the turn is the one that hits
    assert verifier.verify([a, b]).failure == {"move": 0, "from": a, "to": b, "hits": 'obstacles[0] (id "nub")'}
    assert verifier.verify([b, a]).failure["hits"] == 'obstacles[0] (id "nub")'  # turning back the same way
    assert verifier.collision(verifier.swept(a, b)) == 'obstacles[0] (id "nub")'
    # one 10° step across 45°, the nub where the corner's tip passes 0.003 inside the margin at 45° and
    # stays 0.1024 away at 40° and 50°: only the middle of the step reaches it
    x = 10 + math.sqrt(2) + 0.1 - 0.003
    close = PathVerifier(env_with([{"id": "nub", "polygon": [[x, 9.95], [x + 0.1, 9.95], [x + 0.1, 10.05], [x, 10.05]]}],
                                  robot=SQUARE))
    assert close.verify([[10, 10, 40]]).ok and close.verify([[10, 10, 50]]).ok and not close.verify([[10, 10, 45]]).ok
    assert close.verify([[10, 10, 40], [10, 10, 50]]).failure["hits"] == 'obstacles[0] (id "nub")'
    # the nub moved out of the corner's reach (√2 + the margin): the same turn is free
    far = [{"id": "nub", "polygon": [[11.6, 9.95], [11.7, 9.95], [11.7, 10.05], [11.6, 10.05]]}]
    assert verify(env_with(far, robot=SQUARE), [a, b]).ok


def test_a_rotation_through_zero_degrees_clips_what_only_the_mid_turn_pose_reaches():
    # the bar's right end (x 13 at 0°) passes 0.1 from a post at x 13.1 only near 0°; at ±10° it is 0.29 away
    env = env_with([{"id": "post", "polygon": [[13.1, 9.95], [13.2, 9.95], [13.2, 10.05], [13.1, 10.05]]}])
    verifier = PathVerifier(env)
    a, b = [10, 10, 350], [10, 10, 10]  # the short way round: +20° through 0°
    assert verifier.verify([a]).ok and verifier.verify([b]).ok and not verifier.verify([[10, 10, 0]]).ok
    assert verifier.verify([a, b]).failure == {"move": 0, "from": a, "to": b, "hits": 'obstacles[0] (id "post")'}
    assert verifier.collision(verifier.swept(a, b)) == 'obstacles[0] (id "post")'
