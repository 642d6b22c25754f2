"""One planning run, as the CLI, the job service and the benchmark all do it.

environment -> grid -> C-space (built, or taken from a cache) -> for each query:
anchor start and goal on the grid -> the goal's shared fields (wavefront, link
distances; cached per goal) -> each planner -> connecting moves -> independent
verification -> the result document of ``planlab plan --json``.  Pure computation
over core and planners: no files, no database; a ``progress`` callback reports
(fraction, message) and may raise to cancel.

**Anchoring.** The planners search between voxels; a query may ask for any free
configuration.  The start's anchor is the voxel whose cell holds it, at the nearest
θ-layer; its path begins with the connecting moves from the asked start to that
voxel's centre: a translation at the asked θ, then a rotation to the layer (or the
rotation first when the translation collides).  When both orders collide, or the
voxel is blocked, the neighbouring cells and the other nearest layer are tried,
nearest first; when none connects, every planner answers ``found: false`` with the
reason (which obstacle the nearest connection hits).  The goal likewise, in reverse.
The connecting moves are checked by the verifier (exact), are ``"connect"``
segments of the path, count in its length and rotation, and not in its
reconfigurations (the paper counts direction changes of the box on the grid).

**Per-goal work is done once.** A goal's wavefront and link distances are kept in
:data:`GOAL_FIELDS`, an LRU bounded in bytes and keyed by (C-space content key, goal
voxel, field), shared by every planner of a query, every query to the same goal and
the next job in the same process (CLI, API worker, benchmark).  A planner gets only
the fields its spec ``needs``.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence

import numpy as np

from .core import cspace as cspace_module
from .core.cspace import CSpace, CSpaceMode
from .core.environment import Environment
from .core.errors import InvalidInput
from .core.geometry import obstacle_geometry
from .core.grid import DEFAULT_MAX_VOXELS, Grid, make_grid
from .core.lattice import VOXEL
from .core.problem import Problem, compute_goal_field, make_problem
from .core.result import PlanResult, Segment, not_found
from .core.verify import PathVerifier
from .planners import BOX_PUSHING, PLANNERS, get_planner

Progress = Callable[[float, str], None]
CSpaceProvider = Callable[[Environment, Grid, CSpaceMode], tuple[CSpace, str]]
Configuration = tuple[float, float, float]

#: Bytes of per-goal fields kept per process (a 200x200x72 wavefront is 11.5 MB).
DEFAULT_GOAL_CACHE_BYTES = 256 * 2**20


class GoalFieldCache:
    """Per-goal fields of C-spaces (see :func:`planlab.core.problem.compute_goal_field`), LRU by bytes.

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

    def __call__(self, name: str, space: CSpace, goal_flat: int) -> np.ndarray:
        if not space.key:
            return compute_goal_field(name, space, goal_flat)
        key = (space.key, int(goal_flat), name)
        with self._lock:
            found = self._items.get(key)
            if found is not None:
                self._items.move_to_end(key)
                self.hits += 1
                return found
            self.misses += 1
        value = compute_goal_field(name, space, goal_flat)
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
    """The default provider: always builds (``cache: "none"``)."""
    return cspace_module.build(env, grid, mode), "none"


def resolve_planners(env: Environment, planner_ids: Iterable[str] | None) -> list[str]:
    """Expand ``all`` / None to the paper's seven and check each id against the robot kind.

    Every id given is checked, beside ``all`` too (``["all", "zzz"]`` is refused, not read
    as ``["all"]``); ``all`` expands where it stands, without repeating an id.
    """
    ids = list(planner_ids or ["all"])
    for planner_id in ids:
        if planner_id != "all" and env.robot.kind not in get_planner(planner_id).robot_kinds:
            raise InvalidInput("planners", f"planner {planner_id!r} does not support {env.robot.kind} robots")
    paper = [p for p in BOX_PUSHING if env.robot.kind in PLANNERS[p].robot_kinds]
    seen: list[str] = []
    for planner_id in ids:
        for chosen in paper if planner_id == "all" else [planner_id]:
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
    obstacles = obstacle_geometry(env)  # once for every query's check
    problems = [make_problem(env, None, start, goal, obstacles=obstacles)
                for start, goal in (list(queries) if queries else [(None, None)])]
    return PlanRequest(env=env, planners=ids, params=parsed, grid=grid, problems=problems, mode=mode)


