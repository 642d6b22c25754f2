"""Every edge of the exact C-space, checked: thin walls anywhere along a move, and all edges of small grids.

What an edge means (:mod:`planlab.core.cspace`, ``mode="exact"``):

* ``EDGE_X`` of voxel ``(k, j, i)``: the translation of the robot at θ_k from the centre of
  cell ``i`` to the centre of cell ``i + 1`` (the whole segment, one cell long) keeps the
  margin from every obstacle; likewise ``EDGE_Y``.  The test is exact but for the margin's
  disc, which the grid replaces by the 32-gon circumscribed about it
  (:data:`planlab.core.geometry.DISC_SIDES`): a blocked translation between two free voxels
  comes within ``margin / cos(π/32)`` of an obstacle.
* ``EDGE_T``: the rotation at the cell centre from θ_k to θ_{k+1} (θ wraps).  It is free iff
  the footprint at the mid-angle keeps ``margin + δ`` (``δ = 2·r_max·sin(Δθ/4)``, the farthest
  a footprint point strays from its mid-angle position during the step; again the
  circumscribed 32-gon) from every obstacle and the bounds.  That is conservative (the
  sanctioned allowance); its bound: a blocked rotation between two free voxels has its
  mid-angle pose — a pose the rotation passes through — within ``(margin + δ) / cos(π/32)``
  of an obstacle or the bounds.

The thin-wall tests put a wall across one edge at offsets covering the whole cell-to-cell
segment (every 1/8 of the half-segment on either side of its midpoint, out to 1/8 of a
half-segment from each end centre) on both axes and for a box and a point, and require the grid
to be *exactly* the expected one: every voxel free, the crossed edges blocked and nothing
else.  The exhaustive tests take every +x, +y and +θ edge of small grids: each free one is
free for the independent verifier (:mod:`planlab.core.verify`, exact geometry, no grid
code), each blocked one between free voxels is tight to the bounds above; voxels likewise.
Nothing is sampled.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planlab.core import lattice
from planlab.core.cspace import build, rotation_allowance
from planlab.core.environment import parse_environment
from planlab.core.geometry import DISC_SIDES
from planlab.core.grid import make_grid
from planlab.core.verify import PathVerifier, Sweep

#: The grid's stand-in for the margin's disc is circumscribed: it reaches this much farther.
CIRCUMSCRIBED = 1.0 / math.cos(math.pi / DISC_SIDES)
#: Rounding allowance (world units) of the tightness bounds; the kernels widen by a relative 1e-9.
ROUNDING = 1e-7

BOX = {"kind": "polygon", "footprint": [[-0.1, -0.06], [0.1, -0.06], [0.1, 0.06], [-0.1, 0.06]], "margin": 0.03}
POINT = {"kind": "point"}


# --------------------------------------------------------------------------- thin walls across one edge

#: Cells of 4 units on a 20 x 20 map: centres at 2, 6, 10, 14, 18.  The walls cross the move
#: from centre 6 (cell 1) to centre 10 (cell 2), whose midpoint is 8; they span 3 .. 17 along
#: the other axis, so they cross that move in cells 1, 2 and 3 of the other axis and no other.
RES, SIZE, MID, HALF = 4.0, 20.0, 8.0, 2.0
WALL_THICKNESS = 0.02
#: The wall's centre at MID + s·f·HALF: f every 1/8 of the half-segment, both sides.
OFFSETS = sorted({s * f / 8 for f in range(8) for s in (-1, 1)})


def wall_env(robot, axis: str, offset: float):
    centre = MID + offset * HALF
    lo, hi = centre - WALL_THICKNESS / 2, centre + WALL_THICKNESS / 2
    polygon = [[lo, 3], [hi, 3], [hi, 17], [lo, 17]] if axis == "x" else [[3, lo], [17, lo], [17, hi], [3, hi]]
    return parse_environment({"bounds": [0, 0, SIZE, SIZE], "robot": robot,
                              "obstacles": [{"id": "wall", "polygon": polygon}]})


def expected_bits(shape, axis: str) -> np.ndarray:
    """All voxels free; the border edges blocked (off the grid), θ edges too with one layer;
    and the edge across the wall blocked in cells 1..3 of the other axis, on every layer."""
    nt, ny, nx = shape
    bits = np.zeros(shape, dtype=np.uint8)
    bits[:, :, nx - 1] |= lattice.EDGE_X
    bits[:, ny - 1, :] |= lattice.EDGE_Y
    if nt == 1:
        bits |= lattice.EDGE_T
    if axis == "x":
        bits[:, 1:4, 1] |= lattice.EDGE_X
    else:
        bits[:, 1, 1:4] |= lattice.EDGE_Y
    return bits


def describe(bits, expected) -> str:
    wrong = np.argwhere(bits != expected)
    return "; ".join(f"voxel {tuple(int(v) for v in w)}: bits {int(bits[tuple(w)])}, expected {int(expected[tuple(w)])}"
                     for w in wrong[:8]) + (f" (and {len(wrong) - 8} more)" if len(wrong) > 8 else "")


@pytest.mark.parametrize("robot", [BOX, POINT], ids=["box", "point"])
@pytest.mark.parametrize("axis", ["x", "y"])
def test_a_thin_wall_anywhere_along_a_move_blocks_exactly_that_move(robot, axis):
    """Wall offsets from the move's midpoint out to 1/8 of a segment from either end centre."""
    assert len(OFFSETS) == 15 and OFFSETS[0] == -7 / 8 and OFFSETS[-1] == 7 / 8
    for offset in OFFSETS:
        env = wall_env(robot, axis, offset)
        space = build(env, make_grid(env, RES, 8))
        expected = expected_bits(space.grid.shape, axis)
        assert np.array_equal(space.bits, expected), f"wall at {MID + offset * HALF:g} across {axis}: " + describe(space.bits, expected)
        # and the verifier agrees on the move across the wall, at every layer
        verifier = PathVerifier(env)
        for k in range(space.grid.nt):
            a = space.grid.configuration_of((k, 2, 1) if axis == "x" else (k, 1, 2))
            b = space.grid.configuration_of((k, 2, 2))
            assert verifier.verify([a]).ok and verifier.verify([b]).ok
            assert verifier.verify([a, b]).failure["hits"] == 'obstacles[0] (id "wall")', (offset, a, b)


