"""The classic benchmark (``planlab bench --family classic``): the survey's and the chapter's planners.

Two parts, both for point and disc robots:

1. **The maps.** On every shipped map with a point robot, ``queries`` random start/goal
   pairs (free, seeded; a pair the grid planners find unreachable is kept and counted as
   a failure for all): every planner of the ``grid``, ``bug`` and ``fields`` families
   through the pipeline (anchored, verified), reporting per planner its success rate,
   mean length, mean time and expansions, and the length over the grid optimum
   (Dijkstra's); then the chapter's PSO shortening (:func:`~planlab.planners.
   postprocess.pso_smooth`) of A*'s path.  The survey's claims are read off the table:
   A* the most efficient of the optimal ones, Bellman-Ford optimal but costly, Bug
   suboptimal and longer.
2. **A large grid** (``--size``, 1000 × 1000 by default, 20 % of the cells blocked at
   random, seeded, 8-connected, corner to corner): Dijkstra and A* (octile) timed
   (median of ``repeats``; wall and CPU), Bellman-Ford once, and D* Lite's replan after
   a change of 1 % of the map against a fresh A*'s expansions (``obstacle_ahead``: a
   block appears across the path ahead of the robot, the case D* Lite is made for;
   ``scattered``: 1 % of all cells toggled at random, its hard case).

The issue's targets (one core, kernels warm): A* <= 100 ms, Dijkstra <= 200 ms at
1000 x 1000, a D* Lite replan <= 20 % of a fresh A*'s expansions; printed beside the
figures, never asserted.
"""

from __future__ import annotations

import math
import os
import statistics
import time

import numpy as np

from .core.environment import Environment
from .core.geometry import obstacle_geometry
from .core.occupancy import OccupancyGrid
from .pipeline import run_plan
from .planners import PLANNERS
from .planners.grid import DStarLite, astar, bellman_ford, dijkstra
from .planners.postprocess import pso_smooth

#: The families of the classic benchmark, in the order of its table.
FAMILIES = ("grid", "bug", "fields")

BLOCKED_SHARE = 0.2
CHANGE_SHARE = 0.01
TARGETS = {"astar_ms": 100.0, "dijkstra_ms": 200.0, "replan_expansion_ratio": 0.20}


def random_free(size: int, seed: int) -> np.ndarray:
    free = np.random.default_rng(seed).random((size, size)) >= BLOCKED_SHARE
    free[0, 0] = free[-1, -1] = True
    return free


def warm_up() -> None:
    grid = OccupancyGrid.from_array(np.ones((4, 4), dtype=bool))
    dijkstra(grid, (0, 0), (3, 3))
    astar(grid, (0, 0), (3, 3))
    planner = DStarLite(grid, (0, 0), (3, 3))
    planner.plan()
    planner.move_start((1, 1))
    planner.update([(2, 2)], grid)
    planner.replan()


def timed(search, repeats: int) -> dict:
    """Median wall and CPU milliseconds of ``repeats`` runs (after one untimed run), and the last result."""
    search()
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        result = search()
        wall.append((time.perf_counter() - w0) * 1000.0)
        cpu.append((time.process_time() - c0) * 1000.0)
    return {"median_ms": statistics.median(wall), "cpu_median_ms": statistics.median(cpu), "min_ms": min(wall),
            "expanded": result.expanded, "cost": result.cost, "found": result.found}


