"""The planner registry: every planner with its id, family, paper, robot kinds, space and parameters.

A planner is a function ``plan(problem, space, params, prepared) -> PlanResult``; it
never reads files, databases or the network.

* ``problem`` is the frozen :class:`~planlab.core.problem.Problem` (environment,
  space, asked start and goal), ``space`` the space it plans in (its spec's ``space``
  kind: ``se2_lattice`` is the box's C-space; later ``grid2d``, ``continuous``,
  ``torus``, ``joint_space``, ``space_time``, ``fleet``);
* ``params`` an instance of the planner's pydantic model, whose JSON schema is what
  ``GET /planners`` serves;
* ``prepared`` what its family's ``prepare(problem, space, needs, verifier=, cache=)``
  returned for this query (None for a family without one): the work the family's
  planners share, done once per query by the pipeline and cached per goal.  It may
  refuse the query for all of them (``prepared.refusal``) and finishes each result
  (``prepared.complete(result)``: the box family adds its connecting moves).

Families register themselves with :func:`register` when their package is imported.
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
    #: Planners of a family that share a module and its search (``astar``: A*C and A*RR);
    #: the workbench re-plans each group in a lane of its own.
    group: str = ""
    #: The kind of space the planner plans in (see the module docstring).
    space: str = "se2_lattice"
    #: The family's per-query shared work (see the module docstring); None: nothing shared.
    prepare: Callable | None = None
    #: What of the query the planner reads from ``prepare`` (the box family: the goal's
    #: ``"wavefront"``, ``"links"``), computed before the search, once per goal.
    needs: tuple[str, ...] = ()
    #: The family's own figures in ``PlanResult.metrics``, beside the common ones.
    metrics: tuple[str, ...] = ()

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
            "group": self.group or self.family,
            "space": self.space,
            "paper": self.paper,
            "section": self.section,
            "robot_kinds": list(self.robot_kinds),
            "optimises": self.optimises,
            "metrics": list(self.metrics),
            "params_schema": self.params_model.model_json_schema(),
        }


PLANNERS: dict[str, PlannerSpec] = {}

#: ``SPACES[kind](env, grid, mode) -> space``: how the pipeline builds a space kind for a run
#: (the box's C-space comes from the pipeline's provider, the service's cache, instead).
SPACES: dict[str, Callable] = {}


def register_space(kind: str, build: Callable) -> Callable:
    """Say how a space kind is built; a family whose planners plan in a new kind registers it."""
    SPACES.setdefault(kind, build)
    return build


def register(spec: PlannerSpec) -> PlannerSpec:
    if spec.id in PLANNERS:
        raise ValueError(f"planner id {spec.id!r} registered twice")
    PLANNERS[spec.id] = spec
    return spec


def arrange(ids) -> None:
    """Put the registered planners ``ids`` in this order (where the first of them stands): the order of ``all``."""
    ids = list(ids)
    keys = list(PLANNERS)
    at = min(keys.index(pid) for pid in ids)
    rest = [pid for pid in keys if pid not in ids]
    ordered = rest[:at] + ids + rest[at:]
    specs = dict(PLANNERS)
    PLANNERS.clear()
    PLANNERS.update((pid, specs[pid]) for pid in ordered)


def family_of(family: str) -> list[str]:
    """The ids of a family's planners, in registration order; :class:`InvalidInput` for an unknown family."""
    ids = [pid for pid, spec in PLANNERS.items() if spec.family == family]
    if not ids:
        known = ", ".join(dict.fromkeys(spec.family for spec in PLANNERS.values()))
        raise InvalidInput("family", f"unknown planner family {family!r}; known: {known}")
    return ids


def get_planner(planner_id: str) -> PlannerSpec:
    try:
        return PLANNERS[planner_id]
    except KeyError:
        raise InvalidInput("planners", f"unknown planner {planner_id!r}; known: {', '.join(PLANNERS)}") from None
