"""Speed of the planning core on the five paper environments at 200 x 200 cells x 72 θ-layers.

    .venv/bin/python benchmarks/speed.py [--queries N] [--repeats R] [--json]

Prints, per environment, the median C-space build time (exact and paper mode), the
share of voxels decided by bounding boxes alone, the median wavefront time over N
random goals, each planner's median time over N random queries, and the peak memory
(max RSS) of ``planlab plan --planner all`` on that grid.  Kernels are compiled (or
loaded from numba's cache) by a warm-up before anything is timed; compile time is
excluded.  One process, one core.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from planlab.bench import draw_queries, warm_up
from planlab.core import cspace, kernels
from planlab.core.environment import load_environment
from planlab.core.grid import make_grid
from planlab.planners import BOX_PUSHING, get_planner

ROOT = Path(__file__).resolve().parents[1]
TARGETS_MS = {"cspace": 150, "wavefront": 100, "wrn": 10, "wpn": 10, "tcmr": 10, "tclv": 10, "rg": 50, "astar_c": 500, "astar_rr": 500}


def peak_memory_mb(path: Path) -> float:
    """Max RSS of a fresh ``planlab plan --planner all`` process on ``path`` (its own, not ours)."""
    probe = (
        "import resource, sys, io, contextlib; from planlab.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()): main(['plan', sys.argv[1], '--planner', 'all', '--json'])\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", probe, str(path)], check=True, capture_output=True, text=True).stdout
    return int(out.split()[-1]) / 1024.0


def measure(path: Path, queries: int, repeats: int, memory: bool) -> dict:
    env = load_environment(path)
    grid = make_grid(env, 0.5, 72)
    assert grid.shape == (72, 200, 200), grid.shape
    builds = [cspace.build(env, grid, stats=True) for _ in range(repeats)]
    papers = [cspace.build(env, grid, "paper").build_ms for _ in range(repeats)]
    space = builds[-1]
    rng = np.random.default_rng(1)
    drawn = draw_queries(space, rng, queries)
    times: dict[str, list[float]] = {p: [] for p in BOX_PUSHING}
    for problem, _ in drawn:
        problem.env = env
        for pid in BOX_PUSHING:
            spec = get_planner(pid)
            result = spec.plan(problem, space, spec.parse_params({}))
            times[pid].append(result.metrics.time_ms)
    waves = []
    nt, ny, nx = grid.shape
    for problem, _ in drawn:
        started = time.perf_counter()
        kernels.wavefront(space.flat, problem.goal_flat, nt, ny, nx)
        waves.append((time.perf_counter() - started) * 1000.0)
    row = {
        "environment": env.name,
        "voxels": grid.voxels,
        "cspace_ms": statistics.median(b.build_ms for b in builds),
        "cspace_paper_ms": statistics.median(papers),
        "bbox_decided": space.stats["voxels_decided_by_bbox"] / grid.voxels,
        "wavefront_ms": statistics.median(waves),
        "planners_ms": {p: statistics.median(v) for p, v in times.items()},
        "planners_max_ms": {p: max(v) for p, v in times.items()},
    }
    if memory:
        row["peak_rss_mb"] = peak_memory_mb(path)
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-memory", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    warm_up()
    files = sorted(p for p in (ROOT / "environments").glob("*.json") if p.stem[0] in "abcde" and p.stem[1] == "-")
    rows = [measure(p, args.queries, args.repeats, not args.no_memory) for p in files]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    header = f"{'environment':<24}{'cspace':>8}{'paper':>8}{'bbox%':>7}{'wave':>7}" + "".join(f"{p:>9}" for p in BOX_PUSHING) + f"{'RSS MB':>8}"
    print("medians in ms over", args.queries, "random queries; 200x200x72 grids")
    print(header)
    for r in rows:
        line = f"{r['environment']:<24}{r['cspace_ms']:>8.1f}{r['cspace_paper_ms']:>8.1f}{100 * r['bbox_decided']:>7.1f}{r['wavefront_ms']:>7.1f}"
        line += "".join(f"{r['planners_ms'][p]:>9.2f}" for p in BOX_PUSHING)
        line += f"{r.get('peak_rss_mb', float('nan')):>8.0f}"
        print(line)
    print("targets:", ", ".join(f"{k} <= {v} ms" for k, v in TARGETS_MS.items()), "; peak RSS <= 600 MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
