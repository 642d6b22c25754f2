"""The environment being edited in one browser tab, with undo/redo for every edit.

The draft is plain environment JSON (the file format of DESIGN.md). It is checked by
the API when saved, not here: a drawing the API refuses stays in the draft, so the
user can fix it.
"""

from __future__ import annotations

import copy
from collections.abc import Callable


class Draft:
    """An environment document plus its edit history."""

    def __init__(self, environment: dict, *, env_id: str | None = None, revision: int | None = None):
        self.environment = copy.deepcopy(environment)
        self.env_id = env_id
        self.revision = revision
        self._undo: list[dict] = []
        self._redo: list[dict] = []
        self._saved = copy.deepcopy(environment)

    @property
    def obstacles(self) -> list[dict]:
        return self.environment.setdefault("obstacles", [])

    @property
    def dirty(self) -> bool:
        return self.environment != self._saved

    @property
    def saved_apart_from_poses(self) -> bool:
        """True when only the start and the goal differ from the saved revision (if at all)."""
        def without_poses(environment: dict) -> dict:
            return {key: value for key, value in environment.items() if key not in ("start", "goal")}
        return without_poses(self.environment) == without_poses(self._saved)

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    def edit(self, change: Callable[[dict], None]) -> None:
        """Apply ``change`` to the environment, remembering the state before it for undo."""
        before = copy.deepcopy(self.environment)
        change(self.environment)
        if self.environment != before:
            self._undo.append(before)
            self._redo.clear()

    def undo(self) -> bool:
        if not self._undo:
            return False
        self._redo.append(self.environment)
        self.environment = self._undo.pop()
        return True

    def redo(self) -> bool:
        if not self._redo:
            return False
        self._undo.append(self.environment)
        self.environment = self._redo.pop()
        return True

    def mark_saved(self, env_id: str, revision: int) -> None:
        self.env_id, self.revision = env_id, revision
        self._saved = copy.deepcopy(self.environment)

    # Edits, each one undoable step -------------------------------------------------

    def add_obstacle(self, polygon: list[list[float]]) -> int:
        taken = {obstacle.get("id") for obstacle in self.obstacles}
        number = len(self.obstacles) + 1
        while f"drawn-{number}" in taken:
            number += 1
        self.edit(lambda env: env.setdefault("obstacles", []).append(
            {"id": f"drawn-{number}", "polygon": [list(map(float, p)) for p in polygon]}))
        return len(self.obstacles) - 1

    def delete_obstacle(self, index: int) -> None:
        self.edit(lambda env: env["obstacles"].pop(index))

    def move_obstacle(self, index: int, dx: float, dy: float) -> None:
        def change(env: dict) -> None:
            obstacle = env["obstacles"][index]
            obstacle["polygon"] = [[x + dx, y + dy] for x, y in obstacle["polygon"]]
        self.edit(change)

    def move_vertex(self, index: int, vertex: int, x: float, y: float) -> None:
        def change(env: dict) -> None:
            env["obstacles"][index]["polygon"][vertex] = [float(x), float(y)]
        self.edit(change)

    def set_pose(self, key: str, x: float, y: float, theta_deg: float) -> None:
        """Place the start or the goal (``key`` is "start" or "goal")."""
        def change(env: dict) -> None:
            env[key] = [float(x), float(y), float(theta_deg)]
        self.edit(change)

    def set_robot_box(self, width: float, height: float, margin: float) -> None:
        """A rectangular footprint centred on the reference point."""
        half_w, half_h = width / 2.0, height / 2.0

        def change(env: dict) -> None:
            env["robot"] = {"kind": "polygon", "margin": float(margin),
                            "footprint": [[-half_w, -half_h], [half_w, -half_h], [half_w, half_h], [-half_w, half_h]]}
        self.edit(change)

    def set_name(self, name: str) -> None:
        self.edit(lambda env: env.__setitem__("name", name))


def footprint_size(robot: dict) -> tuple[float, float]:
    """Width and height of the robot footprint's bounding box (0 for a point robot)."""
    if robot.get("kind") != "polygon":
        return 0.0, 0.0
    xs = [p[0] for p in robot["footprint"]]
    ys = [p[1] for p in robot["footprint"]]
    return max(xs) - min(xs), max(ys) - min(ys)


def new_environment(name: str, bounds: list[float]) -> dict:
    """An empty environment with a small box robot and start/goal in opposite corners."""
    x0, y0, x1, y1 = bounds
    size = min(x1 - x0, y1 - y0)
    w, h = size * 0.08, size * 0.05
    return {
        "name": name,
        "units": "m",
        "bounds": [x0, y0, x1, y1],
        "obstacles": [],
        "robot": {"kind": "polygon", "margin": round(size * 0.01, 3),
                  "footprint": [[-w, -h], [w, -h], [w, h], [-w, h]]},
        "start": [x0 + (x1 - x0) * 0.12, y0 + (y1 - y0) * 0.15, 0.0],
        "goal": [x0 + (x1 - x0) * 0.88, y0 + (y1 - y0) * 0.85, 0.0],
    }
