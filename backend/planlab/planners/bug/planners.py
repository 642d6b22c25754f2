"""Bug1 and Bug2 as registered planners (space ``continuous``, point and disc robots).

Paper: the obstacle-avoidance survey (``obstacle-avoidance-algorithms-survey``),
section "C. BUG Algorithm"; the readings chosen are in :mod:`.bug`.  ``step``
defaults to the map's diagonal / 400 (a 14 m map: 3.5 cm), the wall-following
offset to the step.
"""

from __future__ import annotations

import time
from typing import Literal

from pydantic import Field

from ...core.workspace import Workspace
from .._continuous import ROBOTS, SPACE, default_step, result_of, xy
from ..registry import PlannerParams, PlannerSpec, register
from .bug import DEFAULT_MAX_STEPS, bug1, bug2

PAPER = "obstacle-avoidance-algorithms-survey"
FAMILY = "bug"
METRICS = ("hits", "obstacles_met", "boundary_length", "min_clearance")


class BugParams(PlannerParams):
    step: float | None = Field(None, gt=0.0, le=1e6, description="Largest move (world units); default the map's diagonal / 400.")
    offset: float | None = Field(None, gt=0.0, le=1e6, description="Distance kept from the grown obstacle while following it; default the step.")
    hand: Literal["left", "right"] = Field("left", description="The side the followed obstacle is kept on.")
    max_steps: int = Field(DEFAULT_MAX_STEPS, ge=1, le=5_000_000, description="Moves before the run gives up (reported).")


def _plan(planner_id: str, run):
    def plan(problem, space: Workspace, params: BugParams, prepared=None):
        started = time.perf_counter()
        outcome = run(space.obstacles, space.bounds, xy(problem.start), xy(problem.goal), radius=space.radius,
                      step=default_step(space, params.step), offset=params.offset, hand=params.hand,
                      max_steps=params.max_steps)
        metrics = {"hits": outcome.hits, "obstacles_met": outcome.obstacles_met,
                   "boundary_length": round(outcome.boundary_length, 9), "min_clearance": round(outcome.min_clearance, 9)}
        extra = {"hit_points": outcome.hit_points.round(9).tolist(), "leave_points": outcome.leave_points.round(9).tolist()}
        if not outcome.found:
            extra["partial_path"] = outcome.path.round(9).tolist()
        return result_of(planner_id, outcome.found, outcome.reason, outcome.path, started, expanded=outcome.steps,
                         metrics=metrics, extra=extra)
    plan.__name__ = f"plan_{planner_id}"
    return plan


for _id, _title, _optimises, _run in (
    ("bug1", "Bug1 (circumnavigate, leave at the closest point)", "reaching the goal; length bounded by D + 1.5·Σ perimeters", bug1),
    ("bug2", "Bug2 (leave on the m-line)", "reaching the goal; length bounded by D + ½·Σ n_i·p_i", bug2),
):
    register(PlannerSpec(id=_id, title=_title, paper=PAPER, section="C. BUG Algorithm", robot_kinds=ROBOTS,
                         optimises=_optimises, params_model=BugParams, plan=_plan(_id, _run), family=FAMILY, group=FAMILY,
                         space=SPACE, metrics=METRICS))
