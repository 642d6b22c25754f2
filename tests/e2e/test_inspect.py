"""The C-space inspector and the Compare tab's tools in a real browser, against real API processes.

One page on a coarse grid (2 m cells, 24 θ-layers) so that every job is small: the
C-space built as a job with progress, the wavefront colour map, the 3-D voxel stack,
the box animated along a path, the search replay and the benchmark panel. A failed
C-space build runs against an API of its own with a short job time limit. Each test on the
shared page first puts back what it uses (the file's grid, layer 0, overlays off, its own
plan), so that the tests run alone or in any order. Each step is checked in the tab's
server-side state and the API, and writes a screenshot.
"""

from __future__ import annotations

import re
from datetime import datetime

import numpy as np
import pytest

from planlab.api.routes_jobs import EVENT_POLL_S
from planlab.client import Client
from planlab_workbench import _geometry as geo

from ._page import (canvas_box, canvas_png, changed_fraction, choose, job_ended, new_job, open_environment, open_folder,
                    open_tab, plan_in_tab, set_number, set_slider, wait_for_camera, wait_for_layer, wait_until,
                    world_to_screen)
from .conftest import CLIENT_TIMEOUT_S, running_api, running_workbench
from .test_workbench import ROOM

pytestmark = pytest.mark.e2e

GRID = {"resolution": 2.0, "theta_steps": 24}
INSPECT = {**ROOM, "name": "e2e-inspect", "grid": GRID}


@pytest.fixture(scope="module")
def inspected(client):
    return client.upload_environment(INSPECT)


@pytest.fixture(scope="module")
def tab(browser, workbench, inspected):
    page, session = open_environment(browser, workbench, inspected["id"])
    open_tab(page, "C-space")
    wait_for_layer(session)
    yield page, session
    page.close()


def _build(page, session, timeout: float = 60.0) -> tuple[str, list[dict]]:
    before = set(session.job_updates)
    page.get_by_role("button", name="Build C-space").click()
    job_id = new_job(session, before)
    return job_id, job_ended(session, job_id, "succeeded", timeout)


def _set_grid(page, session, resolution: float, theta_steps: int) -> None:
    set_number(page, "Resolution", resolution)
    set_number(page, "θ steps", theta_steps)
    wait_until(lambda: session.gui_resolution.value == resolution and session.gui_theta_steps.value == theta_steps, 30,
               message=f"the grid {resolution} m x {theta_steps}")


def _reset(page, session, inspected, camera: bool = False) -> None:
    """Put back what the tests below change on the shared tab: the file's grid (built and shown: a cache hit), θ layer 0,
    no wavefront, no voxel stack; the C-space tab shown. With ``camera``, wait for the camera to look straight down
    again (for a test that compares the canvas)."""
    open_tab(page, "C-space")
    for label, handle in (("Wavefront of the goal", session.gui_wavefront), ("3-D voxel stack", session.gui_stack)):
        if handle.value:
            page.get_by_label(label, exact=True).uncheck()
            wait_until(lambda: not handle.value, 30, message=f"{label} off")
    if (session.gui_resolution.value, session.gui_theta_steps.value) != (GRID["resolution"], GRID["theta_steps"]):
        _set_grid(page, session, GRID["resolution"], GRID["theta_steps"])
        _build(page, session)  # the layer slider and the layer shown follow a build
    if session.gui_layer.value != 0:
        set_slider(page, "θ layer", 0)
    wait_until(lambda: session.gui_layer.value == 0 and session.gui_layer.max == GRID["theta_steps"] - 1
               and session.view.shown["layer"] == 0 and session.view.shown.get("layer_of") == (inspected["id"], 1)
               and session.layer is not None and session.layer["shape"] == [30, 50]
               and not session.view.shown["wavefront"] and not session.view.shown["stack_visible"], 60,
               message="layer 0 of the file's grid, without overlays")
    if camera:
        wait_for_camera(session, (50, 30, 0))


def _seconds(start: str, end: str) -> float:
    return (datetime.fromisoformat(end) - datetime.fromisoformat(start)).total_seconds()


