"""Live re-planning in a real browser: drag the goal handle with the mouse, the paths follow.

The checked planners re-plan while the handle moves (several requests, numbered in
order) and once more for the released pose; the metrics table shows the new answers and
every drawn path ends exactly at the new goal. A goal dragged into an obstacle gets the
API's 422 next to the handle, naming the obstacle, and the last valid paths stay, greyed.
Each test uploads an environment of its own through the tab (which resets the tab's draft,
handles and results), so that the tests run alone or in any order.
"""

from __future__ import annotations

import re

import pytest

from planlab_workbench._compare import STALE_COLOUR
from planlab_workbench._handles import handle_size

from ._page import (OPEN_TIMEOUT_S, check_only, drag, open_environment, open_tab, plan_in_tab, unique, upload_in_tab,
                    wait_for_camera, wait_until, world_to_screen)
from .test_workbench import ROOM

pytestmark = pytest.mark.e2e

DRAGGED = {**ROOM, "name": "e2e-drag", "goal": [88, 48, 0], "grid": {"resolution": 2.0, "theta_steps": 24}}
#: Ten metres further left the goal's box reaches over the pillar's x range [62, 72]: pulled down, it hits it.
OVER_THE_PILLAR = {**DRAGGED, "name": "e2e-drag-pillar", "goal": [78, 48, 0]}
PLANNERS = ("wpn", "tcmr", "astar_rr", "rg")


@pytest.fixture(scope="module")
def shared(browser, workbench, client):
    """The module's tab, opened on a copy of DRAGGED: (page, session, the draft it opened with)."""
    page, session = open_environment(browser, workbench, client.upload_environment(DRAGGED)["id"])
    yield page, session, session.draft
    page.close()


def _tab(shared, document: dict, folder):
    """The module's tab on a fresh copy of ``document``, the Compare tab shown with PLANNERS checked: the copy it
    opened with while nothing has touched it (no plan, no drag), else one uploaded through the tab."""
    page, session, first = shared
    draft = session.draft
    untouched = (document is DRAGGED and draft is first and not draft.dirty and session.result is None
                 and not session.view.shown["paths"] and not session.replanner.sent)
    if not untouched:
        draft = upload_in_tab(page, session, {**document, "name": unique(document["name"])}, folder)
    wait_until(lambda: session.handles.handle("goal") is not None and session.draft is draft, OPEN_TIMEOUT_S,
               message="the goal's handle")
    open_tab(page, "Compare")
    check_only(page, session, PLANNERS)
    wait_for_camera(session, (50, 30, 0))
    return page, session


def _drag_goal_along_x(page, session, metres: float) -> None:
    """Grab the goal handle's x arrow (θ = 0: along world +x) and pull it ``metres``."""
    x, y, _ = session.draft.environment["goal"]
    grab = x + 0.6 * handle_size(session.draft.environment["robot"])
    drag(page, world_to_screen(page, session, grab, y, 0.05), world_to_screen(page, session, grab + metres, y, 0.05),
         steps=16)


def _table_text(page) -> str:
    return page.locator("table").filter(has_text="verified").inner_text()


def test_dragging_the_goal_replans_and_every_path_ends_at_the_new_goal(shared, client, tmp_path, screenshots):
    page, session = _tab(shared, DRAGGED, tmp_path)
    plan_in_tab(page, session, PLANNERS)
    page.locator("table").filter(has_text="verified").wait_for()
    before_table, before_sent = _table_text(page), len(session.replanner.sent)

    _drag_goal_along_x(page, session, -10.0)
    wait_until(lambda: not session.handles.dragging and session.draft.environment["goal"][0] < 85, 60,
               message="the goal released to the left")
    goal = session.draft.environment["goal"]
    assert goal[1] == pytest.approx(48) and goal[2] == pytest.approx(0)  # an x arrow moves only x
    assert session.replanner.wait_idle(120)
    sent = session.replanner.sent[before_sent:]
    assert len(sent) >= 2 and sent == sorted(sent), sent  # re-planned while moving, each request numbered after the last
    final = session.replanner.last
    assert final.body["queries"] == [{"start": DRAGGED["start"], "goal": goal}]  # the released pose was planned

    wait_until(lambda: all((p := session.view.shown["paths"].get(planner)) and p["end"] == goal for planner in PLANNERS),
               60, message="every path drawn to the new goal")
    for entry in session.result["results"]:
        assert entry["found"] and entry["verified"], entry["planner"]
        assert entry["path"][0] == DRAGGED["start"] and entry["path"][-1] == goal, entry["planner"]
    assert not any(p["stale"] for p in session.view.shown["paths"].values())
    wait_until(lambda: _table_text(page) != before_table, 30, message="the metrics table to show the new answers")
    for planner in PLANNERS:
        assert page.locator("table").filter(has_text="verified").get_by_role("cell", name=planner, exact=True).count() == 1
    # What the page shows is what a script gets for the same query.
    script = client.plan(planners=list(PLANNERS), environment_id=session.draft.env_id,
                         grid=DRAGGED["grid"], queries=final.body["queries"], wait_ms=10_000)["result"]
    assert {e["planner"]: e["path"][-1] for e in script["results"]} == dict.fromkeys(PLANNERS, goal)
    page.wait_for_timeout(800)
    page.screenshot(path=str(screenshots / "40-drag-goal.png"))


def test_a_goal_dragged_into_an_obstacle_shows_why_and_greys_the_last_paths(shared, tmp_path, screenshots):
    page, session = _tab(shared, OVER_THE_PILLAR, tmp_path)
    plan_in_tab(page, session, PLANNERS)  # paths to grey, whichever poses on the way down the API answers
    # The pillar is [62, 72] x [8, 22]: pull the goal down onto it along y (the handle's y arrow).
    x, y, _ = session.draft.environment["goal"]
    grab = y + 0.6 * handle_size(session.draft.environment["robot"])
    drag(page, world_to_screen(page, session, x, grab, 0.05), world_to_screen(page, session, x, grab - (y - 15), 0.05),
         steps=16)
    wait_until(lambda: not session.handles.dragging and session.draft.environment["goal"][1] < 30, 60,
               message="the goal released over the pillar")
    assert session.replanner.wait_idle(120)
    wait_until(lambda: session.paths_stale, 30, message="the refusal")
    message = session.handles.messages["goal"]
    assert message and '"pillar"' in message, message  # the API's 422 names the obstacle
    page.get_by_text(re.compile(r"goal refused.*pillar")).first.wait_for()
    shown = session.view.shown["paths"]
    refused = session.draft.environment["goal"]
    ends = {tuple(p["end"]) for p in shown.values()}
    # The paths of the last pose the API accepted (on the way down, or the plan's) stay, greyed.
    assert set(shown) == set(PLANNERS) and len(ends) == 1 and list(ends.pop()) != refused
    assert all(p["stale"] and p["colour"] == STALE_COLOUR for p in shown.values())
    page.wait_for_timeout(800)
    page.screenshot(path=str(screenshots / "41-drag-into-obstacle.png"))
