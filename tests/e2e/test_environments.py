"""Managing environments in a real browser: create, upload, duplicate, rename, drag, present, delete.

One page against an API of the module's own (the gallery lists the oldest environments,
so its buttons depend on what else the API holds). Each test that works on an existing
environment uploads one of its own and opens it from the gallery, so that the tests run
alone or in any order; every step is checked in the API (what a script would see) and in
the tab's server-side state, and writes a screenshot to out/screenshots/.
"""

from __future__ import annotations

import json

import pytest
from shapely.geometry import Polygon

from planlab.client import ApiError

from ._page import (OPEN_TIMEOUT_S, canvas_png, changed_fraction, choose, click_world, drag, open_folder, open_from_gallery,
                    open_page, open_tab, session_of, set_text, set_vector, url_query, wait_for_camera, wait_for_layer,
                    wait_until, world_to_screen)
from .conftest import stack
from .test_workbench import ROOM

pytestmark = pytest.mark.e2e

UPLOADED = {**ROOM, "name": "e2e-uploaded"}
GEOJSON = {
    "type": "FeatureCollection",
    "properties": {"name": "e2e-geojson"},
    "features": [
        {"type": "Feature", "id": "block", "properties": {},
         "geometry": {"type": "Polygon", "coordinates": [[[10, 10], [30, 10], [30, 25], [10, 25], [10, 10]]]}},
        {"type": "Feature", "id": "ell", "properties": {},
         "geometry": {"type": "Polygon", "coordinates": [[[40, 0], [60, 0], [60, 8], [48, 8], [48, 20], [40, 20], [40, 0]]]}},
    ],
}


api, client, workbench = stack("planlab-e2e-environments-")
START = "e2e-envs-start"  # the module's first environment: no test changes or deletes it


@pytest.fixture(scope="module")
def tab(browser, workbench, client):
    known = set(workbench.sessions)
    start = client.upload_environment({**ROOM, "name": START})
    page = open_page(browser, f"{workbench.url}/?env={start['id']}")
    session = session_of(workbench, known)
    wait_until(lambda: session.draft is not None and session.draft.env_id == start["id"], OPEN_TIMEOUT_S,
               message="the start environment to open")
    yield page, session
    page.close()


def _own(page, session, client, name: str, **changes) -> dict:
    """A fresh copy of the room named ``name`` (unique), opened from the gallery: the API's answer."""
    stored = client.upload_environment({**ROOM, "name": name, **changes})
    open_from_gallery(page, session, stored)
    return stored


def _opened(session, predicate, what: str):
    """The tab's draft once it is a stored environment that satisfies ``predicate``."""
    def ready():
        draft = session.draft
        return draft if draft is not None and draft.env_id and predicate(draft) else None
    return wait_until(ready, 30, message=what)


def test_create_an_environment_from_name_and_bounds(tab, client, screenshots):
    page, session = tab
    open_tab(page, "Environments")
    open_folder(page, "New", page.get_by_role("button", name="Create", exact=True))
    set_text(page, "New name", "e2e-created")
    set_vector(page, "Origin (x, y)", (10, 5))
    set_vector(page, "Size (w, h)", (80, 40))
    wait_until(lambda: session.gui_new_name.value == "e2e-created" and tuple(session.gui_new_size.value) == (80, 40)
               and tuple(session.gui_new_origin.value) == (10, 5), 30, message="the new environment's inputs")
    previous = session.draft.env_id
    page.get_by_role("button", name="Create", exact=True).click()
    draft = _opened(session, lambda d: d.env_id != previous, "the created environment to open")
    stored = client.get_environment(draft.env_id)
    assert stored["name"] == "e2e-created" and stored["revision"] == 1
    assert stored["environment"]["bounds"] == [10, 5, 90, 45]
    assert stored["environment"]["obstacles"] == []
    wait_until(lambda: f"env={draft.env_id}" in url_query(page), 30, message="the shareable URL")
    page.get_by_role("button", name="Open e2e-created", exact=True).wait_for()
    page.screenshot(path=str(screenshots / "10-create.png"))


