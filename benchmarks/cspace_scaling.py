"""How the exact C-space build scales with the number of obstacle polygons (issue 10).

Random clutter maps of small, separated blobs (discs and rectangles, traced from a
1000 x 1000 ROS map of 0.05 m cells with :func:`planlab.core.mapimport.from_ros_map`,
so a disc becomes a small non-convex polygon as a laser map's does) with 25, 100, 400,
1600 and 2000 polygons, and the traced warehouse sample; each built on a 200 x 200 x 72
grid for a box robot, and on 200 x 200 for a disc (point robot with a margin: one
θ-layer).  Each figure is the median of ``--repeats`` builds (after one warm-up build
that loads the compiled kernels), wall and CPU milliseconds (CPU of every thread),
with ms per polygon; ``--reference`` also times the original serial path
(``parallel=False, merge=False``) and checks that the bits are the same.

    .venv/bin/python benchmarks/cspace_scaling.py                # full curve
    .venv/bin/python benchmarks/cspace_scaling.py --reference    # with the old path beside it
    .venv/bin/python benchmarks/cspace_scaling.py --quick --json # a short run (smoke test)
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from make_sample_maps import FREE, OCCUPIED, _disc, map_yaml, pgm  # noqa: E402

from planlab.core.cspace import build  # noqa: E402
from planlab.core.environment import parse_environment  # noqa: E402
from planlab.core.grid import make_grid  # noqa: E402
from planlab.core.mapimport import from_ros_map  # noqa: E402

BOX = {"kind": "polygon", "footprint": [[-0.6, -0.4], [0.6, -0.4], [0.6, 0.4], [-0.6, 0.4]], "margin": 0.1}
DISC = {"kind": "point", "margin": 0.3}
ROBOTS = {"box": BOX, "disc": DISC}
COUNTS = (25, 100, 400, 1600, 2000)
SEED = 10


def small_clutter(count: int, size: int = 1000, seed: int = SEED) -> np.ndarray:
    """A size x size map image with ``count`` separated blobs (at most 12 cells across), one per grid cell."""
    rng = np.random.default_rng(seed)
    image = np.full((size, size), FREE, dtype=np.uint8)
    side = int(np.ceil(np.sqrt(count)))
    cell = (size - 20) / side
    for slot in rng.permutation(side * side)[:count]:
        r0, c0 = 10 + (slot // side) * cell, 10 + (slot % side) * cell
        extent = min(cell * 0.6, 12)
        if rng.random() < 0.5:
            _disc(image, r0 + cell / 2, c0 + cell / 2, rng.uniform(1.5, extent / 2), OCCUPIED)
        else:
            h, w = rng.integers(2, max(3, int(extent)), 2)
            row, col = int(r0 + rng.uniform(0, cell - h - 1)), int(c0 + rng.uniform(0, cell - w - 1))
            image[row:row + h, col:col + w] = OCCUPIED
    return image


def clutter_environment(count: int, robot: dict, size: int = 1000):
    doc = from_ros_map(map_yaml("clutter.pgm", (0.0, 0.0)), pgm(small_clutter(count, size)), robot=robot,
                       max_vertices=10**7)
    return parse_environment(doc, max_vertices=10**7)


def warehouse_environment(robot: dict):
    folder = ROOT / "environments" / "imports"
    doc = from_ros_map((folder / "warehouse.yaml").read_text(), (folder / "warehouse.pgm").read_bytes(), robot=robot,
                       max_vertices=10**7)
    return parse_environment(doc, max_vertices=10**7)


def timed(env, grid, repeats: int, **options) -> tuple[dict, np.ndarray]:
    build(env, grid, **options)  # warm-up: loads (or compiles) the kernels
    walls, cpus = [], []
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        space = build(env, grid, **options)
        walls.append((time.perf_counter() - wall) * 1000.0)
        cpus.append((time.process_time() - cpu) * 1000.0)
    n = len(env.obstacles)
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    return {"wall_ms": round(wall, 1), "cpu_ms": round(cpu, 1), "ms_per_polygon": round(wall / max(n, 1), 3),
            "pieces": space.stats["obstacle_pieces"]}, space.bits


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="two small maps (25, 100 polygons) on a coarse grid: seconds")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--repeats", type=int, default=3, help="builds per figure (median), default 3")
    parser.add_argument("--reference", action="store_true",
                        help="also time parallel=False, merge=False (the original path) and compare the bits")
    args = parser.parse_args(argv)
    counts = (25, 100) if args.quick else COUNTS
    cells, layers = (60, 12) if args.quick else (200, 72)
    repeats = 1 if args.quick else args.repeats
    maps = [(str(n), lambda robot, n=n: clutter_environment(n, robot)) for n in counts]
    if not args.quick:
        maps.append(("warehouse", warehouse_environment))
    report: dict = {"grid": [cells, cells, layers], "repeats": repeats, "rows": []}
    for label, make in maps:
        for robot_name, robot in ROBOTS.items():
            env = make(robot)
            span = max(env.bounds[2] - env.bounds[0], env.bounds[3] - env.bounds[1])
            grid = make_grid(env, span / cells, layers, max_voxels=10**9)
            row = {"map": label, "robot": robot_name, "polygons": len(env.obstacles), "shape": list(grid.shape)}
            row["new"], bits = timed(env, grid, repeats)
            if args.reference:
                row["reference"], ref = timed(env, grid, repeats, parallel=False, merge=False)
                row["identical"] = bool(np.array_equal(bits, ref))
            report["rows"].append(row)
            if not args.json:
                line = (f"{label:>9} {robot_name:4} {row['polygons']:5d} polygons {str(tuple(grid.shape)):15} "
                        f"new {row['new']['wall_ms']:8.1f} ms wall {row['new']['cpu_ms']:8.1f} ms cpu "
                        f"{row['new']['ms_per_polygon']:6.3f} ms/polygon")
                if args.reference:
                    line += (f" | reference {row['reference']['wall_ms']:8.1f} wall {row['reference']['cpu_ms']:8.1f} cpu"
                             f" identical={row['identical']}")
                print(line, flush=True)
    if args.json:
        print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
