"""The box-pushing paper's experiment (section 5.1, Tables 1 and 2), reproducible.

For each environment and each resolution, ``queries`` random start/goal pairs are
drawn (seeded) among the free voxels, the goal's wavefront is computed, the start is
drawn among the voxels that reach the goal, and every heuristic plans the query.
Each path is checked by the independent verifier.  The statistics per planner are
the paper's: average, max, min and standard deviation of reconfigurations and of
time, plus length.

The work is split into tasks, one per (environment, resolution), so that a worker
pool or a Dask cluster can fan it out: :func:`make_tasks` -> :func:`run_task` (pure,
picklable) -> :func:`summarise`.
"""

from __future__ import annotations

import statistics
import time
from typing import Callable, Iterable, Sequence

import numpy as np

from .core import cspace as cspace_module
from .core.environment import Environment, parse_environment
from .core.grid import make_grid
from .core.problem import Problem
from .core.verify import PathVerifier
from .pipeline import plan_and_verify, prepare_all
from .planners.box_pushing._query import LatticeQuery, voxel_query
from .planners import BOX_PUSHING, get_planner

DEFAULT_RESOLUTIONS = (1.0, 0.5)


def make_tasks(
    environments: Sequence[Environment],
    *,
    environment_ids: Sequence[str] | None = None,
    queries: int = 20,
    seed: int = 0,
    resolutions: Iterable[float] = DEFAULT_RESOLUTIONS,
    theta_steps: int = 72,
    planners: Sequence[str] = BOX_PUSHING,
    verify: bool = True,
) -> list[dict]:
    """One JSON-serialisable task per (environment, resolution).

    ``environment_ids`` name each environment uniquely (the store's ids, or the files'
    paths); rows and checks are keyed by them, so two maps of the same name stay apart.
    Default: the position in ``environments``.
    """
    if environment_ids is None:
        environment_ids = [str(index) for index in range(len(environments))]
    if len(environment_ids) != len(environments):
        raise ValueError("one environment id per environment")
    tasks = []
    for env_index, (env, env_id) in enumerate(zip(environments, environment_ids)):
        for res_index, resolution in enumerate(resolutions):
            make_grid(env, resolution, theta_steps)  # refuse an oversized grid before any work
            tasks.append({
                "environment": env.to_json(),
                "environment_id": str(env_id),
                "resolution": float(resolution),
                "theta_steps": int(theta_steps),
                "queries": int(queries),
                "seed": int(seed) * 1_000_003 + env_index * 1009 + res_index,
                "planners": list(planners),
                "verify": bool(verify),
            })
    return tasks


def draw_queries(space, rng: np.random.Generator, count: int, attempts: int = 50) -> list[tuple[LatticeQuery, float]]:
    """``count`` random (voxel-to-voxel query, wavefront ms) pairs whose start reaches the goal.

    The goal's wavefront, computed to draw a start that reaches it, is kept in the
    query: the planners that need it do not compute it again.
    """
    from .core.lattice import VOXEL
    from .core.search import wavefront

    grid = space.grid
    free = np.flatnonzero((space.flat & VOXEL) == 0)
    out: list[tuple[LatticeQuery, float]] = []
    if free.size < 2:
        return out
    tries = 0
    while len(out) < count and tries < count * attempts:
        tries += 1
        goal = int(rng.choice(free))
        started = time.perf_counter()
        dist = wavefront(space.flat, goal, grid.nt, grid.ny, grid.nx)
        wave_ms = (time.perf_counter() - started) * 1000.0
        reachable = np.flatnonzero(dist > 0)
        if reachable.size == 0:
            continue
        start = int(rng.choice(reachable))
        query = voxel_query(space, space.voxel(start), space.voxel(goal))
        query.fields["wavefront"] = dist
        out.append((query, wave_ms))
    return out


