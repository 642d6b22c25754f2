"""One planning run, as the CLI, the job service and the benchmark all do it.

environment -> grid -> the spaces the requested planners plan in (the box's C-space
built, or taken from a cache) -> for each query: each family's ``prepare`` once (the
box family anchors start and goal on the grid by verified connecting moves and takes
the goal's shared fields, wavefront and link distances, from a per-goal cache) -> each
planner -> the family's finishing step (the connecting moves) -> independent
verification -> the result document of ``planlab plan --json``.  Pure computation
over core and planners: no files, no database; a ``progress`` callback reports
(fraction, message) and may raise to cancel.

**Per-goal work is done once.** A goal's fields are kept in :data:`GOAL_FIELDS`, an
LRU bounded in bytes and keyed by (space content key, goal, field), shared by every
planner of a query, every query to the same goal and the next job in the same
process (CLI, API worker, benchmark).  A planner gets only the fields its spec
``needs``.  Anchoring is described in :mod:`planlab.core.anchoring`.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .core import cspace as cspace_module
from .core.cspace import CSpace, CSpaceMode
from .core.environment import Environment
from .core.errors import InvalidInput
from .core.geometry import obstacle_geometry
from .core.grid import DEFAULT_MAX_VOXELS, Grid, make_grid
from .core.problem import Problem, make_problem
from .core.result import PlanResult, not_found
from .core.verify import PathVerifier
from .planners import PLANNERS, get_planner
from .planners.registry import SPACES, PlannerSpec, family_of

Progress = Callable[[float, str], None]
CSpaceProvider = Callable[[Environment, Grid, CSpaceMode], tuple[CSpace, str]]

#: Bytes of per-goal fields kept per process (a 200x200x72 wavefront is 11.5 MB).
DEFAULT_GOAL_CACHE_BYTES = 256 * 2**20


class GoalFieldCache:
    """Per-goal fields of spaces (a family's ``prepare`` computes them), LRU by bytes.

    ``cache(name, space, goal, compute)`` returns the field ``name`` of ``space`` for the
    goal ``goal`` (a flat index), calling ``compute(name, space, goal)`` on a miss.

    Keyed by the C-space's content key, so two builds of the same map share entries;
    a C-space without a key (built by hand) is computed every time.  The arrays are
    shared: they are made read-only.  Thread-safe; a field is computed outside the lock.
    """

    def __init__(self, max_bytes: int = DEFAULT_GOAL_CACHE_BYTES):
        self.max_bytes = max_bytes
        self._items: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def __call__(self, name: str, space, goal_flat: int, compute: Callable) -> np.ndarray:
        if not getattr(space, "key", None):
            return compute(name, space, goal_flat)
        key = (space.key, int(goal_flat), name)
        with self._lock:
            found = self._items.get(key)
            if found is not None:
                self._items.move_to_end(key)
                self.hits += 1
                return found
            self.misses += 1
        value = compute(name, space, goal_flat)
        value.flags.writeable = False
        with self._lock:
            if key not in self._items and value.nbytes <= self.max_bytes:
                self._items[key] = value
                self._bytes += value.nbytes
                while self._bytes > self.max_bytes:
                    _, dropped = self._items.popitem(last=False)
                    self._bytes -= dropped.nbytes
        return value

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self._bytes = 0

    def stats(self) -> dict:
        with self._lock:
            return {"items": len(self._items), "bytes": self._bytes, "max_bytes": self.max_bytes,
                    "hits": self.hits, "misses": self.misses}


#: This process's cache of per-goal fields.
GOAL_FIELDS = GoalFieldCache()


def build_cspace(env: Environment, grid: Grid, mode: CSpaceMode = "exact") -> tuple[CSpace, str]:
    """The default provider of the box's C-space: always builds (``cache: "none"``)."""
    return cspace_module.build(env, grid, mode), "none"


def resolve_planners(env: Environment, planner_ids: Iterable[str] | None, family: str | None = None) -> list[str]:
    """Expand ``all`` / None to every planner that supports the map's robot kind (of ``family``, when given).

    Every id given is checked against the robot kind (and the family), beside ``all``
    too (``["all", "zzz"]`` is refused, not read as ``["all"]``); ``all`` expands where
    it stands, in registration order, without repeating an id.
    """
    ids = list(planner_ids or ["all"])
    members = family_of(family) if family is not None else list(PLANNERS)
    for planner_id in ids:
        if planner_id == "all":
            continue
        spec = get_planner(planner_id)
        if env.robot.kind not in spec.robot_kinds:
            raise InvalidInput("planners", f"planner {planner_id!r} does not support {env.robot.kind} robots")
        if planner_id not in members:
            raise InvalidInput("planners", f"planner {planner_id!r} is of the family {spec.family!r}, not {family!r}")
    supported = [p for p in members if env.robot.kind in PLANNERS[p].robot_kinds]
    if "all" in ids and not supported:
        raise InvalidInput("planners", f"no planner{' of ' + repr(family) if family else ''} supports {env.robot.kind} robots")
    seen: list[str] = []
    for planner_id in ids:
        for chosen in supported if planner_id == "all" else [planner_id]:
            if chosen not in seen:
                seen.append(chosen)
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
    family: str | None = None,
) -> PlanRequest:
    """Check planners, their params, the grid size and every query; raise :class:`InvalidInput`.

    Cheap (no C-space is built), so a service can refuse a bad job before accepting it.
    """
    if mode not in ("exact", "paper"):
        raise InvalidInput("cspace_mode", f"must be 'exact' or 'paper', got {mode!r}")
    ids = resolve_planners(env, planner_ids, family)
    unknown = set(params or {}) - set(ids)
    if unknown:
        raise InvalidInput("params", f"parameters given for planners not requested: {', '.join(sorted(unknown))}")
    parsed = {pid: get_planner(pid).parse_params((params or {}).get(pid)) for pid in ids}
    grid = make_grid(env, resolution, theta_steps, max_voxels=max_voxels)
    obstacles = obstacle_geometry(env)  # once for every query's check
    problems = [make_problem(env, None, start, goal, obstacles=obstacles)
                for start, goal in (list(queries) if queries else [(None, None)])]
    return PlanRequest(env=env, planners=ids, params=parsed, grid=grid, problems=problems, mode=mode)


