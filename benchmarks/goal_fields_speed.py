"""Speed of a new goal's per-goal fields: link distances (run search vs the ray search it replaced) and the wavefront.

    .venv/bin/python benchmarks/goal_fields_speed.py [--goals 7] [--repeats 3] [--resolution 0.5] [--theta 72] [--json]

For each figure-11 map (environments/[a-e]-*.json) the C-space is built at
``--resolution`` / ``--theta``; ``--goals`` random free goal voxels (seeded) are
drawn, and for each goal ``box_links.link_distance`` (new), ``box_links.link_distance_rays``
(old) and ``search.wavefront`` are timed ``--repeats`` times, interleaved so that
load swings hit all three alike; a goal's figure is its fastest repeat, a map's the
median over its goals.  The two link kernels' outputs are compared on every goal.

The new kernel needs no per-C-space precomputation (it finds each straight run by
scanning its edge bits once per goal), so the ``precompute`` column is 0 by
construction; it is printed to keep the comparison with a precomputed-runs design
honest.  The load average (``os.getloadavg()``) is printed before and after: the
machine is shared, and the ratios are steadier than the absolute figures.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from planlab.planners.box_pushing import links as box_links
from planlab.core import cspace_kernels
from planlab.core import lattice
from planlab.core import search
from planlab.core.cspace import build
from planlab.core.environment import load_environment
from planlab.core.grid import make_grid

ROOT = Path(__file__).resolve().parents[1]
MAPS = sorted((ROOT / "environments").glob("[a-e]-*.json"))


def timed(fn, *args) -> tuple[float, np.ndarray]:
    started = time.perf_counter()
    out = fn(*args)
    return (time.perf_counter() - started) * 1000.0, out


def warm_up() -> None:
    bits = np.zeros((2, 2, 2), dtype=np.uint8)
    cspace_kernels.close_edges(bits)
    flat = bits.reshape(-1)
    for fn in (box_links.link_distance, box_links.link_distance_rays, search.wavefront):
        fn(flat, 0, 2, 2, 2)


def measure_map(path: Path, resolution: float, theta: int, goals: int, repeats: int, rng: np.random.Generator) -> dict:
    env = load_environment(path)
    grid = make_grid(env, resolution, theta)
    space = build(env, grid)
    flat = space.flat
    nt, ny, nx = grid.shape
    free = np.flatnonzero((flat & lattice.VOXEL) == 0)
    chosen = rng.choice(free, size=min(goals, free.size), replace=False)
    new_ms, old_ms, wave_ms = [], [], []
    identical = True
    for goal in chosen:
        goal = int(goal)
        best = {"new": float("inf"), "old": float("inf"), "wave": float("inf")}
        for _ in range(repeats):
            t_new, links_new = timed(box_links.link_distance, flat, goal, nt, ny, nx)
            t_old, links_old = timed(box_links.link_distance_rays, flat, goal, nt, ny, nx)
            t_wave, _ = timed(search.wavefront, flat, goal, nt, ny, nx)
            best["new"] = min(best["new"], t_new)
            best["old"] = min(best["old"], t_old)
            best["wave"] = min(best["wave"], t_wave)
            identical = identical and np.array_equal(links_new, links_old)
        new_ms.append(best["new"])
        old_ms.append(best["old"])
        wave_ms.append(best["wave"])
    new, old, wave = (statistics.median(v) for v in (new_ms, old_ms, wave_ms))
    return {
        "map": path.stem,
        "shape": [nt, ny, nx],
        "voxels": int(flat.size),
        "free_fraction": round(float(free.size) / flat.size, 3),
        "goals": len(chosen),
        "precompute_ms": 0.0,
        "links_old_ms": round(old, 2),
        "links_new_ms": round(new, 2),
        "wavefront_ms": round(wave, 2),
        "new_over_wavefront": round(new / wave, 2),
        "old_over_new": round(old / new, 2),
        "identical": bool(identical),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=int, default=7)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--resolution", type=float, default=0.5)
    parser.add_argument("--theta", type=int, default=72)
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    warm_up()
    rng = np.random.default_rng(args.seed)
    load_before = os.getloadavg()
    rows = [measure_map(path, args.resolution, args.theta, args.goals, args.repeats, rng) for path in MAPS]
    load_after = os.getloadavg()
    report = {"load_average_before": [round(x, 2) for x in load_before],
              "load_average_after": [round(x, 2) for x in load_after],
              "cpus": os.cpu_count(), "maps": rows}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"load average {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f} (before), "
              f"{load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f} (after) on {os.cpu_count()} CPUs; "
              f"medians over {args.goals} goals, each the best of {args.repeats}")
        header = f"{'map':<26} {'voxels':>9} {'free':>5} {'precompute':>10} {'links old':>10} {'links new':>10} {'wavefront':>10} {'new/wave':>8} {'old/new':>7}  same"
        print(header)
        for r in rows:
            print(f"{r['map']:<26} {r['voxels']:>9} {r['free_fraction']:>5} {r['precompute_ms']:>8.1f}ms "
                  f"{r['links_old_ms']:>8.1f}ms {r['links_new_ms']:>8.1f}ms {r['wavefront_ms']:>8.1f}ms "
                  f"{r['new_over_wavefront']:>8.2f} {r['old_over_new']:>7.2f}  {'yes' if r['identical'] else 'NO'}")
    return 0 if all(r["identical"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
