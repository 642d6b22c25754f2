"""One planning run, as the CLI, the job service and the benchmark all do it.

environment -> grid -> C-space (built, or taken from a cache) -> for each query:
wavefront of the goal -> each planner -> independent verification -> the result
document of ``planlab plan --json``.  Pure computation over core and planners: no
files, no database; a ``progress`` callback reports (fraction, message) and may
raise to cancel.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

from .core import cspace as cspace_module
from .core.cspace import CSpace, CSpaceMode
from .core.environment import Environment
from .core.errors import InvalidInput
from .core.grid import DEFAULT_MAX_VOXELS, Grid, make_grid
from .core.problem import make_problem
from .core.result import PlanResult
from .core.verify import PathVerifier
from .planners import BOX_PUSHING, PLANNERS, get_planner

Progress = Callable[[float, str], None]
CSpaceProvider = Callable[[Environment, Grid, CSpaceMode], tuple[CSpace, str]]


def build_cspace(env: Environment, grid: Grid, mode: CSpaceMode = "exact") -> tuple[CSpace, str]:
    """The default provider: always builds (``cache: "none"``)."""
    return cspace_module.build(env, grid, mode), "none"


def resolve_planners(env: Environment, planner_ids: Iterable[str] | None) -> list[str]:
    """Expand ``all`` / None to the paper's seven and check each id against the robot kind."""
    ids = list(planner_ids or ["all"])
    if "all" in ids:
        ids = [p for p in BOX_PUSHING if env.robot.kind in PLANNERS[p].robot_kinds]
    seen: list[str] = []
    for planner_id in ids:
        spec = get_planner(planner_id)
        if env.robot.kind not in spec.robot_kinds:
            raise InvalidInput("planners", f"planner {planner_id!r} does not support {env.robot.kind} robots")
        if planner_id not in seen:
            seen.append(planner_id)
    return seen


@dataclass
class PlanRequest:
    """A validated planning run: what :func:`run_plan` will do, checked before any work."""

    env: Environment
    planners: list[str]
    params: dict
    grid: Grid
    problems: list
    mode: CSpaceMode


def validate_plan(
    env: Environment,
    planner_ids: Sequence[str] | None = None,
    *,
    resolution: float | None = None,
    theta_steps: int | None = None,
    queries: Sequence[tuple] | None = None,
    params: dict[str, dict] | None = None,
    mode: CSpaceMode = "exact",
    max_voxels: int = DEFAULT_MAX_VOXELS,
) -> PlanRequest:
    """Check planners, their params, the grid size and every query; raise :class:`InvalidInput`.

    Cheap (no C-space is built), so a service can refuse a bad job before accepting it.
    """
    if mode not in ("exact", "paper"):
        raise InvalidInput("cspace_mode", f"must be 'exact' or 'paper', got {mode!r}")
    ids = resolve_planners(env, planner_ids)
    unknown = set(params or {}) - set(ids)
    if unknown:
        raise InvalidInput("params", f"parameters given for planners not requested: {', '.join(sorted(unknown))}")
    parsed = {pid: get_planner(pid).parse_params((params or {}).get(pid)) for pid in ids}
    grid = make_grid(env, resolution, theta_steps, max_voxels=max_voxels)
    problems = [make_problem(env, None, start, goal) for start, goal in (list(queries) if queries else [(None, None)])]
    return PlanRequest(env=env, planners=ids, params=parsed, grid=grid, problems=problems, mode=mode)


def run_plan(
    env: Environment,
    planner_ids: Sequence[str] | None = None,
    *,
    provider: CSpaceProvider = build_cspace,
    progress: Progress | None = None,
    with_expansion: bool = False,
    **options,
) -> dict:
    """Plan every query with every planner; return the result document.

    ``options`` are those of :func:`validate_plan` (``resolution``, ``theta_steps``,
    ``queries`` as ``(start, goal)`` pairs, ``params``, ``mode``, ``max_voxels``).
    Raises :class:`InvalidInput` for bad input; a query without a path is a result with
    ``found: false`` and a reason, not an error.
    """
    report = progress or (lambda fraction, message: None)
    request = validate_plan(env, planner_ids, **options)
    grid, ids, parsed, problems, mode = request.grid, request.planners, request.params, request.problems, request.mode

    report(0.0, f"building C-space {grid.shape[0]}x{grid.shape[1]}x{grid.shape[2]}")
    started = time.perf_counter()
    space, cache = provider(env, grid, mode)
    cspace_ms = (time.perf_counter() - started) * 1000.0
    verifier = PathVerifier(env)
    results: list[dict] = []
    wavefront_ms = 0.0
    total = len(problems) * len(ids)
    done = 0
    for query_index, problem in enumerate(problems):
        problem.space = space
        started = time.perf_counter()
        problem.wavefront  # noqa: B018  (computed once, shared by the planners)
        wavefront_ms += (time.perf_counter() - started) * 1000.0
        for planner_id in ids:
            report(0.1 + 0.9 * done / total, f"query {query_index + 1}/{len(problems)}: {planner_id}")
            result = plan_and_verify(planner_id, problem, space, parsed[planner_id], verifier)
            entry = result.to_json(with_expansion=with_expansion)
            entry["query"] = query_index
            entry["start"] = list(problem.start)
            entry["goal"] = list(problem.goal)
            results.append(entry)
            done += 1
    report(1.0, "done")
    return {
        "environment": env.name,
        "grid": grid.to_json(),
        "cspace_mode": mode,
        "cache": cache,
        "timings_ms": {"cspace": round(cspace_ms, 3), "cspace_build": round(space.build_ms, 3), "wavefront": round(wavefront_ms, 3)},
        "results": results,
    }


def plan_and_verify(planner_id: str, problem, space: CSpace, params, verifier: PathVerifier) -> PlanResult:
    """Run one planner and check its path with the independent verifier."""
    result = get_planner(planner_id).plan(problem, space, params)
    if result.found:
        check = verifier.verify(result.path)
        result.verified = check.ok
        if not check.ok:
            result.verification = check.to_json()
    return result
