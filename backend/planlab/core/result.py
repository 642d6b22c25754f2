"""The result every planner returns.

A path is a list of configurations ``[x, y, theta_deg]``; its *segments* are the
maximal runs of moves in one direction; its *reconfigurations* are the changes of
direction between consecutive moves (the paper's robot reconfigurations): a path of
one straight segment has 0, and the first move is free.

The result format is open for later robot kinds and planners: ``path`` holds
configuration vectors of any length, and ``extra`` carries what a planner family
wants to add (roadmap size, smoothing, robots ...).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr



class Segment(BaseModel):
    """A maximal straight move: ``moves`` steps in ``direction`` from ``start`` to ``end``.

    ``direction`` is one of the six lattice moves, or ``"connect"`` for a move between an
    asked start or goal and its voxel's centre (a translation or a rotation, 1 move).
    """

    direction: str
    moves: int
    start: list[float]
    end: list[float]


class Metrics(BaseModel):
    reconfigurations: int = 0
    length: float = 0.0
    rotation_deg: float = 0.0
    moves: int = 0
    time_ms: float = 0.0
    expanded: int = 0
    cost: float | None = None


class PlanResult(BaseModel):
    """What ``plan(problem, space, params)`` returns."""

    model_config = ConfigDict(extra="forbid")

    planner: str
    found: bool
    reason: str | None = None
    path: list[list[float]] = Field(default_factory=list)
    segments: list[Segment] = Field(default_factory=list)
    metrics: Metrics = Field(default_factory=Metrics)
    verified: bool | None = None
    verification: dict[str, Any] | None = None
    #: Time of the independent verification of ``path`` (``metrics.time_ms`` is the search's alone).
    verify_ms: float = 0.0
    expansion: list[list[int]] | None = None
    extra: dict[str, Any] = Field(default_factory=dict)
    _voxels: np.ndarray | None = PrivateAttr(default=None)

    @property
    def voxels(self) -> np.ndarray | None:
        """The flat voxel indices of the path (None for planners that do not use the grid)."""
        return self._voxels

    def to_json(self, *, with_expansion: bool = False) -> dict:
        data = self.model_dump(mode="json", exclude={"expansion"} if not with_expansion else set())
        if not data.get("extra"):
            data.pop("extra", None)
        return data


def not_found(planner: str, reason: str, *, time_ms: float = 0.0, expanded: int = 0) -> PlanResult:
    return PlanResult(planner=planner, found=False, reason=reason, metrics=Metrics(time_ms=time_ms, expanded=expanded))