def test_the_thin_walls_leave_both_end_poses_free_and_reach_where_a_shorter_check_would_not_look():
    """The walls are placed as the docstring says: even the outermost leaves the robot at the end
    centre its margin (the grids above show those voxels free), and several lie wholly outside the
    middle half of the move, grown robot included: a check over only that half misses them."""
    for robot in (BOX, POINT):
        reach = 0.0 if robot is POINT else math.hypot(0.1, 0.06) + 0.03 * CIRCUMSCRIBED  # the grown box's radius
        nearest_end = min(HALF - abs(o) * HALF for o in OFFSETS) - WALL_THICKNESS / 2
        assert nearest_end > reach
        outside_middle_half = [o for o in OFFSETS if abs(o) * HALF - WALL_THICKNESS / 2 - reach > HALF / 2]
        assert len(outside_middle_half) >= 6, outside_middle_half


def test_the_thin_wall_in_the_audit_is_not_walked_through():
    """The audit's wall: x 4.55 .. 4.65 between centres 4.5 and 5.5 (unit cells), a point robot."""
    env = parse_environment({"bounds": [0, 0, 10, 10], "robot": POINT,
                             "obstacles": [{"id": "sheet", "polygon": [[4.55, 1], [4.65, 1], [4.65, 9], [4.55, 9]]}]})
    space = build(env, make_grid(env, 1.0))
    for j in range(1, 9):
        assert not space.bits[0, j, 4] & lattice.VOXEL and not space.bits[0, j, 5] & lattice.VOXEL
        assert space.bits[0, j, 4] & lattice.EDGE_X, j
    from planlab.pipeline import run_plan

    # rows 0 and 9 pass below and above the sheet: the shortest path goes round, and verifies
    result = run_plan(env, ["astar_c"], resolution=1.0, queries=[((1.5, 5.5, 0), (8.5, 5.5, 0))])["results"][0]
    assert result["found"] and result["verified"] is True, result.get("verification")
    assert result["metrics"]["moves"] > 7  # not the straight 7 moves through the sheet