def test_build_cspace_is_a_job_whose_progress_the_page_follows(tab, client, inspected, screenshots):
    page, session = tab
    _reset(page, session, inspected)
    # 72 x 600 x 1000 voxels: a job of a while, and a grid nothing else in the session builds on this geometry (the
    # C-space cache is the API's, shared by every module): a cache miss.
    _set_grid(page, session, 0.1, 72)
    job_id, updates = _build(page, session, timeout=180)
    job = client.job(job_id)
    assert job["kind"] == "cspace" and job["status"] == "succeeded" and job["environment_id"] == inspected["id"]
    summary = client.result(job_id)
    assert summary["grid"]["shape"] == [72, 600, 1000] and summary["cache"] == "miss"
    assert updates[-1]["progress"] == pytest.approx(1.0) and updates[-1]["message"] == job["message"]
    # The page followed the job's event stream: states in order, progress never going back, the worker's messages.
    order = {"queued": 0, "running": 1, "succeeded": 2}
    assert [order[u["status"]] for u in updates] == sorted(order[u["status"]] for u in updates), updates
    assert [u["progress"] for u in updates] == sorted(u["progress"] for u in updates), updates
    running = [u for u in updates[:-1] if u["status"] == "running"]
    assert all(0.0 <= u["progress"] < 1.0 and u["message"] for u in running), updates
    # Whether the page saw it running depends on how fast the build is (about 0.6 s on an idle machine): the stream
    # looks at the job every EVENT_POLL_S (50 ms). It must have, when the page was listening before the job ended (its first update
    # is not the end) and the job ran for ten of the stream's looks or more (its own timestamps say how long).
    ran_s = _seconds(job["started_at"], job["finished_at"])
    if updates[0]["status"] != "succeeded" and ran_s >= 10 * EVENT_POLL_S:
        assert running, (ran_s, updates)
    page.get_by_text(re.compile(r"C-space 72 × 600 × 1000 ready \(cache miss")).wait_for()
    assert session.gui_layer.max == 71
    wait_until(lambda: session.view.shown["layer"] == 0 and session.view.shown.get("layer_cells")
               and session.layer["shape"] == [600, 1000], 30, message="layer 0 of the built grid")
    page.screenshot(path=str(screenshots / "20-cspace-build.png"))

    _set_grid(page, session, GRID["resolution"], GRID["theta_steps"])  # the file's grid, built when the page opened
    job_id, updates = _build(page, session)
    assert client.result(job_id)["cache"] == "hit"
    page.get_by_text(re.compile(r"C-space 24 × 30 × 50 ready \(cache hit")).wait_for()
    assert session.gui_layer.max == 23
    wait_until(lambda: session.layer is not None and session.layer["shape"] == [30, 50], 30,
               message="layer 0 of the file's grid")


@pytest.fixture
def strict_api():
    """An API of its own whose jobs may run 0.1 s: a fine C-space build goes over it and fails."""
    with running_api("planlab-e2e-strict-", PLANLAB_JOB_TIMEOUT_S="0.1", PLANLAB_WORKERS="1") as process:
        with running_workbench(process) as bench:
            yield process, bench


def test_a_failed_cspace_build_shows_the_api_error(strict_api, browser, screenshots):
    api, bench = strict_api
    with Client(api.url, timeout=CLIENT_TIMEOUT_S) as strict:
        env = strict.upload_environment(INSPECT)
        page, session = open_environment(browser, bench, env["id"])
        try:
            open_tab(page, "C-space")
            _set_grid(page, session, 0.1, 72)  # 72 x 600 x 1000 voxels
            before = set(session.job_updates)
            page.get_by_role("button", name="Build C-space").click()
            job_id = new_job(session, before)
            job_ended(session, job_id, "failed")
            job = strict.job(job_id)
            assert job["status"] == "failed" and job["error"]["code"] == "timeout"
            page.get_by_text("C-space build failed").first.wait_for()
            page.get_by_text(re.compile(r"C-space build \(job .*\) failed: the job ran over its time limit")).wait_for()
            page.wait_for_timeout(700)
            page.screenshot(path=str(screenshots / "21-cspace-build-failed.png"))
        finally:
            page.close()


