"""The first verifier (buffered shapely unions per move), kept as the slow reference.

Only the tests use it: :mod:`planlab.core.verify` must agree with it (same failures,
same labels) up to the tolerance its docstring states.  The method, unchanged:

For each move between consecutive configurations the region swept by the robot with
its margin (less a small epsilon, so that a clearance of exactly the margin is not a
collision) is tested against every obstacle and the bounds:

* a pure translation is checked exactly: the footprint is split into convex pieces,
  each grown by the margin, and the region a convex piece sweeps along a straight
  line is the convex hull of its two end positions;
* a move that rotates is cut into samples so that no point of the footprint moves
  more than a tenth of the margin between two samples (a hundredth of the footprint
  radius when the margin is 0); the region swept between two samples is covered by
  the convex hull of the two positions grown by the arc's sagitta
  ``r_max·(1 - cos(Δφ/2))``, which makes this check conservative too.

Margins are buffered with 32 segments per quarter circle (an inscribed polygon), so
the clearance proven is the margin to within 0.02 % of it, less ``epsilon``.
"""

from __future__ import annotations

import math

import shapely
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon as ShapelyPolygon

from .environment import Environment, PointRobot
from .geometry import VERIFY_EPSILON, convex_pieces, footprint_radius, obstacle_geometry, place
from .verify import Verification

QUAD_SEGS = 32


class ReferenceVerifier:
    """The reference checker for one environment (obstacles indexed once in an STRtree)."""

    def __init__(self, env: Environment, *, epsilon: float = VERIFY_EPSILON):
        self.env = env
        self.obstacles = obstacle_geometry(env)
        self.tree = shapely.STRtree(self.obstacles) if self.obstacles else None
        self.bounds = shapely.box(*env.bounds)
        grow = env.robot.margin - epsilon
        if isinstance(env.robot, PointRobot):
            pieces = [ShapelyPoint(0.0, 0.0)]
        else:
            pieces = [ShapelyPolygon(p) for p in convex_pieces(env.robot.footprint)]
        self.pieces = [p.buffer(grow, quad_segs=QUAD_SEGS) if grow > 0 else p for p in pieces]
        self.radius = footprint_radius(env.robot) + max(grow, 0.0)
        margin = env.robot.margin
        self.tolerance = margin / 10.0 if margin > 0 else max(footprint_radius(env.robot), 1e-9) / 100.0

    def swept(self, a, b):
        """Region covered while moving from configuration ``a`` to ``b`` (straight in x, y, θ)."""
        dtheta = _angle_delta(a[2], b[2])
        if abs(dtheta) < 1e-12:
            return shapely.union_all([shapely.convex_hull(shapely.union(place(p, a), place(p, b))) for p in self.pieces])
        arc = self.radius * math.radians(abs(dtheta))
        linear = math.hypot(b[0] - a[0], b[1] - a[1])
        samples = max(1, math.ceil((arc + linear) / self.tolerance))
        dphi = math.radians(abs(dtheta)) / samples
        sagitta = self.radius * (1.0 - math.cos(dphi / 2.0)) + 1e-12
        poses = [
            (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + dtheta * t)
            for t in (s / samples for s in range(samples + 1))
        ]
        parts = []
        for p in self.pieces:
            placed = [place(p, q) for q in poses]
            parts.extend(shapely.convex_hull(shapely.union(u, v)).buffer(sagitta, quad_segs=4) for u, v in zip(placed, placed[1:]))
        return shapely.union_all(parts)

    def collision(self, region) -> str | None:
        """What ``region`` hits: ``"bounds"``, an obstacle's label, or None."""
        if not self.bounds.covers(region):
            return "bounds"
        if self.tree is not None:
            hits = self.tree.query(region, predicate="intersects")
            if len(hits):
                return self.env.label(int(min(hits)))
        return None

    def verify(self, path) -> Verification:
        """Check every move of ``path`` (a list of ``[x, y, theta_deg]``)."""
        if not path:
            return Verification(ok=False, moves_checked=0, failure={"reason": "empty path"})
        configurations = [tuple(float(v) for v in q[:3]) for q in path]
        hit = self.collision(shapely.union_all([place(p, configurations[0]) for p in self.pieces]))
        if hit:
            return Verification(ok=False, moves_checked=0, failure={"move": 0, "at": list(configurations[0]), "hits": hit})
        # consecutive moves on one line in the same direction are swept at once (exact for translations)
        index = 0
        checked = 0
        while index < len(configurations) - 1:
            end = index + 1
            while end + 1 < len(configurations) and _collinear(configurations[index], configurations[end], configurations[end + 1]):
                end += 1
            region = self.swept(configurations[index], configurations[end])
            hit = self.collision(region)
            if hit:
                return Verification(
                    ok=False,
                    moves_checked=checked,
                    failure={"move": index, "from": list(configurations[index]), "to": list(configurations[end]), "hits": hit},
                )
            checked += end - index
            index = end
        return Verification(ok=True, moves_checked=checked)


def _angle_delta(a: float, b: float) -> float:
    """Signed rotation from ``a`` to ``b`` in degrees, the short way round (ties: positive)."""
    d = (b - a) % 360.0
    return d - 360.0 if d > 180.0 else d


def _collinear(a, b, c) -> bool:
    """True when a->b and b->c are pure translations along the same ray."""
    if abs(_angle_delta(a[2], b[2])) > 1e-12 or abs(_angle_delta(b[2], c[2])) > 1e-12:
        return False
    ux, uy = b[0] - a[0], b[1] - a[1]
    vx, vy = c[0] - b[0], c[1] - b[1]
    cross = ux * vy - uy * vx
    dot = ux * vx + uy * vy
    return abs(cross) <= 1e-12 * max(1.0, abs(ux) + abs(uy)) * max(1.0, abs(vx) + abs(vy)) and dot > 0
