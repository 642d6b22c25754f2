"""One browser tab of the workbench: its GUI, its scene and its state.

Each tab (viser client) gets its own :class:`Session`, so several students work
independently. viser runs callbacks concurrently in a thread pool; every change of
the session's state happens under ``self.lock``, and slow API calls (jobs, layers)
run on the session's own worker threads so that the GUI stays responsive.

Everything shown comes from the API through :class:`planlab.client.Client`; the
session only holds the drawing being edited and what the API last answered.
"""

from __future__ import annotations

import copy
import functools
import json
import logging
import math
import pathlib
import tempfile
import threading
import time
from concurrent.futures import CancelledError, ThreadPoolExecutor

import numpy as np
import plotly.graph_objects as go
import viser
from plotly.subplots import make_subplots

from planlab.client import TERMINAL_STATUSES, ApiError

from . import _geometry as geo
from ._api import ApiLink, is_unreachable
from ._browser import requested_env_id, show_env_id
from ._compare import (DEFAULT_PLANNERS, STALE_COLOUR, format_value as _format, latency_strip, metrics_chart,
                       metrics_table)
from ._draft import Draft, footprint_size, new_environment
from ._follower import JobFollower
from ._handles import PoseHandles
from ._player import Player
from ._replan import Answer, Replanner, lanes
from ._scene import PLANNER_COLOURS, SceneView
from ._views import PATH_VIEW, views_of

log = logging.getLogger(__name__)

MODES = ("Select", "Draw obstacle", "Place start", "Place goal")
GALLERY_SIZE = 24
#: How many expanded voxels a planner that supports it records for the search replay.
REPLAY_RECORD = 200_000
#: The replay draws the expansions in this many steps over this many seconds (each step is one scene
#: update: a browser rendering without a GPU falls behind when they come faster).
REPLAY_STEPS = 30
REPLAY_SECONDS = 3.0
#: At most this many θ-layers in the 3-D voxel stack.
STACK_LAYERS = 18
#: How long one live re-planning request lets the API hold the answer (``POST /plan``'s ``wait_ms``, its maximum).
LIVE_WAIT_MS = 10_000
#: Seconds between the steps of the path animation and of the θ-layer sweep.
PATH_STEP_S = 0.05
SWEEP_STEP_S = 0.3