def test_wavefront_colours_the_current_layer(tab, client, inspected, screenshots):
    page, session = tab
    _reset(page, session, inspected, camera=True)
    before = canvas_png(page)
    page.get_by_label("Wavefront of the goal", exact=True).check()
    goal = tuple(INSPECT["goal"])

    def reachable(k: int) -> int:
        values = client.wavefront_layer(inspected["id"], k, goal=goal, **GRID)["values"]
        return int((np.asarray(values) >= 0).sum())

    wait_until(lambda: session.view.shown["wavefront"] and session.view.shown["wavefront_layer"] == 0, 30,
               message="the wavefront of layer 0")
    assert session.view.shown["wavefront_reachable"] == reachable(0) > 0
    page.wait_for_timeout(800)
    coloured = canvas_png(page)
    assert changed_fraction(before, coloured) > 0.02, "the colour map did not appear on the canvas"
    coloured.save(screenshots / "22-wavefront.png")
    set_slider(page, "θ layer", 6)  # 90°: another layer, another set of reachable cells; the goal's θ, so its cell is 0
    wait_until(lambda: session.view.shown["wavefront_layer"] == 6, 30, message="the wavefront of layer 6")
    assert session.view.shown["wavefront_reachable"] == reachable(6)
    _wait_until_upright(page, session, client.wavefront_layer(inspected["id"], 6, goal=goal, **GRID), before)
    canvas_png(page).save(screenshots / "22-wavefront-goal-layer.png")
    page.get_by_label("Wavefront of the goal", exact=True).uncheck()
    wait_until(lambda: not session.view.shown["wavefront"], 30, message="the wavefront hidden")


