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
* A footprint of radius 0 (point and disc robots) does not move when it turns, so
  its rotations are covered exactly like translations (the reference sampled them).
* The start pose is covered by the footprint where it stands.

The bounds are a box: a cover with clearance ``d`` lies in it iff all its vertices
lie in the box shrunk by ``d``, a numpy comparison.

Speed: all covers of a path are built at once in numpy; obstacles whose bounding
boxes are out of a cover's reach are discarded in numpy; shapely builds polygons only
for the covers that remain and tests all (cover, obstacle) pairs in one vectorised
``dwithin`` against prepared obstacles.  There is no buffering and no union.  A
500-move path costs a few milliseconds instead of the reference's 70-200
(``benchmarks/verify_speed.py``).

Against the reference (:mod:`planlab.core._verify_reference`, buffers with inscribed
polygons, 32 segments per quarter circle for the margin and 4 for the sagitta), the
only difference is in the safe direction: it accepts clearances down to
``margin·cos(π/128)`` (``3·10⁻⁴·margin`` short of the margin, plus about 2 % of the
sagitta in rotations) that are rejected here, except for turning point and disc
robots, where it added a sagitta that is not needed.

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
from .geometry import VERIFY_EPSILON, footprint_pieces, footprint_radius, obstacle_geometry

#: A move that turns by less than this many degrees is a translation.
NO_TURN_DEG = 1e-12
#: Relative tolerance of "the next move continues along the same ray".
COLLINEAR_TOLERANCE = 1e-12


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
    """Reusable checker for one environment (obstacles prepared once)."""

    def __init__(self, env: Environment, *, epsilon: float = VERIFY_EPSILON):
        self.env = env
        self.obstacles = np.array(obstacle_geometry(env), dtype=object)
        shapely.prepare(self.obstacles)
        bounds = shapely.bounds(self.obstacles).reshape(-1, 4)
        self.obstacle_lo, self.obstacle_hi = bounds[:, :2], bounds[:, 2:]
        self.box_lo = np.array(env.bounds[:2], dtype=float)
        self.box_hi = np.array(env.bounds[2:], dtype=float)
        self.pieces = footprint_pieces(env.robot)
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

    def _first_failure(self, sweep: Sweep) -> tuple[int, str] | None:
        """``(move, what)`` of the first cover in ``sweep`` that leaves the bounds or hits an obstacle."""
        out_of_bounds = np.zeros(len(sweep.move), dtype=bool)
        hit_cover, hit_obstacle = [], []
        for piece in self.pieces:
            lo, hi, geometry = self._place(piece, sweep)
            d = sweep.clearance[:, None]
            out_of_bounds |= np.any((lo - d < self.box_lo) | (hi + d > self.box_hi), axis=1)
            cover, obstacle = np.nonzero(np.all((lo[:, None] - d[:, :, None] <= self.obstacle_hi) &
                                                (hi[:, None] + d[:, :, None] >= self.obstacle_lo), axis=2))
            if cover.size:
                unique, inverse = np.unique(cover, return_inverse=True)
                touching = shapely.dwithin(self.obstacles[obstacle], geometry(unique)[inverse], sweep.clearance[cover])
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

    def _place(self, piece: np.ndarray, sweep: Sweep):
        """Bounding boxes of ``piece``'s covers and a function building the covers ``i`` as shapely geometries."""
        ax, ay = _placed(piece, sweep.start)
        bx, by = _placed(piece, sweep.end)
        lo = np.column_stack([np.minimum(ax.min(1), bx.min(1)), np.minimum(ay.min(1), by.min(1))])
        hi = np.column_stack([np.maximum(ax.max(1), bx.max(1)), np.maximum(ay.max(1), by.max(1))])

        def geometry(i: np.ndarray) -> np.ndarray:
            if len(piece) == 1:  # a point sweeps a segment
                return shapely.linestrings(np.stack([np.column_stack([ax[i, 0], ay[i, 0]]), np.column_stack([bx[i, 0], by[i, 0]])], axis=1))
            out = np.empty(len(i), dtype=object)
            still = sweep.start[i, 2] == sweep.end[i, 2]
            if still.any():
                j = i[still]
                out[still] = shapely.polygons(_translation_ring(ax[j], ay[j], sweep.end[j, :2] - sweep.start[j, :2]))
            if not still.all():
                j = i[~still]
                points = np.stack([np.concatenate([ax[j], bx[j]], axis=1), np.concatenate([ay[j], by[j]], axis=1)], axis=2)
                out[~still] = shapely.convex_hull(shapely.multipoints(points))
            return out

        return lo, hi, geometry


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
    d = np.diff(q, axis=0)
    still = np.abs(_angle_delta(q[:-1, 2], q[1:, 2])) <= NO_TURN_DEG
    u, v = d[:-1, :2], d[1:, :2]
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dot = np.einsum("ij,ij->i", u, v)
    scale = np.maximum(1.0, np.abs(u).sum(1)) * np.maximum(1.0, np.abs(v).sum(1))
    continues = still[:-1] & still[1:] & (np.abs(cross) <= COLLINEAR_TOLERANCE * scale) & (dot > 0)
    first = np.flatnonzero(np.concatenate([[True], ~continues]))
    last = np.append(first[1:], moves)
    return first, last


def _angle_delta(a, b):
    """Signed rotation from ``a`` to ``b`` in degrees, the short way round (ties: positive)."""
    d = np.mod(np.subtract(b, a), 360.0)
    return np.where(d > 180.0, d - 360.0, d)


def _placed(piece: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y ``(len(poses), len(piece))`` of ``piece``'s vertices at each pose."""
    theta = np.radians(poses[:, 2])[:, None]
    c, s = np.cos(theta), np.sin(theta)
    px, py = piece[:, 0], piece[:, 1]
    return poses[:, :1] + c * px - s * py, poses[:, 1:2] + s * px + c * py


def _translation_ring(x: np.ndarray, y: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Closed rings ``(n, 2k + 1, 2)`` of ``P ⊕ [0, d]`` for the CCW convex polygons ``(x[i], y[i])``.

    Vertex ``j`` appears moved by the edge before it and by the edge after it, each
    edge moved by ``d`` when its outward normal faces ``d``.
    """
    ex, ey = np.roll(x, -1, axis=1) - x, np.roll(y, -1, axis=1) - y
    facing = (ey * d[:, :1] - ex * d[:, 1:]) > 0
    before = np.roll(facing, 1, axis=1)
    n, k = x.shape
    ring = np.empty((n, 2 * k + 1, 2))
    ring[:, 0:-1:2, 0] = x + before * d[:, :1]
    ring[:, 0:-1:2, 1] = y + before * d[:, 1:]
    ring[:, 1:-1:2, 0] = x + facing * d[:, :1]
    ring[:, 1:-1:2, 1] = y + facing * d[:, 1:]
    ring[:, -1] = ring[:, 0]
    return ring


def verify(env: Environment, path) -> Verification:
    """Verify ``path`` in ``env`` (see the module docstring for the guarantee)."""
    return PathVerifier(env).verify(path)
