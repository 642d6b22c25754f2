"""What a user waits for, end to end: the core, one warm query, the API, throughput, the CLI.

    .venv/bin/python benchmarks/speed.py [--queries N] [--repeats R] [--pairs P] [--json] [--quick] [--no-api]

On the five figure-11 environments (environments/a-*.json ... e-*.json) and a seeded
random clutter map of 25 convex polygons on 100 x 100, all at resolution 0.5 with 72
θ-layers (200 x 200 x 72 voxels), prints medians of:

1. the exact C-space build (R builds);
2. a new goal's per-goal fields, wavefront and link distances (N random goals);
3. each planner's search (``metrics.time_ms``) on a cached goal (N random queries);
4. the independent verification of a path and the moves per path;
5. one warm query in one process: ``run_plan`` with all seven planners and verification
   on a prebuilt C-space and a cached goal (the map's own start and goal);
6. the same query through the REST API on loopback (``planlab api``, fresh data
   directory, free port): ``POST /plan``; ``POST /jobs`` + polling ``GET /jobs/{id}``
   every 10 ms + ``GET /result``; ``POST /jobs`` + the SSE stream + ``GET /result``;
   with ``POST /plan`` split by the job's ``timings_ms`` into queue, server compute and
   HTTP overhead;
7. throughput of one worker: one job of P start/goal pairs (all seven planners) sharing
   1 goal, 10 goals, or P distinct goals, in one process and through the API;
8. the one-shot ``planlab plan environments/c-two-gaps.json --planner all`` (wall and
   peak memory) and ``planlab --help``.

Each figure is printed beside its target.  No figure is asserted: the machine is
shared, so the load average is printed with them.  Numba's kernels are compiled (or
loaded from its cache) by a warm-up before anything is timed.  ``--quick``: one
environment, few queries and pairs (a smoke test); ``--no-api``: skip sections 6 and
7's API part.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from planlab.bench import draw_queries, warm_up
from planlab.client import TERMINAL_STATUSES, Client
from planlab.core import cspace, lattice
from planlab.core.environment import Environment, load_environment, parse_environment
from planlab.core.grid import make_grid
from planlab.planners.box_pushing._query import compute_goal_field
from planlab.pipeline import GOAL_FIELDS, run_plan
from planlab.planners import BOX_PUSHING

from load_jobs import api_server  # the sibling script (benchmarks/ is sys.path[0] when run as a script)

ROOT = Path(__file__).resolve().parents[1]
RESOLUTION = 0.5
THETA_STEPS = 72
GRID = {"resolution": RESOLUTION, "theta_steps": THETA_STEPS}
#: The map of the throughput section and of the quick run.
THROUGHPUT_MAP = "c-two-gaps"
THROUGHPUT_SEED = 100
CLI_MAP = ROOT / "environments" / "c-two-gaps.json"
CLI_REPEATS = 3  # --quick: 1
#: How often the polling client asks ``GET /jobs/{id}``.
POLL_S = 0.01
#: ``wait_ms`` of the first ``POST /plan`` on a map (it builds the C-space).
WARM_WAIT_MS = 10_000
#: The server's job time limit: a throughput job of 100 new goals takes a minute on a loaded machine.
JOB_TIMEOUT_S = 1200
CLUTTER_SEED = 11
CLUTTER_COUNT = 25
#: The clutter map's robot is this map's (footprint and margin).
CLUTTER_ROBOT_OF = ROOT / "environments" / "c-two-gaps.json"
#: Corners the clutter map's default start and goal are put nearest to (free, and reaching each other).
CLUTTER_START_NEAR, CLUTTER_GOAL_NEAR = (10.0, 10.0), (90.0, 90.0)

#: The issue's targets (ms unless named otherwise).
TARGETS = {
    "cspace": 150, "wavefront": 100, "wrn": 10, "wpn": 10, "tcmr": 10, "tclv": 10, "rg": 50, "astar_c": 500,
    "astar_rr": 500, "verify": 5, "warm_query": 50, "api_plan": 100, "queries_per_s": 200, "cli_plan": 800,
    "cli_help": 300, "cli_rss_mb": 600,
}


def log(message: str) -> None:
    print(f"[speed] {message}", file=sys.stderr, flush=True)


def median(values) -> float:
    values = list(values)
    return float(statistics.median(values)) if values else float("nan")


def wall_ms(function) -> tuple[float, object]:
    started = time.perf_counter()
    value = function()
    return (time.perf_counter() - started) * 1000.0, value


# --------------------------------------------------------------------------- maps


def clutter_environment(seed: int = CLUTTER_SEED, count: int = CLUTTER_COUNT) -> Environment:
    """``count`` random convex polygons on 100 x 100 (stretched and turned regular-ish polygons), a box robot.

    The default start and goal are the free voxel centres nearest to two opposite
    corners that reach each other on the 0.5 x 72 grid.
    """
    rng = np.random.default_rng(seed)
    obstacles = []
    for index in range(count):
        n = int(rng.integers(3, 8))
        angles = (np.arange(n) + rng.uniform(-0.2, 0.2, n)) * (2 * math.pi / n)  # on a circle, in order: convex
        shape = np.column_stack([np.cos(angles), np.sin(angles)]) * rng.uniform(2.5, 8.0, 2)  # an ellipse: still convex
        turn = rng.uniform(0, math.pi)
        rotation = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
        points = shape @ rotation.T + rng.uniform(8, 92, 2)
        obstacles.append({"id": f"clutter-{index}", "polygon": [[round(float(x), 3), round(float(y), 3)] for x, y in points]})
    robot = load_environment(CLUTTER_ROBOT_OF).robot.model_dump(mode="json")
    document = {"name": "random-clutter", "bounds": [0, 0, 100, 100], "obstacles": obstacles, "robot": robot}
    env = parse_environment(document)
    space = cspace.build(env, make_grid(env, RESOLUTION, THETA_STEPS))
    goal = _free_voxel_near(space, np.flatnonzero((space.flat & lattice.VOXEL) == 0), CLUTTER_GOAL_NEAR)
    reach = compute_goal_field("wavefront", space, goal)
    start = _free_voxel_near(space, np.flatnonzero(reach > 0), CLUTTER_START_NEAR)
    configuration = lambda flat: [float(v) for v in space.grid.configuration_of(space.voxel(flat))]
    return parse_environment(document | {"start": configuration(start), "goal": configuration(goal)})


def _free_voxel_near(space, candidates: np.ndarray, point: tuple[float, float]) -> int:
    grid = space.grid
    _, j, i = np.unravel_index(candidates, grid.shape)
    x, y = grid.bounds[0] + (i + 0.5) * grid.resolution, grid.bounds[1] + (j + 0.5) * grid.resolution
    return int(candidates[np.argmin((x - point[0]) ** 2 + (y - point[1]) ** 2)])


def load_maps(quick: bool) -> list[dict]:
    """The maps measured: ``{"env", "upload"}`` (``upload``: what ``POST /environments`` is sent)."""
    files = sorted(p for p in (ROOT / "environments").glob("?-*.json") if p.stem[0] in "abcde")
    if quick:
        return [{"env": load_environment(p), "upload": p} for p in files if p.stem == THROUGHPUT_MAP]
    clutter = clutter_environment()
    return [{"env": load_environment(p), "upload": p} for p in files] + [{"env": clutter, "upload": clutter.to_json()}]


def provider_of(space):
    """A C-space provider that returns the prebuilt ``space`` (what a worker's warm cache does)."""
    return lambda env, grid, mode: (space, "hit")


def draw_pairs(space, rng: np.random.Generator, pairs: int, goals: int) -> list[tuple[list, list]]:
    """``pairs`` random (start, goal) configurations over ``goals`` random goals, each start reaching its goal."""
    drawn = [query for query, _ in draw_queries(space, rng, goals)]
    grid = space.grid
    out = []
    for n in range(pairs):
        query = drawn[n % len(drawn)]
        if n < len(drawn):
            start = grid.configuration_of(query.start_voxel)
        else:
            start = grid.configuration_of(space.voxel(int(rng.choice(np.flatnonzero(query.wavefront > 0)))))
        out.append(([float(v) for v in start], [float(v) for v in grid.configuration_of(query.goal_voxel)]))
    return out


def plan_in_process(env, space, queries) -> tuple[float, dict]:
    """Wall ms and document of ``run_plan`` with all seven planners on the prebuilt ``space``."""
    return wall_ms(lambda: run_plan(env, ["all"], provider=provider_of(space), queries=queries, **GRID))


# --------------------------------------------------------------------------- 1-5: one process


def measure_cspace(env, repeats: int):
    """Section 1: median exact build; returns the row and the last space."""
    grid = make_grid(env, RESOLUTION, THETA_STEPS)
    builds = [cspace.build(env, grid) for _ in range(repeats)]
    return {"voxels": grid.voxels, "shape": list(grid.shape), "build_ms": median(b.build_ms for b in builds)}, builds[-1]


def measure_goal_fields(space, goals: list) -> dict:
    """Section 2: a new goal's wavefront and link distances (no cache)."""
    flats = [space.flat_index(space.grid.voxel_of(goal)) for goal in goals]
    waves = [wall_ms(lambda: compute_goal_field("wavefront", space, flat))[0] for flat in flats]
    links = [wall_ms(lambda: compute_goal_field("links", space, flat))[0] for flat in flats]
    return {"goals": len(flats), "wavefront_ms": median(waves), "links_ms": median(links),
            "both_ms": median(w + l for w, l in zip(waves, links))}


def measure_queries(env, space, pairs: list) -> tuple[dict, dict]:
    """Sections 3 and 4: each query planned once to cache its goal, then timed on the cached goal."""
    search: dict[str, list[float]] = {p: [] for p in BOX_PUSHING}
    verify_path, verify_query, moves, walls = [], [], [], []
    found = verified = 0
    for pair in pairs:
        plan_in_process(env, space, [pair])  # the goal's fields into GOAL_FIELDS
        wall, document = plan_in_process(env, space, [pair])
        walls.append(wall)
        seen: set = set()
        for entry in document["results"]:
            search[entry["planner"]].append(entry["metrics"]["time_ms"])
            if not entry["found"]:
                continue
            found += 1
            verified += bool(entry["verified"])
            moves.append(entry["metrics"]["moves"])
            path = tuple(map(tuple, entry["path"]))
            if path not in seen:  # the pipeline checks a path once per query; the planners that agree reuse it
                seen.add(path)
                verify_path.append(entry["verify_ms"])
        verify_query.append(document["timings_ms"]["verify"])
    planners = {"queries": len(pairs), "search_ms": {p: median(v) for p, v in search.items()},
                "search_max_ms": {p: max(v) for p, v in search.items()}, "query_wall_ms": median(walls)}
    verification = {"paths": found, "verified": verified, "distinct_paths": len(verify_path),
                    "verify_ms_per_path": median(verify_path), "verify_ms_per_query": median(verify_query),
                    "moves_per_path": median(moves), "moves_max": max(moves, default=0)}
    return planners, verification


def measure_warm_query(env, space, repeats: int) -> dict:
    """Section 5: the map's own query, all seven + verification, C-space prebuilt, goal cached."""
    query = [(list(env.start), list(env.goal))]
    plan_in_process(env, space, query)
    runs = [plan_in_process(env, space, query) for _ in range(repeats)]
    walls = [wall for wall, _ in runs]
    timings = [doc["timings_ms"] for _, doc in runs]
    parts = {name: median(t[name] for t in timings) for name in ("prepare", "plan", "verify")}
    return {"wall_ms": median(walls), **{f"{k}_ms": v for k, v in parts.items()},
            "other_ms": median(w - t["prepare"] - t["plan"] - t["verify"] - t["cspace"] for w, t in zip(walls, timings)),
            "found": sum(r["found"] for r in runs[-1][1]["results"])}


# --------------------------------------------------------------------------- 6-7: the API


def upload(client: Client, map_: dict) -> str:
    return client.upload_environment(map_["upload"])["id"]


def plan_via_post_plan(client: Client, env_id: str) -> tuple[float, dict]:
    wall, answer = wall_ms(lambda: client.plan(planners=["all"], environment_id=env_id, grid=GRID, wait_ms=WARM_WAIT_MS))
    if answer["result"] is None:
        raise RuntimeError(f"POST /plan did not answer a result: {answer['job']}")
    return wall, answer["job"]


def first_plan(client: Client, env_id: str) -> None:
    """The map's first ``POST /plan``: builds the C-space and caches the goal (followed if it outlasts ``wait_ms``)."""
    answer = client.plan(planners=["all"], environment_id=env_id, grid=GRID, wait_ms=WARM_WAIT_MS)
    if answer["result"] is None and client.wait(answer["job"]["id"], poll=POLL_S)["status"] != "succeeded":
        raise RuntimeError(f"the first POST /plan failed: {client.job(answer['job']['id'])}")


def plan_via_polling(client: Client, env_id: str) -> float:
    def run():
        job = client.submit(planners=["all"], environment_id=env_id, grid=GRID)
        client.wait(job["id"], poll=POLL_S)
        return client.result(job["id"])
    return wall_ms(run)[0]


def plan_via_events(client: Client, env_id: str) -> float:
    def run():
        job = client.submit(planners=["all"], environment_id=env_id, grid=GRID)
        for state in client.events(job["id"]):
            if state["status"] in TERMINAL_STATUSES:
                break
        return client.result(job["id"])
    return wall_ms(run)[0]


def measure_api_query(client: Client, map_: dict, repeats: int) -> dict:
    """Section 6: the map's own query, warm C-space and goal, three ways through the API."""
    env_id = upload(client, map_)
    first_ms = wall_ms(lambda: first_plan(client, env_id))[0]
    plans = [plan_via_post_plan(client, env_id) for _ in range(repeats)]
    walls = [wall for wall, _ in plans]
    timings = [job["timings_ms"] for _, job in plans]
    split = {name: median(t.get(name, 0.0) for t in timings) for name in ("queued", "run", "cspace", "prepare", "plan", "verify")}
    split["worker_other"] = median(t["run"] - sum(t.get(n, 0.0) for n in ("cspace", "prepare", "plan", "verify")) for t in timings)
    split["http_overhead"] = median(w - t["run"] - t["queued"] for w, t in zip(walls, timings))
    return {"environment_id": env_id, "first_plan_ms": first_ms, "post_plan_ms": median(walls),
            "jobs_poll_ms": median(plan_via_polling(client, env_id) for _ in range(repeats)),
            "jobs_events_ms": median(plan_via_events(client, env_id) for _ in range(repeats)),
            "post_plan_split_ms": split}


# --------------------------------------------------------------------------- 7: throughput


def throughput_cases(pairs: int) -> list[tuple[str, int]]:
    return [("1 goal", 1), ("10 goals", min(10, pairs)), ("distinct", pairs)]


def dominant_parts(timings: dict, results: list, pairs: int) -> dict:
    """Per-query ms of the job's parts, and each planner's search per query."""
    by_planner: dict[str, float] = {}
    for entry in results:
        by_planner[entry["planner"]] = by_planner.get(entry["planner"], 0.0) + entry["metrics"]["time_ms"]
    return {"prepare_ms_per_query": timings["prepare"] / pairs, "plan_ms_per_query": timings["plan"] / pairs,
            "verify_ms_per_query": timings["verify"] / pairs,
            "search_ms_per_query": {p: v / pairs for p, v in by_planner.items()}}


def measure_throughput(env, space, pairs: int, seed: int, client: Client | None = None, env_id: str | None = None) -> list[dict]:
    """Section 7: one job of ``pairs`` queries (all seven), new goals; in one process and, given a client and
    the id of the map whose C-space section 6 warmed, through one API job."""
    rows = []
    for index, (label, goals) in enumerate(throughput_cases(pairs)):
        queries = draw_pairs(space, np.random.default_rng(seed + index), pairs, goals)
        GOAL_FIELDS.clear()  # new goals: their fields are part of the job
        wall, document = plan_in_process(env, space, queries)
        row = {"case": label, "pairs": pairs, "goals": goals,
               "in_process": {"queries_per_s": pairs / (wall / 1000.0), "ms_per_query": wall / pairs,
                              **dominant_parts(document["timings_ms"], document["results"], pairs)}}
        if client is not None:
            body = [{"start": s, "goal": g} for s, g in queries]

            def run():
                job = client.submit(planners=["all"], environment_id=env_id, grid=GRID, queries=body)
                final = client.wait(job["id"], poll=POLL_S)
                return final, client.result(job["id"])

            api_wall, (job, result) = wall_ms(run)
            row["api"] = {"queries_per_s": pairs / (api_wall / 1000.0), "ms_per_query": api_wall / pairs,
                          "queued_ms": job["timings_ms"]["queued"], "run_ms": job["timings_ms"]["run"],
                          **dominant_parts(job["timings_ms"], result["results"], pairs)}
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- 8: the CLI


def timed_command(argv: list[str]) -> float:
    """Wall ms of one run of ``argv``."""
    started = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return (time.perf_counter() - started) * 1000.0


#: Runs ``planlab plan`` in-process and prints the process's own peak RSS (kB).  VmHWM, not
#: ``ru_maxrss``: the latter survives exec, so a child forked from this big process would report ours.
PEAK_PROBE = (
    "import contextlib, io, sys; from planlab.cli import main\n"
    "with contextlib.redirect_stdout(io.StringIO()): main(sys.argv[1:])\n"
    "print(next(l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')))"
)


def peak_memory_mb(args: list[str]) -> float:
    out = subprocess.run([sys.executable, "-c", PEAK_PROBE, *args], cwd=ROOT, check=True, capture_output=True, text=True)
    return int(out.stdout.split()[-1]) / 1024.0


def measure_cli(repeats: int) -> dict:
    planlab = Path(sys.executable).with_name("planlab")
    command = [str(planlab)] if planlab.exists() else [sys.executable, "-m", "planlab.cli"]
    plan = ["plan", str(CLI_MAP.relative_to(ROOT)), "--planner", "all"]
    return {"plan_ms": median(timed_command(command + plan) for _ in range(repeats)), "plan_rss_mb": peak_memory_mb(plan),
            "help_ms": median(timed_command(command + ["--help"]) for _ in range(repeats)), "runs": repeats}


# --------------------------------------------------------------------------- the report


def run(args) -> dict:
    report: dict = {"meta": {"load_average_start": list(os.getloadavg()), "cpus": os.cpu_count(),
                             "queries": args.queries,
                             "repeats": args.repeats, "pairs": args.pairs, "quick": args.quick}}
    log("warm-up (numba's cache)")
    warm_up()
    maps = load_maps(args.quick)
    sections = {name: {} for name in ("cspace", "goal_fields", "planners", "verification", "warm_query")}
    spaces = {}
    for index, map_ in enumerate(maps):
        env = map_["env"]
        log(f"{env.name}: C-space, goal fields, {args.queries} queries, warm query")
        sections["cspace"][env.name], space = measure_cspace(env, args.repeats)
        spaces[env.name] = space
        pairs = draw_pairs(space, np.random.default_rng(1 + index), args.queries, args.queries)
        sections["goal_fields"][env.name] = measure_goal_fields(space, [goal for _, goal in pairs])
        sections["planners"][env.name], sections["verification"][env.name] = measure_queries(env, space, pairs)
        sections["warm_query"][env.name] = measure_warm_query(env, space, args.repeats)
    report.update(sections)
    throughput_env = next(m["env"] for m in maps if m["env"].name == THROUGHPUT_MAP)
    if args.no_api:
        report["api"] = None
        log(f"throughput: {args.pairs} pairs x 3 cases, in process")
        report["throughput"] = measure_throughput(throughput_env, spaces[THROUGHPUT_MAP], args.pairs, THROUGHPUT_SEED)
    else:
        with api_server(PLANLAB_JOB_TIMEOUT_S=str(JOB_TIMEOUT_S)) as url, Client(url, timeout=300) as client:
            report["api"] = {}
            for map_ in maps:
                log(f"API: {map_['env'].name}")
                report["api"][map_["env"].name] = measure_api_query(client, map_, args.repeats)
            log(f"throughput: {args.pairs} pairs x 3 cases, in process and through the API")
            report["throughput"] = measure_throughput(throughput_env, spaces[THROUGHPUT_MAP], args.pairs, THROUGHPUT_SEED,
                                                      client, report["api"][THROUGHPUT_MAP]["environment_id"])
    log("CLI")
    report["cli"] = measure_cli(1 if args.quick else CLI_REPEATS)
    report["meta"]["load_average_end"] = list(os.getloadavg())
    return report


def fmt(value: float, target: float | None = None, digits: int = 1, width: int = 9, above: bool = False) -> str:
    """``value`` right-aligned; a ``*`` marks a figure on the wrong side of its target."""
    missed = target is not None and (value < target if above else value > target)
    return f"{value:>{width}.{digits}f}{'*' if missed else ' '}"


def print_report(report: dict) -> None:
    meta = report["meta"]
    print(f"medians; {meta['cpus']} CPUs; grids 200x200x72 (resolution {RESOLUTION}); {meta['queries']} random queries, "
          f"{meta['repeats']} repeats; load average {meta['load_average_start'][0]:.2f} at start, "
          f"{meta['load_average_end'][0]:.2f} at end; * = misses its target")
    names = list(report["cspace"])

    print(f"\n1. C-space build, exact (ms)                       target <= {TARGETS['cspace']}")
    for name in names:
        print(f"  {name:<24}{fmt(report['cspace'][name]['build_ms'], TARGETS['cspace'])}")

    print(f"\n2. a new goal's fields (ms)        wavefront (target <= {TARGETS['wavefront']})    links    both")
    for name in names:
        row = report["goal_fields"][name]
        print(f"  {name:<24}{fmt(row['wavefront_ms'], TARGETS['wavefront'], width=13)}{fmt(row['links_ms'], width=12)}"
              f"{fmt(row['both_ms'], width=8)}")

    print("\n3. search on a cached goal, metrics.time_ms (ms)")
    print(f"  {'':<24}" + "".join(f"{p:>10}" for p in BOX_PUSHING))
    for name in names:
        print(f"  {name:<24}" + "".join(fmt(report['planners'][name]['search_ms'][p], TARGETS[p], 2) for p in BOX_PUSHING))
    print(f"  {'target <=':<24}" + "".join(f"{TARGETS[p]:>9} " for p in BOX_PUSHING))

    print(f"\n4. verification                 ms/path (target <= {TARGETS['verify']})  ms/query (7 planners)  moves/path  max moves  verified")
    for name in names:
        row = report["verification"][name]
        print(f"  {name:<24}{fmt(row['verify_ms_per_path'], TARGETS['verify'], 2, 16)}{fmt(row['verify_ms_per_query'], None, 2, 22)}"
              f"{row['moves_per_path']:>12.0f}{row['moves_max']:>11}{row['verified']:>7}/{row['paths']}")

    print(f"\n5. warm query in one process: run_plan, all seven + verification (ms)   target <= {TARGETS['warm_query']}")
    print(f"  {'':<24}{'wall':>10}{'prepare':>10}{'plan':>10}{'verify':>10}{'other':>10}")
    for name in names:
        row = report["warm_query"][name]
        print(f"  {name:<24}{fmt(row['wall_ms'], TARGETS['warm_query'])}" +
              "".join(fmt(row[k]) for k in ("prepare_ms", "plan_ms", "verify_ms", "other_ms")))

    if report["api"] is not None:
        print(f"\n6. the same query through the API on loopback, client wall (ms)   POST /plan target <= {TARGETS['api_plan']}")
        print(f"  {'':<24}{'POST /plan':>11}{'jobs+poll':>11}{'jobs+SSE':>11}{'first plan':>11}"
              f"  | POST /plan: {'queued':>7}{'run':>7}{'(cspace':>8}{'prep':>6}{'plan':>6}{'verify':>7}{'other)':>7}{'http':>7}")
        for name in names:
            row = report["api"][name]
            s = row["post_plan_split_ms"]
            print(f"  {name:<24}{fmt(row['post_plan_ms'], TARGETS['api_plan'], width=10)}{fmt(row['jobs_poll_ms'], width=10)}"
                  f"{fmt(row['jobs_events_ms'], width=10)}{fmt(row['first_plan_ms'], width=10)}"
                  f"  | {'':>12}{s['queued']:>7.1f}{s['run']:>7.1f}{s['cspace']:>8.1f}{s['prepare']:>6.1f}{s['plan']:>6.1f}"
                  f"{s['verify']:>7.1f}{s['worker_other']:>7.1f}{s['http_overhead']:>7.1f}")

    print(f"\n7. throughput of one worker: one job of {meta['pairs']} pairs, all seven planners, new goals; "
          f"target >= {TARGETS['queries_per_s']} queries/s")
    print(f"  {'case':<12}{'where':<12}{'queries/s':>10}{'ms/query':>10}{'prepare':>9}{'plan':>9}{'verify':>9}  slowest searches (ms/query)")
    for row in report["throughput"]:
        for where in ("in_process", "api"):
            part = row.get(where)
            if part is None:
                continue
            top = sorted(part["search_ms_per_query"].items(), key=lambda kv: -kv[1])[:2]
            print(f"  {row['case']:<12}{where.replace('_', ' '):<12}{fmt(part['queries_per_s'], TARGETS['queries_per_s'], 1, 9, above=True)}"
                  f"{part['ms_per_query']:>10.1f}{part['prepare_ms_per_query']:>9.1f}{part['plan_ms_per_query']:>9.1f}"
                  f"{part['verify_ms_per_query']:>9.1f}  " + ", ".join(f"{p} {v:.1f}" for p, v in top))

    cli = report["cli"]
    print(f"\n8. one-shot CLI, median of {cli['runs']} run(s)")
    print(f"  planlab plan {CLI_MAP.relative_to(ROOT)} --planner all{fmt(cli['plan_ms'], TARGETS['cli_plan'], 0, 8)} ms "
          f"(target <= {TARGETS['cli_plan']}), peak RSS{fmt(cli['plan_rss_mb'], TARGETS['cli_rss_mb'], 0, 5)} MB "
          f"(target <= {TARGETS['cli_rss_mb']})")
    print(f"  planlab --help{fmt(cli['help_ms'], TARGETS['cli_help'], 0, 8)} ms (target <= {TARGETS['cli_help']})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, help="random queries per map (default 10; --quick 2)")
    parser.add_argument("--repeats", type=int, help="repeats of each timed build and warm query (default 5; --quick 2)")
    parser.add_argument("--pairs", type=int, help="start/goal pairs of each throughput job (default 100; --quick 4)")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of the tables")
    parser.add_argument("--quick", action="store_true", help=f"a smoke test: {THROUGHPUT_MAP} only, few queries")
    parser.add_argument("--no-api", action="store_true", help="skip the API server (section 6, and 7's API part)")
    args = parser.parse_args(argv)
    defaults = (2, 2, 4) if args.quick else (10, 5, 100)
    args.queries, args.repeats, args.pairs = (given or default for given, default in
                                              zip((args.queries, args.repeats, args.pairs), defaults))
    report = run(args)
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print_report(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
