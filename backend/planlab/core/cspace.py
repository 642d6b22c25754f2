"""The discrete (x, y, θ) C-space of a pushed box, built exactly and fast.

Paper: *Object Path Planner for the Box Pushing Problem*, section 4.3.  The paper
tests every voxel by intersecting the (virtually expanded) box polygon with every
obstacle, skipping pairs by bounding boxes.  planlab builds the same voxel grid from
C-obstacles instead, and adds what a voxel-centre test cannot promise: safe moves.

How a layer θ_k is built (``mode="exact"``):

* The robot with its margin is ``B(θ) = R(θ)F ⊕ D(m)`` (footprint ``F`` split into
  convex pieces, ``D(m)`` the margin's disc).  Its C-obstacle against an obstacle
  ``O`` is ``O ⊕ -B(θ)``, a union of convex polygons (non-convex obstacles are split
  into convex pieces).  ``D(m)`` is replaced by the regular 32-gon *circumscribed*
  about it, so the grid errs on the blocked side by at most 0.5 % of the margin.
* Voxel ``[k, j, i]`` is blocked iff its cell centre lies in a C-obstacle, or the
  grown footprint would leave the bounds (the bounds are walls).
* The move to the +x neighbour is free iff the segment between the two centres
  misses the C-obstacles: iff its midpoint lies outside ``C ⊕ [-h, h]×{0}`` (``h``
  half a cell) — an exact test, done by rasterising the C-obstacle grown by that
  segment at the edge midpoints.  Likewise for +y.
* The rotation from layer k to k+1 at a cell is free iff the cell centre lies outside
  the C-obstacle of the footprint at the mid-angle ``θ_k + Δθ/2`` grown by the extra
  margin ``δ = 2·r_max·sin(Δθ/4)``: during the step no footprint point strays farther
  than δ from its mid-angle position (``r_max`` is the footprint's largest vertex
  radius), so the test is conservative and tight.

Every C-obstacle polygon is rasterised by scanline (one interval per row): no voxel
is ever tested against a polygon, which is the paper's bounding-box pre-check taken
to its end.  ``mode="paper"`` keeps the voxel test of the paper and lets a move
between two free voxels pass unchecked; such paths are verified afterwards and may
come out ``verified: false``.

The guarantee (exact mode): every path that walks free edges sweeps the robot with a
clearance of at least ``margin`` from every obstacle and keeps it inside the bounds.

>>> from planlab.core.environment import parse_environment
>>> from planlab.core.grid import make_grid
>>> env = parse_environment({"bounds": [0, 0, 10, 10], "robot": {"kind": "point"},
...     "obstacles": [{"polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}]})
>>> space = build(env, make_grid(env, 1.0))
>>> space.occupancy.shape, int(space.occupancy.sum())
((1, 10, 10), 4)
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Literal

import numpy as np
import shapely

from .cspace_kernels import build_cspace_layers, build_cspace_layers_parallel, close_edges
from .lattice import VOXEL
from .environment import Environment
from .geometry import DISC_SIDES, clean_ring, convex_pieces, disc_polygon, footprint_pieces, footprint_radius, obstacle_geometry
from .grid import Grid

CSpaceMode = Literal["exact", "paper"]


@dataclass
class CSpace:
    """A built C-space: ``bits[theta, y, x]`` (see :mod:`planlab.core.lattice`) and its grid."""

    grid: Grid
    bits: np.ndarray
    mode: CSpaceMode = "exact"
    key: str = ""
    build_ms: float = 0.0
    stats: dict = field(default_factory=dict)

    @property
    def occupancy(self) -> np.ndarray:
        """Boolean ``[theta, y, x]``: True where the configuration is in collision."""
        return (self.bits & VOXEL).astype(bool)

    @property
    def flat(self) -> np.ndarray:
        """The bits as the 1-D array the search kernels take (a view)."""
        return self.bits.reshape(-1)

    def free_fraction(self) -> list[float]:
        """Share of free voxels in each θ-layer (6 decimals: a share, not a float's last bits)."""
        return [round(float(x), 6) for x in 1.0 - self.occupancy.reshape(self.grid.nt, -1).mean(axis=1)]

    def flat_index(self, voxel: tuple[int, int, int]) -> int:
        k, j, i = voxel
        return (k * self.grid.ny + j) * self.grid.nx + i

    def voxel(self, flat: int) -> tuple[int, int, int]:
        nx, ny = self.grid.nx, self.grid.ny
        return (int(flat // (nx * ny)), int((flat // nx) % ny), int(flat % nx))


def content_key(env: Environment, grid: Grid, mode: CSpaceMode = "exact") -> str:
    """SHA-256 of what the C-space depends on: geometry, robot, bounds, grid and mode."""
    payload = {
        "bounds": list(env.bounds),
        "obstacles": [o.polygon for o in env.obstacles],
        "robot": env.robot.model_dump(mode="json"),
        "grid": [grid.resolution, grid.theta_steps],
        "mode": mode,
        "version": 1,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _packed(pieces: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate convex pieces into (points, offsets) for the kernels."""
    if not pieces:
        return np.zeros((0, 2)), np.zeros(1, dtype=np.int64)
    offsets = np.cumsum([0] + [len(p) for p in pieces]).astype(np.int64)
    return np.ascontiguousarray(np.concatenate(pieces), dtype=np.float64), offsets


def obstacle_pieces(env: Environment) -> list[np.ndarray]:
    """Convex pieces of every obstacle, in file order."""
    pieces: list[np.ndarray] = []
    for obstacle in env.obstacles:
        pieces.extend(convex_pieces(obstacle.polygon))
    return pieces


def _convex_at(ring: list, prev: int, here: int, nxt: int, tolerance: float) -> bool:
    (ax, ay), (bx, by), (cx, cy) = ring[prev], ring[here], ring[nxt]
    return (bx - ax) * (cy - by) - (by - ay) * (cx - bx) >= -tolerance


def _ccw_list(points) -> list:
    """:func:`~planlab.core.geometry.ccw` as a list of pairs (the same cleaning, the same signed area test)."""
    ring = clean_ring(points)
    if len(ring) >= 3:
        xs = [p[0] for p in ring]
        ys = [p[1] for p in ring]
        area = float(np.dot(xs, ys[1:] + ys[:1]) - np.dot(xs[1:] + xs[:1], ys))
        if area < 0:
            ring = ring[::-1]
    return ring


def _ring_convex(ring: list, tolerance: float) -> bool:
    """:func:`~planlab.core.geometry.is_convex` on a list of pairs, without numpy's per-call cost."""
    n = len(ring)
    return all(_convex_at(ring, v - 2, v - 1, v, tolerance) for v in range(n))


def _merged_triangles(ring: list, tolerance: float, triangles: list[list[int]]) -> list[list[int]]:
    """Hertel–Mehlhorn on index triangles: remove a diagonal while both its ends stay convex.

    Pieces are CCW cycles of ring indices; a diagonal ``(u, v)`` of piece A is ``(v, u)``
    of piece B.  Removing it joins A's cycle from v to u with B's from u to v; only the
    angles at u and v change, so only they are tested.
    """
    pieces: dict[int, list[int]] = {t: list(tri) for t, tri in enumerate(triangles)}
    owner: dict[tuple[int, int], int] = {}
    for t, cycle in pieces.items():
        for a, b in zip(cycle, cycle[1:] + cycle[:1]):
            owner[(a, b)] = t
    changed = True
    while changed:
        changed = False
        for (u, v), a_id in list(owner.items()):
            b_id = owner.get((v, u))
            if b_id is None or b_id == a_id or owner.get((u, v)) != a_id:
                continue
            a, b = pieces[a_id], pieces[b_id]
            ia, ib = a.index(u), b.index(v)
            # A from v round to u, then B's vertices strictly between u and v
            a_path = a[ia + 1:] + a[:ia + 1]  # starts at v, ends at u
            b_path = b[ib + 1:] + b[:ib + 1]  # starts at u, ends at v
            merged = a_path + b_path[1:-1]
            n = len(merged)
            iu, iv = len(a_path) - 1, 0  # where u and v are in the merged cycle
            if not (_convex_at(ring, merged[iu - 1], merged[iu], merged[(iu + 1) % n], tolerance)
                    and _convex_at(ring, merged[iv - 1], merged[iv], merged[(iv + 1) % n], tolerance)):
                continue
            for x, y in zip(b, b[1:] + b[:1]):
                del owner[(x, y)]
            for x, y in zip(a, a[1:] + a[:1]):
                del owner[(x, y)]
            del pieces[b_id]
            pieces[a_id] = merged
            for x, y in zip(merged, merged[1:] + merged[:1]):
                owner[(x, y)] = a_id
            changed = True
    return list(pieces.values())


def obstacle_pieces_fast(env: Environment) -> list[np.ndarray]:
    """Convex pieces of every obstacle, in file order, a union equal to each obstacle.

    The same split as :func:`obstacle_pieces` (convex obstacles kept whole, others a
    constrained Delaunay triangulation merged while convex: Hertel–Mehlhorn), but the
    triangulations are made in one vectorised shapely call and merged on vertex indices
    instead of with shapely unions: thousands of small polygons of a traced map split
    in milliseconds.  The pieces may differ from :func:`obstacle_pieces`' (the merge
    order differs); their union, which is all the C-space depends on, does not.
    """
    lists = [_ccw_list(o.polygon) for o in env.obstacles]
    rings = [np.asarray(ring, dtype=np.float64).reshape(-1, 2) for ring in lists]
    tolerances = [1e-12 * max(float(np.abs(ring).max()), 1.0) ** 2 if len(ring) else 0.0 for ring in rings]
    out: list[list[np.ndarray]] = [[ring] for ring in rings]
    concave = [k for k, ring in enumerate(lists) if len(ring) >= 3 and not _ring_convex(ring, tolerances[k])]
    if concave:
        triangulations = shapely.constrained_delaunay_triangles(np.array([shapely.Polygon(rings[k]) for k in concave], dtype=object))
        parts, part_of = shapely.get_parts(triangulations, return_index=True)
        corners = shapely.get_coordinates(parts).reshape(-1, 4, 2)[:, :3].tolist() if len(parts) else []
        by_polygon: list[list] = [[] for _ in concave]
        for owner, tri in zip(part_of.tolist(), corners):
            by_polygon[owner].append(tri)
        for k, tris in zip(concave, by_polygon):
            ring = rings[k]
            index = {(x, y): v for v, (x, y) in enumerate(lists[k])}
            triangles = [] if len(index) == len(ring) else None  # a repeated vertex: no index split
            for (ax, ay), (bx, by), (cx, cy) in tris if triangles is not None else ():
                ids = [index.get((ax, ay)), index.get((bx, by)), index.get((cx, cy))]
                if None in ids:  # a vertex the triangulation made up: not an index split
                    triangles = None
                    break
                area2 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
                if area2 == 0:
                    continue
                triangles.append(ids if area2 > 0 else ids[::-1])
            if triangles is None:
                out[k] = convex_pieces(env.obstacles[k].polygon)
                continue
            out[k] = [np.ascontiguousarray(ring[cycle]) for cycle in _merged_triangles(lists[k], tolerances[k], triangles)]
    return [piece for pieces in out for piece in pieces]


def rotation_allowance(env: Environment, theta_steps: int) -> float:
    """δ = 2·r_max·sin(Δθ/4): farthest a footprint point strays from its mid-step position."""
    if theta_steps <= 1:
        return 0.0
    return 2.0 * footprint_radius(env.robot) * math.sin(math.pi / (2.0 * theta_steps))


def build(
    env: Environment,
    grid: Grid,
    mode: CSpaceMode = "exact",
    *,
    stats: bool = False,
    progress: Callable[[float, str], None] | None = None,
    parallel: bool = True,
    merge: bool = True,
) -> CSpace:
    """Build the C-space of ``env`` on ``grid``.

    With ``stats`` the result's ``stats`` also counts the voxels that lie outside every
    C-obstacle piece's bounding box (decided by the bounding boxes alone) and the
    scanline rows intersected.  With ``progress`` the layers are built in about ten
    chunks and ``progress(fraction, message)`` is called after each (it may raise to stop).

    ``parallel`` (default) spreads the θ-layers over numba's threads and skips, per
    layer, the pieces whose grown bounding box misses the grid; ``merge`` (default)
    decomposes the obstacles with the faster :func:`obstacle_pieces_fast`.  Both give
    the same bits as ``parallel=False, merge=False`` (the original serial path, kept as
    the reference of ``tests/core/test_cspace_scaling.py``).
    """
    if mode not in ("exact", "paper"):
        raise ValueError(f"unknown C-space mode {mode!r}")
    started = time.perf_counter()
    obs_pts, obs_off = _packed(obstacle_pieces_fast(env) if merge else obstacle_pieces(env))
    fp_pts, fp_off = _packed(footprint_pieces(env.robot))
    margin = env.robot.margin
    disc = disc_polygon(margin, DISC_SIDES)
    disc_rot = disc_polygon(margin + rotation_allowance(env, grid.nt), DISC_SIDES)
    bounds = np.asarray(grid.bounds, dtype=np.float64)
    bits = np.zeros(grid.shape, dtype=np.uint8)
    chunk = grid.nt if progress is None else max(1, -(-grid.nt // 10))
    rows = in_bbox = 0
    for k0 in range(0, grid.nt, chunk):
        k1 = min(k0 + chunk, grid.nt)
        if parallel:
            r, b = build_cspace_layers_parallel(bits, obs_pts, obs_off, fp_pts, fp_off, disc, disc_rot, bounds,
                                                grid.resolution, k0, k1, mode == "exact", stats, True)
        else:
            r, b = build_cspace_layers(bits, obs_pts, obs_off, fp_pts, fp_off, disc, disc_rot, bounds,
                                       grid.resolution, k0, k1, mode == "exact", stats)
        rows, in_bbox = rows + r, in_bbox + b
        if progress is not None:
            progress(k1 / grid.nt, f"built θ-layers {k1}/{grid.nt}")
    close_edges(bits)
    elapsed = (time.perf_counter() - started) * 1000.0
    info = {"voxels": grid.voxels, "obstacle_pieces": len(obs_off) - 1, "footprint_pieces": len(fp_off) - 1}
    if stats:
        info.update(
            voxels_decided_by_bbox=int(grid.voxels - in_bbox),
            scanline_rows=int(rows),
            paper_intersection_tests=int(grid.voxels * len(env.obstacles)),
        )
    return CSpace(grid=grid, bits=bits, mode=mode, key=content_key(env, grid, mode), build_ms=elapsed, stats=info)


def build_reference(env: Environment, grid: Grid, *, margin: float | None = None) -> np.ndarray:
    """The paper's slow method: place the grown footprint at every voxel and intersect.

    Uses shapely (an exact disc buffer of ``margin``, default the robot's) and no code
    of the fast builder; for tests only.  Returns the boolean occupancy ``[theta, y, x]``.
    """
    from .geometry import place, raw_footprint

    margin = env.robot.margin if margin is None else margin
    obstacles = shapely.union_all(obstacle_geometry(env)) if env.obstacles else shapely.Polygon()
    inner = shapely.box(*env.bounds)
    occupancy = np.zeros(grid.shape, dtype=bool)
    base = raw_footprint(env.robot)
    for k in range(grid.nt):
        for j in range(grid.ny):
            for i in range(grid.nx):
                body = place(base, grid.configuration_of((k, j, i)))
                if margin > 0:
                    body = body.buffer(margin, quad_segs=16)
                occupancy[k, j, i] = body.intersects(obstacles) or not inner.covers(body)
    return occupancy
