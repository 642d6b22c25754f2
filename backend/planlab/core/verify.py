"""Independent, grid-free verification of a path with exact polygon geometry (shapely).

Nothing here uses the C-space grid or its kernels: only the environment's polygons,
the robot's footprint and the list of configurations.

The robot with its margin hits an obstacle when the obstacle comes within
``margin - epsilon`` of the raw footprint (touches it, when that is not positive);
``epsilon`` is there so that a clearance of exactly the margin is not a collision.
The margin is a disc, so this distance test *is* the Minkowski sum with the margin,
with no polygonal buffer standing in for the disc.

Every move is covered by convex polygons, each with the clearance it must keep:

* **Translations** (consecutive moves along one ray are merged, which is exact): a
  convex footprint piece ``P`` moved straight from ``a`` to ``b`` covers exactly
  ``conv(P@a ∪ P@b) = P@a ⊕ [0, b - a]``.  Its ring is built in numpy: every vertex of
  ``P`` appears once where it stays and once where it is moved, and the edges that
  face the motion are the moved ones.
* **Rotations** (any move whose θ changes, with or without a translation) are cut
  into samples as in the reference, ``ceil((ρ·|Δθ| + |Δxy|) / τ)`` of them, with
  ``ρ`` the footprint radius plus the margin and ``τ`` a tenth of the margin (a
  hundredth of the footprint radius when the margin is 0), so that no point of the
  robot moves more than ``τ`` between samples.  Between two samples x, y and θ are
  linear in ``t``; a point ``p`` of ``P`` is at ``c(t) + R(θ(t))·p`` and the chord point
  ``(1 - t)·p@s + t·p@s'`` lies in ``conv(P@s ∪ P@s')`` (``P`` is convex).  Their
  difference vanishes at both samples and its second derivative is at most
  ``|p|·Δφ²`` (the translation is linear), so it is at most ``ρ·Δφ²/8``.  The hull
  of the two sample poses with the clearance raised by ``ρ·Δφ²/8`` therefore covers
  the interval: conservative, and tight (it blocks nothing farther than ``τ/2 +
  ρ·Δφ²/8`` from the true swept region).  ``ρ·Δφ²/8`` is at least the reference's
  sagitta ``ρ·(1 - cos(Δφ/2))``, so with the same samples these covers contain the
  reference's: whatever is accepted here the reference accepts too.
* A footprint of radius 0 (point and disc robots: one point at the reference point)
  does not move when it turns, so its rotations are covered exactly, like
  translations (the reference sampled them).
* The start pose is covered by the footprint where it stands.

The bounds are a box: a cover with clearance ``d`` lies in it iff all its vertices
lie in the box shrunk by ``d``, a numpy comparison.

Speed: all covers of a path are built at once in numpy, laid out (vertex, cover) so
that numpy reduces over short leading axes.  A screen in numpy then rules out the
(cover, obstacle) pairs that cannot touch: bounding boxes grown by the clearance,
then separating axes (an obstacle's convex pieces' edge normals, then the cover's
own), where a gap above the clearance on any unit axis proves a distance above it.
It never decides a hit: shapely builds polygons only for the covers left and tests
the pairs left in one vectorised ``dwithin``.  Building every cover in shapely and
querying an STRtree with ``dwithin`` was the first idea, but making a polygon costs
1-2 µs, a convex hull about 7 µs and a ``dwithin`` a few, per cover, which alone is
several milliseconds for 500 moves; the screen leaves a few dozen pairs.  There is no
buffering and no union.  A 500-move WRN path costs 0.7-1.6 ms instead of the
reference's 7-500 (``benchmarks/verify_speed.py``, a loaded 2-core machine).

The report is the reference's: the first failing move in path order (a merged run of
translations is reported from its first move to its last), ``"bounds"`` before any
obstacle, and of several obstacles the lowest index (``env.label``); a start pose in
collision is move 0 ``"at"`` it.

Against the reference (:mod:`planlab.core._verify_reference`, which buffers with
inscribed polygons, 32 segments per quarter circle for the margin and 4 for the
sagitta): this verifier is never more permissive, except for turning point and disc
robots, where the reference added a sagitta that is not needed; and it is stricter
only by what those polygons lose: clearances between ``margin·cos(π/128)``
(``3·10⁻⁴·margin`` short of the margin) and the margin, plus about 2 % of the sagitta
in rotations, pass there and fail here (``tests/core/test_verify_fast.py``).

>>> from planlab.core.environment import parse_environment
>>> env = parse_environment({"bounds": [0, 0, 10, 10], "robot": {"kind": "point"},
...     "obstacles": [{"id": "wall", "polygon": [[4, 0], [5, 0], [5, 9], [4, 9]]}]})
>>> verify(env, [[1, 1, 0], [8, 1, 0]]).failure["hits"]
'obstacles[0] (id "wall")'
>>> verify(env, [[1, 1, 0], [1, 9.5, 0], [8, 9.5, 0]]).ok
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from .environment import Environment
from .geometry import VERIFY_EPSILON, ccw, footprint_pieces, footprint_radius, obstacle_geometry

#: A move that turns by less than this many degrees is a translation.
NO_TURN_DEG = 1e-12
#: Relative tolerance of "the next move continues along the same ray".
COLLINEAR_TOLERANCE = 1e-12
#: Rounding allowance (world units) of the separating-axis screen, which must never drop a touching pair.
SCREEN_SLACK = 1e-9


@dataclass
class Verification:
    ok: bool
    moves_checked: int
    failure: dict | None = None

    def to_json(self) -> dict:
        out = {"ok": self.ok, "moves_checked": self.moves_checked}
        if self.failure:
            out["failure"] = self.failure
        return out


@dataclass(frozen=True)
class Sweep:
    """Convex covers of some motion: cover ``i`` is, for every footprint piece ``P``,
    ``conv(P@start[i] ∪ P@end[i])`` (poses ``[x, y, theta_deg]``), which must keep
    ``clearance[i]`` from every obstacle and the bounds; ``move[i]`` is the index of the
    configuration its move starts from (-1 for the start pose)."""

    start: np.ndarray
    end: np.ndarray
    clearance: np.ndarray
    move: np.ndarray


class PathVerifier:
    """Reusable checker for one environment (obstacles screened once)."""

    def __init__(self, env: Environment, *, epsilon: float = VERIFY_EPSILON):
        self.env = env
        # not prepared: GEOS 3.14's prepared dwithin misses zero-length lines, and the screen leaves few pairs
        self.obstacles = np.array(obstacle_geometry(env), dtype=object)
        self.screen = _ObstacleScreen(self.obstacles)
        self.box = tuple(float(v) for v in env.bounds)
        self.pieces = footprint_pieces(env.robot)
        self.piece_normals = [_outward_normals(p[None])[0] if len(p) >= 3 else np.zeros((0, 2)) for p in self.pieces]
        self.clearance = max(env.robot.margin - epsilon, 0.0)
        self.turning_radius = footprint_radius(env.robot)
        self.radius = self.turning_radius + self.clearance
        margin = env.robot.margin
        self.tolerance = margin / 10.0 if margin > 0 else max(self.turning_radius, 1e-9) / 100.0

    # ------------------------------------------------------------------ public

    def verify(self, path) -> Verification:
        """Check every move of ``path`` (a list of ``[x, y, theta_deg]``)."""
        if not len(path):
            return Verification(ok=False, moves_checked=0, failure={"reason": "empty path"})
        q = _configurations(path)
        first, last = _straight_runs(q)
        sweep = self._covers(np.vstack([q[:1], q[first]]), np.vstack([q[:1], q[last]]), np.concatenate([[-1], first]))
        failure = self._first_failure(sweep)
        if failure is None:
            return Verification(ok=True, moves_checked=len(q) - 1)
        move, hit = failure
        if move < 0:
            return Verification(ok=False, moves_checked=0, failure={"move": 0, "at": q[0].tolist(), "hits": hit})
        end = int(last[np.searchsorted(first, move)])
        return Verification(ok=False, moves_checked=move,
                            failure={"move": move, "from": q[move].tolist(), "to": q[end].tolist(), "hits": hit})

    def swept(self, a, b) -> Sweep:
        """The covers of the move from configuration ``a`` to ``b`` (straight in x, y, θ)."""
        return self._covers(np.array([a[:3]], dtype=float), np.array([b[:3]], dtype=float), np.zeros(1, dtype=np.int64))

    def collision(self, sweep: Sweep) -> str | None:
        """What ``sweep`` hits first: ``"bounds"``, an obstacle's label, or None."""
        failure = self._first_failure(sweep)
        return failure[1] if failure else None

    # ------------------------------------------------------------------ covers

    def _covers(self, a: np.ndarray, b: np.ndarray, move: np.ndarray) -> Sweep:
        """Covers of the straight moves ``a[i] -> b[i]``, rotations cut into samples."""
        turn = _angle_delta(a[:, 2], b[:, 2])
        turns = np.abs(turn) >= NO_TURN_DEG
        if self.turning_radius == 0.0:
            turns[:] = False
        still = ~turns
        start = [a[still]]
        end = [np.column_stack([b[still, :2], a[still, 2]])]
        clearance = [np.full(int(still.sum()), self.clearance)]
        moves = [move[still]]
        if turns.any():
            a, b, turn, move = a[turns], b[turns], turn[turns], move[turns]
            angle = np.radians(np.abs(turn))
            linear = np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])
            samples = np.maximum(1, np.ceil((self.radius * angle + linear) / self.tolerance)).astype(np.int64)
            step = angle / samples
            owner = np.repeat(np.arange(len(a)), samples)
            index = np.arange(owner.size) - np.repeat(np.cumsum(samples) - samples, samples)
            t0 = (index / samples[owner])[:, None]
            t1 = ((index + 1) / samples[owner])[:, None]
            delta = np.column_stack([b[:, :2] - a[:, :2], turn])[owner]
            start.append(a[owner] + t0 * delta)
            end.append(a[owner] + t1 * delta)
            clearance.append(self.clearance + self.radius * step[owner] ** 2 / 8.0)
            moves.append(move[owner])
        return Sweep(*(np.concatenate(part) for part in (start, end, clearance, moves)))

    # ------------------------------------------------------------------ checks
    # Arrays of vertices are laid out (vertex, cover): numpy reduces fast over leading axes.

    def _first_failure(self, sweep: Sweep) -> tuple[int, str] | None:
        """``(move, what)`` of the first cover in ``sweep`` that leaves the bounds or hits an obstacle."""
        out_of_bounds = np.zeros(len(sweep.move), dtype=bool)
        hit_cover, hit_obstacle = [], []
        d = sweep.clearance
        for piece, normals in zip(self.pieces, self.piece_normals):
            (ax, ay), (bx, by) = _placed(piece, sweep.start), _placed(piece, sweep.end)
            x, y = np.concatenate([ax, bx]), np.concatenate([ay, by])
            box = x.min(axis=0), y.min(axis=0), x.max(axis=0), y.max(axis=0)
            out_of_bounds |= ((box[0] - d < self.box[0]) | (box[1] - d < self.box[1])
                              | (box[2] + d > self.box[2]) | (box[3] + d > self.box[3]))
            cover, obstacle = self.screen.near(x, y, box, _cover_axes(normals, sweep), d)
            if cover.size:
                unique, inverse = np.unique(cover, return_inverse=True)
                a = np.stack([ax[:, unique].T, ay[:, unique].T], axis=2)
                b = np.stack([bx[:, unique].T, by[:, unique].T], axis=2)
                covers = _cover_geometry(a, b, sweep.start[unique, 2] == sweep.end[unique, 2])
                touching = shapely.dwithin(self.obstacles[obstacle], covers[inverse], d[cover])
                hit_cover.append(cover[touching])
                hit_obstacle.append(obstacle[touching])
        hit_cover = np.concatenate(hit_cover) if hit_cover else np.zeros(0, dtype=np.int64)
        hit_obstacle = np.concatenate(hit_obstacle) if hit_obstacle else np.zeros(0, dtype=np.int64)
        failing = np.concatenate([sweep.move[out_of_bounds], sweep.move[hit_cover]])
        if not failing.size:
            return None
        move = int(failing.min())
        if np.any(out_of_bounds & (sweep.move == move)):
            return move, "bounds"
        return move, self.env.label(int(hit_obstacle[sweep.move[hit_cover] == move].min()))


