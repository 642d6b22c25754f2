"""The workbench in a real browser against a real API process.

One page (like a student's session): open an environment from the gallery, draw and save
an obstacle, inspect θ-layers, compare planners, see the API refuse a bad polygon, survive
an API restart. Each test uploads a room of its own and opens it from the gallery (which
resets the tab), so that the tests run alone or in any order; the module has an API of its
own (the gallery lists the oldest environments; the restart stops it). Each step writes a
screenshot to out/screenshots/.
"""

from __future__ import annotations

import re

import pytest

from ._page import (OPEN_TIMEOUT_S, canvas_png, changed_fraction, choose, click_world, open_from_gallery, open_page, open_tab,
                    plan_in_tab, session_of, set_slider, settle, unique, url_query, wait_for_camera, wait_until)
from .conftest import stack

pytestmark = pytest.mark.e2e

ROOM = {
    "name": "e2e-room",
    "units": "m",
    "bounds": [0, 0, 100, 60],
    "obstacles": [
        {"id": "wall-north", "polygon": [[0, 38], [40, 38], [40, 60], [0, 60]]},
        {"id": "pillar", "polygon": [[62, 8], [72, 8], [72, 22], [62, 22]]},
    ],
    "robot": {"kind": "polygon", "footprint": [[-6, -3], [6, -3], [6, 3], [-6, 3]], "margin": 1.0},
    "start": [12, 12, 0],
    "goal": [88, 48, 90],
    "grid": {"resolution": 1.0, "theta_steps": 36},
}
DRAWN = [[44, 16], [52, 16], [52, 24], [44, 24]]
BOW_TIE = [[20, 20], [30, 30], [30, 20], [20, 30]]

api, client, workbench = stack("planlab-e2e-workbench-")


@pytest.fixture(scope="module")
def tab(browser, workbench, client):
    """One page and its server-side session, opened without ?env= on the gallery's first environment."""
    client.upload_environment({**ROOM, "name": "e2e-first"})
    known = set(workbench.sessions)
    page = open_page(browser, workbench.url)
    session = session_of(workbench, known)
    wait_until(lambda: session.draft is not None, OPEN_TIMEOUT_S, message="the tab to open an environment")
    yield page, session
    page.close()


@pytest.fixture
def room(tab, client):
    """A fresh copy of the room (revision 1, two obstacles), open in the tab."""
    page, session = tab
    stored = client.upload_environment({**ROOM, "name": unique("e2e-room")})
    open_from_gallery(page, session, stored)
    wait_until(lambda: session.view.shown["obstacles"] == 2, 30, message="the room drawn")
    return stored


def test_open_environment_from_gallery(tab, client, screenshots):
    page, session = tab
    settle(session)  # no gallery refresh of an earlier test still queued: only the click below rebuilds it
    stored = client.upload_environment({**ROOM, "name": unique("e2e-room")})
    assert session.draft.env_id != stored["id"]
    open_tab(page, "Environments")
    page.get_by_role("button", name="Refresh gallery").click()
    page.get_by_role("button", name=f"Open {stored['name']}", exact=True).click()  # in the gallery once it is rebuilt
    wait_until(lambda: session.draft is not None and session.draft.env_id == stored["id"]
               and session.view.shown["obstacles"] == 2, 30, message="the room to open")
    wait_until(lambda: f"env={stored['id']}" in url_query(page), 10, message="the shareable URL")
    page.get_by_text(stored["name"], exact=True).first.wait_for()
    page.screenshot(path=str(screenshots / "01-gallery.png"))


def test_a_shared_url_opens_its_environment_in_an_independent_tab(tab, browser, workbench, client):
    _, first = tab
    before = first.draft.env_id  # whatever the first tab shows
    other = client.upload_environment({**ROOM, "name": unique("e2e-other"), "obstacles": ROOM["obstacles"][:1]})
    known = set(workbench.sessions)
    page = open_page(browser, f"{workbench.url}/?env={other['id']}")
    try:
        session = session_of(workbench, known)
        wait_until(lambda: session.draft is not None and session.draft.env_id == other["id"]
                   and session.view.shown["obstacles"] == 1, OPEN_TIMEOUT_S, message="the shared environment to open")
        wait_until(lambda: f"env={other['id']}" in url_query(page), 30, message="the shared URL kept")
        assert first.draft.env_id == before  # the first tab is untouched
    finally:
        page.close()


