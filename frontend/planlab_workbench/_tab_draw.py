"""The *Draw* tab: clicks on the map draw, select and move obstacles and place the start and goal; the robot's box."""

from __future__ import annotations

import math

import numpy as np
import viser

from . import _geometry as geo
from ._draft import footprint_size
from ._tab import Tab, guarded

MODES = ("Select", "Draw obstacle", "Place start", "Place goal")


class DrawTab(Tab):
    def __init__(self, session):
        super().__init__(session)
        gui = self.gui
        self._gizmos: list = []
        self.gui_mode = gui.add_dropdown("Mode", MODES, initial_value="Draw obstacle",
                                         hint="What a click on the map does")
        self.gui_mode.on_update(lambda _: self.on_mode())
        self.gui_snap = gui.add_checkbox("Snap to grid", True)
        self.gui_snap_step = gui.add_number("Snap step", 1.0, min=0.001, step=0.5)
        self.gui_draw_status = gui.add_markdown("")
        for label, action in (("Finish polygon", self.finish_polygon), ("Cancel polygon", self.cancel_polygon),
                              ("Delete obstacle", self.delete_selected), ("Undo", self.undo), ("Redo", self.redo)):
            gui.add_button(label).on_click(lambda _, action=action: action())
        self.gui_edit_vertices = gui.add_checkbox("Edit vertices", False, hint="Show a handle on every vertex of the selected obstacle")
        self.gui_edit_vertices.on_update(lambda _: self.redraw_selection())
        save = gui.add_button("Save", color="green", icon=viser.Icon.DEVICE_FLOPPY)
        save.on_click(lambda _: session.ops.submit(session.environments.save))
        with gui.add_folder("Robot"):
            self.gui_width = gui.add_number("Footprint width", 12.0, min=0.0, step=0.5)
            self.gui_height = gui.add_number("Footprint height", 6.0, min=0.0, step=0.5)
            self.gui_margin = gui.add_number("Margin", 1.0, min=0.0, step=0.1)
            gui.add_button("Apply footprint").on_click(lambda _: self.apply_footprint())
            self.gui_start_theta = gui.add_slider("Start θ°", 0, 359, 1, 0)
            self.gui_goal_theta = gui.add_slider("Goal θ°", 0, 359, 1, 0)
            self.gui_start_theta.on_update(lambda _: self.set_theta("start", self.gui_start_theta.value))
            self.gui_goal_theta.on_update(lambda _: self.set_theta("goal", self.gui_goal_theta.value))
        session.client.scene.on_click()(self.on_scene_click)

    def adopt(self, environment: dict) -> None:
        width, height = footprint_size(environment.get("robot", {}))
        self.gui_width.value, self.gui_height.value = round(width, 6), round(height, 6)
        self.gui_margin.value = float(environment.get("robot", {}).get("margin", 0.0))
        self.show_theta("start", (environment.get("start") or [0, 0, 0])[2])
        self.show_theta("goal", (environment.get("goal") or [0, 0, 0])[2])
        x0, y0, x1, y1 = environment["bounds"]
        self.gui_snap_step.value = geo.default_resolution(x1 - x0, y1 - y0)

    def show_theta(self, key: str, theta: float) -> None:
        """Set the start's or goal's θ slider (the caller keeps the session quiet)."""
        (self.gui_start_theta if key == "start" else self.gui_goal_theta).value = int(round(theta)) % 360

    def redraw(self) -> None:
        """The drawing in progress, the selection's handles and the status line."""
        self.session.view.draw_draft(self.session.pending)
        self.redraw_selection()
        self.update_status()

    def update_status(self) -> None:
        session = self.session
        draft = session.draft
        lines = [f"Mode: **{self.gui_mode.value}**"]
        if session.pending:
            lines.append(f"Drawing: {len(session.pending)} vertices (click the first vertex or *Finish polygon*)")
        if draft is not None:
            lines.append(f"Obstacles: {len(draft.obstacles)}")
            if session.selected is not None and session.selected < len(draft.obstacles):
                lines.append(f"Selected: `{draft.obstacles[session.selected].get('id') or session.selected}`")
        self.gui_draw_status.content = "  \n".join(lines)

    # -- clicks on the map -------------------------------------------------------------

    def on_mode(self) -> None:
        session = self.session
        with session.lock:
            if self.gui_mode.value != "Draw obstacle":
                session.pending = []
                session.view.draw_draft([])
            if self.gui_mode.value != "Select":
                session.selected = None
            session.redraw_environment()

    @guarded
    def on_scene_click(self, event) -> None:
        point = geo.ground_point(event.ray_origin, event.ray_direction)
        if point is None or self.session.draft is None:
            return
        self.handle_ground_click(*point)

    def handle_ground_click(self, x: float, y: float) -> None:
        """What a click on the map at world (x, y) does in the current mode."""
        session = self.session
        with session.lock:
            draft = session.draft
            if draft is None:
                return
            if self.gui_snap.value:
                x, y = geo.snap(x, self.gui_snap_step.value), geo.snap(y, self.gui_snap_step.value)
            mode = self.gui_mode.value
            if mode == "Draw obstacle":
                x0, y0, x1, y1 = draft.environment["bounds"]
                closing = 0.025 * max(x1 - x0, y1 - y0)
                if len(session.pending) >= 3 and math.dist(session.pending[0], (x, y)) <= closing:
                    self.finish_polygon()
                    return
                if not session.pending or math.dist(session.pending[-1], (x, y)) > 1e-9:
                    session.pending.append([x, y])
                session.view.draw_draft(session.pending)
            elif mode == "Select":
                session.selected = geo.obstacle_at(draft.obstacles, x, y)
            elif mode in ("Place start", "Place goal"):
                key = "start" if mode == "Place start" else "goal"
                theta = (self.gui_start_theta if key == "start" else self.gui_goal_theta).value
                draft.set_pose(key, x, y, float(theta))
            session.redraw_environment()

    # -- buttons -------------------------------------------------------------------------

    def finish_polygon(self) -> None:
        session = self.session
        with session.lock:
            if session.draft is None:
                return
            if len(session.pending) < 3:
                self.notify("Polygon", "A polygon needs at least three vertices.", color="yellow", seconds=4.0)
                return
            session.selected = session.draft.add_obstacle(session.pending)
            session.pending = []
            session.redraw_environment()

    def cancel_polygon(self) -> None:
        session = self.session
        with session.lock:
            session.pending = []
            session.redraw_environment()

    def delete_selected(self) -> None:
        session = self.session
        with session.lock:
            if session.draft is None or session.selected is None:
                return
            session.draft.delete_obstacle(session.selected)
            session.selected = None
            session.redraw_environment()

    def undo(self) -> None:
        session = self.session
        with session.lock:
            if session.pending:
                session.pending.pop()
            elif session.draft is not None:
                session.draft.undo()
                session.selected = None
            session.redraw_environment()

    def redo(self) -> None:
        session = self.session
        with session.lock:
            if session.draft is not None and session.draft.redo():
                session.selected = None
                session.redraw_environment()

    def apply_footprint(self) -> None:
        session = self.session
        with session.lock:
            if session.draft is None:
                return
            session.draft.set_robot_box(self.gui_width.value, self.gui_height.value, self.gui_margin.value)
            session.redraw_environment()

    def set_theta(self, key: str, theta: float) -> None:
        session = self.session
        with session.lock:
            if session.syncing or session.draft is None or not session.draft.environment.get(key):
                return
            x, y = session.draft.environment[key][:2]
            session.draft.set_pose(key, x, y, float(theta))
            session.redraw_environment()

    # -- handles on the selected obstacle ------------------------------------------------------

    def redraw_selection(self) -> None:
        """Transform controls on the selected obstacle (move it) and, optionally, on each of its vertices."""
        session = self.session
        with session.lock:
            for gizmo in self._gizmos:
                gizmo.remove()
            self._gizmos.clear()
            draft = session.draft
            if draft is None or session.selected is None or session.selected >= len(draft.obstacles):
                return
            index = session.selected
            polygon = np.asarray(draft.obstacles[index]["polygon"], dtype=float)
            centre = polygon.mean(axis=0)
            x0, y0, x1, y1 = draft.environment["bounds"]
            size = 0.08 * max(x1 - x0, y1 - y0)
            scene = session.client.scene
            mover = scene.add_transform_controls("/edit/move", scale=size, position=(*centre, 0.05),
                                                 active_axes=(True, True, False), disable_rotations=True,
                                                 disable_sliders=False, depth_test=False)
            outline = session.view.segments("/map/selected", [geo.ring_segments(polygon, geo.Z_OUTLINE + 0.002)],
                                            (255, 160, 30), 4.0)

            @mover.on_update
            def _(event) -> None:
                dx, dy = mover.position[0] - centre[0], mover.position[1] - centre[1]
                if event.phase != "end":
                    outline.position = (dx, dy, 0.0)  # live preview while dragging
                    return
                with session.lock:
                    if self.gui_snap.value:
                        dx, dy = geo.snap(dx, self.gui_snap_step.value), geo.snap(dy, self.gui_snap_step.value)
                    session.draft.move_obstacle(index, dx, dy)
                    session.redraw_environment()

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
                        with session.lock:
                            x, y = handle.position[0], handle.position[1]
                            if self.gui_snap.value:
                                x, y = geo.snap(x, self.gui_snap_step.value), geo.snap(y, self.gui_snap_step.value)
                            session.draft.move_vertex(index, vertex, x, y)
                            session.redraw_environment()

                    self._gizmos.append(handle)