# --------------------------------------------------------------------------- planning


def prepare_all(problem: Problem, planner_ids: Iterable[str], verifier: PathVerifier,
                goal_fields: GoalFieldCache | None = None, spaces: dict | None = None) -> dict[Callable, Any]:
    """Each family's ``prepare`` once for ``problem``: ``{prepare function: what it returned}``.

    The planners of one family share its result; each gets the fields its spec ``needs``.
    ``spaces`` maps a space kind to the space its planners plan in (default: ``problem.space``).
    """
    groups: dict[Callable, list[PlannerSpec]] = {}
    for planner_id in planner_ids:
        spec = get_planner(planner_id)
        if spec.prepare is not None:
            groups.setdefault(spec.prepare, []).append(spec)
    cache = goal_fields or GOAL_FIELDS
    out = {}
    for function, specs in groups.items():
        space = spaces[specs[0].space] if spaces else problem.space
        out[function] = function(dataclasses.replace(problem, space=space), space,
                                 [n for spec in specs for n in spec.needs], verifier=verifier, cache=cache)
    return out


def build_spaces(env: Environment, grid: Grid, mode: CSpaceMode, kinds: Iterable[str],
                 provider: CSpaceProvider = None) -> tuple[dict, str, float]:
    """The space of each kind the run's planners plan in: ``(spaces, cache status, C-space build ms)``.

    The box's C-space (``se2_lattice``) comes from ``provider`` (a cache) when given; every
    other kind from its family's builder (:data:`planlab.planners.registry.SPACES`).
    """
    spaces, cache, build_ms = {}, "none", 0.0
    for kind in dict.fromkeys(kinds):
        if kind == "se2_lattice" and provider is not None:
            spaces[kind], cache = provider(env, grid, mode)
            build_ms = spaces[kind].build_ms
        else:
            spaces[kind] = SPACES[kind](env, grid, mode)
            build_ms += getattr(spaces[kind], "build_ms", 0.0)
    return spaces, cache, build_ms