@pytest.mark.parametrize("filename, document, obstacles", [
    ("room.json", UPLOADED, ROOM["obstacles"]),
    ("blocks.geojson", GEOJSON, [{"id": "block", "polygon": [[10, 10], [30, 10], [30, 25], [10, 25]]},
                                 {"id": "ell", "polygon": [[40, 0], [60, 0], [60, 8], [48, 8], [48, 20], [40, 20]]}]),
])
def test_upload_a_file_with_the_upload_button(tab, client, tmp_path, screenshots, filename, document, obstacles):
    page, session = tab
    open_tab(page, "Environments")
    path = tmp_path / filename
    path.write_text(json.dumps(document))
    previous = session.draft.env_id
    with page.expect_file_chooser() as chooser:
        page.get_by_role("button", name="Upload .json / .geojson").click()
    chooser.value.set_files(str(path))
    name = document.get("name") or document["properties"]["name"]
    draft = _opened(session, lambda d: d.env_id != previous and d.environment.get("name") == name,
                    f"the uploaded {filename} to open")
    stored = client.get_environment(draft.env_id)["environment"]
    assert [o["id"] for o in stored["obstacles"]] == [o["id"] for o in obstacles]
    for got, expected in zip(stored["obstacles"], obstacles):
        assert Polygon(got["polygon"]).equals(Polygon(expected["polygon"])), got
    wait_until(lambda: session.view.shown["obstacles"] == len(obstacles), 30, message="the obstacles drawn")
    page.get_by_text("Uploaded", exact=True).first.wait_for()
    page.get_by_role("button", name=f"Open {name}", exact=True).wait_for()
    page.screenshot(path=str(screenshots / f"11-upload-{path.suffix[1:]}.png"))


def test_duplicate_stores_a_copy_and_opens_it(tab, client):
    page, session = tab
    original = _own(page, session, client, "e2e-duplicated")["id"]
    page.get_by_role("button", name="Duplicate", exact=True).click()
    copy_id = _opened(session, lambda d: d.env_id != original, "the copy to open").env_id
    copy, source = client.get_environment(copy_id), client.get_environment(original)
    assert copy["name"] == "e2e-duplicated-copy" and copy["revision"] == 1
    assert copy["environment"]["obstacles"] == source["environment"]["obstacles"]
    assert source["name"] == "e2e-duplicated" and source["revision"] == 1  # the original is untouched
    page.get_by_role("button", name="Open e2e-duplicated-copy", exact=True).wait_for()


def test_rename_writes_a_new_revision(tab, client, screenshots):
    page, session = tab
    env_id = _own(page, session, client, "e2e-to-rename")["id"]
    set_text(page, "Name", "e2e-renamed")
    wait_until(lambda: session.gui_name.value == "e2e-renamed", 30, message="the name input")
    page.get_by_role("button", name="Rename", exact=True).click()
    wait_until(lambda: client.get_environment(env_id)["revision"] == 2, 30, message="revision 2 in the API")
    stored = client.get_environment(env_id)
    assert stored["name"] == "e2e-renamed" and stored["environment"]["name"] == "e2e-renamed"
    page.get_by_role("button", name="Open e2e-renamed", exact=True).wait_for()
    assert page.get_by_role("button", name="Open e2e-to-rename", exact=True).count() == 0
    page.screenshot(path=str(screenshots / "12-rename.png"))


