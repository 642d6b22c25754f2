"""The independent verifier catches collisions a grid could miss."""

from __future__ import annotations

from planlab.core.environment import parse_environment
from planlab.core.verify import verify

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
