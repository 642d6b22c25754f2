"""One browser tab of the workbench: its tabs, the state they share, and its life from connection to close.

Each tab (viser client) gets its own :class:`Session`, so several students work
independently. The panel's tabs are one module each (:mod:`._tab_environments`,
:mod:`._tab_draw`, :mod:`._tab_cspace`, :mod:`._tab_compare`); the session wires them
to what they share: the drawing being edited (:attr:`Session.draft`), the scene, the
start and goal handles, the job follower, the player and the API link.

viser runs callbacks concurrently in a thread pool; every change of the session's state
happens under ``self.lock``, and slow API calls (jobs, layers) run on the session's own
worker threads so that the GUI stays responsive.

Everything shown comes from the API through :class:`planlab.client.Client`; the
session only holds the drawing being edited and what the API last answered.
"""

from __future__ import annotations

import contextlib
import threading
from concurrent.futures import CancelledError, ThreadPoolExecutor

import viser

from planlab.client import ApiError

from ._api import ApiLink, is_unreachable
from ._browser import requested_env_id, show_env_id
from ._draft import Draft
from ._follower import JobFollower
from ._handles import PoseHandles
from ._player import Player
from ._replan import Replanner
from ._scene import SceneView
from ._tab import guarded
from ._tab_compare import CompareTab
from ._tab_cspace import CSpaceTab
from ._tab_draw import DrawTab
from ._tab_environments import EnvironmentsTab