# --------------------------------------------------------------------------- anchoring


@dataclass
class Connection:
    """How a query's asked start and goal meet the grid (see the module docstring)."""

    start_moves: list[Configuration] = field(default_factory=list)  # asked start ... start voxel centre
    goal_moves: list[Configuration] = field(default_factory=list)  # goal voxel centre ... asked goal
    reason: str | None = None  # why the query cannot be connected; None when it can


def anchor(problem: Problem, verifier: PathVerifier) -> Connection:
    """Choose the start and goal voxels of ``problem`` (sets its anchors) and the moves to them."""
    connection = Connection()
    for name in ("start", "goal"):
        asked = getattr(problem, name)
        found = _connect(problem.space, asked, verifier)
        if isinstance(found, str):
            connection.reason = f"the {name} {_fmt(asked)} cannot be connected to the grid: {found}"
            return connection
        voxel, moves = found
        setattr(problem, f"{name}_anchor", voxel)
        if name == "start":
            connection.start_moves = moves
        else:
            connection.goal_moves = moves[::-1]
    return connection


def _connect(space: CSpace, asked: Configuration, verifier: PathVerifier):
    """``(voxel, [asked, ..., centre])`` for the nearest voxel that connects, else the reason."""
    grid = space.grid
    k0, j0, i0 = grid.voxel_of(asked)
    offset = ((asked[2] % 360.0) / grid.theta_step_deg - k0 + grid.nt / 2) % grid.nt - grid.nt / 2  # in layers, wrapped
    other = (k0 + (1 if offset > 0 else -1)) % grid.nt  # the other layer next to the asked θ
    candidates = []
    for k in dict.fromkeys((k0, other)):
        for j in range(max(j0 - 1, 0), min(j0 + 2, grid.ny)):
            for i in range(max(i0 - 1, 0), min(i0 + 2, grid.nx)):
                x, y, theta = grid.configuration_of((k, j, i))
                turn = abs((theta - asked[2] + 180.0) % 360.0 - 180.0)
                # nearest first; ties (a point on a cell's corner) to the cell that holds the point
                distance = round(math.hypot(x - asked[0], y - asked[1]), 9)
                candidates.append((distance, round(turn, 9), (k, j, i) != (k0, j0, i0), (k, j, i)))
    candidates.sort()
    blocked = hit = None  # the nearest failure of each kind, for the reason
    for *_, voxel in candidates:
        if space.bits[voxel] & VOXEL:
            blocked = blocked or f"its voxel {list(voxel)} is blocked at resolution {grid.resolution:g}"
            continue
        centre = grid.configuration_of(voxel)
        orders = ([asked, (centre[0], centre[1], asked[2]), centre], [asked, (asked[0], asked[1], centre[2]), centre])
        for moves in orders:
            moves = _without_repeats(moves)
            if len(moves) == 1:
                return voxel, []
            check = verifier.verify(moves)
            if check.ok:
                return voxel, moves
            hit = hit or f"the move to the nearest free centre {_fmt(centre)} (voxel {list(voxel)}) hits {check.failure['hits']}"
    return "; ".join(filter(None, (blocked, hit))) + "; try a finer grid or move it away from the obstacle"


def _without_repeats(moves: list[Configuration]) -> list[Configuration]:
    out = [moves[0]]
    for q in moves[1:]:
        if any(abs(a - b) > 1e-9 for a, b in zip(q, out[-1])):
            out.append(q)
    return out


def _fmt(configuration) -> str:
    x, y, theta = configuration
    return f"({x:g}, {y:g}, {theta:g}°)"