def plan_and_verify(planner_id: str, problem: Problem, space, params, verifier: PathVerifier, prepared=None, *,
                    checked: dict | None = None) -> PlanResult:
    """Run one planner on what its family prepared, finish its path and check it with the independent verifier.

    ``checked`` memoises verdicts by path within a query (planners often agree).
    """
    if prepared is not None and prepared.refusal:
        return not_found(planner_id, prepared.refusal)
    result = get_planner(planner_id).plan(problem, space, params, prepared)
    if prepared is not None:
        result = prepared.complete(result)
    if result.found:
        key = tuple(map(tuple, result.path))
        started = time.perf_counter()
        check = checked.get(key) if checked is not None else None
        if check is None:
            check = verifier.verify(result.path)
            if checked is not None:
                checked[key] = check
        result.verify_ms = round((time.perf_counter() - started) * 1000.0, 4)
        result.verified = check.ok
        if not check.ok:
            result.verification = check.to_json()
    return result


def plan_one(env: Environment, planner: str, *, space: CSpace, start=None, goal=None, params: dict | None = None,
             verifier: PathVerifier | None = None) -> PlanResult:
    """One query with one planner on ``space`` (None: built for it), prepared (from the cache) and verified."""
    spec = get_planner(planner)
    parsed = spec.parse_params(params)
    if space is None:
        space = SPACES[spec.space](env, make_grid(env), "exact")
    problem = make_problem(env, space, start, goal)
    verifier = verifier or PathVerifier(env)
    prepared = prepare_all(problem, [planner], verifier).get(spec.prepare)
    return plan_and_verify(planner, problem, space, parsed, verifier, prepared)


def run_plan(
    env: Environment,
    planner_ids: Sequence[str] | None = None,
    *,
    provider: CSpaceProvider = build_cspace,
    progress: Progress | None = None,
    with_expansion: bool = False,
    goal_fields: GoalFieldCache | None = None,
    **options,
) -> dict:
    """Plan every query with every planner; return the result document.

    ``options`` are those of :func:`validate_plan` (``resolution``, ``theta_steps``,
    ``queries`` as ``(start, goal)`` pairs, ``params``, ``mode``, ``max_voxels``, ``family``).
    Raises :class:`InvalidInput` for bad input; a query without a path is a result with
    ``found: false`` and a reason, not an error.  ``timings_ms`` splits the work:
    ``cspace`` (look-up or build), ``prepare`` (the families' prepare: anchoring and the goals' fields),
    ``plan`` (the planners' searches), ``verify``.
    """
    report = progress or (lambda fraction, message: None)
    request = validate_plan(env, planner_ids, **options)
    grid, ids, parsed, problems, mode = request.grid, request.planners, request.params, request.problems, request.mode
    goal_fields = goal_fields or GOAL_FIELDS

    kinds = [get_planner(planner_id).space for planner_id in ids]
    report(0.0, f"building C-space {grid.shape[0]}x{grid.shape[1]}x{grid.shape[2]}" if "se2_lattice" in kinds
           else f"building the {', '.join(dict.fromkeys(kinds))} space")
    started = time.perf_counter()
    spaces, cache, build_ms = build_spaces(env, grid, mode, kinds, provider)
    cspace_ms = (time.perf_counter() - started) * 1000.0
    verifier = PathVerifier(env)
    results: list[dict] = []
    prepare_ms = plan_ms = verify_ms = 0.0
    total = len(problems) * len(ids)
    done = 0
    for query_index, problem in enumerate(problems):
        started = time.perf_counter()
        prepared = prepare_all(problem, ids, verifier, goal_fields, spaces)
        prepare_ms += (time.perf_counter() - started) * 1000.0
        checked: dict = {}
        for planner_id in ids:
            spec = get_planner(planner_id)
            report(0.1 + 0.9 * done / total, f"query {query_index + 1}/{len(problems)}: {planner_id}")
            space = spaces[spec.space]
            result = plan_and_verify(planner_id, dataclasses.replace(problem, space=space), space, parsed[planner_id],
                                     verifier, prepared.get(spec.prepare), checked=checked)
            plan_ms += result.metrics.time_ms
            verify_ms += result.verify_ms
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
        "timings_ms": {"cspace": round(cspace_ms, 3), "cspace_build": round(build_ms, 3),
                       "prepare": round(prepare_ms, 3), "plan": round(plan_ms, 3), "verify": round(verify_ms, 3)},
        "results": results,
    }
