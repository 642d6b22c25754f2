"""Start and goal as handles on the map: drag the arrows or the square to move, the ring to turn.

Each handle is a viser transform control restricted to translation in x and y and
rotation about z (``active_axes=(True, True, False)``: the x and y arrows, the xy square
and the z ring). ``on_drag(key, pose, phase)`` hears every change with the pose as
``[x, y, θ°]`` and the drag's phase (``"start"``, ``"update"``, ``"end"``). A label next to a
handle says why the API refused its pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from . import _geometry as geo

KEYS = ("start", "goal")
#: Height of the handles above the map (drawn without depth test, so always on top).
Z_HANDLE = 0.05


def rotation_about_z(theta_deg: float) -> tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) of a turn by θ about the z axis."""
    half = math.radians(theta_deg) / 2.0
    return (math.cos(half), 0.0, 0.0, math.sin(half))


def pose_of(position: Sequence[float], wxyz: Sequence[float]) -> list[float]:
    """``[x, y, θ°]`` of a handle (θ in [0, 360)); the handle only turns about z."""
    w, _, _, z = (float(v) for v in wxyz)
    theta = math.degrees(2.0 * math.atan2(z, w)) % 360.0
    return [float(position[0]), float(position[1]), round(theta, 6) % 360.0]


def handle_size(robot: dict) -> float:
    """About the robot's own size, so that a handle covers its footprint and not its neighbours."""
    outline = geo.expanded_footprint(robot)
    return 0.9 * float(np.max(np.linalg.norm(outline, axis=1)))


class PoseHandles:
    """The start and goal handles of one tab's scene."""

    def __init__(self, scene, on_drag: Callable[[str, list[float], str], None]):
        self.scene = scene
        self.on_drag = on_drag
        self.dragging: set[str] = set()
        self._handles: dict[str, object] = {}
        self._size: float | None = None
        self.messages: dict[str, str | None] = {key: None for key in KEYS}

    def handle(self, key: str):
        return self._handles.get(key)

    def show(self, environment: dict | None) -> None:
        """Put each handle on its pose of ``environment`` (one being dragged stays under the pointer)."""
        size = handle_size((environment or {}).get("robot", {"kind": "point"})) if environment else None
        for key in KEYS:
            pose = (environment or {}).get(key)
            handle = self._handles.get(key)
            if not pose:
                if handle is not None:
                    handle.remove()
                    del self._handles[key]
                continue
            if key in self.dragging:
                continue
            x, y, theta = (list(pose) + [0.0])[:3]
            if handle is None or size != self._size:
                if handle is not None:
                    handle.remove()
                handle = self.scene.add_transform_controls(
                    f"/handles/{key}", scale=size, line_width=3.0, active_axes=(True, True, False),
                    disable_rotations=False, disable_sliders=False, depth_test=False, position=(x, y, Z_HANDLE),
                    wxyz=rotation_about_z(theta))
                handle.on_update(lambda event, key=key: self._moved(key, event))
                self._handles[key] = handle
            else:
                handle.position = (x, y, Z_HANDLE)
                handle.wxyz = rotation_about_z(theta)
        self._size = size

    def say(self, key: str, message: str | None) -> None:
        """A label next to the handle (None clears it)."""
        self.messages[key] = message
        handle = self._handles.get(key)
        position = tuple(handle.position) if handle is not None else (0.0, 0.0, Z_HANDLE)
        offset = (self._size or 1.0) * 1.2
        self.scene.add_label(f"/handle_messages/{key}", message or "", position=(position[0], position[1] + offset, Z_HANDLE),
                             visible=bool(message))

    def _moved(self, key: str, event) -> None:
        handle = event.target
        if event.phase == "start":
            self.dragging.add(key)
        elif event.phase == "end":
            self.dragging.discard(key)
        self.on_drag(key, pose_of(handle.position, handle.wxyz), event.phase)