def replan_case(free: np.ndarray, kind: str, seed: int) -> dict:
    """D* Lite's first search, one change of ``kind``, its replan against a fresh A*."""
    size = free.shape[0]
    goal = (size - 1, size - 1)
    planner = DStarLite(OccupancyGrid.from_array(free), (0, 0), goal)
    w0 = time.perf_counter()
    path = planner.plan()
    plan_ms = (time.perf_counter() - w0) * 1000.0
    changed = free.copy()
    if kind == "obstacle_ahead":
        walked = path.cells[len(path.cells) // 8]
        planner.move_start(tuple(walked))
        side = int(round(size * math.sqrt(CHANGE_SHARE)))
        centre = path.cells[min(len(path.cells) // 8 + side, len(path.cells) - 1)]
        j, i = np.clip(centre - side // 2, 0, size - side)
        changed[j : j + side, i : i + side] = False
    else:
        cells = np.random.default_rng(seed).choice(size * size, size=int(CHANGE_SHARE * size * size), replace=False)
        changed.flat[cells] = ~changed.flat[cells]
    changed[planner.start] = changed[goal] = True
    grid = OccupancyGrid.from_array(changed)
    w0 = time.perf_counter()
    planner.update(np.argwhere(changed != free), grid)
    repaired = planner.replan()
    replan_ms = (time.perf_counter() - w0) * 1000.0
    w0 = time.perf_counter()
    fresh = astar(grid, planner.start, goal)
    fresh_ms = (time.perf_counter() - w0) * 1000.0
    same = repaired.found == fresh.found and (not fresh.found or math.isclose(repaired.cost, fresh.cost, rel_tol=1e-12))
    return {
        "cells_changed": int((changed != free).sum()), "first_plan_expanded": planner.expanded[0],
        "first_plan_ms": plan_ms, "replan_expanded": planner.expanded[-1], "replan_ms": replan_ms,
        "fresh_astar_expanded": fresh.expanded, "fresh_astar_ms": fresh_ms,
        "expansion_ratio": planner.expanded[-1] / max(fresh.expanded, 1), "same_cost": same,
    }


def draw_pairs(env: Environment, rng: np.random.Generator, count: int, attempts: int = 200) -> list[tuple]:
    """``count`` random (start, goal) pairs of free points, at least a quarter of the map's diagonal apart."""
    from .core.errors import InvalidInput
    from .core.problem import make_problem

    x0, y0, x1, y1 = env.bounds
    diagonal = math.hypot(x1 - x0, y1 - y0)
    obstacles = obstacle_geometry(env)
    pairs: list[tuple] = []
    for _ in range(count * attempts):
        if len(pairs) == count:
            break
        start, goal = (tuple(float(v) for v in rng.uniform((x0, y0), (x1, y1)).round(3)) for _ in range(2))
        if math.dist(start, goal) < diagonal / 4:
            continue
        try:
            make_problem(env, None, start, goal, obstacles=obstacles)
        except InvalidInput:
            continue
        pairs.append((start, goal))
    return pairs


def _mean(values):
    values = [v for v in values if v is not None]
    return round(statistics.fmean(values), 4) if values else None


def run_maps(environments: list[Environment], queries: int = 5, seed: int = 0, progress=None) -> dict:
    """Part 1: every classic planner on random queries of every map (see the module docstring)."""
    planners = [pid for pid, spec in PLANNERS.items() if spec.family in FAMILIES]
    rows: list[dict] = []
    smoothing: list[dict] = []
    for index, env in enumerate(environments):
        rng = np.random.default_rng(seed * 1_000_003 + index)
        pairs = draw_pairs(env, rng, queries)
        if not pairs:
            continue
        document = run_plan(env, planners, queries=pairs)
        optimum = {e["query"]: e["metrics"]["length"] for e in document["results"] if e["planner"] == "dijkstra" and e["found"]}
        for entry in document["results"]:
            best = optimum.get(entry["query"])
            rows.append({"environment": env.name, "query": entry["query"], "planner": entry["planner"],
                         "found": entry["found"] and entry["verified"] is True, "reason": entry.get("reason"),
                         "length": entry["metrics"]["length"] if entry["found"] else None,
                         "over_optimum": round(entry["metrics"]["length"] / best, 4) if entry["found"] and best else None,
                         "time_ms": round(entry["metrics"]["time_ms"], 4), "expanded": entry["metrics"]["expanded"]})
            if entry["planner"] == "astar" and entry["found"]:
                path = np.asarray(entry["path"])[:, :2]
                smoothed = pso_smooth(path, obstacle_geometry(env), env.bounds, radius=env.robot.margin, seed=seed)
                smoothing.append({"environment": env.name, "query": entry["query"], "before": round(smoothed.length_before, 4),
                                  "after": round(smoothed.length_after, 4), "shortening": round(smoothed.shortening, 4),
                                  "collision_free": smoothed.collision_free})
        if progress:
            progress(index + 1)
    table = {}
    for planner in planners:
        mine = [r for r in rows if r["planner"] == planner]
        table[planner] = {"queries": len(mine), "success": round(sum(r["found"] for r in mine) / max(len(mine), 1), 4),
                          "length": _mean(r["length"] for r in mine), "over_optimum": _mean(r["over_optimum"] for r in mine),
                          "time_ms": _mean(r["time_ms"] for r in mine), "expanded": _mean(r["expanded"] for r in mine)}
    return {"planners": table, "rows": rows, "pso_smoothing": smoothing, "claims": survey_claims(table)}


def survey_claims(table: dict) -> dict:
    """The survey's three claims, read off the table: each True, False or None (not measured)."""
    def get(planner, key):
        return table.get(planner, {}).get(key)

    optimal = [p for p in ("dijkstra", "bellman_ford", "astar") if get(p, "time_ms") is not None]
    fastest = min(optimal, key=lambda p: (get(p, "expanded"), get(p, "time_ms"))) if optimal else None
    bugs = [get(p, "over_optimum") for p in ("bug1", "bug2") if get(p, "over_optimum") is not None]
    return {
        "astar_most_efficient": None if fastest is None else fastest == "astar",
        "bellman_ford_optimal_but_costly": None if get("bellman_ford", "over_optimum") is None else bool(
            abs(get("bellman_ford", "over_optimum") - 1) < 1e-6 and get("bellman_ford", "time_ms") >= get("astar", "time_ms")),
        "bug_suboptimal_and_longer": None if not bugs else all(b > 1 for b in bugs),
    }


def run_large_grid(size: int = 1000, repeats: int = 5, seed: int = 0) -> dict:
    """Part 2: the large grid (see the module docstring)."""
    load_before = os.getloadavg()
    warm_up()
    free = random_free(size, seed)
    grid = OccupancyGrid.from_array(free)
    start, goal = (0, 0), (size - 1, size - 1)
    started = time.perf_counter()
    bf = bellman_ford(grid, start, goal)
    bf_ms = (time.perf_counter() - started) * 1000.0
    return {
        "map": {"size": size, "blocked_share": BLOCKED_SHARE, "seed": seed, "connectivity": 8, "repeats": repeats},
        "dijkstra": timed(lambda: dijkstra(grid, start, goal), repeats),
        "astar_octile": timed(lambda: astar(grid, start, goal, heuristic="octile"), repeats),
        "bellman_ford": {"ms": bf_ms, "expanded": bf.expanded, "cost": bf.cost, "found": bf.found},
        "dstar_lite": {kind: replan_case(free, kind, seed) for kind in ("obstacle_ahead", "scattered")},
        "targets": TARGETS,
        "load_average": {"before": list(load_before), "after": list(os.getloadavg())},
    }


def format_report(report: dict) -> str:
    lines = ["Classic planners on the point-robot maps (random queries; length over Dijkstra's grid optimum):",
             f"{'planner':<14}{'success':>8}{'length':>10}{'x optimum':>11}{'ms':>10}{'expanded':>11}"]
    for planner, row in report["maps"]["planners"].items():
        fmt = lambda v, spec: format(v, spec) if v is not None else "-"
        lines.append(f"{planner:<14}{row['success']:>8.0%}{fmt(row['length'], '>10.2f')}{fmt(row['over_optimum'], '>11.3f')}"
                     f"{fmt(row['time_ms'], '>10.2f')}{fmt(row['expanded'], '>11.0f')}")
    smooth = report["maps"]["pso_smoothing"]
    if smooth:
        lines.append(f"PSO smoothing of A*'s paths: mean {statistics.fmean(s['before'] for s in smooth):.3f} -> "
                     f"{statistics.fmean(s['after'] for s in smooth):.3f} (mean shortening "
                     f"{statistics.fmean(s['shortening'] for s in smooth):.3f}), all collision-free: "
                     f"{all(s['collision_free'] for s in smooth)}")
    lines.append("Survey's claims: " + ", ".join(f"{k} = {v}" for k, v in report["maps"]["claims"].items()))
    large = report.get("large_grid")
    if large:
        size = large["map"]["size"]
        lines.append(f"{size} x {size}, {BLOCKED_SHARE:.0%} blocked, 8-connected, corner to corner "
                     f"(load average {large['load_average']['before'][0]:.2f}):")
        for name, target in (("dijkstra", "dijkstra_ms"), ("astar_octile", "astar_ms")):
            row = large[name]
            lines.append(f"  {name:13s} median {row['median_ms']:7.1f} ms (cpu {row['cpu_median_ms']:7.1f}), "
                         f"{row['expanded']:>9,} expanded, cost {row['cost']:.3f}; target <= {TARGETS[target]:.0f} ms")
        bf = large["bellman_ford"]
        lines.append(f"  bellman_ford  once   {bf['ms']:7.1f} ms, {bf['expanded']:>9,} scans, cost {bf['cost']:.3f}")
        for kind, row in large["dstar_lite"].items():
            lines.append(f"  D* Lite {kind:15s} replan {row['replan_expanded']:>9,} vs fresh A* {row['fresh_astar_expanded']:>9,}"
                         f" = {row['expansion_ratio']:.1%} (target <= {TARGETS['replan_expansion_ratio']:.0%}), "
                         f"same cost: {row['same_cost']}")
    return "\n".join(lines)