class _ObstacleScreen:
    """Convex pieces of the obstacles (an obstacle's hull when it is convex, else GEOS's
    constrained Delaunay triangles), to rule out (cover, obstacle) pairs cheaply.

    The gap between the projections of two convex sets on any unit axis is at most
    their distance, so a pair with a gap above the clearance on some axis (the
    obstacle piece's edge normals, the cover's own axes) cannot touch; the screen only
    ever drops such pairs and leaves every decision to shapely.
    """

    def __init__(self, obstacles: np.ndarray):
        rings, owner = [], []
        for index, polygon in enumerate(obstacles):
            for part in _convex_cover(polygon):
                rings.append(ccw(part.exterior.coords))
                owner.append(index)
        size = max((len(r) for r in rings), default=3)
        # pad by repeating the first vertex: a zero edge has a zero normal, which separates nothing
        vertices = np.array([np.vstack([r, np.repeat(r[:1], size - len(r), axis=0)]) for r in rings]).reshape(-1, size, 2)
        normals = _outward_normals(vertices)
        self.count = max(len(obstacles), 1)
        self.owner = np.array(owner, dtype=np.int64)
        self.x, self.y = vertices[..., 0].T.copy(), vertices[..., 1].T.copy()
        self.box = self.x.min(axis=0), self.y.min(axis=0), self.x.max(axis=0), self.y.max(axis=0)
        self.nx, self.ny = normals[..., 0].T.copy(), normals[..., 1].T.copy()
        self.offset = self.nx * self.x + self.ny * self.y

    def near(self, x: np.ndarray, y: np.ndarray, box, axes, reach: np.ndarray):
        """(cover, obstacle) index pairs that the screen cannot rule out, each pair once.

        ``x[:, i]``, ``y[:, i]`` are points of cover ``i`` including all its hull's vertices,
        ``box`` their bounding boxes, ``axes`` unit axes ``(ux, uy)`` per cover (or zeros),
        ``reach[i]`` its clearance.
        """
        r = reach + SCREEN_SLACK
        piece, cover = np.nonzero((box[0] - r <= self.box[2][:, None]) & (box[2] + r >= self.box[0][:, None])
                                  & (box[1] - r <= self.box[3][:, None]) & (box[3] + r >= self.box[1][:, None]))
        # the obstacle piece's edge normals rule out most pairs; the cover's axes are tried on the rest
        px, py = x[:, cover], y[:, cover]
        gap = _min_projection(px, py, self.nx[:, piece], self.ny[:, piece]) - self.offset[:, piece]
        close = gap.max(axis=0, initial=-np.inf) <= r[cover]
        piece, cover, px, py = piece[close], cover[close], px[:, close], py[:, close]
        ux, uy = axes[0][:, cover], axes[1][:, cover]
        gap = _min_projection(self.x[:, piece], self.y[:, piece], ux, uy) + _min_projection(px, py, -ux, -uy)
        close = gap.max(axis=0, initial=-np.inf) <= r[cover]
        pairs = np.unique(cover[close] * self.count + self.owner[piece[close]])
        return pairs // self.count, pairs % self.count