def test_drag_an_obstacle_with_its_handle_and_save(tab, client, screenshots):
    page, session = tab
    env_id = _own(page, session, client, "e2e-dragged")["id"]  # ROOM's obstacles: the pillar is [62..72] x [8..22]
    open_tab(page, "Draw")
    wait_for_camera(session, (50, 30, 0))
    choose(page, "Mode", "Select")
    wait_until(lambda: session.gui_mode.value == "Select", 30, message="select mode")
    click_world(page, session, 67, 15)
    wait_until(lambda: session.selected == 1 and session.view.shown["selected"] == 1, 30, message="the pillar selected")
    wait_for_layer(session)  # so that only the move changes the canvas below
    before = canvas_png(page)
    # Grab the handle's x arrow (it runs from the pillar's centre along +x) and pull it 10 m to the right.
    drag(page, world_to_screen(page, session, 67 + 5, 15, 0.05), world_to_screen(page, session, 67 + 15, 15, 0.05))
    moved = [[72.0, 8.0], [82.0, 8.0], [82.0, 22.0], [72.0, 22.0]]
    wait_until(lambda: session.draft.obstacles[1]["polygon"] == moved, 30, message="the pillar moved by 10 m")
    assert session.draft.dirty and session.view.shown["obstacles"] == 2
    page.wait_for_timeout(800)
    assert changed_fraction(before, canvas_png(page)) > 0.002, "the canvas did not show the move"
    page.screenshot(path=str(screenshots / "13-drag.png"))
    page.get_by_role("button", name="Save").click()
    wait_until(lambda: client.get_environment(env_id)["revision"] == 2, 30, message="revision 2 in the API")
    stored = client.get_environment(env_id)["environment"]
    assert stored["obstacles"][1]["id"] == "pillar" and stored["obstacles"][1]["polygon"] == moved
    assert stored["obstacles"][0] == ROOM["obstacles"][0]


def test_present_mode_enlarges_labels_and_lines(tab, client, screenshots):
    page, session = tab
    _own(page, session, client, "e2e-presented")
    view = session.view
    if session.gui_present.value:  # whatever an earlier test left: start from the normal view
        page.get_by_label("Present", exact=True).uncheck()
        wait_until(lambda: not session.gui_present.value, 30, message="present mode off")
    wait_until(lambda: view.node("/map/start/label") is not None, 30, message="the start label")
    wait_for_layer(session)
    normal = {"label": view.node("/map/start/label").font_screen_scale, "bounds": view.node("/map/bounds").thickness,
              "outline": view.node("/map/start/outline").thickness}
    before = canvas_png(page)
    page.get_by_label("Present", exact=True).check()
    wait_until(lambda: view.node("/map/start/label").font_screen_scale == pytest.approx(2 * normal["label"]), 30,
               message="labels twice as large")
    assert view.node("/map/bounds").thickness == pytest.approx(2.5 * normal["bounds"])
    assert view.node("/map/start/outline").thickness == pytest.approx(2.5 * normal["outline"])
    assert view.node("/map/obstacle_outlines").thickness == pytest.approx(2.5 * 1.5)
    page.wait_for_timeout(800)
    after = canvas_png(page)
    assert changed_fraction(before, after) > 0.001, "the canvas did not change in present mode"
    page.screenshot(path=str(screenshots / "14-present.png"))
    page.get_by_label("Present", exact=True).uncheck()
    wait_until(lambda: view.node("/map/start/label").font_screen_scale == pytest.approx(normal["label"]), 30,
               message="labels back to normal")
    assert view.node("/map/bounds").thickness == pytest.approx(normal["bounds"])


def test_delete_removes_the_environment(tab, client, screenshots):
    page, session = tab
    env_id = _own(page, session, client, "e2e-deleted")["id"]
    page.get_by_role("button", name="Delete environment").click()
    with pytest.raises(ApiError) as missing:
        wait_until(lambda: client.get_environment(env_id) and False, 30, 0.3, "the deletion")
    assert missing.value.status == 404
    _opened(session, lambda d: d.env_id != env_id, "another environment to open")
    page.get_by_role("button", name=f"Open {START}", exact=True).wait_for()
    assert page.get_by_role("button", name="Open e2e-deleted", exact=True).count() == 0
    assert env_id not in {item["id"] for item in client.list_environments(limit=500)["items"]}
    page.screenshot(path=str(screenshots / "15-delete.png"))
