"""Polygon helpers shared by the C-space builder and the independent verifier.

* :func:`convex_pieces` splits a simple polygon (either winding, convex or not) into
  convex pieces: triangles of a constrained Delaunay triangulation, greedily merged
  while the union stays convex (Hertel–Mehlhorn).  Minkowski sums of convex pieces are
  convex hulls of vertex sums, which is what the compiled kernels compute.
* :func:`disc_polygon` is the regular polygon *circumscribed* about a disc: used for
  the margin it contains the true rounded expansion, so the grid is conservative.
* :func:`body_at` is the exact (shapely) region the robot covers at a configuration;
  it is what :mod:`planlab.core.verify` and the start/goal checks use, and it does not
  share any code with the grid construction.

>>> [len(p) for p in convex_pieces([(0, 0), (2, 0), (2, 2), (0, 2)])]
[4]
>>> len(convex_pieces([(0, 0), (3, 0), (3, 1), (1, 1), (1, 3), (0, 3)]))  # an L
2
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon as ShapelyPolygon


def clean_ring(points: list[tuple[float, float]] | list[list[float]]) -> list[tuple[float, float]]:
    """Drop a closing vertex equal to the first and consecutive repeated vertices."""
    ring = [(float(x), float(y)) for x, y in points]
    cleaned: list[tuple[float, float]] = []
    for point in ring:
        if not cleaned or point != cleaned[-1]:
            cleaned.append(point)
    while len(cleaned) > 1 and cleaned[0] == cleaned[-1]:
        cleaned.pop()
    return cleaned


#: Sides of the polygon that stands for the margin's disc in the grid (circumscribed).
DISC_SIDES = 32
#: Shapely's quarter-circle segments for exact-ish buffers in verification.
BUFFER_QUAD_SEGS = 16
#: What the verifier takes off the margin so that tangent contact at the margin is not a collision.
VERIFY_EPSILON = 1e-6


def ccw(points) -> np.ndarray:
    """The ring as a float64 ``(n, 2)`` array in counter-clockwise order."""
    ring = np.asarray(clean_ring(points), dtype=np.float64)
    if len(ring) >= 3 and signed_area(ring) < 0:
        ring = ring[::-1].copy()
    return ring


def signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def is_convex(ring: np.ndarray, tolerance: float = 1e-12) -> bool:
    """True when the CCW ring turns left (or goes straight) at every vertex."""
    a = ring
    b = np.roll(ring, -1, axis=0)
    c = np.roll(ring, -2, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - b[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - b[:, 0])
    scale = max(float(np.abs(ring).max()), 1.0) ** 2
    return bool(np.all(cross >= -tolerance * scale))


def convex_pieces(points, *, merge_limit: int = 400) -> list[np.ndarray]:
    """Convex CCW pieces whose union is the simple polygon ``points``.

    Triangles from a constrained Delaunay triangulation are merged greedily across
    shared edges while the merged piece stays convex; with more than ``merge_limit``
    triangles the triangles are kept as they are (still exact, just more pieces).
    """
    ring = ccw(points)
    if is_convex(ring):
        return [ring]
    polygon = ShapelyPolygon(ring)
    triangles = [ShapelyPolygon(t.exterior.coords) for t in shapely.get_parts(shapely.constrained_delaunay_triangles(polygon))]
    triangles = [t for t in triangles if t.area > 0]
    pieces = triangles
    if len(triangles) <= merge_limit:
        pieces = _merge_convex(triangles)
    return [ccw(list(p.exterior.coords)) for p in pieces]


def _merge_convex(pieces: list[ShapelyPolygon]) -> list[ShapelyPolygon]:
    merged = True
    pieces = list(pieces)
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                shared = pieces[i].intersection(pieces[j])
                if shared.length <= 0:
                    continue
                union = shapely.union(pieces[i], pieces[j])
                if union.geom_type != "Polygon" or len(union.interiors):
                    continue
                union = shapely.simplify(union, 0)  # drop collinear vertices of the shared edge
                if union.convex_hull.area - union.area <= 1e-9 * max(union.area, 1e-12):
                    pieces[i] = union
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return pieces


@lru_cache(maxsize=64)
def disc_polygon(radius: float, sides: int = DISC_SIDES) -> np.ndarray:
    """CCW regular ``sides``-gon circumscribed about the disc of ``radius`` at the origin.

    A zero radius gives the single point (0, 0).
    """
    if radius <= 0:
        return np.zeros((1, 2))
    circumradius = radius / math.cos(math.pi / sides)
    angles = (np.arange(sides) + 0.5) * (2 * math.pi / sides)
    return np.column_stack([circumradius * np.cos(angles), circumradius * np.sin(angles)])


def footprint_pieces(robot) -> list[np.ndarray]:
    """Convex pieces of the robot's raw footprint in its own frame (a point robot is one point)."""
    if robot.kind == "point":
        return [np.zeros((1, 2))]
    return convex_pieces(robot.footprint)


def footprint_radius(robot) -> float:
    """Largest distance of a raw footprint vertex from the reference point."""
    if robot.kind == "point":
        return 0.0
    ring = np.asarray(robot.footprint, dtype=float)
    return float(np.hypot(ring[:, 0], ring[:, 1]).max())


# --------------------------------------------------------------------------- exact shapes


def obstacle_geometry(env) -> list[ShapelyPolygon]:
    """Each obstacle as a shapely polygon (cleaned ring), in file order."""
    return [ShapelyPolygon(clean_ring(o.polygon)) for o in env.obstacles]


def raw_footprint(robot):
    """The robot's raw footprint as a shapely geometry in its own frame."""
    if robot.kind == "point":
        return ShapelyPoint(0.0, 0.0)
    return ShapelyPolygon(clean_ring(robot.footprint))


def place(geometry, configuration):
    """``geometry`` (robot frame) moved to ``(x, y, theta_deg)``."""
    x, y, theta = configuration
    c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
    return shapely.affinity.affine_transform(geometry, [c, -s, s, c, x, y])


def body_at(robot, configuration, *, epsilon: float = VERIFY_EPSILON):
    """Region the robot with its margin (less ``epsilon``) covers at ``configuration``."""
    body = place(raw_footprint(robot), configuration)
    grow = robot.margin - epsilon
    if grow > 0:
        body = body.buffer(grow, quad_segs=BUFFER_QUAD_SEGS)
    return body

