"""Helpers to drive the workbench page: camera projection for canvas clicks, sliders, screenshots."""

from __future__ import annotations

import io
import json
import re
import time
import uuid
from pathlib import Path

import numpy as np
from PIL import Image, ImageChops


def wait_until(predicate, timeout: float = 30.0, interval: float = 0.1, message: str = "condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {message}")


#: How long a locator waits for the page (software WebGL on a busy machine can lag the server by seconds).
PAGE_TIMEOUT_MS = 60_000


def open_page(browser, url: str):
    page = browser.new_page()
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    page.goto(url)
    page.get_by_text("Connected", exact=True).wait_for(timeout=60_000)
    return page


#: How long a new tab may take to open its environment: the page loads, viser connects the tab (after the
#: browser's first camera message), the browser answers which ``?env=`` it asks for, the planners and the
#: gallery load. Tens of seconds on a loaded machine with software WebGL.
OPEN_TIMEOUT_S = 90.0


def session_of(workbench, known: set[int] | None = None, timeout: float = OPEN_TIMEOUT_S):
    """The session of the newest tab (one that is not in ``known``: the sessions before the tab was opened,
    so that neither a tab closed earlier whose session is still being removed nor one not connected yet
    can be taken for it)."""
    known = known or set()
    return wait_until(lambda: next((s for cid, s in sorted(workbench.sessions.items(), reverse=True)
                                    if cid not in known), None), timeout, message="the tab's session")


def canvas_box(page) -> dict:
    return page.locator("canvas").first.bounding_box()


def world_to_screen(page, session, x: float, y: float, z: float = 0.0) -> tuple[float, float]:
    """Page pixel of world point (x, y, z) under the tab's current camera (OpenCV pinhole, vertical fov)."""
    camera = session.client.camera
    w, qx, qy, qz = camera.wxyz
    rotation = np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * w), 2 * (qx * qz + qy * w)],
        [2 * (qx * qy + qz * w), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * w)],
        [2 * (qx * qz - qy * w), 2 * (qy * qz + qx * w), 1 - 2 * (qx * qx + qy * qy)]])
    local = rotation.T @ (np.array([x, y, z]) - np.asarray(camera.position))
    box = canvas_box(page)
    focal = (box["height"] / 2) / np.tan(camera.fov / 2)
    return box["x"] + box["width"] / 2 + focal * local[0] / local[2], box["y"] + box["height"] / 2 + focal * local[1] / local[2]


def wait_for_camera(session, look_at, timeout: float = 15.0) -> None:
    """Wait until the browser reports the camera the workbench framed (its look-at point)."""
    wait_until(lambda: np.allclose(session.client.camera.look_at, look_at, atol=1e-3), timeout,
               message="the browser's camera to settle")
    time.sleep(0.5)


def url_query(page) -> str:
    """The page's query string, read in the page: Playwright's page.url only hears of
    history.replaceState while it is talking to the page."""
    return page.evaluate("window.location.search")


def wait_for_layer(session, timeout: float = 60.0) -> None:
    """Wait until the θ-layer on screen is the one of the tab's saved revision (the C-space is built)."""
    wait_until(lambda: session.draft is not None and session.view.shown.get("layer_of") == (session.draft.env_id, session.draft.revision),
               timeout, message="the layer of the saved revision")
    time.sleep(0.5)


def click_world(page, session, x: float, y: float) -> None:
    page.mouse.click(*world_to_screen(page, session, x, y))


def open_environment(browser, workbench, env_id: str):
    """A new tab of the workbench on ``?env=env_id``, once its session has opened that environment: (page, session)."""
    known = set(workbench.sessions)
    page = open_page(browser, f"{workbench.url}/?env={env_id}")
    session = session_of(workbench, known)
    wait_until(lambda: session.draft is not None and session.draft.env_id == env_id, OPEN_TIMEOUT_S,
               message="the environment to open")
    return page, session


def open_tab(page, name: str) -> None:
    page.get_by_role("tab", name=name).click()


def set_slider(page, label: str, value) -> None:
    """Type into the number box beside a viser slider (arrow keys would move the camera instead)."""
    slider_id = page.locator("label", has_text=re.compile(f"^{re.escape(label)}$")).first.get_attribute("for")
    box = page.locator(f'[id="{slider_id}"] ~ div input').first
    box.fill(str(value))
    box.press("Enter")


def canvas_png(page) -> Image.Image:
    box = canvas_box(page)
    # The control panel floats over the right of the canvas; compare only the map part.
    clip = {"x": box["x"], "y": box["y"], "width": box["width"] * 0.68, "height": box["height"]}
    return Image.open(io.BytesIO(page.screenshot(clip=clip))).convert("RGB")


def changed_fraction(a: Image.Image, b: Image.Image, threshold: int = 40) -> float:
    difference = np.asarray(ImageChops.difference(a, b)).max(axis=2)
    return float((difference > threshold).mean())


def gui_row_inputs(page, label: str):
    """The inputs of the GUI row labelled ``label`` (a vector input has one box per component)."""
    label_node = page.locator("label", has_text=re.compile(f"^{re.escape(label)}$")).first
    return label_node.locator("xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]").locator("input")


def set_vector(page, label: str, values) -> None:
    boxes = gui_row_inputs(page, label)
    for index, value in enumerate(values):
        box = boxes.nth(index)
        box.fill(str(value))
        box.press("Enter")


def choose(page, label: str, option: str) -> None:
    """Pick ``option`` in the GUI dropdown ``label``."""
    page.get_by_role("combobox", name=label).click()
    page.get_by_role("option", name=option, exact=True).click()


