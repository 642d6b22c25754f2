"""The *Compare* tab: the planners and their parameters, *Plan* as a job, live re-planning while a start or goal
handle is dragged, the metrics, the paths on the map (each drawn by its planner's view), the path animation, the
search replay and the paper's benchmark."""

from __future__ import annotations

import copy
import time

import numpy as np
import plotly.graph_objects as go
import viser

from planlab.client import TERMINAL_STATUSES, ApiError

from . import _geometry as geo
from ._api import is_unreachable
from ._compare import (DEFAULT_PLANNERS, STALE_COLOUR, benchmark_boxes, benchmark_tables, latency_strip, metrics_chart,
                       metrics_table)
from ._replan import Answer, lanes
from ._scene import PLANNER_COLOURS
from ._tab import Tab, guarded
from ._views import PATH_VIEW, views_of

#: How many expanded voxels a planner that supports it records for the search replay.
REPLAY_RECORD = 200_000
#: The replay draws the expansions in this many steps over this many seconds (each step is one scene
#: update: a browser rendering without a GPU falls behind when they come faster).
REPLAY_STEPS = 30
REPLAY_SECONDS = 3.0
#: Seconds between the steps of the path animation, and the fraction of the path each step moves on.
PATH_STEP_S = 0.05
PATH_STEP = 0.01
#: How long one live re-planning request lets the API hold the answer (``POST /plan``'s ``wait_ms``, its maximum).
LIVE_WAIT_MS = 10_000


