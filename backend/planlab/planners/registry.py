"""The planner registry: every planner with its id, paper, robot kinds and parameters.

A planner is a function ``plan(problem, space, params) -> PlanResult``; it never
reads files, databases or the network.  Its ``params`` is an instance of the
planner's pydantic model, whose JSON schema is what ``GET /planners`` serves.
Families register themselves with :func:`register` when their module is imported.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from pydantic import BaseModel, ConfigDict, ValidationError

from ..core.errors import InvalidInput


class PlannerParams(BaseModel):
    """Base of every planner's parameter model.

    Unknown keys are refused, and values are taken strictly: ``true`` is not the number 1,
    nor ``"2"`` the number 2 (an integer is still a valid float).
    """

    model_config = ConfigDict(extra="forbid", strict=True)


@dataclass(frozen=True)
class PlannerSpec:
    id: str
    title: str
    paper: str
    section: str
    robot_kinds: tuple[str, ...]
    optimises: str
    params_model: type[PlannerParams]
    plan: Callable
    family: str
    #: The per-goal fields the planner reads (``"wavefront"``, ``"links"``): the pipeline
    #: prepares them before the search, once per goal, from its cache.
    needs: tuple[str, ...] = ()

    def parse_params(self, params: dict | None) -> PlannerParams:
        try:
            return self.params_model.model_validate(params or {})
        except ValidationError as error:
            detail = error.errors(include_url=False)[0]
            where = ".".join(str(p) for p in detail["loc"])
            reason = detail["msg"].removeprefix("Value error, ")  # a validator's own words, as written
            raise InvalidInput(f"params.{self.id}" + (f".{where}" if where else ""), reason) from None

    def describe(self) -> dict:
        return {
            "id": self.id,
            "title": self.title,
            "family": self.family,
            "paper": self.paper,
            "section": self.section,
            "robot_kinds": list(self.robot_kinds),
            "optimises": self.optimises,
            "params_schema": self.params_model.model_json_schema(),
        }


PLANNERS: dict[str, PlannerSpec] = {}


def register(spec: PlannerSpec) -> PlannerSpec:
    if spec.id in PLANNERS:
        raise ValueError(f"planner id {spec.id!r} registered twice")
    PLANNERS[spec.id] = spec
    return spec


def get_planner(planner_id: str) -> PlannerSpec:
    try:
        return PLANNERS[planner_id]
    except KeyError:
        raise InvalidInput("planners", f"unknown planner {planner_id!r}; known: {', '.join(PLANNERS)}") from None
