"""Pieces shared by the box-pushing planners: their registration, parameters, and results from voxel paths."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from ...core.cspace import CSpace
from ...core.grid import DIRECTION_INDEX, DIRECTIONS
from ...core.lattice import directions_of
from ...core.result import Metrics, PlanResult, Segment
from ..registry import PlannerParams, PlannerSpec, register
from ._query import prepare

PAPER = "box-pushing-object-path-planner"
FAMILY = "box_pushing"
#: Robot kinds the family plans for (a point robot's C-space has one layer).
ROBOTS = ("point", "polygon")
Direction = Literal["+x", "-x", "+y", "-y", "+theta", "-theta"]
#: The paper's order of neighbours: north, south, east, west, up, down.
PAPER_ORDER: list[Direction] = ["+y", "-y", "+x", "-x", "+theta", "-theta"]


class OrderedParams(PlannerParams):
    order: list[Direction] = Field(
        default_factory=lambda: list(PAPER_ORDER),
        min_length=6,
        max_length=6,
        json_schema_extra={"uniqueItems": True},
        description="Order in which neighbours are evaluated (ties go to the earlier one); a permutation of the six moves.",
    )

    @field_validator("order")
    @classmethod
    def _a_permutation(cls, order: list[str]) -> list[str]:
        if sorted(order) != sorted(DIRECTION_INDEX):
            raise ValueError("must name each of the six moves exactly once")
        return order

    def order_array(self) -> np.ndarray:
        return np.array([DIRECTION_INDEX[d] for d in self.order], dtype=np.int64)


def grid_args(space):
    grid = space.grid
    return space.flat, grid.nt, grid.ny, grid.nx


def register_box_planner(*, group: str, **spec) -> PlannerSpec:
    """Register one of the family's planners: the paper, robot kinds, space and ``prepare`` they all share."""
    return register(PlannerSpec(paper=PAPER, robot_kinds=ROBOTS, family=FAMILY, group=group, space="se2_lattice",
                                prepare=prepare, **spec))


def from_voxels(
    planner: str,
    space: CSpace,
    voxels: np.ndarray,
    *,
    time_ms: float,
    expanded: int,
    cost: float | None = None,
    expansion: np.ndarray | None = None,
) -> PlanResult:
    """Build a :class:`PlanResult` from a sequence of flat voxel indices."""
    grid = space.grid
    voxels = np.asarray(voxels, dtype=np.int64)
    nt, ny, nx = grid.shape
    k = voxels // (nx * ny)
    j = (voxels // nx) % ny
    i = voxels % nx
    xs = grid.bounds[0] + (i + 0.5) * grid.resolution
    ys = grid.bounds[1] + (j + 0.5) * grid.resolution
    thetas = k * grid.theta_step_deg
    path = np.column_stack([xs, ys, thetas]).round(9).tolist()
    directions = directions_of(voxels, nt, ny, nx)
    if np.any(directions < 0):
        raise AssertionError(f"{planner}: consecutive path voxels are not neighbours")
    segments: list[Segment] = []
    start = 0
    for index in range(1, len(directions) + 1):
        if index == len(directions) or directions[index] != directions[start]:
            segments.append(
                # built from checked voxels: no validation pass (hundreds per path)
                Segment.model_construct(direction=DIRECTIONS[directions[start]], moves=index - start,
                                        start=path[start], end=path[index])
            )
            start = index
    translations = int(np.count_nonzero(directions < 4))
    rotations = len(directions) - translations
    metrics = Metrics(
        reconfigurations=max(len(segments) - 1, 0),
        length=translations * grid.resolution,
        rotation_deg=rotations * grid.theta_step_deg,
        moves=len(directions),
        time_ms=time_ms,
        expanded=expanded,
        cost=cost,
    )
    result = PlanResult(planner=planner, found=True, path=path, segments=segments, metrics=metrics)
    if expansion is not None:
        result.expansion = [list(space.voxel(v)) for v in expansion]
    result._voxels = voxels
    return result
