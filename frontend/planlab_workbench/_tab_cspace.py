"""The *C-space* tab: build the saved revision's C-space as a job, look at its θ-layers, the goal's wavefront
and the 3-D voxel stack."""

from __future__ import annotations

import math

from . import _geometry as geo
from ._compare import format_value
from ._tab import Tab, guarded

#: At most this many θ-layers in the 3-D voxel stack.
STACK_LAYERS = 18
#: Seconds between the steps of the θ-layer sweep.
SWEEP_STEP_S = 0.3
#: The θ steps of an environment that names none.
DEFAULT_THETA_STEPS = 72


class CSpaceTab(Tab):
    def __init__(self, session):
        super().__init__(session)
        gui = self.gui
        self.layer_cache: dict[tuple, dict] = {}
        #: The layer on screen (None when none is), the one asked for last, and the stack's layers.
        self.layer: dict | None = None
        self.wanted_layer: int | None = None
        self.stack: list[dict] | None = None
        self.gui_resolution = gui.add_number("Resolution", 1.0, min=1e-3, step=0.1)
        self.gui_theta_steps = gui.add_number("θ steps", DEFAULT_THETA_STEPS, min=1, max=720, step=1)
        gui.add_button("Build C-space").on_click(lambda _: session.jobs.submit(self.build))
        self.gui_cspace_progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.gui_cspace_job = gui.add_markdown("")
        self.gui_layer = gui.add_slider("θ layer", 0, DEFAULT_THETA_STEPS - 1, 1, 0)
        self.gui_layer.on_update(lambda _: self.request_layer())
        self.gui_play_layers = gui.add_checkbox("Sweep layers", False, hint="Play through the θ-layers")
        self.gui_play_layers.on_update(lambda _: self.toggle_sweep())
        self.gui_show_layer = gui.add_checkbox("Show layer", True)
        self.gui_show_layer.on_update(lambda _: self.request_layer())
        self.gui_wavefront = gui.add_checkbox("Wavefront of the goal", False)
        self.gui_wavefront.on_update(lambda _: self.request_layer())
        self.gui_stack = gui.add_checkbox("3-D voxel stack", False)
        self.gui_stack.on_update(lambda _: self.toggle_stack())
        self.gui_stack_opacity = gui.add_slider("Stack opacity", 0.05, 1.0, 0.05, 0.35)
        self.gui_stack_opacity.on_update(lambda _: self.redraw_stack())
        self.gui_cspace_info = gui.add_markdown("")

    def adopt(self, environment: dict) -> None:
        self.layer, self.stack = None, None
        self.gui_play_layers.value = False
        x0, y0, x1, y1 = environment["bounds"]
        grid = environment.get("grid") or {}
        self.gui_resolution.value = float(grid.get("resolution") or geo.default_resolution(x1 - x0, y1 - y0))
        self.gui_theta_steps.value = int(grid.get("theta_steps") or DEFAULT_THETA_STEPS)
        self.gui_layer.max = max(int(self.gui_theta_steps.value) - 1, 0)
        self.gui_layer.value = 0
        self.gui_stack.value = False

    def clear(self) -> None:
        """Nothing of a C-space on the map (a newly opened environment)."""
        view = self.session.view
        view.draw_layer(None)
        view.draw_stack(None, 0.0)
        view.draw_wavefront(None)

    def forget(self) -> None:
        """The draft was saved as a new revision: the layers and the stack read so far are of an older one."""
        self.layer_cache.clear()
        self.stack = None

    def grid(self) -> dict:
        return {"resolution": float(self.gui_resolution.value), "theta_steps": int(self.gui_theta_steps.value)}

    def target(self) -> tuple[str, int] | None:
        """The stored revision whose C-space is shown (the API computes C-spaces of stored environments)."""
        draft = self.session.draft
        if draft is None or draft.env_id is None:
            return None
        return draft.env_id, draft.revision

    # -- build ---------------------------------------------------------------------------

    @guarded
    def build(self) -> None:
        """Build the C-space of the saved revision as a job of the API's pool, showing its progress."""
        session = self.session
        target = self.target()
        if target is None:
            self.notify("C-space", "Save the environment first: the API builds C-spaces of stored environments.")
            return
        grid = self.grid()
        self.gui_cspace_progress.value = 0.0
        self.gui_cspace_progress.visible = True
        self.gui_cspace_job.content = "Submitting the C-space build…"
        try:
            job = session.api.build_cspace(target[0], **grid)
            job = session.follower.follow(job["id"], self.gui_cspace_progress, self.gui_cspace_job)
        finally:
            self.gui_cspace_progress.visible = False
        if not session.follower.succeeded(job, self.gui_cspace_job, "C-space build"):
            return
        summary = session.api.result(job["id"])
        nt, ny, nx = summary["grid"]["shape"]
        free = summary.get("free_fraction") or [0.0]
        with session.lock:
            self.gui_layer.max = max(nt - 1, 0)
            if self.gui_layer.value > self.gui_layer.max:
                self.gui_layer.value = self.gui_layer.max
        self.gui_cspace_job.content = (
            f"C-space {nt} × {ny} × {nx} ready (cache {summary.get('cache')}, built in {format_value(summary.get('build_ms'))} ms); "
            f"free per layer {100 * min(free):.0f}–{100 * max(free):.0f} %")
        self.request_layer()
        if self.gui_stack.value:
            self.load_stack()

    # -- one layer -------------------------------------------------------------------------

    def request_layer(self) -> None:
        """Show layer k: the latest request wins, so dragging the slider never queues a backlog."""
        session = self.session
        if session.syncing or session.closed:
            return
        with session.lock:
            self.wanted_layer = int(self.gui_layer.value)
        session.layer_reads.submit(self.fetch_layer)

    @guarded
    def fetch_layer(self) -> None:
        session = self.session
        with session.lock:
            k = self.wanted_layer
            target = self.target()
            grid = self.grid()
            show_layer, show_wavefront = self.gui_show_layer.value, self.gui_wavefront.value
            draft = session.draft
        if k is None or target is None or draft is None:
            return
        key = (*target, grid["resolution"], grid["theta_steps"], k)
        layer = self.layer_cache.get(key) if show_layer else None
        if show_layer and layer is None:
            layer = session.link.computing.cspace_layer(target[0], k, **grid)
            self.layer_cache[key] = layer
        wavefront = None
        goal = draft.environment.get("goal")
        if show_wavefront and goal:
            wavefront = session.link.computing.wavefront_layer(target[0], k, goal=tuple(goal), **grid)
        with session.lock:
            if self.wanted_layer != k or session.draft is not draft:
                return  # a newer request superseded this one
            self.layer = layer
            view = session.view
            start = draft.environment.get("start")
            outline = geo.expanded_footprint(draft.environment.get("robot", {"kind": "point"}))
            view.draw_layer(layer, outline, start)
            view.shown["layer_of"] = target  # (environment id, revision) of the layer on screen
            bounds = layer["bounds"] if layer else draft.environment["bounds"]
            if wavefront is not None:
                wavefront.setdefault("resolution", grid["resolution"])
            view.draw_wavefront(wavefront, bounds)
            theta = layer["theta_deg"] if layer else k * 360.0 / grid["theta_steps"]
            cells = view.shown.get("layer_cells", 0) if layer else 0
            note = " (saved revision; save to include your edits)" if draft.dirty else ""
            self.gui_cspace_info.content = (f"Layer **{k}** of {grid['theta_steps']}: θ = {theta:.1f}°, "
                                            f"{cells} blocked cells{note}")

    def toggle_sweep(self) -> None:
        player = self.session.player
        if not self.gui_play_layers.value:
            player.stop("layers")
        elif not player.playing("layers"):
            player.play("layers", self._next_layer, SWEEP_STEP_S)

    def _next_layer(self) -> bool:
        steps = int(self.gui_theta_steps.value)
        self.gui_layer.value = (int(self.gui_layer.value) + 1) % max(steps, 1)
        return not self.session.closed

    # -- the 3-D stack -----------------------------------------------------------------------

    def toggle_stack(self) -> None:
        session = self.session
        if session.syncing:
            return
        draft = session.draft
        if self.gui_stack.value:
            session.view.frame(draft.environment["bounds"] if draft else (0, 0, 1, 1), tilted=True)
            session.jobs.submit(self.load_stack)
        else:
            session.view.set_stack_visible(False)
            if draft is not None:
                session.view.frame(draft.environment["bounds"])
        session.compare.redraw_paths()

    @guarded
    def load_stack(self) -> None:
        session = self.session
        target = self.target()
        if target is None:
            return
        grid = self.grid()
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
                    self.layer_cache[key] = session.link.computing.cspace_layer(target[0], k, **grid)
                layers.append(self.layer_cache[key])
                self.gui_cspace_progress.value = 100.0 * len(layers) / len(shown)
        finally:
            self.gui_cspace_progress.visible = False
        with session.lock:
            self.stack = layers
            self.redraw_stack()

    def redraw_stack(self) -> None:
        session = self.session
        with session.lock:
            draft = session.draft
            if not self.gui_stack.value or not self.stack or draft is None:
                return
            poses = [p for p in (draft.environment.get("start"), draft.environment.get("goal")) if p]
            session.view.draw_stack(self.stack, float(self.gui_stack_opacity.value), poses)
