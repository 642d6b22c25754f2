"""How the workbench draws a planner's results, by the kind of space the planner plans in.

``GET /planners`` gives each planner's ``space`` (``se2_lattice``, ``grid2d``, ``continuous``,
...). :data:`RESULT_VIEWS` maps a space kind to the view that draws its results; a new family
whose results need another drawing adds its view here, without touching the others. A kind
without a view of its own is drawn as a path on the map (:data:`PATH_VIEW`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import _geometry as geo

#: The scene nodes a path view draws under ``/paths/<planner>/``.
PATH_PARTS = ("line", "footprints", "curve3d")


class PathView:
    """A path on the map: its line, the robot's outline at each reconfiguration, the (x, y, θ) curve in the stack."""

    #: Whether the robot's outline turns with the configuration's θ.
    turns = True

    def place(self, outline: np.ndarray, pose: Sequence[float]) -> np.ndarray:
        """An outline in the robot's frame placed at one configuration of the path."""
        x, y, theta = (list(pose) + [0.0, 0.0])[:3]
        return geo.place(outline, x, y, theta if self.turns else 0.0)

    def outline_at(self, robot: dict, pose: Sequence[float]) -> np.ndarray:
        """The robot's (expanded) outline placed at one configuration of the path."""
        return self.place(geo.expanded_footprint(robot), pose)

    def draw(self, scene, result: dict, colour, robot: dict, *, on: bool, show_3d: bool, stale: bool) -> dict:
        """Draw one result entry with ``scene`` (a :class:`~._scene.SceneView`); what is shown, in plain values."""
        name = f"/paths/{result['planner']}"
        path = result.get("path") or []
        points2d = [[p[0], p[1]] for p in path]
        scene.segments(f"{name}/line", [geo.ring_segments(points2d, geo.Z_PATH, closed=False)] if path else [],
                       colour, 3.0, visible=on)
        outline = geo.expanded_footprint(robot)
        outlines = [geo.ring_segments(self.place(outline, pose), geo.Z_PATH) for pose in geo.reconfiguration_points(result)]
        scene.segments(f"{name}/footprints", outlines, colour, 1.5, visible=on)
        curve = geo.path_segments_3d(path, scene.stack_height / 360.0) if path else np.zeros((0, 2, 3))
        scene.segments(f"{name}/curve3d", [curve], colour, 3.0, visible=on and show_3d)
        return {"visible": on, "points": len(path), "footprints": len(outlines), "stale": stale,
                "colour": tuple(int(c) for c in colour), "end": list(path[-1]) if path else None}


class BoxPathView(PathView):
    """The pushed box's path in its C-space (``se2_lattice``): its footprint turned by θ at every reconfiguration."""


class PointPathView(PathView):
    """A point or disc robot's path (``grid2d``, ``continuous``): the disc at the path's turns, θ not drawn."""

    turns = False


PATH_VIEW = PathView()
RESULT_VIEWS: dict[str, PathView] = {
    "se2_lattice": BoxPathView(),
    "grid2d": PointPathView(),
    "continuous": PointPathView(),
}


def view_for(space: str | None) -> PathView:
    """The view that draws results planned in a space of kind ``space``."""
    return RESULT_VIEWS.get(space or "", PATH_VIEW)


def views_of(planners: Sequence[dict]) -> dict[str, PathView]:
    """Each planner's view (by its ``space`` in ``GET /planners``), by planner id."""
    return {planner["id"]: view_for(planner.get("space")) for planner in planners}