class Session:
    """The state, GUI and scene of one browser tab."""

    def __init__(self, client: viser.ClientHandle, link: ApiLink):
        self.client = client
        self.link = link
        self.api = link.client
        self.lock = threading.RLock()
        self.view = SceneView(client)
        name = f"planlab-tab{client.client_id}"
        # Environment operations (open, create, save, ...) run one at a time, in the order of the clicks;
        # long API jobs (plans, C-space builds, benchmarks) run beside them so that they never block editing.
        self.ops = ThreadPoolExecutor(1, thread_name_prefix=f"{name}-ops")
        self.jobs = ThreadPoolExecutor(3, thread_name_prefix=f"{name}-jobs")
        self.layer_reads = ThreadPoolExecutor(1, thread_name_prefix=f"{name}-layers")
        self.closed = False

        self.draft: Draft | None = None
        #: The polygon being drawn (its vertices so far) and the selected obstacle.
        self.pending: list[list[float]] = []
        self.selected: int | None = None
        #: The planners the API serves (``GET /planners``).
        self.planners: list[dict] = []
        self.api_up = link.up
        #: True while the session sets inputs itself (opening an environment): their callbacks do nothing then.
        self.syncing = False
        self._reconnecting_note = None
        self.follower = JobFollower(self.api, lambda: self.closed, self.notify)
        #: What the tab showed of each job it followed: ``{job id: [{"status", "progress", "message"}, ...]}``.
        self.job_updates = self.follower.updates
        self.player = Player(name=f"{name}-player")

        # The page's ?env= is asked for before the GUI is sent, so that the browser answers before it parses the
        # GUI; the gallery loads meanwhile (see _load_everything).
        self._url_env = self.jobs.submit(requested_env_id, client)
        self.handles = PoseHandles(client.scene, self._on_handle)
        self._build_gui()
        self.replanner = Replanner(self.compare.plan_call, self.compare.show_answer, name=f"{name}-replan")
        link.subscribe(self._on_api_state)
        self.ops.submit(self._start)

    def close(self) -> None:
        self.closed = True
        self.player.close()
        self.link.unsubscribe(self._on_api_state)
        self.ops.shutdown(wait=False, cancel_futures=True)
        self.jobs.shutdown(wait=False, cancel_futures=True)
        self.layer_reads.shutdown(wait=False, cancel_futures=True)
        self.replanner.close()

    def _build_gui(self) -> None:
        gui = self.client.gui
        self.gui_status = gui.add_markdown("Connecting to the API…")
        self.gui_present = gui.add_checkbox("Present", False, hint="Larger labels and lines for a projector")
        self.gui_present.on_update(lambda _: self._toggle_present())
        tabs = gui.add_tab_group()
        with tabs.add_tab("Environments", icon=viser.Icon.MAP):
            self.environments = EnvironmentsTab(self)
        with tabs.add_tab("Draw", icon=viser.Icon.PENCIL):
            self.draw = DrawTab(self)
        with tabs.add_tab("C-space", icon=viser.Icon.STACK_2):
            self.cspace = CSpaceTab(self)
        with tabs.add_tab("Compare", icon=viser.Icon.CHART_BAR):
            self.compare = CompareTab(self)
        self.tabs = (self.environments, self.draw, self.cspace, self.compare)

    @contextlib.contextmanager
    def quietly(self):
        """Set inputs without their callbacks acting on them (see :attr:`syncing`)."""
        self.syncing, syncing = True, self.syncing
        try:
            yield
        finally:
            self.syncing = syncing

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

    def set_status(self) -> None:
        api = f"**API** {self.link.url}: " + ("connected" if self.api_up else "**reconnecting…**")
        if self.draft is None:
            env = "no environment open"
        else:
            name = self.draft.environment.get("name", "unnamed")
            revision = f"revision {self.draft.revision}" if self.draft.env_id else "not saved yet"
            env = f"**{name}** ({revision})" + (" · unsaved changes" if self.draft.dirty else "")
        self.gui_status.content = f"{api}  \n{env}"

    # ------------------------------------------------------------------ start-up and reconnection

    @guarded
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

    def show_url(self, env_id: str | None) -> None:
        """Put ``?env=<id>`` into the address bar and the Environments tab, so that the URL is shareable."""
        show_env_id(self.client, env_id)
        self.environments.show_share(env_id)

    def _load_everything(self, env_id: str | None = None) -> None:
        self.compare.load_planners()
        items = self.environments.refresh_gallery()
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
        self.set_status()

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
            self.set_status()
        if up:
            self.ops.submit(self._recover)

    @guarded
    def _recover(self) -> None:
        """The API is back: reload what it serves, keeping the user's unsaved drawing."""
        keep = self.draft if self.draft is not None and self.draft.dirty else None
        self._load_everything(None if keep else (self.draft.env_id if self.draft else None))
        if keep is not None:
            with self.lock:
                self.draft = keep
                self.redraw_environment()
        self.notify("Reconnected", "The API answers again.", color="green", seconds=4.0)

    # ------------------------------------------------------------------ the environment being edited

    def open_environment(self, env_id: str) -> None:
        self.adopt(self.api.get_environment(env_id))

    def adopt(self, stored: dict) -> None:
        """Open a stored environment in the tab: draft, scene, shareable URL and its current layer."""
        self._replace_draft(stored)
        self.show_url(stored["id"])
        self.cspace.request_layer()

    def _replace_draft(self, stored: dict) -> None:
        """Make a stored environment the tab's draft and redraw everything for it."""
        with self.lock:
            environment = stored["environment"]
            self.draft = Draft(environment, env_id=stored["id"], revision=stored["revision"])
            self.pending, self.selected = [], None
            for key in ("start", "goal"):
                self.handles.say(key, None)
            self.player.stop()
            with self.quietly():
                for tab in self.tabs:
                    tab.adopt(environment)
            self.compare.clear_results()
            self.cspace.clear()
            self.view.frame(environment["bounds"])
            self.redraw_environment()

    def redraw_environment(self) -> None:
        with self.lock:
            if self.draft is None:
                return
            self.view.draw_environment(self.draft.environment, self.selected)
            self.handles.show(self.draft.environment)
            self.draw.redraw()
            self.set_status()

    def _on_handle(self, key: str, pose: list[float], phase: str) -> None:
        """A start or goal handle moved: show the pose, re-plan for it; on release it becomes the draft's."""
        with self.lock:
            if self.draft is None or self.closed:
                return
            environment = {**self.draft.environment, key: pose}
            self.view.draw_poses(environment)
            if phase == "end":
                self.draft.set_pose(key, *pose)
                with self.quietly():
                    self.draw.show_theta(key, pose[2])
                self.redraw_environment()
        if phase != "start":
            self.compare.replan(environment)

    def _toggle_present(self) -> None:
        with self.lock:
            present = self.gui_present.value
            self.view.line_scale = 2.5 if present else 1.0
            self.view.label_scale = 2.0 if present else 1.0
            self.redraw_environment()
            self.compare.redraw_paths()
            self.compare.draw_animation()
        self.cspace.request_layer()  # the footprint probe of the layer

    # ------------------------------------------------------------------ what the browser tests (tests/e2e) read

    def __getattr__(self, name: str):
        # A tab's inputs, by the names the tests read on the session (``session.gui_layer``).
        if name.startswith("gui_"):
            for tab in self.__dict__.get("tabs", ()):
                if name in vars(tab):
                    return vars(tab)[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def layer(self) -> dict | None:
        return self.cspace.layer

    @property
    def result(self) -> dict | None:
        return self.compare.result

    @property
    def result_revision(self) -> int | None:
        return self.compare.result_revision

    @property
    def paths_stale(self) -> bool:
        return self.compare.paths_stale

    @property
    def job_id(self) -> str | None:
        return self.compare.job_id

    @property
    def _ops(self) -> ThreadPoolExecutor:
        return self.ops

    @property
    def _planner_boxes(self) -> dict:
        return self.compare._planner_boxes

    @property
    def _playing_path(self) -> bool:
        return self.player.playing("path")

    def _checked_planners(self) -> list[str]:
        return self.compare.checked_planners()

    def _load_planners(self) -> None:
        self.compare.load_planners()

    def _refresh_gallery_guarded(self) -> None:
        self.environments.refresh_gallery_guarded()
