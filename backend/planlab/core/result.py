"""The result every planner returns, whatever its family.

A path is a list of configurations in the robot's own coordinates (``[x, y, theta_deg]``
for the box, point and disc robots); ``times`` (seconds from the start, one per
configuration) where the path is timed.  Its *segments* are the maximal runs of moves
in one direction; its *reconfigurations* are the changes of direction between
consecutive moves (the paper's robot reconfigurations): a path of one straight
segment has 0, and the first move is free.  Every family's path has directions, so
every result reports reconfigurations: lattice families from their moves
(:func:`planlab.planners.box_pushing._common.from_voxels`), the others by
:func:`from_path`.

``metrics`` holds the common figures; a family declares further ones in its specs
(``PlannerSpec.metrics``) and sets them here; ``extra`` carries what does not fit a
number (a roadmap, a cost curve, tuned factors, rejected alternatives ...).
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
    """The figures every result has; a family adds the ones its specs declare (``extra`` fields allowed)."""

    model_config = ConfigDict(extra="allow")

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
    #: Seconds from the start at each configuration of ``path``, for timed paths; None otherwise.
    times: list[float] | None = None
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
        for optional in ("extra", "times"):
            if not data.get(optional):
                data.pop(optional, None)
        return data


def not_found(planner: str, reason: str, *, time_ms: float = 0.0, expanded: int = 0) -> PlanResult:
    return PlanResult(planner=planner, found=False, reason=reason, metrics=Metrics(time_ms=time_ms, expanded=expanded))


#: Two consecutive moves whose headings differ by less than this are one segment (degrees).
SAME_DIRECTION_DEG = 1e-6


def from_path(planner: str, path, *, time_ms: float, expanded: int = 0, cost: float | None = None,
              times=None, **metrics) -> PlanResult:
    """A found :class:`PlanResult` for a path of ``[x, y, theta_deg]`` configurations (any family).

    Segments are the maximal runs of moves with the same heading (within
    :data:`SAME_DIRECTION_DEG`; a turn on the spot is the direction ``"rotate"``), named by
    the heading in degrees (``"45°"``); ``reconfigurations`` are the changes between
    them; ``length`` sums the translations, ``rotation_deg`` the turns (each the shorter
    way round).  ``metrics`` are the family's own figures, set on :class:`Metrics`.
    """
    points = np.asarray(path, dtype=float).reshape(len(path), -1)
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    points = points.round(9)
    steps = np.diff(points, axis=0)
    lengths = np.hypot(steps[:, 0], steps[:, 1])
    turns = np.abs((steps[:, 2] + 180.0) % 360.0 - 180.0) if len(steps) else np.zeros(0)
    headings = np.degrees(np.arctan2(steps[:, 1], steps[:, 0])) % 360.0
    moving = (lengths > 1e-12) | (turns > 1e-12)
    directions = [f"{round(h, 3):g}°" if length > 1e-12 else "rotate" for h, length in zip(headings, lengths)]
    segments: list[Segment] = []
    last = None
    for index in np.flatnonzero(moving):
        heading = headings[index] if lengths[index] > 1e-12 else None
        same = last is not None and (
            (heading is None and last[0] is None)
            or (heading is not None and last[0] is not None
                and abs((heading - last[0] + 180.0) % 360.0 - 180.0) < SAME_DIRECTION_DEG))
        if same:
            segment = segments[-1]
            segments[-1] = Segment.model_construct(direction=segment.direction, moves=segment.moves + 1,
                                                   start=segment.start, end=points[index + 1].tolist())
        else:
            segments.append(Segment.model_construct(direction=directions[index], moves=1, start=points[index].tolist(),
                                                    end=points[index + 1].tolist()))
        last = (heading,)
    result = PlanResult(
        planner=planner, found=True, path=points.tolist(), segments=segments,
        times=None if times is None else [float(t) for t in times],
        metrics=Metrics(reconfigurations=max(len(segments) - 1, 0), length=round(float(lengths.sum()), 9),
                        rotation_deg=round(float(turns.sum()), 9), moves=int(moving.sum()), time_ms=time_ms,
                        expanded=expanded, cost=cost, **metrics),
    )
    if times is not None and len(result.times) != len(result.path):
        raise ValueError(f"{planner}: {len(result.times)} times for {len(result.path)} configurations")
    return result
