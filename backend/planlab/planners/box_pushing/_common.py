"""Pieces shared by the grid planners of the box-pushing paper."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from ...core.grid import DIRECTION_INDEX
from ..registry import PlannerParams

PAPER = "box-pushing-object-path-planner"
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