def connected(result: PlanResult, connection: Connection) -> PlanResult:
    """``result`` with the connecting moves before and after its grid path."""
    if not result.found or not (connection.start_moves or connection.goal_moves):
        return result
    before = [_connect_segment(a, b) for a, b in zip(connection.start_moves, connection.start_moves[1:])]
    after = [_connect_segment(a, b) for a, b in zip(connection.goal_moves, connection.goal_moves[1:])]
    head = [list(q) for q in connection.start_moves[:-1]]
    tail = [list(q) for q in connection.goal_moves[1:]]
    result.path = head + result.path + tail
    result.segments = before + result.segments + after
    for segment in before + after:
        a, b = segment.start, segment.end
        result.metrics.length += math.hypot(b[0] - a[0], b[1] - a[1])
        result.metrics.rotation_deg += abs((b[2] - a[2] + 180.0) % 360.0 - 180.0)
    result.metrics.length = round(result.metrics.length, 9)
    result.metrics.rotation_deg = round(result.metrics.rotation_deg, 9)
    return result


def _connect_segment(a: Configuration, b: Configuration) -> Segment:
    return Segment.model_construct(direction="connect", moves=1, start=[round(v, 9) for v in a], end=[round(v, 9) for v in b])


# --------------------------------------------------------------------------- planning


def prepare(problem: Problem, planner_ids: Iterable[str]) -> None:
    """Compute (or take from the cache) the goal fields the planners need, before any search."""
    for name in dict.fromkeys(n for pid in planner_ids for n in get_planner(pid).needs):
        problem.goal_field(name)


def plan_and_verify(planner_id: str, problem: Problem, space: CSpace, params, verifier: PathVerifier, *,
                    connection: Connection | None = None, checked: dict | None = None) -> PlanResult:
    """Run one planner, add the connecting moves and check the path with the independent verifier.

    ``checked`` memoises verdicts by path within a query (planners often agree).
    """
    if connection is not None and connection.reason:
        return not_found(planner_id, connection.reason)
    result = get_planner(planner_id).plan(problem, space, params)
    if connection is not None:
        result = connected(result, connection)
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
    """One query with one planner on ``space``, anchored, prepared from the cache and verified."""
    spec = get_planner(planner)
    parsed = spec.parse_params(params)
    problem = make_problem(env, space, start, goal)
    problem.field_provider = GOAL_FIELDS
    verifier = verifier or PathVerifier(env)
    connection = anchor(problem, verifier)
    if not connection.reason:
        prepare(problem, [planner])
    return plan_and_verify(planner, problem, space, parsed, verifier, connection=connection)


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
    ``queries`` as ``(start, goal)`` pairs, ``params``, ``mode``, ``max_voxels``).
    Raises :class:`InvalidInput` for bad input; a query without a path is a result with
    ``found: false`` and a reason, not an error.  ``timings_ms`` splits the work:
    ``cspace`` (look-up or build), ``prepare`` (anchoring and the goals' fields),
    ``plan`` (the planners' searches), ``verify``.
    """
    report = progress or (lambda fraction, message: None)
    request = validate_plan(env, planner_ids, **options)
    grid, ids, parsed, problems, mode = request.grid, request.planners, request.params, request.problems, request.mode
    goal_fields = goal_fields or GOAL_FIELDS

    report(0.0, f"building C-space {grid.shape[0]}x{grid.shape[1]}x{grid.shape[2]}")
    started = time.perf_counter()
    space, cache = provider(env, grid, mode)
    cspace_ms = (time.perf_counter() - started) * 1000.0
    verifier = PathVerifier(env)
    results: list[dict] = []
    prepare_ms = plan_ms = verify_ms = 0.0
    total = len(problems) * len(ids)
    done = 0
    for query_index, problem in enumerate(problems):
        problem.space = space
        problem.field_provider = goal_fields
        started = time.perf_counter()
        connection = anchor(problem, verifier)
        if not connection.reason:
            prepare(problem, ids)
        prepare_ms += (time.perf_counter() - started) * 1000.0
        checked: dict = {}
        for planner_id in ids:
            report(0.1 + 0.9 * done / total, f"query {query_index + 1}/{len(problems)}: {planner_id}")
            result = plan_and_verify(planner_id, problem, space, parsed[planner_id], verifier,
                                     connection=connection, checked=checked)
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
        "timings_ms": {"cspace": round(cspace_ms, 3), "cspace_build": round(space.build_ms, 3),
                       "prepare": round(prepare_ms, 3), "plan": round(plan_ms, 3), "verify": round(verify_ms, 3)},
        "results": results,
    }