def drag(page, start: tuple[float, float], end: tuple[float, float], steps: int = 12) -> None:
    """Press at ``start``, move to ``end`` in small steps (the gizmo follows pointer moves), release."""
    page.mouse.move(*start)
    page.mouse.down()
    for step in range(1, steps + 1):
        page.mouse.move(start[0] + (end[0] - start[0]) * step / steps, start[1] + (end[1] - start[1]) * step / steps)
        page.wait_for_timeout(40)
    page.mouse.up()


def set_number(page, label: str, value) -> None:
    set_vector(page, label, [value])


def set_text(page, label: str, value: str) -> None:
    """Type into a GUI text input (its label's ``for`` does not name the input, so find it by row)."""
    box = gui_row_inputs(page, label).first
    box.fill(value)
    box.press("Enter")


def check_only(page, session, planners) -> None:
    """Check exactly ``planners`` in the Compare tab's planner list (the tab opens with the paper's seven)."""
    def boxes():
        with session.lock:  # the list is built under the tab's lock: never read it half-built
            return list(session._planner_boxes.items())

    for planner_id, box in wait_until(boxes, 30, message="the planner list"):
        if box.value != (planner_id in planners):  # (the page's state, as the tab last heard it)
            page.get_by_label(planner_id, exact=True).set_checked(planner_id in planners)
    wait_until(lambda: sorted(session._checked_planners()) == sorted(planners), 30, message=f"only {planners} checked")


def unique(name: str) -> str:
    """``name`` with a random suffix: the test's own environment, which no other test (or earlier run) opens."""
    return f"{name}-{uuid.uuid4().hex[:8]}"


def open_folder(page, title: str, inside) -> None:
    """Expand the GUI folder ``title`` unless it is already open (a click on its title toggles it): ``inside``
    is a locator of something in it. The folder's tab must be the one shown."""
    page.get_by_text(title, exact=True).wait_for()
    if not inside.is_visible():
        page.get_by_text(title, exact=True).click()
    inside.wait_for()


def _new_draft(session, previous, predicate, what: str):
    def ready():
        draft = session.draft
        return draft if draft is not None and draft is not previous and draft.env_id and predicate(draft) else None
    return wait_until(ready, OPEN_TIMEOUT_S, message=what)


def upload_in_tab(page, session, document: dict, folder: Path):
    """Store a fresh copy of ``document`` (give it a unique name) with the tab's upload button, which opens it
    in the tab with everything reset (results, selection, layer): the tab's new draft."""
    open_tab(page, "Environments")
    path = folder / f"{document['name']}.json"
    path.write_text(json.dumps(document))
    previous = session.draft
    with page.expect_file_chooser() as chooser:
        page.get_by_role("button", name="Upload .json / .geojson").click()
    chooser.value.set_files(str(path))
    return _new_draft(session, previous, lambda d: d.environment.get("name") == document["name"],
                      f"the upload of {document['name']} to open")


def settle(session, timeout: float = 60.0) -> None:
    """Wait until the tab has done every environment operation queued so far (open, save, gallery refresh, ...):
    they run one at a time, in order, on the tab's ops thread."""
    session._ops.submit(lambda: None).result(timeout)


def refresh_gallery(session, timeout: float = 60.0) -> None:
    """Rebuild the tab's gallery from the API (as its Refresh button does) and wait until it is rebuilt with nothing
    else queued: a click on a gallery button is lost when a rebuild removes the button first."""
    session._ops.submit(session._refresh_gallery_guarded).result(timeout)


def open_from_gallery(page, session, stored: dict):
    """Open a stored environment (an API answer: id, name, revision) with its gallery button: the tab's new draft.
    The gallery lists the oldest environments only: a module that relies on it has an API of its own."""
    open_tab(page, "Environments")
    previous = session.draft
    refresh_gallery(session)
    page.get_by_role("button", name=f"Open {stored['name']}", exact=True).click()
    return _new_draft(session, previous, lambda d: d.env_id == stored["id"] and d.revision == stored["revision"]
                      and not d.dirty, f"{stored['name']} to open from the gallery")


def new_job(session, before: set[str], timeout: float = 30.0) -> str:
    """The id of the job the tab follows that is not in ``before`` (the tab's jobs before the click)."""
    return wait_until(lambda: next((job for job in session.job_updates if job not in before), None), timeout,
                      message="the tab to follow a new job")


def job_ended(session, job_id: str, status: str, timeout: float = 60.0) -> list[dict]:
    """Wait until the tab has seen job ``job_id`` end; it must have ended ``status``: every update the tab showed."""
    wait_until(lambda: any(u["status"] in ("succeeded", "failed", "cancelled") for u in session.job_updates[job_id]),
               timeout, message=f"job {job_id} to end")
    updates = session.job_updates[job_id]
    assert updates[-1]["status"] == status, updates
    return updates


def plan_in_tab(page, session, planners, timeout: float = 120.0) -> dict:
    """Click Plan with exactly ``planners`` checked (the Compare tab shown) and wait for that job's result on the tab."""
    wait_until(lambda: session.job_id is None, timeout, message="the tab's previous plan to end")
    check_only(page, session, planners)
    before = set(session.job_updates)
    page.get_by_role("button", name="Plan").click()
    job_id = new_job(session, before)
    job_ended(session, job_id, "succeeded", timeout)
    return wait_until(lambda: (r := session.result) is not None and {e["planner"] for e in r["results"]} == set(planners)
                      and session.job_id is None and r, timeout, message="the plan result on the tab")
