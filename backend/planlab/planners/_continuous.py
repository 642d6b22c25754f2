"""What the continuous families (Bug, potential fields) share: their space and how a result is made.

The space kind ``continuous`` is :class:`~planlab.core.workspace.Workspace`: the map's raw
polygons, its bounds as walls and the robot's radius (a point robot's ``margin``), with
exact clearances.  A planner of these families returns a 2-D path; :func:`result_of`
makes it a :class:`~planlab.core.result.PlanResult` with θ = 0 at every configuration
(a disc has no orientation), and the pipeline then checks it with the independent
verifier like every other path.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.result import PlanResult, from_path, not_found
from ..core.workspace import Workspace
from .registry import register_space

SPACE = "continuous"
#: The robot kinds the continuous planners take (a point robot of ``margin`` r is a disc of radius r).
ROBOTS = ("point",)
#: Default step of the continuous planners when none is given: the map's diagonal over this many.
STEPS_PER_DIAGONAL = 400


def build_workspace(env, grid=None, mode=None) -> Workspace:
    return Workspace.from_environment(env)


register_space(SPACE, build_workspace)


def default_step(space: Workspace, step: float | None) -> float:
    """``step``, or the map's diagonal / :data:`STEPS_PER_DIAGONAL` (so a 14 m map steps 5 cm)."""
    return float(step) if step is not None else space.diagonal / STEPS_PER_DIAGONAL


def xy(configuration) -> tuple[float, float]:
    return float(configuration[0]), float(configuration[1])


def result_of(planner: str, found: bool, reason: str, path, started: float, *, expanded: int = 0,
              metrics: dict | None = None, extra: dict | None = None) -> PlanResult:
    """The :class:`PlanResult` of a continuous planner's 2-D ``path`` (``found`` or not, with its ``reason``)."""
    import time

    elapsed = (time.perf_counter() - started) * 1000.0
    if not found:
        result = not_found(planner, reason, time_ms=elapsed, expanded=expanded)
    else:
        points = np.asarray(path, dtype=float).reshape(-1, 2)
        result = from_path(planner, np.column_stack([points, np.zeros(len(points))]), time_ms=elapsed,
                           expanded=expanded, **(metrics or {}))
    if not found and metrics:
        for key, value in metrics.items():
            setattr(result.metrics, key, value)
    result.extra.update(extra or {})
    return result


def finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None