def run_task(task: dict, progress: Callable[[int], None] | None = None) -> dict:
    """Run one (environment, resolution) task; returns its rows and timings."""
    env = parse_environment(task["environment"])
    grid = make_grid(env, task["resolution"], task["theta_steps"])
    space = cspace_module.build(env, grid, stats=True)
    rng = np.random.default_rng(task["seed"])
    verifier = PathVerifier(env) if task.get("verify", True) else None
    drawn = draw_queries(space, rng, task["queries"])
    rows = []
    for query, (prepared, wave_ms) in enumerate(drawn):
        grid = space.grid
        problem = Problem(env, space, grid.configuration_of(prepared.start_voxel), grid.configuration_of(prepared.goal_voxel))
        for planner_id in task["planners"]:
            spec = get_planner(planner_id)
            params = spec.parse_params({"seed": task["seed"] + query} if planner_id == "wrn" else {})
            if verifier is not None:
                result = plan_and_verify(planner_id, problem, space, params, verifier, prepared)
            else:
                result = spec.plan(problem, space, params, prepared)
            rows.append({
                "environment_id": task.get("environment_id"),
                "environment": env.name,
                "resolution": task["resolution"],
                "query": query,
                "planner": planner_id,
                "found": result.found,
                "reconfigurations": result.metrics.reconfigurations,
                "length": result.metrics.length,
                "moves": result.metrics.moves,
                "time_ms": round(result.metrics.time_ms, 4),
                "expanded": result.metrics.expanded,
                "verified": result.verified,
            })
        if progress:
            progress(1)
    return {
        "environment_id": task.get("environment_id"),
        "environment": env.name,
        "resolution": task["resolution"],
        "shape": list(grid.shape),
        "cspace_ms": space.build_ms,
        "cspace_stats": space.stats,
        "wavefront_ms": [w for _, w in drawn],
        "rows": rows,
    }


def _stats(values: list[float]) -> dict:
    if not values:
        return {"mean": None, "max": None, "min": None, "std": None, "median": None, "n": 0}
    return {
        "mean": round(statistics.fmean(values), 4),
        "max": round(max(values), 4),
        "min": round(min(values), 4),
        "std": round(statistics.pstdev(values), 4) if len(values) > 1 else 0.0,
        "median": round(statistics.median(values), 4),
        "n": len(values),
    }


def summarise(outputs: Sequence[dict]) -> dict:
    """The paper's Tables 1 and 2 (and length) per planner, over every task's rows."""
    rows = [row for out in outputs for row in out["rows"]]
    planners = list(dict.fromkeys(row["planner"] for row in rows))
    tables = {}
    for metric in ("reconfigurations", "time_ms", "length"):
        tables[metric] = {p: _stats([r[metric] for r in rows if r["planner"] == p and r["found"]]) for p in planners}
    return {
        "tables": tables,
        "timings_ms": {
            "cspace": _stats([out["cspace_ms"] for out in outputs]),
            "wavefront": _stats([w for out in outputs for w in out["wavefront_ms"]]),
        },
        "cspace": [
            {"environment_id": out.get("environment_id"), "environment": out["environment"],
             "resolution": out["resolution"], "shape": out["shape"],
             "build_ms": round(out["cspace_ms"], 3), **out["cspace_stats"]}
            for out in outputs
        ],
        "checks": checks(rows),
        "rows": rows,
    }


def checks(rows: Sequence[dict]) -> dict:
    """The experiment's promises, counted: every path verified, A*RR never above another planner."""
    by_query: dict[tuple, dict[str, dict]] = {}
    for row in rows:
        key = (row.get("environment_id"), row["environment"], row["resolution"], row["query"])
        by_query.setdefault(key, {})[row["planner"]] = row
    astar_rr_worse = 0
    for planners in by_query.values():
        best = planners.get("astar_rr")
        if best is None or not best["found"]:
            continue
        astar_rr_worse += sum(1 for r in planners.values() if r["found"] and r["reconfigurations"] < best["reconfigurations"])
    return {
        "queries": len(by_query),
        "paths": sum(1 for r in rows if r["found"]),
        "not_found": sum(1 for r in rows if not r["found"]),
        "unverified": sum(1 for r in rows if r["found"] and r["verified"] is False),
        "astar_rr_beaten": astar_rr_worse,
    }