class CompareTab(Tab):
    def __init__(self, session):
        super().__init__(session)
        gui = self.gui
        #: The tab's choice of planners (id -> checked), kept when the planner list is rebuilt.
        self.planner_choice: dict[str, bool] = {planner_id: True for planner_id in DEFAULT_PLANNERS}
        self._planner_boxes: dict[str, viser.GuiCheckboxHandle] = {}
        self._param_inputs: dict[str, dict[str, object]] = {}
        self._param_handles: list = []
        self._visibility_boxes: dict[str, viser.GuiCheckboxHandle] = {}
        self.result: dict | None = None
        #: The answers shown: each planner's result entry, and per lane (job, result, client wall ms) for the latency strip.
        self.entries: dict[str, dict] = {}
        self.answers: dict[tuple[str, ...], tuple[dict, dict | None, float]] = {}
        #: True while the paths on screen belong to an older pose than the handles' (the API refused the new one).
        self.paths_stale = False
        self.result_revision: int | None = None
        self.job_id: str | None = None

        self.gui_planner_folder = gui.add_folder("Planners")
        self.gui_params_folder = gui.add_folder("Parameters", expand_by_default=False)
        self.gui_record = gui.add_checkbox("Record search for replay", True,
                                           hint="Planners that can report their expansion order keep it for the replay")
        self.gui_live = gui.add_checkbox("Re-plan while dragging", True,
                                         hint="Drag the start or goal handle on the map: the checked planners re-plan as it moves")
        plan = gui.add_button("Plan", color="blue", icon=viser.Icon.ROUTE)
        plan.on_click(lambda _: self.submit_plan())
        self.gui_cancel = gui.add_button("Cancel job", disabled=True)
        self.gui_cancel.on_click(lambda _: self.cancel_job())
        self.gui_plan_progress = gui.add_progress_bar(0.0, visible=False)
        self.gui_job_status = gui.add_markdown("")
        self.gui_metrics = gui.add_markdown("")
        self.gui_latency = gui.add_markdown("")
        self.gui_visibility_folder = gui.add_folder("Show paths")
        self.gui_chart = gui.add_plotly(go.Figure(), aspect=1.6, visible=False)
        with gui.add_folder("Animate", expand_by_default=False):
            self.gui_anim_planner = gui.add_dropdown("Path", ("–",))
            self.gui_anim_planner.on_update(lambda _: self.draw_animation())
            self.gui_anim_t = gui.add_slider("Time", 0.0, 1.0, 0.005, 0.0)
            self.gui_anim_t.on_update(lambda _: self.draw_animation())
            self.gui_anim_play = gui.add_checkbox("Play path", False)
            self.gui_anim_play.on_update(lambda _: self.toggle_path_play())
        with gui.add_folder("Search replay", expand_by_default=False):
            self.gui_replay_planner = gui.add_dropdown("Replay planner", ("–",))
            gui.add_button("Replay search").on_click(lambda _: self.start_replay())
            self.gui_replay_info = gui.add_markdown("")
        with gui.add_folder("Benchmark", expand_by_default=False):
            self.gui_bench_queries = gui.add_number("Queries", 10, min=1, max=500, step=1)
            self.gui_bench_seed = gui.add_number("Seed", 0, min=0, step=1)
            gui.add_button("Run benchmark").on_click(lambda _: session.jobs.submit(self.run_benchmark))
            self.gui_bench_progress = gui.add_progress_bar(0.0, visible=False)
            self.gui_bench_tables = gui.add_markdown("")
            self.gui_bench_chart = gui.add_plotly(go.Figure(), aspect=1.4, visible=False)

    def adopt(self, environment: dict) -> None:
        self.result, self.entries, self.answers, self.paths_stale = None, {}, {}, False
        self.gui_anim_play.value = False

    # ------------------------------------------------------------------ planners

    def load_planners(self) -> None:
        session = self.session
        planners = session.api.planners()
        with session.lock:
            if [p["id"] for p in planners] == [p["id"] for p in session.planners]:
                return
            session.planners = planners
            for handle in [*self._planner_boxes.values(), *self._param_handles]:
                handle.remove()
            self._planner_boxes.clear()
            self._param_inputs.clear()
            self._param_handles.clear()
            gui = self.gui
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

    def planner_params(self, planner_ids: list[str], record: bool = True) -> dict:
        params: dict[str, dict] = {}
        for planner_id in planner_ids:
            values = {name: handle.value for name, handle in self._param_inputs.get(planner_id, {}).items()}
            if record and self.gui_record.value and "record_expansion" in values and not values["record_expansion"]:
                values["record_expansion"] = REPLAY_RECORD
            if values:
                params[planner_id] = values
        return params

    def checked_planners(self) -> list[str]:
        return [planner_id for planner_id, box in self._planner_boxes.items() if box.value]

    # ------------------------------------------------------------------ Plan (a job)

    @guarded
    def submit_plan(self) -> None:
        session = self.session
        planners = self.checked_planners()
        if not planners:
            why = "No planner is checked: check at least one in Planners above, then press Plan."
            self.gui_job_status.content = why
            self.notify("Nothing to plan", why, color="yellow", seconds=8.0)
            return
        with session.lock:
            draft = session.draft
            if draft is None:
                return
            if self.job_id is not None:
                self.notify("Plan", "A job is already running; cancel it first.", color="yellow", seconds=4.0)
                return
            body = {"planners": planners, "grid": session.cspace.grid(), "params": self.planner_params(planners)}
            if draft.env_id is not None and not draft.dirty:
                body["environment_id"] = draft.env_id
            else:
                body["environment"] = copy.deepcopy(draft.environment)
            revision = draft.revision if not draft.dirty else None
            self.gui_job_status.content = "Submitting…"
            seq = session.replanner.next_seq()
            started = time.perf_counter()
            job = session.api.submit(**body)
            self.job_id = job["id"]
            self.gui_cancel.disabled = False
            self.gui_plan_progress.visible = True
            self.gui_plan_progress.value = 0.0
        session.jobs.submit(self.follow_plan, job["id"], planners, revision, seq, started)

    @guarded
    def follow_plan(self, job_id: str, planners: list[str], revision: int | None, seq: int, started: float) -> None:
        session = self.session
        try:
            job = session.follower.follow(job_id, self.gui_plan_progress, self.gui_job_status)
            if session.follower.succeeded(job, self.gui_job_status, "Plan"):
                result = session.api.result(job_id)
                wall_ms = 1000 * (time.perf_counter() - started)

                def draw(fresh: tuple[str, ...]) -> None:
                    with session.lock:
                        self.entries = {e["planner"]: e for e in result["results"] if e["planner"] in fresh}
                        self.answers = {tuple(planners): (job, result, wall_ms)}
                        self.result, self.result_revision, self.paths_stale = result, revision, False
                        self.show_results()

                if not session.replanner.offer(seq, planners, draw):
                    self.gui_job_status.content = f"Job `{job_id}` succeeded; newer paths are shown."
                    return
                self.gui_job_status.content = f"Job `{job_id}` succeeded."
        finally:
            with session.lock:
                self.job_id = None
                self.gui_cancel.disabled = True
                self.gui_plan_progress.visible = False

    @guarded
    def cancel_job(self) -> None:
        job_id = self.job_id
        if job_id:
            self.session.api.cancel(job_id)
            self.gui_job_status.content = f"Cancelling job `{job_id}`…"

    # ------------------------------------------------------------------ results

    def clear_results(self) -> None:
        session = self.session
        session.view.clear_paths([p["id"] for p in session.planners])
        for box in self._visibility_boxes.values():
            box.remove()
        self._visibility_boxes.clear()
        self.gui_metrics.content = ""
        self.gui_latency.content = ""
        self.gui_chart.visible = False
        self.gui_job_status.content = ""
        session.player.stop("replay")
        session.view.draw_expansion(np.zeros((0, 2), dtype=np.int64), None, 1.0, (0, 0, 0, 0))

    def show_results(self, live: bool = False) -> None:
        """Metrics table, show/hide boxes and paths; after a *Plan* (not ``live``) also the chart and the
        animation and replay choices. A live answer keeps the tab's show/hide choices."""
        session = self.session
        results = self.result["results"]
        planners = list(dict.fromkeys(entry["planner"] for entry in results))
        if live:
            gone = [planner for planner in session.view.shown["paths"] if planner not in planners]
            if gone:
                session.view.clear_paths(gone)
        else:
            self.clear_results()
        cache = self.result.get("cache")
        footer = f"\n\nC-space cache {cache}" if cache else ""
        if self.result_revision is None:
            footer += " · planned on the unsaved drawing"
        colours = self.colours()
        self.gui_metrics.content = metrics_table(results, colours, stale=self.paths_stale) + footer
        self.gui_latency.content = latency_strip(list(self.answers.values()), colours)
        with self.gui_visibility_folder:
            for planner in planners:
                if planner not in self._visibility_boxes:
                    box = self.gui.add_checkbox(f"show {planner}", True)
                    box.on_update(lambda _: self.redraw_paths())
                    self._visibility_boxes[planner] = box
        if not live or not session.handles.dragging:
            self.gui_chart.figure = metrics_chart(results, self.colours())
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
        self.redraw_paths()
        self.draw_animation()

    def colours(self) -> dict[str, tuple]:
        order = [p["id"] for p in self.session.planners]
        colours = {pid: PLANNER_COLOURS[i % len(PLANNER_COLOURS)] for i, pid in enumerate(order)}
        for entry in (self.result or {}).get("results", []):
            colours.setdefault(entry["planner"], PLANNER_COLOURS[len(colours) % len(PLANNER_COLOURS)])
        return colours

    def redraw_paths(self) -> None:
        session = self.session
        with session.lock:
            if not self.result or session.draft is None:
                return
            visible = {planner: box.value for planner, box in self._visibility_boxes.items()}
            robot = session.draft.environment.get("robot", {"kind": "point"})
            colours = self.colours()
            if self.paths_stale:
                colours = dict.fromkeys(colours, STALE_COLOUR)
            session.view.draw_paths(self.result["results"], colours, visible, robot, bool(session.cspace.gui_stack.value),
                                    views_of(session.planners), stale=self.paths_stale)

    def result_of(self, planner: str) -> dict | None:
        for entry in (self.result or {}).get("results", []):
            if entry["planner"] == planner:
                return entry
        return None

    # ------------------------------------------------------------------ live re-planning (start and goal handles)

    def replan(self, environment: dict) -> int | None:
        """Ask the checked planners for paths between ``environment``'s start and goal (lanes, latest wins)."""
        session = self.session
        with session.lock:
            planners = self.checked_planners()
            start, goal = environment.get("start"), environment.get("goal")
            draft = session.draft
            if draft is None or not self.gui_live.value or not planners or not start or not goal:
                return None
            body = {"grid": session.cspace.grid(), "queries": [{"start": list(start), "goal": list(goal)}],
                    "params": self.planner_params(planners, record=False)}
            if draft.env_id is not None and draft.saved_apart_from_poses:
                body["environment_id"] = draft.env_id
            else:
                body["environment"] = copy.deepcopy(environment)
            last = session.replanner.last
            if last is not None and last.body == body and last.planners == tuple(planners):
                return None  # that pose is planned already (the release after the last move)
            families = {planner["id"]: planner.get("group") or planner.get("family") or planner["id"]
                        for planner in session.planners}
            return session.replanner.request(lanes(planners, families), body)

    def plan_call(self, planners, body: dict) -> tuple[dict, dict | None]:
        """One ``POST /plan``; a job still running after ``wait_ms`` (202) is followed to its end."""
        api = self.session.api
        params = {planner: values for planner, values in body["params"].items() if planner in planners}
        answer = api.plan(planners=list(planners), wait_ms=LIVE_WAIT_MS, **{**body, "params": params})
        job, result = answer["job"], answer["result"]
        if result is None and job["status"] not in TERMINAL_STATUSES:
            job = api.wait(job["id"], poll=0.05)
        if result is None and job["status"] == "succeeded":
            result = api.result(job["id"])
        return job, result

    def show_answer(self, answer: Answer, fresh: tuple[str, ...]) -> None:
        """A fresh live answer: its planners' entries replace theirs; a refusal greys the paths and says why."""
        session = self.session
        with session.lock:
            if session.closed or session.draft is None:
                return
            if answer.error is not None:
                self._show_refusal(answer.error)
                return
            job, result = answer.job, answer.result
            if result is None:
                reason = (job.get("error") or {}).get("message") or job.get("message") or "no reason given"
                self.gui_job_status.content = f"Re-planning job `{job['id']}` **{job['status']}**: {reason}"
                return
            last = session.replanner.last
            wanted = set(last.planners) if last else set(fresh)
            self.entries.update({e["planner"]: e for e in result["results"] if e["planner"] in fresh})
            self.entries = {planner: entry for planner, entry in self.entries.items() if planner in wanted}
            self.answers[answer.request.planners] = (job, result, answer.wall_ms)
            self.answers = {lane: shown for lane, shown in self.answers.items() if set(lane) <= wanted}
            order = {planner["id"]: index for index, planner in enumerate(session.planners)}
            results = sorted(self.entries.values(), key=lambda e: (order.get(e["planner"], len(order)), e.get("query", 0)))
            self.result = {**result, "results": results}
            self.result_revision = session.draft.revision if not session.draft.dirty else None
            if self.paths_stale:
                self.paths_stale = False
                for key in ("start", "goal"):
                    session.handles.say(key, None)
            self.gui_job_status.content = f"Re-planned for the handles' poses (request {answer.request.seq})."
            self.show_results(live=True)

    def _show_refusal(self, error: ApiError) -> None:
        session = self.session
        field = error.field or ""
        key = "start" if "start" in field else "goal" if "goal" in field else None
        if error.status != 422 or key is None:  # not about the handles' poses: say so, keep the paths as they are
            if is_unreachable(error):
                session.link.report_failure(error)
            self.gui_job_status.content = f"Re-planning failed: {error.status} {error.code}: {error.message}"
            return
        self.paths_stale = True
        session.handles.say(key, error.message)
        session.handles.say("goal" if key == "start" else "start", None)
        self.gui_job_status.content = f"**{key} refused**: {error.message} · the grey paths are the last valid ones."
        if self.result:
            self.show_results(live=True)

    # ------------------------------------------------------------------ animation and search replay

    def draw_animation(self) -> None:
        session = self.session
        with session.lock:
            entry = self.result_of(self.gui_anim_planner.value)
            if entry is None or not entry.get("path") or session.draft is None:
                session.view.draw_robot_at(None, {})
                return
            pose = geo.interpolate(entry["path"], float(self.gui_anim_t.value))
            session.view.draw_robot_at(pose, session.draft.environment.get("robot", {"kind": "point"}),
                                       self.colours().get(entry["planner"], (0, 0, 0)),
                                       views_of(session.planners).get(entry["planner"], PATH_VIEW))

    def toggle_path_play(self) -> None:
        player = self.session.player
        if not self.gui_anim_play.value:
            player.stop("path")
        elif not player.playing("path"):
            player.play("path", self._step_path, PATH_STEP_S)

    def _step_path(self) -> bool:
        value = float(self.gui_anim_t.value) + PATH_STEP
        self.gui_anim_t.value = 0.0 if value > 1.0 else value
        return not self.session.closed

    def start_replay(self) -> None:
        session = self.session
        entry = self.result_of(self.gui_replay_planner.value)
        if entry is None or not entry.get("expansion"):
            self.notify("Search replay", "Plan with a planner that reports its expansion order (A*) first.",
                        color="yellow", seconds=5.0)
            return
        expansion = np.asarray(entry["expansion"], dtype=np.int64).reshape(-1, 3)
        grid = (self.result or {}).get("grid") or session.cspace.grid()
        bounds = session.draft.environment["bounds"]
        k = int(session.cspace.gui_layer.value)
        on_layer = expansion[expansion[:, 0] == k][:, 1:]
        steps = iter(range(1, REPLAY_STEPS + 1))

        def replay() -> bool:
            step = next(steps, None)
            if step is None or session.closed:
                return False
            count = int(len(on_layer) * step / REPLAY_STEPS)
            session.view.draw_expansion(on_layer[:count], None, grid["resolution"], bounds)
            self.gui_replay_info.content = (f"{entry['planner']}: {count} of {len(on_layer)} expansions on layer {k} "
                                            f"({len(expansion)} in all)")
            return True

        session.player.play("replay", replay, REPLAY_SECONDS / REPLAY_STEPS)

    # ------------------------------------------------------------------ benchmark

    @guarded
    def run_benchmark(self) -> None:
        session = self.session
        target = session.cspace.target()
        if target is None:
            self.notify("Benchmark", "Save the environment first.", color="yellow")
            return
        grid = session.cspace.grid()
        self.gui_bench_progress.visible = True
        self.gui_bench_tables.content = "Submitting the benchmark…"
        try:
            job = session.api.submit_benchmark(environment_ids=[target[0]], queries=int(self.gui_bench_queries.value),
                                               seed=int(self.gui_bench_seed.value), resolutions=[grid["resolution"]],
                                               theta_steps=grid["theta_steps"])
            job = session.follower.follow(job["id"], self.gui_bench_progress, self.gui_bench_tables)
        finally:
            self.gui_bench_progress.visible = False
        if not session.follower.succeeded(job, self.gui_bench_tables, "Benchmark"):
            return
        report = session.api.result(job["id"])
        self.gui_bench_tables.content = benchmark_tables(report)
        self.gui_bench_chart.figure = benchmark_boxes(report, self.colours())
        self.gui_bench_chart.visible = True