# --------------------------------------------------------------------------- every edge of small grids

EXHAUSTIVE = {
    # a box with a margin among convex and non-convex obstacles, 45° steps
    "box_among_polygons": ({
        "bounds": [0, 0, 10, 7],
        "robot": {"kind": "polygon", "footprint": [[-0.45, -0.25], [0.45, -0.25], [0.45, 0.25], [-0.45, 0.25]],
                  "margin": 0.1},
        "obstacles": [
            {"id": "triangle", "polygon": [[1.3, 3.6], [2.6, 3.4], [1.8, 4.7]]},
            {"id": "ell", "polygon": [[4.2, 0.9], [6.3, 0.9], [6.3, 1.6], [5.0, 1.6], [5.0, 3.1], [4.2, 3.1]]},
            {"id": "diamond", "polygon": [[6.4, 3.9], [7.0, 4.5], [6.4, 5.1], [5.8, 4.5]]},
            {"id": "sheet", "polygon": [[2.95, 0.0], [3.05, 0.0], [3.05, 2.2], [2.95, 2.2]]},
            {"id": "ledge", "polygon": [[3.2, 3.95], [5.4, 3.95], [5.4, 4.05], [3.2, 4.05]]},
        ],
    }, 1.0, 8),
    # a small box and thin sheets off the edges' midpoints, 4 layers (90° turns)
    "small_box_thin_sheets": ({
        "bounds": [0, 0, 7, 6],
        "robot": {"kind": "polygon", "footprint": [[-0.02, -0.015], [0.02, -0.015], [0.02, 0.015], [-0.02, 0.015]],
                  "margin": 0.01},
        "obstacles": [
            {"id": "x_sheet", "polygon": [[4.55, 1.2], [4.65, 1.2], [4.65, 4.8], [4.55, 4.8]]},
            {"id": "y_sheet", "polygon": [[0.8, 2.37], [3.8, 2.37], [3.8, 2.43], [0.8, 2.43]]},
            {"id": "x_sheet_far", "polygon": [[1.36, 3.2], [1.4, 3.2], [1.4, 5.6], [1.36, 5.6]]},
            {"id": "block", "polygon": [[5.3, 0.3], [6.8, 0.3], [6.8, 1.9], [5.3, 1.9]]},
        ],
    }, 1.0, 4),
    # a long bar at 30° steps: turns sweep far
    "bar_30_degrees": ({
        "bounds": [0, 0, 9, 7],
        "robot": {"kind": "polygon", "footprint": [[-1.2, -0.15], [1.2, -0.15], [1.2, 0.15], [-1.2, 0.15]],
                  "margin": 0.05},
        "obstacles": [
            {"id": "pillar", "polygon": [[4.1, 2.9], [4.9, 2.9], [4.9, 3.7], [4.1, 3.7]]},
            {"id": "spike", "polygon": [[7.0, 6.9], [7.4, 4.6], [7.8, 6.9]]},
            {"id": "shelf", "polygon": [[1.5, 4.95], [3.5, 4.95], [3.5, 5.05], [1.5, 5.05]]},
            {"id": "fin", "polygon": [[2.95, 0.8], [3.05, 0.8], [3.05, 2.4], [2.95, 2.4]]},
        ],
    }, 1.0, 12),
}