PAPER_TABLES = {
    "reconfigurations": {
        "wrn": (22.08, 51, 4, 11.02), "wpn": (12.16, 27, 2, 8.06), "astar_c": (13.1, 40, 3, 8.65),
        "astar_rr": (6.98, 14, 3, 2.29), "tcmr": (5.84, 12, 2, 2.39), "tclv": (5.94, 13, 2, 2.4), "rg": (5.2, 10, 2, 1.92),
    },
    "time_ms": {
        "wrn": (375.08, 377, 375, 0.34), "wpn": (375, 375, 375, 0), "astar_c": (24948.3, 272625, 1, 53531.45),
        "astar_rr": (1174.34, 10062, 1, 2109.2), "tcmr": (375.02, 376, 375, 0.14), "tclv": (375.02, 376, 375, 0.14),
        "rg": (421, 438, 406, 9.78),
    },
}


def format_tables(summary: dict) -> str:
    """Tables 1 and 2 as text, with the paper's averages beside ours."""
    lines = []
    titles = {"reconfigurations": "Table 1. Reconfigurations", "time_ms": "Table 2. Time (ms)", "length": "Length (world units)"}
    for metric, title in titles.items():
        table = summary["tables"].get(metric, {})
        lines.append(title)
        header = f"{'method':<10}{'average':>11}{'max':>11}{'min':>11}{'std':>11}"
        if metric in PAPER_TABLES:
            header += f"{'paper avg':>12}"
        lines.append(header)
        for planner, row in table.items():
            if row["n"] == 0:
                lines.append(f"{planner:<10}{'-':>11}")
                continue
            line = f"{planner:<10}{row['mean']:>11.2f}{row['max']:>11.2f}{row['min']:>11.2f}{row['std']:>11.2f}"
            if metric in PAPER_TABLES and planner in PAPER_TABLES[metric]:
                line += f"{PAPER_TABLES[metric][planner][0]:>12.2f}"
            lines.append(line)
        lines.append("")
    timing = summary["timings_ms"]
    lines.append(
        f"C-space build: median {timing['cspace']['median']} ms over {timing['cspace']['n']} grids; "
        f"wavefront: median {timing['wavefront']['median']} ms over {timing['wavefront']['n']} goals"
    )
    grids = summary.get("cspace", [])
    if grids and all("voxels_decided_by_bbox" in g for g in grids):
        voxels = sum(g["voxels"] for g in grids)
        by_bbox = sum(g["voxels_decided_by_bbox"] for g in grids)
        rows = sum(g["scanline_rows"] for g in grids)
        tests = sum(g["paper_intersection_tests"] for g in grids)
        lines.append(
            f"Exact C-space: {100 * by_bbox / voxels:.1f} % of {voxels:,} voxels lie outside every C-obstacle piece's "
            f"bounding box; no voxel is tested against a polygon ({rows:,} scanline rows instead of the paper's "
            f"{tests:,} voxel-obstacle intersection tests)"
        )
    checks_ = summary["checks"]
    lines.append(
        f"{checks_['queries']} queries, {checks_['paths']} paths, {checks_['unverified']} unverified, "
        f"{checks_['not_found']} not found; A*RR beaten on reconfigurations: {checks_['astar_rr_beaten']} times"
    )
    return "\n".join(lines)


#: A small map that every planner solves in milliseconds (a polygon robot, one pillar):
#: the warm-up's, the API tests' and the load script's.
SMALL_ENVIRONMENT = {
    "name": "small",
    "bounds": [0, 0, 20, 20],
    "obstacles": [{"id": "pillar", "polygon": [[8, 8], [12, 8], [12, 12], [8, 12]]}],
    "robot": {"kind": "polygon", "footprint": [[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]], "margin": 0.2},
    "start": [2, 2, 0],
    "goal": [18, 18, 90],
}


def warm_up() -> None:
    """Compile (or load from the cache) every kernel on a tiny problem, so timings exclude it."""
    from .core.problem import make_problem

    env = parse_environment(SMALL_ENVIRONMENT)
    space = cspace_module.build(env, make_grid(env, 1.0, 8), stats=True)
    cspace_module.build(env, make_grid(env, 1.0, 8), "paper", progress=lambda fraction, message: None)
    problem = make_problem(env, space)
    verifier = PathVerifier(env)
    prepared = prepare_all(problem, BOX_PUSHING, verifier)
    for planner_id in BOX_PUSHING:
        plan_and_verify(planner_id, problem, space, get_planner(planner_id).parse_params({}), verifier,
                        prepared.get(get_planner(planner_id).prepare))
