"""Speed of the independent path verifier: the fast one against the reference it replaced.

    .venv/bin/python benchmarks/verify_speed.py [--moves 500] [--repeats 30] [--json]

For every map in environments/ (at resolution 0.5) and a random clutter map of 25
polygons on 100 x 100, WRN plans the map's own query (the clutter map: a random
reachable one); its path is walked there and back until it has ``--moves`` moves (a
path of real planner moves: lattice steps, turns and the connecting moves at both
ends).  Prints the median time of ``PathVerifier.verify`` and of the reference over
``--repeats`` runs (the reference over a fifth of them), their ratio, and whether the
two agree.  One process, one core; the machine's noise shows in the medians only.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import planlab
from planlab.core._verify_reference import ReferenceVerifier
from planlab.core.errors import InvalidInput
from planlab.core.verify import PathVerifier

ROOT = Path(__file__).resolve().parents[1]
RESOLUTION = 0.5
TARGET_MS = 5.0
BOX = {"kind": "polygon", "footprint": [[-4, -2], [4, -2], [4, 2], [-4, 2]], "margin": 1.0}


def clutter_environment(seed: int = 3, count: int = 25) -> planlab.Environment:
    """``count`` random convex and star-shaped polygons on 100 x 100, the paper's box robot."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for index in range(count):
        n = int(rng.integers(3, 8))
        centre, radius = rng.uniform(5, 95, 2), rng.uniform(2, 6)
        angles = (np.arange(n) + rng.uniform(-0.2, 0.2, n)) * (2 * math.pi / n)
        radii = radius * (rng.uniform(0.4, 1.0, n) if index % 2 else np.ones(n))
        obstacles.append({"id": f"clutter-{index}",
                          "polygon": [[float(centre[0] + r * math.cos(a)), float(centre[1] + r * math.sin(a))] for a, r in zip(angles, radii)]})
    return planlab.parse_environment({"name": "random-clutter", "bounds": [0, 0, 100, 100], "obstacles": obstacles, "robot": BOX})


def planned_path(env, space, rng: np.random.Generator) -> list:
    """WRN's path for the map's query, or for random queries until one is found."""
    if env.start is not None and env.goal is not None:
        result = planlab.plan(env, "wrn", space=space)
        if result.found:
            return result.path
    x0, y0, x1, y1 = env.bounds
    for _ in range(200):
        start, goal = ([float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(rng.uniform(0, 360))] for _ in range(2))
        try:
            result = planlab.plan(env, "wrn", space=space, start=start, goal=goal)
        except InvalidInput:  # start or goal in collision
            continue
        if result.found and len(result.path) > 10:
            return result.path
    raise RuntimeError(f"no path found on {env.name}")


def there_and_back(path: list, moves: int) -> list:
    """``path`` walked forwards and backwards until it has ``moves`` moves."""
    out = list(path)
    forward = False
    while len(out) <= moves and len(path) > 1:
        out.extend(path[1:] if forward else path[-2::-1])
        forward = not forward
    return out[: moves + 1]


def median_ms(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        function()
        times.append((time.perf_counter() - started) * 1000.0)
    return statistics.median(times)


def measure(env, moves: int, repeats: int, rng: np.random.Generator) -> dict:
    space = planlab.build_cspace(env, resolution=RESOLUTION)
    path = there_and_back(planned_path(env, space, rng), moves)
    fast, reference = PathVerifier(env), ReferenceVerifier(env)
    fast.verify(path)  # warm caches (numpy, shapely) before timing
    verdicts = fast.verify(path).to_json(), reference.verify(path).to_json()
    return {
        "environment": env.name,
        "moves": len(path) - 1,
        "fast_ms": median_ms(lambda: fast.verify(path), repeats),
        "reference_ms": median_ms(lambda: reference.verify(path), max(3, repeats // 5)),
        "agree": verdicts[0] == verdicts[1],
        "ok": verdicts[0]["ok"],
        **({} if verdicts[0] == verdicts[1] else {"fast": verdicts[0], "reference": verdicts[1]}),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(1)
    envs = [planlab.load_environment(p) for p in sorted((ROOT / "environments").glob("*.json"))] + [clutter_environment()]
    rows = [measure(env, args.moves, args.repeats, rng) for env in envs]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"median ms to verify a WRN path of {args.moves} moves (resolution {RESOLUTION}); target fast <= {TARGET_MS} ms")
    print(f"{'environment':<26}{'moves':>6}{'fast':>9}{'reference':>11}{'ratio':>8}  verdict")
    for r in rows:
        verdict = ("ok" if r["ok"] else "fails") + ("" if r["agree"] else "  (DISAGREES with the reference)")
        print(f"{r['environment']:<26}{r['moves']:>6}{r['fast_ms']:>9.2f}{r['reference_ms']:>11.1f}{r['reference_ms'] / r['fast_ms']:>8.0f}  {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