def _guarded(method):
    """Run a GUI callback, turning API errors into notifications instead of stack traces."""

    @functools.wraps(method)
    def wrapper(self: "Session", *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except ApiError as error:
            self.show_api_error(error)
        except Exception as error:  # a bug must not kill the tab; show it and log it
            log.exception("workbench callback %s failed", method.__name__)
            self.notify("Workbench error", f"{type(error).__name__}: {error}", color="red")
        return None

    return wrapper


class Session:
    """The state, GUI and scene of one browser tab."""

    def __init__(self, client: viser.ClientHandle, link: ApiLink):
        self.client = client
        self.link = link
        self.api = link.client
        self.lock = threading.RLock()
        self.view = SceneView(client)
        # Environment operations (open, create, save, ...) run one at a time, in the order of the clicks;
        # long API jobs (plans, C-space builds, benchmarks) run beside them so that they never block editing.
        self._ops = ThreadPoolExecutor(1, thread_name_prefix=f"planlab-tab{client.client_id}-ops")
        self._jobs = ThreadPoolExecutor(3, thread_name_prefix=f"planlab-tab{client.client_id}-jobs")
        self._layers = ThreadPoolExecutor(1, thread_name_prefix=f"planlab-tab{client.client_id}-layers")
        self.closed = False

        self.draft: Draft | None = None
        self.pending: list[list[float]] = []
        self.selected: int | None = None
        self.planners: list[dict] = []
        self.result: dict | None = None
        #: The answers shown: each planner's result entry, and per lane (job, result, client wall ms) for the latency strip.
        self.entries: dict[str, dict] = {}
        self.answers: dict[tuple[str, ...], tuple[dict, dict | None, float]] = {}
        #: True while the paths on screen belong to an older pose than the handles' (the API refused the new one).
        self.paths_stale = False
        self.result_revision: int | None = None
        self.job_id: str | None = None
        self.follower = JobFollower(self.api, lambda: self.closed, self.notify)
        #: What the tab showed of each job it followed: ``{job id: [{"status", "progress", "message"}, ...]}``.
        self.job_updates = self.follower.updates
        self.layer_cache: dict[tuple, dict] = {}
        self.layer: dict | None = None
        self.wanted_layer: int | None = None
        self.stack: list[dict] | None = None
        self.api_up = link.up
        self._syncing = False
        self._reconnecting_note = None
        self._gallery_handles: list = []
        self._planner_boxes: dict[str, viser.GuiCheckboxHandle] = {}
        #: The tab's choice of planners (id -> checked), kept when the planner list is rebuilt.
        self.planner_choice: dict[str, bool] = {planner_id: True for planner_id in DEFAULT_PLANNERS}
        self._param_inputs: dict[str, dict[str, object]] = {}
        self._param_handles: list = []
        self._visibility_boxes: dict[str, viser.GuiCheckboxHandle] = {}
        self._gizmos: list = []
        self.player = Player(name=f"planlab-tab{client.client_id}-player")

        # The page's ?env= is asked for before the GUI is sent, so that the browser answers before it parses the
        # GUI; the gallery loads meanwhile (see _load_everything).
        self._url_env = self._jobs.submit(requested_env_id, client)
        self.handles = PoseHandles(client.scene, self._on_handle)
        self.replanner = Replanner(self._plan_call, self._show_answer, name=f"planlab-tab{client.client_id}-replan")
        self._build_gui()
        client.scene.on_click()(self._on_scene_click)
        link.subscribe(self._on_api_state)
        self._ops.submit(self._start)

    def close(self) -> None:
        self.closed = True
        self.player.close()
        self.link.unsubscribe(self._on_api_state)
        self._ops.shutdown(wait=False, cancel_futures=True)
        self._jobs.shutdown(wait=False, cancel_futures=True)
        self._layers.shutdown(wait=False, cancel_futures=True)
        self.replanner.close()

    # ------------------------------------------------------------------ feedback

    def notify(self, title: str, body: str, *, color: str | None = None, seconds: float | None = 8.0):
        if self.closed:
            return None
        return self.client.add_notification(title, body, color=color, auto_close_seconds=seconds)

    def show_api_error(self, error: ApiError) -> None:
        if is_unreachable(error):
            self.link.report_failure(error)
            self.notify("API unreachable", "The API did not answer; the workbench reconnects as soon as it is back.",
                        color="yellow")
            return
        where = f"{error.field}: " if error.field else ""
        self.notify(f"API refused ({error.status} {error.code})", f"{where}{error.message}", color="red", seconds=20.0)

    def _set_status(self) -> None:
        api = f"**API** {self.link.url}: " + ("connected" if self.api_up else "**reconnecting…**")
        if self.draft is None:
            env = "no environment open"
        else:
            name = self.draft.environment.get("name", "unnamed")
            revision = f"revision {self.draft.revision}" if self.draft.env_id else "not saved yet"
            env = f"**{name}** ({revision})" + (" · unsaved changes" if self.draft.dirty else "")
        self.gui_status.content = f"{api}  \n{env}"

    # ------------------------------------------------------------------ GUI

    def _build_gui(self) -> None:
        gui = self.client.gui
        self.gui_status = gui.add_markdown("Connecting to the API…")
        self.gui_present = gui.add_checkbox("Present", False, hint="Larger labels and lines for a projector")
        self.gui_present.on_update(lambda _: self._toggle_present())
        tabs = gui.add_tab_group()
        with tabs.add_tab("Environments", icon=viser.Icon.MAP):
            self._build_environment_tab(gui)
        with tabs.add_tab("Draw", icon=viser.Icon.PENCIL):
            self._build_draw_tab(gui)
        with tabs.add_tab("C-space", icon=viser.Icon.STACK_2):
            self._build_cspace_tab(gui)
        with tabs.add_tab("Compare", icon=viser.Icon.CHART_BAR):
            self._build_compare_tab(gui)

    def _build_environment_tab(self, gui) -> None:
        self.gui_share = gui.add_markdown("")
        with gui.add_folder("Current"):
            self.gui_name = gui.add_text("Name", "")
            rename = gui.add_button("Rename")
            rename.on_click(lambda _: self._ops.submit(self._rename))
            duplicate = gui.add_button("Duplicate")
            duplicate.on_click(lambda _: self._ops.submit(self._duplicate))
            download = gui.add_button("Download")
            download.on_click(lambda _: self._download())
            delete = gui.add_button("Delete environment", color="red")
            delete.on_click(lambda _: self._ops.submit(self._delete_environment))
        with gui.add_folder("New", expand_by_default=False):
            self.gui_new_name = gui.add_text("New name", "my-map")
            self.gui_new_origin = gui.add_vector2("Origin (x, y)", (0.0, 0.0), step=1.0, hint="Lower-left corner of the bounds")
            self.gui_new_size = gui.add_vector2("Size (w, h)", (100.0, 60.0), min=(1.0, 1.0), step=1.0)
            create = gui.add_button("Create")
            create.on_click(lambda _: self._ops.submit(self._create))
        upload = gui.add_upload_button("Upload .json / .geojson", mime_type=".json,.geojson,application/json")
        upload.on_upload(lambda event: self._ops.submit(self._upload, event.target.value))
        refresh = gui.add_button("Refresh gallery")
        refresh.on_click(lambda _: self._ops.submit(self._refresh_gallery_guarded))
        self.gui_gallery = gui.add_folder("Gallery")

    def _build_draw_tab(self, gui) -> None:
        self.gui_mode = gui.add_dropdown("Mode", MODES, initial_value="Draw obstacle",
                                         hint="What a click on the map does")
        self.gui_mode.on_update(lambda _: self._on_mode())
        self.gui_snap = gui.add_checkbox("Snap to grid", True)
        self.gui_snap_step = gui.add_number("Snap step", 1.0, min=0.001, step=0.5)
        self.gui_draw_status = gui.add_markdown("")
        for label, action in (("Finish polygon", self._finish_polygon), ("Cancel polygon", self._cancel_polygon),
                              ("Delete obstacle", self._delete_selected), ("Undo", self._undo), ("Redo", self._redo)):
            gui.add_button(label).on_click(lambda _, action=action: action())
        self.gui_edit_vertices = gui.add_checkbox("Edit vertices", False, hint="Show a handle on every vertex of the selected obstacle")
        self.gui_edit_vertices.on_update(lambda _: self._redraw_selection())
        save = gui.add_button("Save", color="green", icon=viser.Icon.DEVICE_FLOPPY)
        save.on_click(lambda _: self._ops.submit(self._save))
        with gui.add_folder("Robot"):
            self.gui_width = gui.add_number("Footprint width", 12.0, min=0.0, step=0.5)
            self.gui_height = gui.add_number("Footprint height", 6.0, min=0.0, step=0.5)
            self.gui_margin = gui.add_number("Margin", 1.0, min=0.0, step=0.1)
            gui.add_button("Apply footprint").on_click(lambda _: self._apply_footprint())
            self.gui_start_theta = gui.add_slider("Start θ°", 0, 359, 1, 0)
            self.gui_goal_theta = gui.add_slider("Goal θ°", 0, 359, 1, 0)
            self.gui_start_theta.on_update(lambda _: self._set_theta("start", self.gui_start_theta.value))
            self.gui_goal_theta.on_update(lambda _: self._set_theta("goal", self.gui_goal_theta.value))

    def _build_cspace_tab(self, gui) -> None:
        self.gui_resolution = gui.add_number("Resolution", 1.0, min=1e-3, step=0.1)
        self.gui_theta_steps = gui.add_number("θ steps", 72, min=1, max=720, step=1)
        gui.add_button("Build C-space").on_click(lambda _: self._jobs.submit(self._build_cspace))
        self.gui_cspace_progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.gui_cspace_job = gui.add_markdown("")
        self.gui_layer = gui.add_slider("θ layer", 0, 71, 1, 0)
        self.gui_layer.on_update(lambda _: self._request_layer())
        self.gui_play_layers = gui.add_checkbox("Sweep layers", False, hint="Play through the θ-layers")
        self.gui_play_layers.on_update(lambda _: self._toggle_layer_sweep())
        self.gui_show_layer = gui.add_checkbox("Show layer", True)
        self.gui_show_layer.on_update(lambda _: self._request_layer())
        self.gui_wavefront = gui.add_checkbox("Wavefront of the goal", False)
        self.gui_wavefront.on_update(lambda _: self._request_layer())
        self.gui_stack = gui.add_checkbox("3-D voxel stack", False)
        self.gui_stack.on_update(lambda _: self._toggle_stack())
        self.gui_stack_opacity = gui.add_slider("Stack opacity", 0.05, 1.0, 0.05, 0.35)
        self.gui_stack_opacity.on_update(lambda _: self._redraw_stack())
        self.gui_cspace_info = gui.add_markdown("")

    def _build_compare_tab(self, gui) -> None:
        self.gui_planner_folder = gui.add_folder("Planners")
        self.gui_params_folder = gui.add_folder("Parameters", expand_by_default=False)
        self.gui_record = gui.add_checkbox("Record search for replay", True,
                                           hint="Planners that can report their expansion order keep it for the replay")
        self.gui_live = gui.add_checkbox("Re-plan while dragging", True,
                                         hint="Drag the start or goal handle on the map: the checked planners re-plan as it moves")
        plan = gui.add_button("Plan", color="blue", icon=viser.Icon.ROUTE)
        plan.on_click(lambda _: self._submit_plan())
        self.gui_cancel = gui.add_button("Cancel job", disabled=True)
        self.gui_cancel.on_click(lambda _: self._cancel_job())
        self.gui_plan_progress = gui.add_progress_bar(0.0, visible=False)
        self.gui_job_status = gui.add_markdown("")
        self.gui_metrics = gui.add_markdown("")
        self.gui_latency = gui.add_markdown("")
        self.gui_visibility_folder = gui.add_folder("Show paths")
        self.gui_chart = gui.add_plotly(go.Figure(), aspect=1.6, visible=False)
        with gui.add_folder("Animate", expand_by_default=False):
            self.gui_anim_planner = gui.add_dropdown("Path", ("–",))
            self.gui_anim_planner.on_update(lambda _: self._draw_animation())
            self.gui_anim_t = gui.add_slider("Time", 0.0, 1.0, 0.005, 0.0)
            self.gui_anim_t.on_update(lambda _: self._draw_animation())
            self.gui_anim_play = gui.add_checkbox("Play path", False)
            self.gui_anim_play.on_update(lambda _: self._toggle_path_play())
        with gui.add_folder("Search replay", expand_by_default=False):
            self.gui_replay_planner = gui.add_dropdown("Replay planner", ("–",))
            gui.add_button("Replay search").on_click(lambda _: self._start_replay())
            self.gui_replay_info = gui.add_markdown("")
        with gui.add_folder("Benchmark", expand_by_default=False):
            self.gui_bench_queries = gui.add_number("Queries", 10, min=1, max=500, step=1)
            self.gui_bench_seed = gui.add_number("Seed", 0, min=0, step=1)
            gui.add_button("Run benchmark").on_click(lambda _: self._jobs.submit(self._run_benchmark))
            self.gui_bench_progress = gui.add_progress_bar(0.0, visible=False)
            self.gui_bench_tables = gui.add_markdown("")
            self.gui_bench_chart = gui.add_plotly(go.Figure(), aspect=1.4, visible=False)

    # ------------------------------------------------------------------ start-up and reconnection

    @_guarded
    def _start(self) -> None:
        if not self.link.up:
            self._on_api_state(False)  # the URL's environment opens when the API is back (_recover)
            return
        self._load_everything()

    def _url_env_id(self) -> str | None:
        """The page's ``?env=`` once the browser has said it (None without one, or when the tab closed)."""
        try:
            return self._url_env.result()
        except CancelledError:
            return None

    def _show_url(self, env_id: str | None) -> None:
        """Put ``?env=<id>`` into the address bar, so that the URL is shareable."""
        show_env_id(self.client, env_id)
        self.gui_share.content = f"Share: `?env={env_id}`" if env_id else ""

    def _load_everything(self, env_id: str | None = None) -> None:
        self._load_planners()
        items = self._refresh_gallery()
        target = env_id or (self.draft.env_id if self.draft else None) or self._url_env_id()
        if target:
            try:
                self.open_environment(target)
                return
            except ApiError as error:
                if error.status != 404:
                    raise
                self.notify("Environment not found", f"No stored environment has id {target}.", color="yellow")
        if self.draft is None and items:
            self.open_environment(items[0]["id"])
        self._set_status()

    def _on_api_state(self, up: bool) -> None:
        if self.closed:
            return
        with self.lock:
            self.api_up = up
            if self._reconnecting_note is not None:
                self._reconnecting_note.remove()
                self._reconnecting_note = None
            if not up:
                self._reconnecting_note = self.client.add_notification(
                    "Reconnecting", f"The API at {self.link.url} does not answer; retrying…", loading=True,
                    with_close_button=False, color="yellow")
            self._set_status()
        if up:
            self._ops.submit(self._recover)

    @_guarded
    def _recover(self) -> None:
        """The API is back: reload what it serves, keeping the user's unsaved drawing."""
        keep = self.draft if self.draft is not None and self.draft.dirty else None
        self._load_everything(None if keep else (self.draft.env_id if self.draft else None))
        if keep is not None:
            with self.lock:
                self.draft = keep
                self._redraw_environment()
        self.notify("Reconnected", "The API answers again.", color="green", seconds=4.0)

    # ------------------------------------------------------------------ planners

    def _load_planners(self) -> None:
        planners = self.api.planners()
        with self.lock:
            if [p["id"] for p in planners] == [p["id"] for p in self.planners]:
                return
            self.planners = planners
            for handle in [*self._planner_boxes.values(), *self._param_handles]:
                handle.remove()
            self._planner_boxes.clear()
            self._param_inputs.clear()
            self._param_handles.clear()
            gui = self.client.gui
            with self.gui_planner_folder:
                for planner in planners:
                    hint = f"{planner.get('title', '')} — {planner.get('paper', '')} {planner.get('section', '')}".strip()
                    box = gui.add_checkbox(planner["id"], self.planner_choice.get(planner["id"], False), hint=hint)
                    box.on_update(lambda _, planner_id=planner["id"], box=box: self.planner_choice.__setitem__(
                        planner_id, bool(box.value)))
                    self._planner_boxes[planner["id"]] = box
            with self.gui_params_folder:
                for planner in planners:
                    properties = (planner.get("params_schema") or {}).get("properties") or {}
                    if not properties:
                        continue
                    folder = gui.add_folder(planner["id"], expand_by_default=False)
                    self._param_handles.append(folder)
                    with folder:
                        self._param_inputs[planner["id"]] = {
                            name: handle for name, spec in properties.items()
                            if (handle := self._param_input(gui, f"{planner['id']}.{name}", spec)) is not None}

    @staticmethod
    def _param_input(gui, label: str, spec: dict):
        """A GUI input for one JSON-schema property (numbers, integers, booleans, enums, strings)."""
        kind = spec.get("type")
        if kind is None and spec.get("anyOf"):
            kinds = [option.get("type") for option in spec["anyOf"] if option.get("type") != "null"]
            kind = kinds[0] if kinds else None
        default = spec.get("default")
        hint = spec.get("description")
        if spec.get("enum"):
            options = [str(option) for option in spec["enum"]]
            return gui.add_dropdown(label, options, initial_value=str(default) if default is not None else options[0], hint=hint)
        if kind == "boolean":
            return gui.add_checkbox(label, bool(default), hint=hint)
        if kind in ("integer", "number"):
            value = default if isinstance(default, (int, float)) else (spec.get("minimum", 0) or 0)
            step = 1 if kind == "integer" else None
            return gui.add_number(label, value, min=spec.get("minimum"), max=spec.get("maximum"), step=step, hint=hint)
        if kind == "string":
            return gui.add_text(label, str(default or ""), hint=hint)
        return None  # lists and objects keep their defaults

    def _planner_params(self, planner_ids: list[str], record: bool = True) -> dict:
        params: dict[str, dict] = {}
        for planner_id in planner_ids:
            values = {name: handle.value for name, handle in self._param_inputs.get(planner_id, {}).items()}
            if record and self.gui_record.value and "record_expansion" in values and not values["record_expansion"]:
                values["record_expansion"] = REPLAY_RECORD
            if values:
                params[planner_id] = values
        return params

    # ------------------------------------------------------------------ gallery and environments

    def _refresh_gallery(self) -> list[dict]:
        page = self.api.list_environments(offset=0, limit=GALLERY_SIZE)
        items = page["items"]
        thumbnails = []
        for item in items:
            environment = item.get("environment") or self.api.get_environment(item["id"])["environment"]
            thumbnails.append(geo.thumbnail(environment))
        with self.lock:
            for handle in self._gallery_handles:
                handle.remove()
            self._gallery_handles.clear()
            gui = self.client.gui
            with self.gui_gallery:
                if page.get("total", len(items)) > len(items):
                    self._gallery_handles.append(gui.add_markdown(f"{len(items)} of {page['total']} shown"))
                for item, image in zip(items, thumbnails):
                    name = item.get("name") or item["id"]
                    self._gallery_handles.append(gui.add_image(image, label=f"{name} · rev {item.get('revision', '?')}",
                                                               format="png"))
                    button = gui.add_button(f"Open {name}")
                    button.on_click(lambda _, env_id=item["id"]: self._ops.submit(self._open_guarded, env_id))
                    self._gallery_handles.append(button)
        return items

    @_guarded
    def _refresh_gallery_guarded(self) -> None:
        self._refresh_gallery()

    @_guarded
    def _open_guarded(self, env_id: str) -> None:
        self.open_environment(env_id)

    def open_environment(self, env_id: str) -> None:
        self._adopt(self.api.get_environment(env_id))

    def _adopt(self, stored: dict) -> None:
        """Open a stored environment in the tab: draft, scene, shareable URL and its current layer."""
        self._replace_draft(stored)
        self._show_url(stored["id"])
        self._request_layer()

    def _replace_draft(self, stored: dict) -> None:
        """Make a stored environment the tab's draft and redraw everything for it."""
        with self.lock:
            environment = stored["environment"]
            self.draft = Draft(environment, env_id=stored["id"], revision=stored["revision"])
            self.pending, self.selected = [], None
            self.layer, self.stack, self.result = None, None, None
            self.entries, self.answers, self.paths_stale = {}, {}, False
            for key in ("start", "goal"):
                self.handles.say(key, None)
            self._stop_animations()
            self._syncing = True
            try:
                self.gui_name.value = environment.get("name", "")
                width, height = footprint_size(environment.get("robot", {}))
                self.gui_width.value, self.gui_height.value = round(width, 6), round(height, 6)
                self.gui_margin.value = float(environment.get("robot", {}).get("margin", 0.0))
                self.gui_start_theta.value = int(round((environment.get("start") or [0, 0, 0])[2])) % 360
                self.gui_goal_theta.value = int(round((environment.get("goal") or [0, 0, 0])[2])) % 360
                x0, y0, x1, y1 = environment["bounds"]
                grid = environment.get("grid") or {}
                self.gui_resolution.value = float(grid.get("resolution") or _default_resolution(x1 - x0, y1 - y0))
                self.gui_theta_steps.value = int(grid.get("theta_steps") or 72)
                self.gui_layer.max = max(int(self.gui_theta_steps.value) - 1, 0)
                self.gui_layer.value = 0
                self.gui_snap_step.value = _default_resolution(x1 - x0, y1 - y0)
                self.gui_stack.value = False
            finally:
                self._syncing = False
            self._clear_results()
            self.view.draw_layer(None)
            self.view.draw_stack(None, 0.0)
            self.view.draw_wavefront(None)
            self.view.frame(environment["bounds"])
            self._redraw_environment()

    def _redraw_environment(self) -> None:
        with self.lock:
            if self.draft is None:
                return
            self.view.draw_environment(self.draft.environment, self.selected)
            self.handles.show(self.draft.environment)
            self.view.draw_draft(self.pending)
            self._redraw_selection()
            self._update_draw_status()
            self._set_status()

    def _update_draw_status(self) -> None:
        draft = self.draft
        lines = [f"Mode: **{self.gui_mode.value}**"]
        if self.pending:
            lines.append(f"Drawing: {len(self.pending)} vertices (click the first vertex or *Finish polygon*)")
        if draft is not None:
            lines.append(f"Obstacles: {len(draft.obstacles)}")
            if self.selected is not None and self.selected < len(draft.obstacles):
                lines.append(f"Selected: `{draft.obstacles[self.selected].get('id') or self.selected}`")
        self.gui_draw_status.content = "  \n".join(lines)

    @_guarded
    def _create(self) -> None:
        (x0, y0), (width, height) = self.gui_new_origin.value, self.gui_new_size.value
        bounds = [float(x0), float(y0), float(x0) + float(width), float(y0) + float(height)]
        environment = new_environment(self.gui_new_name.value.strip() or "unnamed", bounds)
        stored = self.api.upload_environment(environment)
        self._adopt(stored)
        self._ops.submit(self._refresh_gallery_guarded)

    @_guarded
    def _duplicate(self) -> None:
        if self.draft is None:
            return
        environment = copy.deepcopy(self.draft.environment)
        environment["name"] = f"{environment.get('name', 'unnamed')}-copy"
        stored = self.api.upload_environment(environment)
        self._adopt(stored)
        self._ops.submit(self._refresh_gallery_guarded)
        self.notify("Duplicated", f"Now editing {environment['name']}.", seconds=4.0)

    @_guarded
    def _rename(self) -> None:
        if self.draft is None:
            return
        with self.lock:
            self.draft.set_name(self.gui_name.value.strip() or "unnamed")
        self._save()

    @_guarded
    def _delete_environment(self) -> None:
        if self.draft is None or self.draft.env_id is None:
            return
        name = self.draft.environment.get("name")
        self.api.delete_environment(self.draft.env_id)
        with self.lock:
            self.draft = None
            self._show_url(None)
        items = self._refresh_gallery()
        if items:
            self.open_environment(items[0]["id"])
        self._set_status()
        self.notify("Deleted", f"Environment {name} was deleted.", seconds=4.0)

    @_guarded
    def _upload(self, uploaded) -> None:
        suffix = ".geojson" if uploaded.name.lower().endswith(".geojson") else ".json"
        with tempfile.TemporaryDirectory() as folder:
            # The browser's file name is never used as a path: only its suffix picks the format.
            path = pathlib.Path(folder) / f"upload{suffix}"
            path.write_bytes(uploaded.content)
            stored = self.api.upload_environment(path)
        self._adopt(stored)
        self._ops.submit(self._refresh_gallery_guarded)
        self.notify("Uploaded", f"{stored.get('name')} is stored as revision {stored.get('revision')}.", seconds=4.0)

    def _download(self) -> None:
        if self.draft is None:
            return
        name = self.draft.environment.get("name") or "environment"
        safe = "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in name)
        self.client.send_file_download(f"{safe}.json", json.dumps(self.draft.environment, indent=2).encode())

    @_guarded
    def _save(self) -> None:
        """Write the draft as a new revision; a refusal keeps the drawing and shows the API's reason."""
        with self.lock:
            if self.draft is None:
                return
            environment = copy.deepcopy(self.draft.environment)
            env_id, revision = self.draft.env_id, self.draft.revision
        if env_id is None:
            stored = self.api.upload_environment(environment)
        else:
            stored = self.api.update_environment(env_id, environment, if_match=revision)
        with self.lock:
            self.draft.mark_saved(stored["id"], stored["revision"])
            self.layer_cache.clear()
            self.stack = None
            self._set_status()
        self._show_url(stored["id"])
        self.notify("Saved", f"{stored.get('name')}: revision {stored['revision']}.", color="green", seconds=4.0)
        self._ops.submit(self._refresh_gallery_guarded)
        self._request_layer()

    # ------------------------------------------------------------------ drawing

    def _on_mode(self) -> None:
        with self.lock:
            if self.gui_mode.value != "Draw obstacle":
                self.pending = []
                self.view.draw_draft([])
            if self.gui_mode.value != "Select":
                self.selected = None
            self._redraw_environment()

    @_guarded
    def _on_scene_click(self, event) -> None:
        point = geo.ground_point(event.ray_origin, event.ray_direction)
        if point is None or self.draft is None:
            return
        self.handle_ground_click(*point)

    def handle_ground_click(self, x: float, y: float) -> None:
        """What a click on the map at world (x, y) does in the current mode."""
        with self.lock:
            if self.draft is None:
                return
            if self.gui_snap.value:
                x, y = geo.snap(x, self.gui_snap_step.value), geo.snap(y, self.gui_snap_step.value)
            mode = self.gui_mode.value
            if mode == "Draw obstacle":
                x0, y0, x1, y1 = self.draft.environment["bounds"]
                closing = 0.025 * max(x1 - x0, y1 - y0)
                if len(self.pending) >= 3 and math.dist(self.pending[0], (x, y)) <= closing:
                    self._finish_polygon()
                    return
                if not self.pending or math.dist(self.pending[-1], (x, y)) > 1e-9:
                    self.pending.append([x, y])
                self.view.draw_draft(self.pending)
            elif mode == "Select":
                self.selected = geo.obstacle_at(self.draft.obstacles, x, y)
            elif mode in ("Place start", "Place goal"):
                key = "start" if mode == "Place start" else "goal"
                theta = (self.gui_start_theta if key == "start" else self.gui_goal_theta).value
                self.draft.set_pose(key, x, y, float(theta))
            self._redraw_environment()

    def _finish_polygon(self) -> None:
        with self.lock:
            if self.draft is None:
                return
            if len(self.pending) < 3:
                self.notify("Polygon", "A polygon needs at least three vertices.", color="yellow", seconds=4.0)
                return
            self.selected = self.draft.add_obstacle(self.pending)
            self.pending = []
            self._redraw_environment()

    def _cancel_polygon(self) -> None:
        with self.lock:
            self.pending = []
            self._redraw_environment()

    def _delete_selected(self) -> None:
        with self.lock:
            if self.draft is None or self.selected is None:
                return
            self.draft.delete_obstacle(self.selected)
            self.selected = None
            self._redraw_environment()

    def _undo(self) -> None:
        with self.lock:
            if self.pending:
                self.pending.pop()
            elif self.draft is not None:
                self.draft.undo()
                self.selected = None
            self._redraw_environment()

    def _redo(self) -> None:
        with self.lock:
            if self.draft is not None and self.draft.redo():
                self.selected = None
                self._redraw_environment()

    def _apply_footprint(self) -> None:
        with self.lock:
            if self.draft is None:
                return
            self.draft.set_robot_box(self.gui_width.value, self.gui_height.value, self.gui_margin.value)
            self._redraw_environment()

    def _set_theta(self, key: str, theta: float) -> None:
        with self.lock:
            if self._syncing or self.draft is None or not self.draft.environment.get(key):
                return
            x, y = self.draft.environment[key][:2]
            self.draft.set_pose(key, x, y, float(theta))
            self._redraw_environment()

    def _redraw_selection(self) -> None:
        """Transform controls on the selected obstacle (move it) and, optionally, on each of its vertices."""
        with self.lock:
            for gizmo in self._gizmos:
                gizmo.remove()
            self._gizmos.clear()
            if self.draft is None or self.selected is None or self.selected >= len(self.draft.obstacles):
                return
            index = self.selected
            polygon = np.asarray(self.draft.obstacles[index]["polygon"], dtype=float)
            centre = polygon.mean(axis=0)
            x0, y0, x1, y1 = self.draft.environment["bounds"]
            size = 0.08 * max(x1 - x0, y1 - y0)
            scene = self.client.scene
            mover = scene.add_transform_controls("/edit/move", scale=size, position=(*centre, 0.05),
                                                 active_axes=(True, True, False), disable_rotations=True,
                                                 disable_sliders=False, depth_test=False)
            outline = self.view.segments("/map/selected", [geo.ring_segments(polygon, geo.Z_OUTLINE + 0.002)],
                                          (255, 160, 30), 4.0)

            @mover.on_update
            def _(event) -> None:
                dx, dy = mover.position[0] - centre[0], mover.position[1] - centre[1]
                if event.phase != "end":
                    outline.position = (dx, dy, 0.0)  # live preview while dragging
                    return
                with self.lock:
                    if self.gui_snap.value:
                        dx, dy = geo.snap(dx, self.gui_snap_step.value), geo.snap(dy, self.gui_snap_step.value)
                    self.draft.move_obstacle(index, dx, dy)
                    self._redraw_environment()

            self._gizmos.append(mover)
            if self.gui_edit_vertices.value:
                for vertex, (vx, vy) in enumerate(polygon):
                    handle = scene.add_transform_controls(f"/edit/vertex{vertex}", scale=size * 0.4, position=(vx, vy, 0.05),
                                                          active_axes=(True, True, False), disable_rotations=True,
                                                          depth_test=False)

                    @handle.on_update
                    def _(event, handle=handle, vertex=vertex) -> None:
                        if event.phase != "end":
                            return
                        with self.lock:
                            x, y = handle.position[0], handle.position[1]
                            if self.gui_snap.value:
                                x, y = geo.snap(x, self.gui_snap_step.value), geo.snap(y, self.gui_snap_step.value)
                            self.draft.move_vertex(index, vertex, x, y)
                            self._redraw_environment()

                    self._gizmos.append(handle)

    # ------------------------------------------------------------------ C-space inspector

    def _grid(self) -> dict:
        return {"resolution": float(self.gui_resolution.value), "theta_steps": int(self.gui_theta_steps.value)}

    def _cspace_target(self) -> tuple[str, int] | None:
        """The stored revision whose C-space is shown (the API computes C-spaces of stored environments)."""
        if self.draft is None or self.draft.env_id is None:
            return None
        return self.draft.env_id, self.draft.revision

    @_guarded
    def _build_cspace(self) -> None:
        """Build the C-space of the saved revision as a job of the API's pool, showing its progress."""
        target = self._cspace_target()
        if target is None:
            self.notify("C-space", "Save the environment first: the API builds C-spaces of stored environments.")
            return
        grid = self._grid()
        self.gui_cspace_progress.value = 0.0
        self.gui_cspace_progress.visible = True
        self.gui_cspace_job.content = "Submitting the C-space build…"
        try:
            job = self.api.build_cspace(target[0], **grid)
            job = self.follower.follow(job["id"], self.gui_cspace_progress, self.gui_cspace_job)
        finally:
            self.gui_cspace_progress.visible = False
        if not self.follower.succeeded(job, self.gui_cspace_job, "C-space build"):
            return
        summary = self.api.result(job["id"])
        nt, ny, nx = summary["grid"]["shape"]
        free = summary.get("free_fraction") or [0.0]
        with self.lock:
            self.gui_layer.max = max(nt - 1, 0)
            if self.gui_layer.value > self.gui_layer.max:
                self.gui_layer.value = self.gui_layer.max
        self.gui_cspace_job.content = (
            f"C-space {nt} × {ny} × {nx} ready (cache {summary.get('cache')}, built in {_format(summary.get('build_ms'))} ms); "
            f"free per layer {100 * min(free):.0f}–{100 * max(free):.0f} %")
        self._request_layer()
        if self.gui_stack.value:
            self._load_stack()

    def _request_layer(self) -> None:
        """Show layer k: the latest request wins, so dragging the slider never queues a backlog."""
        if self._syncing or self.closed:
            return
        with self.lock:
            self.wanted_layer = int(self.gui_layer.value)
        self._layers.submit(self._fetch_layer)

    @_guarded
    def _fetch_layer(self) -> None:
        with self.lock:
            k = self.wanted_layer
            target = self._cspace_target()
            grid = self._grid()
            show_layer, show_wavefront = self.gui_show_layer.value, self.gui_wavefront.value
            draft = self.draft
        if k is None or target is None or draft is None:
            return
        key = (*target, grid["resolution"], grid["theta_steps"], k)
        layer = self.layer_cache.get(key) if show_layer else None
        if show_layer and layer is None:
            layer = self.link.computing.cspace_layer(target[0], k, **grid)
            self.layer_cache[key] = layer
        wavefront = None
        goal = draft.environment.get("goal")
        if show_wavefront and goal:
            wavefront = self.link.computing.wavefront_layer(target[0], k, goal=tuple(goal), **grid)
        with self.lock:
            if self.wanted_layer != k or self.draft is not draft:
                return  # a newer request superseded this one
            self.layer = layer
            start = draft.environment.get("start")
            outline = geo.expanded_footprint(draft.environment.get("robot", {"kind": "point"}))
            self.view.draw_layer(layer, outline, start)
            self.view.shown["layer_of"] = target  # (environment id, revision) of the layer on screen
            bounds = layer["bounds"] if layer else draft.environment["bounds"]
            if wavefront is not None:
                wavefront.setdefault("resolution", grid["resolution"])
            self.view.draw_wavefront(wavefront, bounds)
            theta = layer["theta_deg"] if layer else k * 360.0 / grid["theta_steps"]
            cells = self.view.shown.get("layer_cells", 0) if layer else 0
            note = " (saved revision; save to include your edits)" if draft.dirty else ""
            self.gui_cspace_info.content = (f"Layer **{k}** of {grid['theta_steps']}: θ = {theta:.1f}°, "
                                            f"{cells} blocked cells{note}")

    def _toggle_layer_sweep(self) -> None:
        if not self.gui_play_layers.value:
            self.player.stop("layers")
        elif not self.player.playing("layers"):
            self.player.play("layers", self._step_layers, SWEEP_STEP_S)

    def _step_layers(self) -> bool:
        steps = int(self.gui_theta_steps.value)
        self.gui_layer.value = (int(self.gui_layer.value) + 1) % max(steps, 1)
        return not self.closed

    def _toggle_stack(self) -> None:
        if self._syncing:
            return
        if self.gui_stack.value:
            self.view.frame(self.draft.environment["bounds"] if self.draft else (0, 0, 1, 1), tilted=True)
            self._jobs.submit(self._load_stack)
        else:
            self.view.set_stack_visible(False)
            if self.draft is not None:
                self.view.frame(self.draft.environment["bounds"])
        self._redraw_paths()

    @_guarded
    def _load_stack(self) -> None:
        target = self._cspace_target()
        if target is None:
            return
        grid = self._grid()
        steps = grid["theta_steps"]
        # A browser without a GPU renders a few thousand boxes per layer slowly: show every n-th layer.
        stride = max(1, math.ceil(steps / STACK_LAYERS))
        shown = range(0, steps, stride)
        self.gui_cspace_progress.visible = True
        layers = []
        try:
            for k in shown:
                key = (*target, grid["resolution"], steps, k)
                if key not in self.layer_cache:
                    self.layer_cache[key] = self.link.computing.cspace_layer(target[0], k, **grid)
                layers.append(self.layer_cache[key])
                self.gui_cspace_progress.value = 100.0 * len(layers) / len(shown)
        finally:
            self.gui_cspace_progress.visible = False
        with self.lock:
            self.stack = layers
            self._redraw_stack()

    def _redraw_stack(self) -> None:
        with self.lock:
            if not self.gui_stack.value or not self.stack or self.draft is None:
                return
            poses = [p for p in (self.draft.environment.get("start"), self.draft.environment.get("goal")) if p]
            self.view.draw_stack(self.stack, float(self.gui_stack_opacity.value), poses)

    # ------------------------------------------------------------------ planning

    def _checked_planners(self) -> list[str]:
        return [planner_id for planner_id, box in self._planner_boxes.items() if box.value]

    @_guarded
    def _submit_plan(self) -> None:
        planners = self._checked_planners()
        if not planners:
            why = "No planner is checked: check at least one in Planners above, then press Plan."
            self.gui_job_status.content = why
            self.notify("Nothing to plan", why, color="yellow", seconds=8.0)
            return
        with self.lock:
            if self.draft is None:
                return
            if self.job_id is not None:
                self.notify("Plan", "A job is already running; cancel it first.", color="yellow", seconds=4.0)
                return
            body = {"planners": planners, "grid": self._grid(), "params": self._planner_params(planners)}
            if self.draft.env_id is not None and not self.draft.dirty:
                body["environment_id"] = self.draft.env_id
            else:
                body["environment"] = copy.deepcopy(self.draft.environment)
            revision = self.draft.revision if not self.draft.dirty else None
            self.gui_job_status.content = "Submitting…"
            seq = self.replanner.next_seq()
            started = time.perf_counter()
            job = self.api.submit(**body)
            self.job_id = job["id"]
            self.gui_cancel.disabled = False
            self.gui_plan_progress.visible = True
            self.gui_plan_progress.value = 0.0
        self._jobs.submit(self._follow_job, job["id"], planners, revision, seq, started)

    @_guarded
    def _follow_job(self, job_id: str, planners: list[str], revision: int | None, seq: int, started: float) -> None:
        try:
            job = self.follower.follow(job_id, self.gui_plan_progress, self.gui_job_status)
            if self.follower.succeeded(job, self.gui_job_status, "Plan"):
                result = self.api.result(job_id)
                wall_ms = 1000 * (time.perf_counter() - started)

                def draw(fresh: tuple[str, ...]) -> None:
                    with self.lock:
                        self.entries = {e["planner"]: e for e in result["results"] if e["planner"] in fresh}
                        self.answers = {tuple(planners): (job, result, wall_ms)}
                        self.result, self.result_revision, self.paths_stale = result, revision, False
                        self._show_results()

                if not self.replanner.offer(seq, planners, draw):
                    self.gui_job_status.content = f"Job `{job_id}` succeeded; newer paths are shown."
                    return
                self.gui_job_status.content = f"Job `{job_id}` succeeded."
        finally:
            with self.lock:
                self.job_id = None
                self.gui_cancel.disabled = True
                self.gui_plan_progress.visible = False

    @_guarded
    def _cancel_job(self) -> None:
        job_id = self.job_id
        if job_id:
            self.api.cancel(job_id)
            self.gui_job_status.content = f"Cancelling job `{job_id}`…"

    def _clear_results(self) -> None:
        self.view.clear_paths([p["id"] for p in self.planners])
        for box in self._visibility_boxes.values():
            box.remove()
        self._visibility_boxes.clear()
        self.gui_metrics.content = ""
        self.gui_latency.content = ""
        self.gui_chart.visible = False
        self.gui_job_status.content = ""
        self.player.stop("replay")
        self.view.draw_expansion(np.zeros((0, 2), dtype=np.int64), None, 1.0, (0, 0, 0, 0))

    def _show_results(self, live: bool = False) -> None:
        """Metrics table, show/hide boxes and paths; after a *Plan* (not ``live``) also the chart and the
        animation and replay choices. A live answer keeps the tab's show/hide choices."""
        results = self.result["results"]
        planners = list(dict.fromkeys(entry["planner"] for entry in results))
        if live:
            gone = [planner for planner in self.view.shown["paths"] if planner not in planners]
            if gone:
                self.view.clear_paths(gone)
        else:
            self._clear_results()
        cache = self.result.get("cache")
        footer = f"\n\nC-space cache {cache}" if cache else ""
        if self.result_revision is None:
            footer += " · planned on the unsaved drawing"
        colours = self._colours()
        self.gui_metrics.content = metrics_table(results, colours, stale=self.paths_stale) + footer
        self.gui_latency.content = latency_strip(list(self.answers.values()), colours)
        with self.gui_visibility_folder:
            for planner in planners:
                if planner not in self._visibility_boxes:
                    box = self.client.gui.add_checkbox(f"show {planner}", True)
                    box.on_update(lambda _: self._redraw_paths())
                    self._visibility_boxes[planner] = box
        if not live or not self.handles.dragging:
            self.gui_chart.figure = metrics_chart(results, self._colours())
            self.gui_chart.visible = True
        if not live:
            with_path = [entry["planner"] for entry in results if entry.get("path")] or ["–"]
            self.gui_anim_planner.options = with_path
            self.gui_anim_planner.value = with_path[0]
            replayable = [entry["planner"] for entry in results if entry.get("expansion")] or ["–"]
            self.gui_replay_planner.options = replayable
            self.gui_replay_planner.value = replayable[0]
            self.gui_replay_info.content = ("" if replayable != ["–"] else
                                            "No planner in this result reported its expansion order.")
        self._redraw_paths()
        self._draw_animation()

    # ------------------------------------------------------------------ live re-planning (start and goal handles)

    def _on_handle(self, key: str, pose: list[float], phase: str) -> None:
        """A start or goal handle moved: show the pose, re-plan for it; on release it becomes the draft's."""
        with self.lock:
            if self.draft is None or self.closed:
                return
            environment = {**self.draft.environment, key: pose}
            self.view.draw_poses(environment)
            if phase == "end":
                self.draft.set_pose(key, *pose)
                self._syncing = True
                try:
                    (self.gui_start_theta if key == "start" else self.gui_goal_theta).value = int(round(pose[2])) % 360
                finally:
                    self._syncing = False
                self._redraw_environment()
        if phase != "start":
            self._replan(environment)

    def _replan(self, environment: dict) -> int | None:
        """Ask the checked planners for paths between ``environment``'s start and goal (lanes, latest wins)."""
        with self.lock:
            planners = self._checked_planners()
            start, goal = environment.get("start"), environment.get("goal")
            if self.draft is None or not self.gui_live.value or not planners or not start or not goal:
                return None
            body = {"grid": self._grid(), "queries": [{"start": list(start), "goal": list(goal)}],
                    "params": self._planner_params(planners, record=False)}
            if self.draft.env_id is not None and self.draft.saved_apart_from_poses:
                body["environment_id"] = self.draft.env_id
            else:
                body["environment"] = copy.deepcopy(environment)
            last = self.replanner.last
            if last is not None and last.body == body and last.planners == tuple(planners):
                return None  # that pose is planned already (the release after the last move)
            families = {planner["id"]: planner.get("group") or planner.get("family") or planner["id"] for planner in self.planners}
            return self.replanner.request(lanes(planners, families), body)

    def _plan_call(self, planners, body: dict) -> tuple[dict, dict | None]:
        """One ``POST /plan``; a job still running after ``wait_ms`` (202) is followed to its end."""
        params = {planner: values for planner, values in body["params"].items() if planner in planners}
        answer = self.api.plan(planners=list(planners), wait_ms=LIVE_WAIT_MS, **{**body, "params": params})
        job, result = answer["job"], answer["result"]
        if result is None and job["status"] not in TERMINAL_STATUSES:
            job = self.api.wait(job["id"], poll=0.05)
        if result is None and job["status"] == "succeeded":
            result = self.api.result(job["id"])
        return job, result

    def _show_answer(self, answer: Answer, fresh: tuple[str, ...]) -> None:
        """A fresh live answer: its planners' entries replace theirs; a refusal greys the paths and says why."""
        with self.lock:
            if self.closed or self.draft is None:
                return
            if answer.error is not None:
                self._show_refusal(answer.error)
                return
            job, result = answer.job, answer.result
            if result is None:
                reason = (job.get("error") or {}).get("message") or job.get("message") or "no reason given"
                self.gui_job_status.content = f"Re-planning job `{job['id']}` **{job['status']}**: {reason}"
                return
            wanted = set(self.replanner.last.planners) if self.replanner.last else set(fresh)
            self.entries.update({e["planner"]: e for e in result["results"] if e["planner"] in fresh})
            self.entries = {planner: entry for planner, entry in self.entries.items() if planner in wanted}
            self.answers[answer.request.planners] = (job, result, answer.wall_ms)
            self.answers = {lane: shown for lane, shown in self.answers.items() if set(lane) <= wanted}
            order = {planner["id"]: index for index, planner in enumerate(self.planners)}
            results = sorted(self.entries.values(), key=lambda e: (order.get(e["planner"], len(order)), e.get("query", 0)))
            self.result = {**result, "results": results}
            self.result_revision = self.draft.revision if not self.draft.dirty else None
            if self.paths_stale:
                self.paths_stale = False
                for key in ("start", "goal"):
                    self.handles.say(key, None)
            self.gui_job_status.content = f"Re-planned for the handles' poses (request {answer.request.seq})."
            self._show_results(live=True)

    def _show_refusal(self, error: ApiError) -> None:
        field = error.field or ""
        key = "start" if "start" in field else "goal" if "goal" in field else None
        if error.status != 422 or key is None:  # not about the handles' poses: say so, keep the paths as they are
            if is_unreachable(error):
                self.link.report_failure(error)
            self.gui_job_status.content = f"Re-planning failed: {error.status} {error.code}: {error.message}"
            return
        self.paths_stale = True
        self.handles.say(key, error.message)
        self.handles.say("goal" if key == "start" else "start", None)
        self.gui_job_status.content = f"**{key} refused**: {error.message} · the grey paths are the last valid ones."
        if self.result:
            self._show_results(live=True)

    def _colours(self) -> dict[str, tuple]:
        order = [p["id"] for p in self.planners]
        colours = {pid: PLANNER_COLOURS[i % len(PLANNER_COLOURS)] for i, pid in enumerate(order)}
        for entry in (self.result or {}).get("results", []):
            colours.setdefault(entry["planner"], PLANNER_COLOURS[len(colours) % len(PLANNER_COLOURS)])
        return colours

    def _redraw_paths(self) -> None:
        with self.lock:
            if not self.result or self.draft is None:
                return
            visible = {planner: box.value for planner, box in self._visibility_boxes.items()}
            robot = self.draft.environment.get("robot", {"kind": "point"})
            colours = self._colours()
            if self.paths_stale:
                colours = dict.fromkeys(colours, STALE_COLOUR)
            self.view.draw_paths(self.result["results"], colours, visible, robot, bool(self.gui_stack.value),
                                 views_of(self.planners), stale=self.paths_stale)

    def _result_of(self, planner: str) -> dict | None:
        for entry in (self.result or {}).get("results", []):
            if entry["planner"] == planner:
                return entry
        return None

    def _draw_animation(self) -> None:
        with self.lock:
            entry = self._result_of(self.gui_anim_planner.value)
            if entry is None or not entry.get("path") or self.draft is None:
                self.view.draw_robot_at(None, {})
                return
            pose = geo.interpolate(entry["path"], float(self.gui_anim_t.value))
            self.view.draw_robot_at(pose, self.draft.environment.get("robot", {"kind": "point"}),
                                    self._colours().get(entry["planner"], (0, 0, 0)),
                                    views_of(self.planners).get(entry["planner"], PATH_VIEW))

    @property
    def _playing_path(self) -> bool:
        return self.player.playing("path")

    def _toggle_path_play(self) -> None:
        if not self.gui_anim_play.value:
            self.player.stop("path")
        elif not self.player.playing("path"):
            self.player.play("path", self._step_path, PATH_STEP_S)

    def _step_path(self) -> bool:
        value = float(self.gui_anim_t.value) + 0.01
        self.gui_anim_t.value = 0.0 if value > 1.0 else value
        return not self.closed

    def _stop_animations(self) -> None:
        self.player.stop()
        self._syncing, syncing = True, self._syncing
        try:
            self.gui_anim_play.value = False
            self.gui_play_layers.value = False
        finally:
            self._syncing = syncing

    def _start_replay(self) -> None:
        entry = self._result_of(self.gui_replay_planner.value)
        if entry is None or not entry.get("expansion"):
            self.notify("Search replay", "Plan with a planner that reports its expansion order (A*) first.",
                        color="yellow", seconds=5.0)
            return
        expansion = np.asarray(entry["expansion"], dtype=np.int64).reshape(-1, 3)
        grid = (self.result or {}).get("grid") or self._grid()
        bounds = self.draft.environment["bounds"]

        k = int(self.gui_layer.value)
        on_layer = expansion[expansion[:, 0] == k][:, 1:]
        steps = iter(range(1, REPLAY_STEPS + 1))

        def replay() -> bool:
            step = next(steps, None)
            if step is None or self.closed:
                return False
            count = int(len(on_layer) * step / REPLAY_STEPS)
            self.view.draw_expansion(on_layer[:count], None, grid["resolution"], bounds)
            self.gui_replay_info.content = (f"{entry['planner']}: {count} of {len(on_layer)} expansions on layer {k} "
                                            f"({len(expansion)} in all)")
            return True

        self.player.play("replay", replay, REPLAY_SECONDS / REPLAY_STEPS)

    # ------------------------------------------------------------------ benchmark

    @_guarded
    def _run_benchmark(self) -> None:
        target = self._cspace_target()
        if target is None:
            self.notify("Benchmark", "Save the environment first.", color="yellow")
            return
        grid = self._grid()
        self.gui_bench_progress.visible = True
        self.gui_bench_tables.content = "Submitting the benchmark…"
        try:
            job = self.api.submit_benchmark(environment_ids=[target[0]], queries=int(self.gui_bench_queries.value),
                                            seed=int(self.gui_bench_seed.value), resolutions=[grid["resolution"]],
                                            theta_steps=grid["theta_steps"])
            job = self.follower.follow(job["id"], self.gui_bench_progress, self.gui_bench_tables)
        finally:
            self.gui_bench_progress.visible = False
        if not self.follower.succeeded(job, self.gui_bench_tables, "Benchmark"):
            return
        report = self.api.result(job["id"])
        self.gui_bench_tables.content = _benchmark_tables(report)
        self.gui_bench_chart.figure = _benchmark_boxes(report, self._colours())
        self.gui_bench_chart.visible = True

    # ------------------------------------------------------------------ present mode

    def _toggle_present(self) -> None:
        with self.lock:
            present = self.gui_present.value
            self.view.line_scale = 2.5 if present else 1.0
            self.view.label_scale = 2.0 if present else 1.0
            self._redraw_environment()
            self._redraw_paths()
            self._draw_animation()
        self._request_layer()  # the footprint probe of the layer


def _default_resolution(width: float, height: float) -> float:
    """About 100 cells along the longer side, rounded to a 1-2-5 step."""
    raw = max(width, height) / 100.0
    exponent = math.floor(math.log10(raw))
    for factor in (1, 2, 5, 10):
        if raw <= factor * 10 ** exponent:
            return float(factor * 10 ** exponent)
    return raw


def _benchmark_tables(report: dict) -> str:
    """The paper's Tables 1 and 2 (reconfigurations and time per planner) as markdown."""
    parts = []
    for key, title in (("reconfigurations", "Table 1 — reconfigurations"), ("time_ms", "Table 2 — time (ms)")):
        table = (report.get("tables") or {}).get(key) or {}
        if not table:
            continue
        lines = [f"**{title}**", "", "| planner | mean | max | min | std |", "|---|---|---|---|---|"]
        for planner, stats in table.items():
            lines.append(f"| {planner} | " + " | ".join(_format(stats.get(s)) for s in ("mean", "max", "min", "std")) + " |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts) or "The benchmark returned no tables."


def _benchmark_boxes(report: dict, colours: dict[str, tuple]) -> go.Figure:
    rows = report.get("rows") or []
    figure = make_subplots(rows=1, cols=2, subplot_titles=["reconfigurations", "time (ms)"])
    planners = list(dict.fromkeys(row["planner"] for row in rows))
    for planner in planners:
        mine = [row for row in rows if row["planner"] == planner and row.get("found", True)]
        colour = f"rgb{tuple(colours.get(planner, (100, 100, 100)))}"
        figure.add_trace(go.Box(y=[row.get("reconfigurations") for row in mine], name=planner, marker_color=colour,
                                showlegend=False), row=1, col=1)
        figure.add_trace(go.Box(y=[row.get("time_ms") for row in mine], name=planner, marker_color=colour,
                                showlegend=False), row=1, col=2)
    figure.update_layout(margin=dict(l=20, r=10, t=30, b=20), height=300)
    return figure
