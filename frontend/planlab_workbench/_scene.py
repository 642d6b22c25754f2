"""Drawing one tab's 3-D scene: the map, the drawing in progress, C-space layers and paths.

Every node is client-scoped (``client.scene``), so tabs never see each other's
drawings. :attr:`SceneView.shown` records what is on screen in plain values; the
tests read it to check the scene without parsing WebGL pixels.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import viser

from . import _geometry as geo
from ._views import PATH_PARTS, PATH_VIEW, PathView

OBSTACLE_COLOUR = (72, 76, 92)
SELECTED_COLOUR = (255, 160, 30)
START_COLOUR = (30, 160, 60)
GOAL_COLOUR = (210, 50, 50)
LAYER_COLOUR = (225, 80, 80)
DRAFT_COLOUR = (20, 110, 230)
PLANNER_COLOURS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                   (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


class SceneView:
    """The scene of one browser tab."""

    def __init__(self, client: viser.ClientHandle):
        self.scene = client.scene
        self.camera = client.camera
        self.line_scale = 1.0
        self.label_scale = 1.0
        self.shown: dict = {"obstacles": 0, "layer": None, "layer_runs": 0, "stack_layers": 0, "stack_voxels": 0,
                            "stack_visible": False, "paths": {}, "draft_vertices": 0, "selected": None, "wavefront": False}
        self._bounds = (0.0, 0.0, 1.0, 1.0)
        self._handles: dict[str, object] = {}

    def node(self, name: str):
        """The handle of a scene node this view drew last under ``name`` (None if never drawn)."""
        return self._handles.get(name)

    # -- map -----------------------------------------------------------------------

    @property
    def stack_height(self) -> float:
        """Height of the 3-D (x, y, θ) stack: half the larger side of the map, so it reads as a cube-ish block."""
        x0, y0, x1, y1 = self._bounds
        return 0.5 * max(x1 - x0, y1 - y0)

    def frame(self, bounds: Sequence[float], tilted: bool = False) -> None:
        """Point the camera at the map (top-down for drawing, tilted for the 3-D stack)."""
        x0, y0, x1, y1 = bounds
        cx, cy, size = (x0 + x1) / 2, (y0 + y1) / 2, max(x1 - x0, y1 - y0)
        self.camera.up_direction = (0.0, 0.0, 1.0)
        if tilted:
            self.camera.position = (cx, cy - 1.3 * size, 0.9 * size)
            self.camera.look_at = (cx, cy, 0.2 * size)
        else:
            self.camera.position = (cx, cy - 0.02 * size, 1.15 * size)
            self.camera.look_at = (cx, cy, 0.0)

    def draw_environment(self, environment: dict, selected: int | None = None) -> None:
        """Ground, bounds, obstacles (triangulated, lifted above the ground), start and goal."""
        self._bounds = tuple(environment["bounds"])
        x0, y0, x1, y1 = self._bounds
        width, height = x1 - x0, y1 - y0
        cell = 10 ** np.floor(np.log10(max(width, height) / 10))
        self.scene.add_grid("/map/ground", width=width, height=height, position=((x0 + x1) / 2, (y0 + y1) / 2, 0.0),
                            plane="xy", cell_size=float(cell), section_size=float(cell * 5))
        self.segments("/map/bounds", [geo.ring_segments([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], geo.Z_OUTLINE)],
                      (40, 40, 40), 2.0)
        obstacles = [o for o in environment.get("obstacles", []) if len(o.get("polygon", [])) >= 3]
        meshes = []
        for obstacle in obstacles:
            try:
                meshes.append(geo.triangulate(obstacle["polygon"]))
            except (ValueError, RuntimeError):
                continue  # a polygon the API will refuse; its outline below still shows it
        vertices, faces = geo.merge_meshes(meshes)
        if len(faces):
            self._handles["/map/obstacles"] = self.scene.add_mesh_simple(
                "/map/obstacles", vertices, faces, color=OBSTACLE_COLOUR, side="double", cast_shadow=False,
                receive_shadow=False)
        elif "/map/obstacles" in self._handles:
            self._handles["/map/obstacles"].visible = False
        outlines = [geo.ring_segments(o["polygon"], geo.Z_OUTLINE) for o in obstacles]
        self.segments("/map/obstacle_outlines", outlines, (20, 20, 20), 1.5)
        if selected is not None and 0 <= selected < len(environment.get("obstacles", [])):
            ring = environment["obstacles"][selected]["polygon"]
            self.segments("/map/selected", [geo.ring_segments(ring, geo.Z_OUTLINE + 0.002)], SELECTED_COLOUR, 4.0)
        else:
            self.segments("/map/selected", [], SELECTED_COLOUR, 4.0)
        self.shown["obstacles"] = len(obstacles)
        self.shown["selected"] = selected
        self.draw_poses(environment)

    def draw_poses(self, environment: dict) -> None:
        outline = geo.expanded_footprint(environment.get("robot", {"kind": "point"}))
        for key, colour in (("start", START_COLOUR), ("goal", GOAL_COLOUR)):
            pose = environment.get(key)
            if not pose:
                continue
            x, y, theta = (list(pose) + [0.0])[:3]
            self.segments(f"/map/{key}/outline", [geo.ring_segments(geo.place(outline, x, y, theta), geo.Z_OUTLINE)],
                          colour, 2.5)
            self.scene.add_point_cloud(f"/map/{key}/point", np.array([[x, y, geo.Z_OUTLINE]]), colour,
                                       point_size=self._marker_size(), point_shape="circle", point_shading="flat")
            self._handles[f"/map/{key}/label"] = self.scene.add_label(
                f"/map/{key}/label", key, position=(x, y, geo.Z_OUTLINE), font_screen_scale=self.label_scale)

    def _marker_size(self) -> float:
        x0, y0, x1, y1 = self._bounds
        return 0.012 * max(x1 - x0, y1 - y0)

    def segments(self, name: str, parts: Sequence[np.ndarray], colour, thickness: float, visible: bool = True):
        segments = np.concatenate(parts) if parts else np.zeros((0, 2, 3))
        if len(segments) == 0:
            segments = np.zeros((1, 2, 3))
            visible = False
        handle = self.scene.add_line_segments(name, segments, colour, thickness=thickness * self.line_scale,
                                              thickness_units="screen", visible=visible)
        self._handles[name] = handle
        return handle

    # -- drawing in progress -------------------------------------------------------

    def draw_draft(self, vertices: Sequence[Sequence[float]]) -> None:
        """The polygon being drawn: its vertices and the edges so far, with a dashed-looking closing edge."""
        self.shown["draft_vertices"] = len(vertices)
        if not vertices:
            self.scene.add_point_cloud("/draft/vertices", np.zeros((1, 3)), DRAFT_COLOUR, visible=False)
            self.segments("/draft/edges", [], DRAFT_COLOUR, 2.0)
            self.segments("/draft/closing", [], DRAFT_COLOUR, 1.0)
            return
        points = np.column_stack([np.asarray(vertices, dtype=float), np.full(len(vertices), geo.Z_DRAFT)])
        self.scene.add_point_cloud("/draft/vertices", points, DRAFT_COLOUR, point_size=self._marker_size(),
                                   point_shape="circle", point_shading="flat")
        self.segments("/draft/edges", [geo.ring_segments(vertices, geo.Z_DRAFT, closed=False)], DRAFT_COLOUR, 2.5)
        closing = [geo.ring_segments([vertices[-1], vertices[0]], geo.Z_DRAFT, closed=False)] if len(vertices) > 2 else []
        self.segments("/draft/closing", closing, (150, 180, 230), 1.0)

    # -- C-space ----------------------------------------------------------------------

    def draw_layer(self, layer: dict | None, outline: np.ndarray | None = None, pose=None) -> None:
        """Layer k's blocked cells as one image under the map, and the footprint rotated to the layer's θ.

        One textured quad rather than a mesh per run: the browser tests every pointer move against the
        scene's meshes, and thousands of quads of a fine grid made each move (and so each drag) take a second.
        """
        if layer is None:
            self.scene.add_image("/cspace/layer", np.zeros((2, 2, 4), dtype=np.uint8), 1.0, 1.0, visible=False)
            self.segments("/cspace/probe", [], LAYER_COLOUR, 2.0)
            self.shown.update(layer=None, layer_runs=0, layer_of=None)
            return
        runs = geo.layer_runs(layer)
        ny, nx = layer["shape"]
        resolution = layer["resolution"]
        width, height = nx * resolution, ny * resolution
        x0, y0 = layer["bounds"][0], layer["bounds"][1]
        self._handles["/cspace/layer"] = self.scene.add_image(
            "/cspace/layer", geo.layer_image(runs, (ny, nx), LAYER_COLOUR), width, height, format="png",
            position=(x0 + width / 2, y0 + height / 2, geo.Z_LAYER), cast_shadow=False, receive_shadow=False)
        if outline is not None and pose is not None:
            placed = geo.place(outline, pose[0], pose[1], layer["theta_deg"])
            self.segments("/cspace/probe", [geo.ring_segments(placed, geo.Z_OUTLINE + 0.004)], (180, 30, 30), 2.5)
        self.shown.update(layer=layer["layer"], theta_deg=layer["theta_deg"], layer_runs=len(runs),
                          layer_cells=int(runs[:, 2].sum()) if len(runs) else 0)

    def draw_wavefront(self, wavefront: dict | None, bounds: Sequence[float] | None = None) -> None:
        """The goal's wavefront on one layer as a colour map under the map (dark = near the goal)."""
        if wavefront is None or bounds is None:
            self.scene.add_image("/cspace/wavefront", np.zeros((2, 2, 4), dtype=np.uint8), 1.0, 1.0, visible=False)
            self.shown.update(wavefront=False, wavefront_layer=None, wavefront_reachable=0)
            return
        ny, nx = wavefront["shape"]
        resolution = wavefront.get("resolution") or (bounds[2] - bounds[0]) / nx
        width, height = nx * resolution, ny * resolution
        self.scene.add_image("/cspace/wavefront", geo.wavefront_image(wavefront["values"]), width, height, format="png",
                             position=(bounds[0] + width / 2, bounds[1] + height / 2, geo.Z_WAVEFRONT),
                             cast_shadow=False, receive_shadow=False)
        self.shown.update(wavefront=True, wavefront_layer=wavefront.get("layer"),
                          wavefront_reachable=int((np.asarray(wavefront["values"]) >= 0).sum()))

    def draw_stack(self, layers: Sequence[dict] | None, opacity: float, poses: Sequence[Sequence[float]] = ()) -> None:
        """The C-obstacles as a voxel stack, θ as height; start and goal as points in it.

        ``layers`` are evenly spaced over 360° (every n-th layer of the grid); each fills its share of the height.
        """
        if not layers:
            self._handles["/stack/voxels"] = self.scene.add_batched_meshes_simple(
                "/stack/voxels", *geo.unit_square(1.0), np.zeros((0, 4)), np.zeros((0, 3)), visible=False)
            self._handles["/stack/poses"] = self.scene.add_point_cloud("/stack/poses", np.zeros((1, 3)), (0, 0, 0),
                                                                       visible=False)
            self.shown.update(stack_layers=0, stack_voxels=0, stack_visible=False)
            return
        per_degree = self.stack_height / 360.0
        centres, scales = [], []
        for layer in layers:
            runs = geo.layer_runs(layer)
            if not len(runs):
                continue
            c, s = geo.run_quads(runs, layer["bounds"], layer["resolution"], 0.0)
            layer_height = 360.0 / len(layers) * per_degree  # evenly spaced layers fill the stack
            c[:, 2] = layer["theta_deg"] * per_degree + layer_height / 2
            s[:, 2] = layer_height
            centres.append(c)
            scales.append(s)
        centres_all = np.concatenate(centres) if centres else np.zeros((0, 3))
        scales_all = np.concatenate(scales) if scales else np.zeros((0, 3))
        heights = centres_all[:, 2] / max(self.stack_height, 1e-9)
        colours = np.column_stack([120 + 120 * heights, 90 + 60 * (1 - heights), 200 - 120 * heights]).astype(np.uint8)
        vertices, faces = geo.unit_square(1.0)
        self._handles["/stack/voxels"] = self.scene.add_batched_meshes_simple(
            "/stack/voxels", vertices, faces, np.tile([1.0, 0, 0, 0], (len(centres_all), 1)), centres_all,
            batched_scales=scales_all, batched_colors=colours if len(colours) else (150, 120, 200), lod="off",
            # toon shading: the standard (PBR) material renders several times slower in software WebGL
            material="toon3", opacity=opacity if opacity < 0.99 else None, cast_shadow=False, receive_shadow=False)
        if poses:
            points = np.array([[p[0], p[1], (p[2] % 360.0) * per_degree] for p in poses])
            colours_p = np.array([START_COLOUR, GOAL_COLOUR][: len(points)], dtype=np.uint8)
            self._handles["/stack/poses"] = self.scene.add_point_cloud("/stack/poses", points, colours_p, point_size=self._marker_size() * 1.5,
                                       point_shape="circle", point_shading="flat")
        self.shown.update(stack_layers=len(layers), stack_voxels=len(centres_all), stack_visible=True)

    def set_stack_visible(self, visible: bool) -> None:
        for name in ("/stack/voxels", "/stack/poses"):
            if name in self._handles:
                self._handles[name].visible = visible
        self.shown["stack_visible"] = visible and self.shown["stack_layers"] > 0

    # -- paths ----------------------------------------------------------------------

    def draw_paths(self, results: Sequence[dict], colours: dict[str, tuple], visible: dict[str, bool],
                   robot: dict, show_3d: bool, views: dict[str, PathView], stale: bool = False) -> None:
        """Each planner's results, drawn by its view (:mod:`._views`), on the map and in the (x, y, θ) stack.

        ``stale`` marks paths kept from an earlier pose (drawn in the colours given, grey)."""
        shown = {}
        for result in results:
            planner = result["planner"]
            on = bool(visible.get(planner, True)) and bool(result.get("path"))
            shown[planner] = views.get(planner, PATH_VIEW).draw(self, result, colours[planner], robot, on=on,
                                                                show_3d=show_3d, stale=stale)
        self.shown["paths"] = shown

    def clear_paths(self, planners: Sequence[str]) -> None:
        for planner in planners:
            for part in PATH_PARTS:
                self.segments(f"/paths/{planner}/{part}", [], (0, 0, 0), 1.0)
        self.shown["paths"] = {}
        self.draw_robot_at(None, {})

    def draw_robot_at(self, pose, robot: dict, colour=(20, 20, 20), view: PathView = PATH_VIEW) -> None:
        """The animated robot (its expanded outline, as ``view`` places it) at one configuration of a path."""
        if pose is None:
            self.segments("/anim/outline", [], colour, 3.0)
            self.shown["anim_pose"] = None
            return
        placed = view.outline_at(robot, pose)
        self.segments("/anim/outline", [geo.ring_segments(placed, geo.Z_PATH + 0.005)], colour, 3.5)
        self.shown["anim_pose"] = [float(v) for v in pose]

    def draw_expansion(self, cells: np.ndarray, layer: dict | None, resolution: float, bounds: Sequence[float]) -> None:
        """Search replay: the voxels a planner expanded so far on the current layer, as points."""
        if len(cells) == 0:
            self.scene.add_point_cloud("/replay/cells", np.zeros((1, 3)), (0, 0, 0), visible=False)
            self.shown["replay_cells"] = 0
            return
        points = np.column_stack([bounds[0] + (cells[:, 1] + 0.5) * resolution, bounds[1] + (cells[:, 0] + 0.5) * resolution,
                                  np.full(len(cells), geo.Z_WAVEFRONT + 0.001)])
        self.scene.add_point_cloud("/replay/cells", points, (90, 200, 255), point_size=resolution * 0.9,
                                   point_shape="square", point_shading="flat")
        self.shown["replay_cells"] = len(cells)
