"""Speed of the grid family (issue 10): Dijkstra and A* on a large grid, D* Lite's replanning.

    .venv/bin/python benchmarks/grid_speed.py
    .venv/bin/python benchmarks/grid_speed.py --quick --json

The map is an ``--size`` x ``--size`` grid (1000; 200 with ``--quick``) with 20 % of
its cells blocked at random (seeded), built directly as an ``OccupancyGrid`` from the
array, 8-connected; the query runs corner to corner.  Kernels are warmed first; each
search is timed ``--repeats`` times (5) and its median reported, in wall time and in
the process's CPU time (the machine may be shared: the load average is printed).

D* Lite, after its first search, meets two changes of 1 % of the map each, and its
repair is compared with a fresh A* (octile) on the changed grid, in cells expanded:

* ``obstacle_ahead``: the robot walks an eighth of the way along its path and a square
  block of 1 % of the map appears across the path ahead of it — the case D* Lite is
  made for (the search runs from the goal, so a change near the robot is repaired
  near the leaves of its search tree);
* ``scattered``: 1 % of all cells, drawn at random over the whole map, toggled — the
  hard case (changes near the goal, the root of the search, undo much of it).

The issue's targets, on one core: A* <= 100 ms and Dijkstra <= 200 ms at 1000 x 1000,
and a D* Lite replan <= 20 % of a fresh A*'s expansions.  Printed beside the figures;
not asserted (tests never assert on time).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from planlab.bench_classic import BLOCKED_SHARE, TARGETS, random_free, replan_case, timed, warm_up
from planlab.core.occupancy import OccupancyGrid
from planlab.planners.grid import astar, dijkstra


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a 200 x 200 map and 3 repeats (a smoke run)")
    parser.add_argument("--size", type=int, default=None, help="cells along each side (default 1000, 200 with --quick)")
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per search (default 5, 3 with --quick)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the map and of the scattered change")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of the table")
    args = parser.parse_args(argv)
    size = args.size or (200 if args.quick else 1000)
    repeats = args.repeats or (3 if args.quick else 5)
    load_before = os.getloadavg()
    warm_up()
    free = random_free(size, args.seed)
    w0 = time.perf_counter()
    grid = OccupancyGrid.from_array(free)
    build_ms = (time.perf_counter() - w0) * 1000.0
    start, goal = (0, 0), (size - 1, size - 1)
    report = {
        "map": {"size": size, "blocked_share": BLOCKED_SHARE, "seed": args.seed, "connectivity": 8,
                "from_array_ms": build_ms, "repeats": repeats},
        "dijkstra": timed(lambda: dijkstra(grid, start, goal), repeats),
        "astar_octile": timed(lambda: astar(grid, start, goal, heuristic="octile"), repeats),
        "dstar_lite": {kind: replan_case(free, kind, args.seed) for kind in ("obstacle_ahead", "scattered")},
        "targets": TARGETS,
        "load_average": {"before": list(load_before), "after": list(os.getloadavg())},
    }
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        print()
        return 0
    print(f"{size} x {size}, {BLOCKED_SHARE:.0%} blocked, 8-connected, corner to corner; "
          f"load average {load_before[0]:.2f} -> {report['load_average']['after'][0]:.2f}")
    for name, target in (("dijkstra", "dijkstra_ms"), ("astar_octile", "astar_ms")):
        row = report[name]
        print(f"  {name:13s} median {row['median_ms']:7.1f} ms (cpu {row['cpu_median_ms']:7.1f} ms), "
              f"{row['expanded']:>8,} expanded, cost {row['cost']:.3f}   target <= {TARGETS[target]:.0f} ms")
    for kind, row in report["dstar_lite"].items():
        print(f"  D* Lite {kind:15s} {row['cells_changed']:>7,} cells changed: replan {row['replan_expanded']:>8,} expanded "
              f"vs fresh A* {row['fresh_astar_expanded']:>8,} = {row['expansion_ratio']:.1%} "
              f"(target <= {TARGETS['replan_expansion_ratio']:.0%}); {row['replan_ms']:.0f} ms vs {row['fresh_astar_ms']:.0f} ms; "
              f"same cost: {row['same_cost']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