def test_draw_an_obstacle_by_clicks_and_save_a_new_revision(tab, room, client, screenshots):
    page, session = tab
    open_tab(page, "Draw")
    choose(page, "Mode", "Draw obstacle")
    wait_until(lambda: session.gui_mode.value == "Draw obstacle", 30, message="draw mode")
    wait_for_camera(session, (50, 30, 0))
    for x, y in DRAWN:
        click_world(page, session, x, y)
    wait_until(lambda: len(session.pending) == 4, 10, message="four vertices")
    assert [[round(v) for v in p] for p in session.pending] == DRAWN  # snapped to the 1 m grid
    click_world(page, session, *DRAWN[0])  # clicking the first vertex closes the polygon
    wait_until(lambda: len(session.draft.obstacles) == 3 and not session.pending, 10, message="the polygon to close")
    page.screenshot(path=str(screenshots / "02-draw.png"))
    page.get_by_role("button", name="Save").click()
    wait_until(lambda: client.get_environment(room["id"])["revision"] == 2, 15, message="revision 2 in the API")
    stored = client.get_environment(room["id"])["environment"]
    assert [[round(v) for v in p] for p in stored["obstacles"][-1]["polygon"]] == DRAWN
    wait_until(lambda: not session.draft.dirty and session.draft.revision == 2, 10, message="a clean draft")


def test_theta_slider_changes_the_layer_shown(tab, room, client, screenshots):
    page, session = tab
    open_tab(page, "C-space")
    wait_until(lambda: session.view.shown["layer"] == 0 and session.view.shown.get("layer_of") == (room["id"], 1), 60,
               message="layer 0 of the room")
    page.wait_for_timeout(800)
    before_image, before = canvas_png(page), dict(session.view.shown)
    set_slider(page, "θ layer", 9)  # 90° with 36 layers
    wait_until(lambda: session.view.shown["layer"] == 9, 30, message="layer 9 to be drawn")
    page.wait_for_timeout(800)
    after_image, after = canvas_png(page), dict(session.view.shown)
    assert after["theta_deg"] == pytest.approx(90.0)
    api_layer = client.cspace_layer(room["id"], 9, resolution=1.0, theta_steps=36)
    assert after["layer_cells"] == sum(length for row in api_layer["rows"] for _, length in row)
    assert after["layer_cells"] != before["layer_cells"]
    assert changed_fraction(before_image, after_image) > 0.002, "the canvas did not change with the layer"
    page.get_by_text(re.compile(r"Layer 9 of 36: θ = 90.0°")).wait_for()
    after_image.save(screenshots / "03-cspace-layer.png")


def test_compare_three_planners(tab, room, screenshots):
    page, session = tab
    open_tab(page, "Compare")
    plan_in_tab(page, session, ("astar_c", "astar_rr", "rg"))
    table = page.locator("table").filter(has_text="verified")
    table.wait_for()
    for planner in ("astar_c", "astar_rr", "rg"):
        row = table.locator("tr", has=page.get_by_role("cell", name=planner, exact=True))
        assert row.count() == 1 and "✓" in row.inner_text(), f"{planner} is not listed as verified"
    shown = session.view.shown["paths"]
    assert set(shown) == {"astar_c", "astar_rr", "rg"} and all(p["points"] > 1 and p["visible"] for p in shown.values())
    page.get_by_label("show astar_c", exact=True).uncheck()
    wait_until(lambda: not session.view.shown["paths"]["astar_c"]["visible"], 10, message="astar_c hidden")
    page.wait_for_timeout(800)
    page.screenshot(path=str(screenshots / "04-compare.png"))


def test_bad_polygon_shows_the_api_error_and_keeps_the_drawing(tab, room, client, screenshots):
    page, session = tab
    open_tab(page, "Draw")
    choose(page, "Mode", "Draw obstacle")
    wait_until(lambda: session.gui_mode.value == "Draw obstacle", 30, message="draw mode")
    wait_for_camera(session, (50, 30, 0))
    for x, y in BOW_TIE:
        click_world(page, session, x, y)
    wait_until(lambda: len(session.pending) == 4, 10, message="four vertices")
    page.get_by_role("button", name="Finish polygon").click()
    wait_until(lambda: len(session.draft.obstacles) == 3, 10, message="the bow-tie obstacle")
    page.get_by_role("button", name="Save").click()
    page.get_by_text(re.compile("self-intersect", re.I)).first.wait_for(timeout=15_000)
    page.wait_for_timeout(700)  # let the notification finish sliding in
    page.screenshot(path=str(screenshots / "05-api-error.png"))
    assert client.get_environment(room["id"])["revision"] == 1  # nothing partial was written
    assert len(session.draft.obstacles) == 3 and session.draft.dirty  # the drawing is kept
    page.get_by_role("button", name="Undo").click()
    wait_until(lambda: len(session.draft.obstacles) == 2 and not session.draft.dirty, 10, message="undo")


def test_recovers_after_an_api_restart(tab, api, room, screenshots):
    page, session = tab
    api.stop()  # the module's own API: no other module's tab sees it go
    try:
        page.get_by_text("reconnecting…").first.wait_for(timeout=20_000)
        page.screenshot(path=str(screenshots / "06-reconnecting.png"))
    finally:
        api.start()
    page.get_by_text("Reconnected").first.wait_for(timeout=30_000)
    wait_until(lambda: session.api_up, 10, message="the session to see the API")
    open_tab(page, "C-space")
    set_slider(page, "θ layer", 18)
    wait_until(lambda: session.view.shown["layer"] == 18, 30, message="a layer after the restart")
    assert session.draft.env_id == room["id"] and session.draft.revision == 1