def every_edge(space):
    """``(a, b, d, blocked)`` for every +x, +y and +θ edge whose two voxels are free (none off the grid)."""
    grid = space.grid
    nt, ny, nx = grid.shape
    bits = space.bits
    for k in range(nt):
        for j in range(ny):
            for i in range(nx):
                if bits[k, j, i] & lattice.VOXEL:
                    continue
                for d, bit, (kk, jj, ii) in ((0, lattice.EDGE_X, (k, j, i + 1)), (2, lattice.EDGE_Y, (k, j + 1, i)),
                                             (4, lattice.EDGE_T, ((k + 1) % nt, j, i))):
                    if ii >= nx or jj >= ny or (d == 4 and nt == 1) or bits[kk, jj, ii] & lattice.VOXEL:
                        continue
                    a = list(grid.configuration_of((k, j, i)))
                    b = list(grid.configuration_of((kk, jj, ii)))
                    yield a, b, d, bool(bits[k, j, i] & bit)


def pose_sweep(pose, clearance) -> Sweep:
    """The robot standing at ``pose``, to keep ``clearance``."""
    q = np.array([pose], dtype=float)
    return Sweep(start=q, end=q, clearance=np.array([clearance]), move=np.zeros(1, dtype=np.int64))


def joined(sweeps: list[Sweep]) -> Sweep:
    """One sweep of all of ``sweeps`` (cover ``i`` of sweep ``n`` becomes a cover of move ``n``)."""
    return Sweep(start=np.concatenate([s.start for s in sweeps]), end=np.concatenate([s.end for s in sweeps]),
                 clearance=np.concatenate([s.clearance for s in sweeps]),
                 move=np.concatenate([np.full(len(s.move), n, dtype=np.int64) for n, s in enumerate(sweeps)]))


def colliding(verifier: PathVerifier, sweeps: list[Sweep]) -> list[int]:
    """Indices of the sweeps that hit something: all checked in one call, one by one only if some hit."""
    if not sweeps or verifier.collision(joined(sweeps)) is None:
        return []
    return [n for n, sweep in enumerate(sweeps) if verifier.collision(sweep) is not None]


def exhaustive_space(name: str):
    document, resolution, theta_steps = EXHAUSTIVE[name]
    env = parse_environment(document)
    return env, build(env, make_grid(env, resolution, theta_steps))


def edge_report(env, space) -> tuple[list[str], dict[str, int]]:
    """Every +x, +y, +θ edge between free voxels checked: the edges the grid gets wrong, and counts."""
    grid = space.grid
    verifier = PathVerifier(env)
    margin = env.robot.margin
    translation_bound = margin * CIRCUMSCRIBED + ROUNDING
    rotation_bound = (margin + rotation_allowance(env, grid.nt)) * CIRCUMSCRIBED + ROUNDING
    counts = {"free": 0, "blocked": 0, "free_turns": 0, "blocked_turns": 0}
    wrong = []
    free = []
    for a, b, d, blocked in every_edge(space):
        if not blocked:
            free.append((a, b))
            counts["free_turns" if d == 4 else "free"] += 1
        elif d < 4:
            # the whole translation, with the clearance the grid's circumscribed disc demands
            sweep = verifier.swept(a, b)
            tight = Sweep(sweep.start, sweep.end, np.full_like(sweep.clearance, translation_bound), sweep.move)
            if verifier.collision(tight) is None:
                wrong.append(f"blocked edge {a} -> {b} keeps {translation_bound:g} from everything")
            counts["blocked"] += 1
        else:
            # the mid-angle pose (the rotation passes through it) with margin + δ, circumscribed
            mid = [a[0], a[1], a[2] + grid.theta_step_deg / 2]
            if verifier.collision(pose_sweep(mid, rotation_bound)) is None:
                wrong.append(f"blocked turn {a} -> {b} keeps {rotation_bound:g} from everything at mid-angle")
            counts["blocked_turns"] += 1
    for n in colliding(verifier, [verifier.swept(a, b) for a, b in free]):
        wrong.append(f"free edge {free[n][0]} -> {free[n][1]} collides")
    return wrong, counts


@pytest.mark.parametrize("name", sorted(EXHAUSTIVE))
def test_every_edge_of_a_small_grid_is_free_for_the_verifier_or_tightly_blocked(name):
    env, space = exhaustive_space(name)
    wrong, counts = edge_report(env, space)
    assert not wrong, f"{len(wrong)} wrong edges: " + "; ".join(wrong[:10])
    # the grid is worth checking: each kind of edge occurs, free and blocked
    assert all(count >= 10 for count in counts.values()), counts


