"""The scaled C-space build (parallel layers, per-layer culling, fast decomposition) gives the same bits.

``build(..., parallel=False, merge=False)`` is the original path: the serial kernel and
the shapely Hertel–Mehlhorn split of :func:`planlab.core.cspace.obstacle_pieces`.  The
default path must give the same ``bits`` array, byte for byte, on every shipped
environment, the traced warehouse and a random clutter map, for box and point robots
and in both modes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import shapely

from planlab.core import cspace
from planlab.core.cspace import build, obstacle_pieces, obstacle_pieces_fast
from planlab.core.environment import load_environment, parse_environment
from planlab.core.geometry import is_convex
from planlab.core.grid import make_grid

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
from cspace_scaling import BOX, DISC, clutter_environment, warehouse_environment  # noqa: E402

SHIPPED = sorted((ROOT / "environments").glob("*.json"))


def same_bits(env, grid, mode):
    new = build(env, grid, mode)
    old = build(env, grid, mode, parallel=False, merge=False)
    assert new.bits.shape == old.bits.shape
    mismatch = int(np.count_nonzero(new.bits != old.bits))
    assert mismatch == 0, f"{mismatch} voxels differ"


@pytest.mark.parametrize("mode", ["exact", "paper"])
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_environments(path, mode):
    env = load_environment(path)
    same_bits(env, make_grid(env), mode)


@pytest.mark.parametrize("mode", ["exact", "paper"])
@pytest.mark.parametrize("robot", ["box", "disc"])
def test_warehouse(robot, mode):
    env = warehouse_environment(BOX if robot == "box" else DISC)
    same_bits(env, make_grid(env, 0.1, 24), mode)


@pytest.mark.parametrize("mode", ["exact", "paper"])
@pytest.mark.parametrize("robot", ["box", "disc"])
def test_clutter_map(robot, mode):
    env = clutter_environment(300, BOX if robot == "box" else DISC)
    same_bits(env, make_grid(env, 0.5, 24), mode)


def test_parallel_kernel_alone_keeps_bits_and_stats():
    env = clutter_environment(100, BOX)
    grid = make_grid(env, 0.5, 16)
    new = build(env, grid, stats=True, merge=False)
    old = build(env, grid, stats=True, parallel=False, merge=False)
    assert np.array_equal(new.bits, old.bits)
    assert new.stats == old.stats  # the culling skips only pieces that touch no row


def test_grid_smaller_than_the_map_culls_without_changing_bits():
    """Pieces far outside the grid's rows and columns are skipped; the bits stay the same."""
    env = clutter_environment(200, BOX)
    bounds = shapely.box(10.0, 10.0, 25.0, 25.0)
    kept = [{"polygon": o.polygon} for o in env.obstacles if shapely.Polygon(o.polygon).intersects(bounds)]
    # an L whose arms reach far beyond the bounds: its pieces outside the grid are culled
    kept.append({"polygon": [[24, 24], [60, 24], [60, 60], [59, 60], [59, 25], [24, 25]]})
    kept.append({"polygon": [[11, 11], [11, -40], [-40, -40], [-40, -39], [10.5, -39], [10.5, 11]]})
    small = parse_environment({"bounds": [10.0, 10.0, 25.0, 25.0], "robot": BOX, "obstacles": kept},
                              max_vertices=10**7)
    same_bits(small, make_grid(small, 0.25, 12), "exact")
    grid = make_grid(small, 0.25, 12)
    assert build(small, grid, stats=True, merge=False).stats == build(small, grid, stats=True, parallel=False,
                                                                        merge=False).stats


def test_fast_pieces_are_convex_and_cover_each_obstacle_exactly():
    env = clutter_environment(300, DISC)
    pieces = obstacle_pieces_fast(env)
    assert all(is_convex(p) for p in pieces)
    fast = shapely.union_all([shapely.Polygon(p) for p in pieces])
    slow = shapely.union_all([shapely.Polygon(p) for p in obstacle_pieces(env)])
    assert fast.symmetric_difference(slow).area <= 1e-12 * slow.area
    assert len(pieces) <= len(obstacle_pieces(env)) * 1.05  # as few pieces, near enough


def test_non_convex_shapes_split_the_same_set():
    """An L, a comb and a star: each obstacle's fast pieces tile it (areas add up, union equal)."""
    shapes = [
        [[0, 0], [3, 0], [3, 1], [1, 1], [1, 3], [0, 3]],
        [[0, 0], [5, 0], [5, 3], [4, 3], [4, 1], [3, 1], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]],
        [[5 + (2 if k % 2 else 4) * np.cos(k * np.pi / 5), 5 + (2 if k % 2 else 4) * np.sin(k * np.pi / 5)]
         for k in range(10)][::-1],  # clockwise
    ]
    for shape in shapes:
        env = parse_environment({"bounds": [-1, -1, 11, 11], "robot": {"kind": "point"}, "obstacles": [{"polygon": shape}]})
        pieces = obstacle_pieces_fast(env)
        polygon = shapely.Polygon(shape)
        assert abs(sum(shapely.Polygon(p).area for p in pieces) - polygon.area) <= 1e-9 * polygon.area
        assert shapely.union_all([shapely.Polygon(p) for p in pieces]).symmetric_difference(polygon).area <= 1e-9
        assert all(is_convex(p) for p in pieces)
        same_bits(env, make_grid(env, 0.25), "exact")


def test_parallel_kernel_matches_with_progress_chunks():
    env = clutter_environment(100, BOX)
    grid = make_grid(env, 0.5, 20)
    seen = []
    chunked = build(env, grid, progress=lambda f, m: seen.append(f))
    assert len(seen) > 1 and np.array_equal(chunked.bits, build(env, grid, parallel=False, merge=False).bits)


def test_empty_environment():
    env = parse_environment({"bounds": [0, 0, 5, 5], "robot": BOX, "obstacles": []})
    same_bits(env, make_grid(env, 0.5, 8), "exact")
    assert cspace.obstacle_pieces_fast(env) == []
