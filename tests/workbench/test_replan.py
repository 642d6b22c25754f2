"""Live re-planning: one request in flight per lane plus the latest pending, stale answers never drawn.

The API is a fake whose answers the test releases one by one (threading events), so the
order of events is fixed and nothing depends on timing.
"""

from __future__ import annotations

import math
import threading

import pytest

from planlab.client import ApiError
from planlab_workbench._handles import pose_of, rotation_about_z
from planlab_workbench._replan import Replanner, lanes

WAIT_S = 30.0  # only a bound on a hang; never reached when the code is right


class FakeApi:
    """``plan`` blocks until the test releases the request with that goal; records what was asked."""

    def __init__(self):
        self.asked: list[tuple[tuple[str, ...], float]] = []
        self.release: dict[float, threading.Event] = {}
        self.started = threading.Condition()
        self.refuse: set[float] = set()

    def gate(self, goal_x: float) -> threading.Event:
        return self.release.setdefault(goal_x, threading.Event())

    def plan(self, planners, body):
        goal_x = body["queries"][0]["goal"][0]
        with self.started:
            self.asked.append((tuple(planners), goal_x))
            self.started.notify_all()
        assert self.gate(goal_x).wait(WAIT_S), f"request for goal x={goal_x} was never released"
        if goal_x in self.refuse:
            raise ApiError(422, "invalid_input", f'goal collides with obstacles[0] (id "bow")', "goal")
        entries = [{"planner": p, "found": True, "path": [[0, 0, 0], [goal_x, 0, 0]]} for p in planners]
        return {"id": f"job-{goal_x}", "status": "succeeded", "timings_ms": {}}, {"results": entries}

    def wait_asked(self, count: int) -> None:
        with self.started:
            assert self.started.wait_for(lambda: len(self.asked) >= count, WAIT_S), self.asked


def body(goal_x: float) -> dict:
    return {"queries": [{"start": [0, 0, 0], "goal": [goal_x, 0, 0]}]}


@pytest.fixture
def replanning():
    api = FakeApi()
    drawn: list[tuple[int, tuple[str, ...], object]] = []

    def deliver(answer, fresh):
        with api.started:
            drawn.append((answer.request.seq, fresh, answer.error or answer.request.body["queries"][0]["goal"][0]))
            api.started.notify_all()

    replanner = Replanner(api.plan, deliver)
    yield api, replanner, drawn
    for event in api.release.values():
        event.set()
    replanner.close()


def test_a_busy_lane_sends_only_the_latest_pose_when_it_is_free(replanning):
    api, replanner, drawn = replanning
    first = replanner.request([("wrn",)], body(1.0))
    api.wait_asked(1)
    for x in (2.0, 3.0, 4.0):  # the drag goes on while the first answer is awaited
        latest = replanner.request([("wrn",)], body(x))
    assert api.asked == [(("wrn",), 1.0)]  # one request in flight, nothing more sent
    api.gate(1.0).set()
    api.gate(4.0).set()
    assert replanner.wait_idle(WAIT_S)
    assert api.asked == [(("wrn",), 1.0), (("wrn",), 4.0)]  # 2 and 3 were replaced while pending
    assert replanner.sent == [first, latest] and first < latest
    assert [goal for _, _, goal in drawn] == [1.0, 4.0]


def test_lanes_run_side_by_side(replanning):
    api, replanner, drawn = replanning
    replanner.request([("astar_c", "astar_rr"), ("wrn", "tcmr")], body(5.0))
    api.wait_asked(2)  # both lanes are in flight at once
    assert sorted(api.asked) == [(("astar_c", "astar_rr"), 5.0), (("wrn", "tcmr"), 5.0)]
    api.gate(5.0).set()
    assert replanner.wait_idle(WAIT_S)
    assert sorted(fresh for _, fresh, _ in drawn) == [("astar_c", "astar_rr"), ("wrn", "tcmr")]


def test_an_answer_older_than_the_one_shown_is_dropped(replanning):
    api, replanner, drawn = replanning
    old = replanner.request([("wrn",)], body(1.0))  # wrn alone: a lane of its own
    api.wait_asked(1)
    new = replanner.request([("wrn", "wpn")], body(2.0))  # wpn checked too: another lane, in flight beside it
    api.wait_asked(2)
    api.gate(2.0).set()  # the newer answer comes first ...
    with api.started:
        assert api.started.wait_for(lambda: len(drawn) == 1, WAIT_S)
    api.gate(1.0).set()  # ... the older one after it
    assert replanner.wait_idle(WAIT_S)
    assert drawn == [(new, ("wrn", "wpn"), 2.0)]  # the old answer never replaced the new one
    assert replanner.stale == 1 and old < new
    # A Plan button result numbered before the live request is not drawn either.
    assert replanner.offer(old, ["wpn"], lambda fresh: drawn.append(("plan", fresh, None))) == ()
    assert len(drawn) == 1


def test_a_refusal_is_delivered_and_a_newer_valid_answer_replaces_it(replanning):
    api, replanner, drawn = replanning
    api.refuse.add(9.0)
    api.gate(9.0).set()
    replanner.request([("rg",)], body(9.0))
    assert replanner.wait_idle(WAIT_S)
    api.gate(3.0).set()
    replanner.request([("rg",)], body(3.0))
    assert replanner.wait_idle(WAIT_S)
    (_, _, refusal), (_, _, valid) = drawn
    assert isinstance(refusal, ApiError) and refusal.status == 422 and '"bow"' in refusal.message
    assert valid == 3.0


def test_lanes_are_the_planner_families_in_the_order_checked():
    families = {"wrn": "wavefront_descent", "tcmr": "wavefront_descent", "astar_c": "astar", "astar_rr": "astar",
                "rg": "route_graph"}
    assert lanes(["wrn", "astar_c", "rg", "tcmr", "astar_rr"], families) == [
        ("wrn", "tcmr"), ("astar_c", "astar_rr"), ("rg",)]
    assert lanes(["new_one"], families) == [("new_one",)]  # a planner of no known family plans alone


@pytest.mark.parametrize("theta", [0.0, 37.5, 90.0, 179.0, 270.0, 359.5])
def test_a_handles_turn_about_z_is_the_poses_theta(theta):
    x, y, turned = pose_of((3.0, 4.0, 0.05), rotation_about_z(theta))
    assert (x, y) == (3.0, 4.0)
    assert math.isclose(turned, theta, abs_tol=1e-6)