def _wait_until_upright(page, session, wavefront: dict, under) -> None:
    """The colour map is not upside down: on the goal's own layer, beside the goal (near the top of the map)
    the canvas shows the ramp's zero end, and at the mirror image of that spot (near the bottom) a farther
    colour, not the other way round. ``under`` is the canvas without the colour map.

    The spot is a free cell just below and left of the goal, clear of the goal's marker, label and handle.
    Waits (bounded) for the browser to draw the layer's image; a flipped image never passes."""
    resolution, bounds = GRID["resolution"], INSPECT["bounds"]
    near = (INSPECT["goal"][0] - 2.0, INSPECT["goal"][1] - 3.0)
    mirror = (near[0], bounds[1] + bounds[3] - near[1])
    values = np.asarray(wavefront["values"])

    def cell(point):
        return int((point[1] - bounds[1]) // resolution), int((point[0] - bounds[0]) // resolution)

    assert 0 <= values[cell(near)] <= 3 and values[cell(mirror)] >= 10, (values[cell(near)], values[cell(mirror)])
    box = canvas_box(page)

    def pixel(image, point) -> np.ndarray:
        sx, sy = world_to_screen(page, session, *point)
        px, py = int(round(sx - box["x"])), int(round(sy - box["y"]))
        return np.median(np.asarray(image, dtype=float)[py - 2:py + 3, px - 2:px + 3].reshape(-1, 3), axis=0)

    def blended(background, point) -> np.ndarray:  # the map's pixel under the colour of ``point``'s cell
        # The ramp's colour of that cell's value, from a one-row image (which no row order can turn over).
        rgba = geo.wavefront_image([[values[cell(point)], values.max()]])[0, 0].astype(float)
        return background + (rgba[:3] - background) * rgba[3] / 255.0

    problems: list[str] = []

    def upright() -> bool:
        shown_image = canvas_png(page)
        problems.clear()
        for here, there in ((near, mirror), (mirror, near)):
            background, shown = pixel(under, here), pixel(shown_image, here)
            own, other = blended(background, here), blended(background, there)
            if not np.linalg.norm(shown - own) < np.linalg.norm(shown - other):
                problems.append(f"at {here} the canvas shows {shown.round()}, nearer the colour of {there} "
                                f"({other.round()}) than its own ({own.round()})")
        return not problems

    try:
        wait_until(upright, 30, 0.5, "the colour map of the goal's layer on the canvas")
    except AssertionError:
        raise AssertionError("the wavefront is drawn upside down: " + "; ".join(problems)) from None


def test_voxel_stack_toggles_the_3d_view(tab, client, inspected, screenshots):
    page, session = tab
    _reset(page, session, inspected, camera=True)
    flat = canvas_png(page)
    page.get_by_label("3-D voxel stack", exact=True).check()
    wait_until(lambda: session.view.shown["stack_visible"], 30, message="the voxel stack")
    shown = [k for k in range(0, 24, 2)]  # 24 layers, at most 18 in the stack: every second one
    assert session.view.shown["stack_layers"] == len(shown)
    runs = sum(len(run) for k in shown for run in client.cspace_layer(inspected["id"], k, **GRID)["rows"])
    assert session.view.shown["stack_voxels"] == runs > 0
    wait_for_camera(session, (50, 30, 20))  # tilted towards the stack
    stacked = canvas_png(page)
    assert changed_fraction(flat, stacked) > 0.05, "the canvas did not show the stack"
    stacked.save(screenshots / "23-voxel-stack.png")
    page.get_by_label("3-D voxel stack", exact=True).uncheck()
    wait_until(lambda: not session.view.shown["stack_visible"], 30, message="the stack hidden")
    wait_for_camera(session, (50, 30, 0))


PLANNED = ("astar_c", "astar_rr")


@pytest.fixture
def planned(tab, inspected):
    """astar_c and astar_rr planned from the page on the file's grid, with their search recorded for the replay.
    The tests below only read the plan: one the tab still shows from an earlier test is used again."""
    page, session = tab
    _reset(page, session, inspected, camera=True)  # (the tests compare the canvas before and after)
    open_tab(page, "Compare")
    assert session.gui_record.value  # "Record search for replay" is on by default
    result = session.result
    shown = (result is not None and session.job_id is None and not session.paths_stale  # (no test here edits the map)
             and session.draft.env_id == inspected["id"] and session.draft.revision == 1 and not session.draft.dirty
             and sorted(e["planner"] for e in result["results"]) == sorted(PLANNED)
             and all(e.get("expansion") for e in result["results"] if e["planner"] == "astar_rr")
             and {k: result["grid"][k] for k in GRID} == GRID
             and not session.view.shown.get("replay_cells"))  # (a replay drawn over it stays until the next plan)
    if not shown:
        result = plan_in_tab(page, session, PLANNED)
    page.locator("table").filter(has_text="verified").wait_for()
    return {entry["planner"]: entry for entry in result["results"]}


def test_animation_moves_the_box_along_the_path(tab, planned, screenshots):
    page, session = tab
    path = planned["astar_rr"]["path"]
    open_folder(page, "Animate", page.get_by_label("Play path", exact=True))
    if session.gui_anim_play.value:
        page.get_by_label("Play path", exact=True).uncheck()
        wait_until(lambda: not session._playing_path, 30, message="the animation to stop")
    if session.gui_anim_t.value != 0:  # the time an earlier test left
        set_slider(page, "Time", 0)
        wait_until(lambda: session.gui_anim_t.value == 0, 30, message="the start of the path")
    choose(page, "Path", "astar_rr")
    wait_until(lambda: session.gui_anim_planner.value == "astar_rr", 30, message="the astar_rr path")
    wait_until(lambda: session.view.shown.get("anim_pose") is not None, 30, message="the box on the path")
    assert session.view.shown["anim_pose"] == pytest.approx(list(geo.interpolate(path, 0.0)))
    page.wait_for_timeout(600)
    at_start = canvas_png(page)
    set_slider(page, "Time", 0.5)
    middle = list(geo.interpolate(path, 0.5))
    wait_until(lambda: session.view.shown["anim_pose"] == pytest.approx(middle), 30, message="the box half-way")
    assert np.hypot(middle[0] - path[0][0], middle[1] - path[0][1]) > 10
    page.wait_for_timeout(600)
    half_way = canvas_png(page)
    assert changed_fraction(at_start, half_way) > 0.001, "the box did not move on the canvas"
    half_way.save(screenshots / "24-animate.png")
    page.get_by_label("Play path", exact=True).check()
    first = list(session.view.shown["anim_pose"])
    wait_until(lambda: session.view.shown["anim_pose"] != first, 30, message="the box to move by itself")
    page.get_by_label("Play path", exact=True).uncheck()
    wait_until(lambda: not session._playing_path, 30, message="the animation to stop")
    page.wait_for_timeout(300)
    stopped = list(session.view.shown["anim_pose"])
    page.wait_for_timeout(500)
    assert session.view.shown["anim_pose"] == stopped


def test_search_replay_draws_the_expansion_on_the_current_layer(tab, planned, screenshots):
    page, session = tab
    expansion = np.asarray(planned["astar_rr"]["expansion"])
    assert expansion.shape[1] == 3 and len(expansion) == planned["astar_rr"]["metrics"]["expanded"]
    on_layer = int((expansion[:, 0] == 0).sum())  # the start is at θ = 0: layer 0 is searched
    assert on_layer > 0 and session.gui_layer.value == 0
    open_folder(page, "Search replay", page.get_by_role("button", name="Replay search"))
    choose(page, "Replay planner", "astar_rr")
    wait_until(lambda: session.gui_replay_planner.value == "astar_rr", 30, message="astar_rr to replay")
    page.wait_for_timeout(500)
    before = canvas_png(page)
    # Every step the replay draws, recorded as it is drawn (a poll could miss the steps in between on a busy machine).
    drawn: list[int] = []
    draw_expansion = session.view.draw_expansion

    def recorded(cells, *args, **kwargs):
        drawn.append(len(cells))
        return draw_expansion(cells, *args, **kwargs)

    session.view.draw_expansion = recorded
    try:
        page.get_by_role("button", name="Replay search").click()
        wait_until(lambda: session.view.shown["replay_cells"] == on_layer and drawn and drawn[-1] == on_layer, 30,
                   message="every expansion on layer 0")
    finally:
        del session.view.draw_expansion  # the method again
    assert any(0 < count < on_layer for count in drawn), drawn  # drawn step by step, growing
    assert drawn == sorted(drawn), drawn
    page.get_by_text(f"astar_rr: {on_layer} of {on_layer} expansions on layer 0 ({len(expansion)} in all)").wait_for()
    page.wait_for_timeout(600)
    replayed = canvas_png(page)
    assert changed_fraction(before, replayed) > 0.005, "the replayed cells do not show on the canvas"
    replayed.save(screenshots / "25-search-replay.png")


def test_benchmark_panel_shows_tables_and_box_plots(tab, client, inspected, screenshots):
    page, session = tab
    _reset(page, session, inspected)  # the benchmark runs on the tab's grid
    open_tab(page, "Compare")
    open_folder(page, "Benchmark", page.get_by_role("button", name="Run benchmark"))
    set_number(page, "Queries", "2")
    wait_until(lambda: session.gui_bench_queries.value == 2, 30, message="two queries")
    before = set(session.job_updates)
    page.get_by_role("button", name="Run benchmark").click()
    job_id = new_job(session, before)
    job_ended(session, job_id, "succeeded", timeout=180)
    job = client.job(job_id)
    assert job["kind"] == "benchmark" and job["environment_id"] == inspected["id"]
    report = client.result(job_id)
    planners = list(report["tables"]["reconfigurations"])
    assert len(planners) >= 3
    page.get_by_text("Table 1 — reconfigurations").wait_for()
    page.get_by_text("Table 2 — time (ms)").wait_for()
    tables = page.locator("table").filter(has_text="std")
    assert tables.count() == 2
    for planner in planners:
        assert tables.first.locator("tr", has=page.get_by_role("cell", name=planner, exact=True)).count() == 1
        mean = report["tables"]["reconfigurations"][planner]["mean"]
        row = tables.first.locator("tr", has=page.get_by_role("cell", name=planner, exact=True)).inner_text()
        assert f"{mean:.4g}" in row
    chart = page.locator(".js-plotly-plot").filter(has_text="reconfigurations").last
    chart.wait_for()
    boxes = chart.locator("g.trace.boxes")
    wait_until(lambda: boxes.count() == 2 * len(planners), 30, message="one box per planner and metric")
    chart.scroll_into_view_if_needed()
    page.wait_for_timeout(500)
    page.screenshot(path=str(screenshots / "26-benchmark.png"))