def _min_projection(px: np.ndarray, py: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> np.ndarray:
    """``(axes, n)``: for each column, the least projection of the points ``(px, py)`` ``(points, n)``
    on each axis ``(ux, uy)`` ``(axes, n)`` (a running minimum: no ``(axes, points, n)`` temporary)."""
    least = np.full(ux.shape, np.inf)
    for x, y in zip(px, py):
        np.minimum(least, ux * x + uy * y, out=least)
    return least


def _convex_cover(polygon) -> list:
    """Convex polygons whose union contains ``polygon``: itself when convex, else its
    triangles (its hull if they do not add up to its area: the screen must stay sound)."""
    hull = shapely.convex_hull(polygon)
    if hull.area - polygon.area <= 1e-12 * polygon.area:
        return [hull]
    triangles = shapely.get_parts(shapely.constrained_delaunay_triangles(polygon))
    if abs(float(shapely.area(triangles).sum()) - polygon.area) > 1e-9 * polygon.area:
        return [hull]
    return list(triangles)


def _configurations(path) -> np.ndarray:
    """``path`` as a float ``(n, 3)`` array of ``[x, y, theta_deg]``."""
    try:
        q = np.asarray(path, dtype=float)
    except ValueError:  # rows of different lengths
        q = np.array([list(c[:3]) for c in path], dtype=float)
    return np.ascontiguousarray(q.reshape(len(q), -1)[:, :3])


def _straight_runs(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and last configuration index of each maximal run of translations along one ray."""
    moves = len(q) - 1
    if moves == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    dx, dy = np.diff(q[:, 0]), np.diff(q[:, 1])
    still = np.abs(_angle_delta(q[:-1, 2], q[1:, 2])) <= NO_TURN_DEG
    cross = dx[:-1] * dy[1:] - dy[:-1] * dx[1:]
    dot = dx[:-1] * dx[1:] + dy[:-1] * dy[1:]
    size = np.maximum(1.0, np.abs(dx) + np.abs(dy))
    continues = still[:-1] & still[1:] & (np.abs(cross) <= COLLINEAR_TOLERANCE * size[:-1] * size[1:]) & (dot > 0)
    first = np.flatnonzero(np.concatenate([[True], ~continues]))
    last = np.append(first[1:], moves)
    return first, last


def _angle_delta(a, b):
    """Signed rotation from ``a`` to ``b`` in degrees, the short way round (ties: positive)."""
    d = np.mod(np.subtract(b, a), 360.0)
    return np.where(d > 180.0, d - 360.0, d)


def _placed(piece: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y ``(len(piece), len(poses))`` of ``piece``'s vertices at each pose."""
    theta = np.radians(poses[:, 2])
    c, s = np.cos(theta), np.sin(theta)
    px, py = piece[:, :1], piece[:, 1:]
    return poses[:, 0] + c * px - s * py, poses[:, 1] + s * px + c * py


def _outward_normals(rings: np.ndarray) -> np.ndarray:
    """Unit outward normals ``(n, k, 2)`` of the edges ``j -> j+1`` of CCW rings ``(n, k, 2)`` (zero for a zero edge)."""
    edge = np.roll(rings, -1, axis=1) - rings
    length = np.hypot(edge[..., 0], edge[..., 1])[..., None]
    normal = np.stack([edge[..., 1], -edge[..., 0]], axis=-1)
    return np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)


def _cover_axes(normals: np.ndarray, sweep: Sweep) -> tuple[np.ndarray, np.ndarray]:
    """Axes ``(ux, uy)``, each ``(k + 2, n)``, for the screen: the piece's edge normals at the start
    pose and both normals of the motion (the sides of a translation's sweep); zero where undefined."""
    theta = np.radians(sweep.start[:, 2])
    c, s = np.cos(theta), np.sin(theta)
    nx, ny = normals[:, :1], normals[:, 1:]
    dx, dy = sweep.end[:, 0] - sweep.start[:, 0], sweep.end[:, 1] - sweep.start[:, 1]
    length = np.hypot(dx, dy)
    inverse = np.divide(1.0, length, out=np.zeros_like(length), where=length > 0)
    ux = np.vstack([c * nx - s * ny, -dy * inverse, dy * inverse])
    uy = np.vstack([s * nx + c * ny, dx * inverse, -dx * inverse])
    return ux, uy


def _cover_geometry(a: np.ndarray, b: np.ndarray, still: np.ndarray) -> np.ndarray:
    """Shapely covers ``conv(a[i] ∪ b[i])`` of one piece placed at two poses, ``(n, k, 2)`` each;
    ``still[i]``: both poses have the same θ (a translation, whose ring numpy builds)."""
    if a.shape[1] == 1:  # a point sweeps a segment, or stays a point
        out = shapely.points(a[:, 0])
        moved = np.any(a[:, 0] != b[:, 0], axis=1)
        if moved.any():
            out[moved] = shapely.linestrings(np.concatenate([a[moved], b[moved]], axis=1))
        return out
    out = np.empty(len(a), dtype=object)
    ring = still & (a.shape[1] >= 3)
    if ring.any():
        out[ring] = shapely.polygons(_translation_ring(a[ring], b[ring, 0] - a[ring, 0]))
    if not ring.all():
        out[~ring] = shapely.convex_hull(shapely.multipoints(np.concatenate([a[~ring], b[~ring]], axis=1)))
    return out


def _translation_ring(p: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Closed rings ``(n, 2k + 1, 2)`` of ``P ⊕ [0, d]`` for the CCW convex polygons ``p[i]``.

    Vertex ``j`` appears moved by the edge before it and by the edge after it, each
    edge moved by ``d`` when its outward normal faces ``d``.
    """
    edge = np.roll(p, -1, axis=1) - p
    facing = ((edge[..., 1] * d[:, :1] - edge[..., 0] * d[:, 1:]) > 0)[..., None]
    before = np.roll(facing, 1, axis=1)
    n, k = p.shape[:2]
    ring = np.empty((n, 2 * k + 1, 2))
    ring[:, 0:-1:2] = p + before * d[:, None]
    ring[:, 1:-1:2] = p + facing * d[:, None]
    ring[:, -1] = ring[:, 0]
    return ring


def verify(env: Environment, path) -> Verification:
    """Verify ``path`` in ``env`` (see the module docstring for the guarantee)."""
    return PathVerifier(env).verify(path)