def test_the_edge_check_flags_a_wrong_edge_either_way():
    """The check above is not vacuous: a free translation marked blocked, or a colliding one marked free,
    is reported (edges picked by rule: the first of each kind in index order)."""
    env, space = exhaustive_space("small_box_thin_sheets")
    assert edge_report(env, space)[0] == []
    nt, ny, nx = space.grid.shape
    free_x = next(v for v in np.ndindex(nt, ny, nx - 1)
                  if not space.bits[v] & (lattice.VOXEL | lattice.EDGE_X) and not space.bits[v[0], v[1], v[2] + 1] & lattice.VOXEL)
    blocked_x = next(v for v in np.ndindex(nt, ny, nx - 1)
                     if space.bits[v] & lattice.EDGE_X and not space.bits[v] & lattice.VOXEL
                     and not space.bits[v[0], v[1], v[2] + 1] & lattice.VOXEL)
    space.bits[free_x] |= lattice.EDGE_X
    wrong, _ = edge_report(env, space)
    assert len(wrong) == 1 and wrong[0].startswith("blocked edge"), wrong
    space.bits[free_x] &= ~lattice.EDGE_X
    space.bits[blocked_x] &= ~lattice.EDGE_X
    wrong, _ = edge_report(env, space)
    assert len(wrong) == 1 and wrong[0].startswith("free edge"), wrong


@pytest.mark.parametrize("name", sorted(EXHAUSTIVE))
def test_every_voxel_of_a_small_grid_is_free_for_the_verifier_or_tightly_blocked(name):
    env, space = exhaustive_space(name)
    grid = space.grid
    verifier = PathVerifier(env)
    bound = env.robot.margin * CIRCUMSCRIBED + ROUNDING
    wrong = []
    free = []
    for voxel in np.ndindex(*grid.shape):
        pose = list(grid.configuration_of(voxel))
        if space.bits[voxel] & lattice.VOXEL:
            if verifier.collision(pose_sweep(pose, bound)) is None:
                wrong.append(f"blocked voxel {voxel} at {pose} keeps {bound:g}")
        else:
            free.append((voxel, pose))
    for n in colliding(verifier, [pose_sweep(pose, verifier.clearance) for _, pose in free]):
        wrong.append(f"free voxel {free[n][0]} at {free[n][1]} collides")
    assert not wrong, "; ".join(wrong[:10])
    blocked = int(space.occupancy.sum())
    assert 10 <= blocked <= space.occupancy.size - 10, blocked  # both kinds occur


def test_the_exhaustive_grids_put_thin_sheets_near_the_ends_of_moves():
    """The small box's sheets lie in the outer quarters of moves (where a check of the middle half
    of the segment would not look) and block them: not a sample, the grid shows it."""
    env, space = exhaustive_space("small_box_thin_sheets")
    bits = space.bits
    # x_sheet (x 4.55 .. 4.65) between centres 4.5 and 5.5: rows j = 2, 3 (y 2.5, 3.5) and the ones it spans
    for j in (2, 3):
        assert not np.any(bits[:, j, 4:6] & lattice.VOXEL) and np.all(bits[:, j, 4] & lattice.EDGE_X)
    # y_sheet (y 2.37 .. 2.43) between centres 1.5 and 2.5: columns i = 1, 2, 3
    for i in (1, 2, 3):
        assert not np.any(bits[:, 1:3, i] & lattice.VOXEL) and np.all(bits[:, 1, i] & lattice.EDGE_Y)
    # x_sheet_far (x 1.36 .. 1.4) between centres 0.5 and 1.5: rows j = 4, 5
    for j in (4, 5):
        assert not np.any(bits[:, j, 0:2] & lattice.VOXEL) and np.all(bits[:, j, 0] & lattice.EDGE_X)
