"""The Compare tab's planner choice and metrics table in a real browser, against the real API process.

A tab opens with the paper's seven heuristics checked and keeps its own choice; Plan with
nothing checked says why; each row of the metrics table carries the colour its path has
on the map.
"""

from __future__ import annotations

import re

import pytest

from planlab_workbench._compare import DEFAULT_PLANNERS

from ._page import check_only, open_environment, open_tab, plan_in_tab, wait_until
from .test_workbench import ROOM

pytestmark = pytest.mark.e2e

COMPARED = {**ROOM, "name": "e2e-compare", "grid": {"resolution": 2.0, "theta_steps": 24}}


@pytest.fixture(scope="module")
def compared(client):
    return client.upload_environment(COMPARED)


@pytest.fixture(scope="module")
def tab(browser, workbench, compared):
    """A tab the tests below share: each first checks the planners it needs (nothing else of the tab changes)."""
    page, session = open_environment(browser, workbench, compared["id"])
    yield page, session
    page.close()


def _checked_in_browser(page, session) -> set[str]:
    with session.lock:  # the list is built under the tab's lock: never read it half-built
        planners = list(session._planner_boxes)
    return {planner for planner in planners if page.get_by_label(planner, exact=True).is_checked()}


def test_a_tab_opens_with_the_papers_seven_checked_and_keeps_its_choice(tab, browser, workbench, compared):
    page, session = tab
    open_tab(page, "Compare")
    check_only(page, session, DEFAULT_PLANNERS)  # as the tab opened (an earlier test may have checked others)
    assert _checked_in_browser(page, session) == set(DEFAULT_PLANNERS)

    page.get_by_label("wrn", exact=True).uncheck()
    wait_until(lambda: "wrn" not in session._checked_planners(), 30, message="wrn unchecked")
    # The planner list is rebuilt when the API answers a different one (e.g. after an upgrade): the tab's
    # choice survives it.
    session.planners = []
    session._load_planners()
    wait_until(lambda: not page.get_by_label("wrn", exact=True).is_checked(), 30, message="the rebuilt list")
    assert _checked_in_browser(page, session) == set(DEFAULT_PLANNERS) - {"wrn"}

    # A new tab opens with the seven checked: it has its own choice.
    other_page, other = open_environment(browser, workbench, compared["id"])  # (its planner list is loaded first)
    try:
        open_tab(other_page, "Compare")
        assert _checked_in_browser(other_page, other) == set(DEFAULT_PLANNERS)
    finally:
        other_page.close()
    assert "wrn" not in session._checked_planners()


def test_plan_with_no_planner_checked_says_why(tab, screenshots):
    page, session = tab
    open_tab(page, "Compare")
    wait_until(lambda: session.job_id is None, 120, message="no plan running on the tab")  # (one would refuse a new Plan)
    check_only(page, session, ())
    before = set(session.job_updates)
    page.get_by_role("button", name="Plan").click()
    page.get_by_role("alert").filter(has_text=re.compile("Nothing to plan.*No planner is checked")).wait_for()
    page.wait_for_timeout(700)  # the notification slides in
    page.screenshot(path=str(screenshots / "30-plan-nothing-checked.png"))
    assert set(session.job_updates) == before and session.job_id is None  # nothing was submitted


def test_each_metrics_row_has_the_colour_of_its_path(tab, screenshots):
    page, session = tab
    planners = ("wpn", "astar_rr", "tcmr")
    open_tab(page, "Compare")
    plan_in_tab(page, session, planners)
    table = page.locator("table").filter(has_text="verified")
    table.wait_for()
    colours = {}
    for planner in planners:
        row = table.locator("tr", has=page.get_by_role("cell", name=planner, exact=True))
        assert row.count() == 1, f"no row of its own for {planner}"
        chip = row.locator(f'.planlab-swatch[data-planner="{planner}"]')
        shown = chip.evaluate("node => getComputedStyle(node).backgroundColor")
        drawn = session.view.node(f"/paths/{planner}/line").colors.reshape(-1, 3)[0]
        assert shown == "rgb({}, {}, {})".format(*drawn), f"{planner}: row {shown}, path {tuple(drawn)}"
        colours[planner] = shown
    assert len(set(colours.values())) == len(planners)  # one colour per planner
    page.wait_for_timeout(800)
    page.screenshot(path=str(screenshots / "31-compare-colours.png"))
