"""The workspace of the continuous planners: raw polygons, bounds and a disc robot.

Every continuous planner (:mod:`planlab.planners.bug`, :mod:`planlab.planners.fields`, later the sampling ones)
and every post-processing step (this package) takes the same inputs and checks its
paths the same way, so they live in one place:

* **obstacles** are the environment's *raw* polygons (shapely, as
  :func:`planlab.core.geometry.obstacle_geometry` returns them), and **radius** is the
  robot's (a :class:`~planlab.core.environment.PointRobot`'s ``margin``).  A position is
  free when its distance to every raw polygon is at least ``radius`` and the disc lies
  inside the bounds.  The disc is never replaced by a buffered polygon in a collision
  test: distances to the raw polygons are exact, so "free" means exactly the Minkowski
  sum with the disc.  ``d`` measured "to the grown obstacle" is ``distance - radius``.
* **bounds** ``(x0, y0, x1, y1)`` are walls: the disc must stay inside them.

Two independent checks, like the core's grid and :mod:`planlab.core.verify`:

* compiled (numba) kernels answer the planners' hot loops (:meth:`Workspace.clearance`,
  :meth:`Workspace.segment_clearances`): point-to-edge and segment-to-edge distances with
  a bounding-box screen, inside tests by crossings;
* :meth:`Workspace.check` verifies a finished path with shapely only (vectorised
  ``distance`` between each segment and each raw polygon): what every result reports as
  its ``collision_free`` flag and ``min_clearance``.

A path is a float array ``[n, 2]``; its *clearance* is the smallest distance between the
robot's disc and an obstacle or a wall along its segments (negative in collision).

>>> from shapely.geometry import box
>>> ws = Workspace([box(4, 4, 6, 6)], (0, 0, 10, 10), radius=0.5)
>>> [round(float(c), 3) for c in ws.clearance([[1, 1], [5, 3]])]
[0.5, 0.5]
>>> ws.check([[1, 1], [1, 9], [9, 9]]).collision_free
True
>>> ws.check([[1, 1], [9, 9]]).first_collision
0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from numba import njit
from shapely.geometry import Polygon

from .geometry import clean_ring, obstacle_geometry

#: A clearance above ``-CLEARANCE_TOLERANCE`` counts as free (tangent contact is not a collision).
CLEARANCE_TOLERANCE = 1e-9


def as_path(path) -> np.ndarray:
    """``path`` as a float64 array ``[n, 2]`` (a ValueError names a bad shape)."""
    array = np.array(path, dtype=np.float64)  # a copy: results never alias their inputs
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] == 0:
        raise ValueError(f"a path is an array [n, 2] with n >= 1, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError("a path has non-finite coordinates")
    return array


def path_length(path) -> float:
    """Sum of the segment lengths of ``path`` (the chapter's trajectory cost, eq. 12.5)."""
    array = as_path(path)
    return float(np.hypot(*np.diff(array, axis=0).T).sum()) if len(array) > 1 else 0.0


@dataclass(frozen=True)
class PathCheck:
    """Verdict of :meth:`Workspace.check`: shapely distances along every segment."""

    collision_free: bool
    #: Smallest clearance along the path (distance to an obstacle or a wall, less the radius).
    min_clearance: float
    #: Index of the first segment in collision (of the single point when the path is one point), or None.
    first_collision: int | None
    #: Clearance of each segment (one value for a one-point path).
    clearances: np.ndarray


@dataclass(frozen=True)
class Workspace:
    """Raw obstacle polygons, bounds ``(x0, y0, x1, y1)`` and the robot's radius."""

    obstacles: tuple[Polygon, ...]
    bounds: tuple[float, float, float, float]
    radius: float = 0.0
    _vertices: np.ndarray = field(init=False, repr=False, compare=False)
    _offsets: np.ndarray = field(init=False, repr=False, compare=False)
    _boxes: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        obstacles = tuple(Polygon(clean_ring(p.exterior.coords)) for p in self.obstacles)
        x0, y0, x1, y1 = (float(v) for v in self.bounds)
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"bounds {self.bounds} need x1 > x0 and y1 > y0")
        if not (math.isfinite(self.radius) and self.radius >= 0):
            raise ValueError(f"radius must be finite and >= 0, got {self.radius}")
        rings = [np.asarray(p.exterior.coords, dtype=np.float64)[:-1] for p in obstacles]
        vertices = np.concatenate(rings) if rings else np.zeros((0, 2))
        offsets = np.cumsum([0] + [len(r) for r in rings]).astype(np.int64)
        boxes = np.array([p.bounds for p in obstacles], dtype=np.float64).reshape(-1, 4)
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "bounds", (x0, y0, x1, y1))
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "_vertices", np.ascontiguousarray(vertices))
        object.__setattr__(self, "_offsets", offsets)
        object.__setattr__(self, "_boxes", boxes)

    @classmethod
    def from_environment(cls, env) -> "Workspace":
        """The workspace of an :class:`~planlab.core.environment.Environment` with a point (disc) robot."""
        if env.robot.kind != "point":
            raise ValueError(f"continuous planners take point (disc) robots, not {env.robot.kind!r}")
        return cls(tuple(obstacle_geometry(env)), tuple(env.bounds), env.robot.margin)

    @property
    def diagonal(self) -> float:
        x0, y0, x1, y1 = self.bounds
        return math.hypot(x1 - x0, y1 - y0)

    @property
    def kernel_args(self) -> tuple:
        """What the compiled kernels take: vertices, offsets, boxes, radius, bounds array."""
        return self._vertices, self._offsets, self._boxes, self.radius, np.array(self.bounds)

    # ----------------------------------------------------------------- compiled answers

    def clearance(self, points) -> np.ndarray:
        """Clearance of the disc at each point (``[n]``; negative in collision)."""
        return points_clearance(as_path(points), *self.kernel_args)

    def segment_clearances(self, path) -> np.ndarray:
        """Clearance of the disc along each segment of ``path`` (``[n - 1]``)."""
        path = as_path(path)
        if len(path) < 2:
            return np.zeros(0)
        return segments_clearance(path, *self.kernel_args)

    def segment_free(self, a, b) -> bool:
        return bool(self.segment_clearances([a, b])[0] >= -CLEARANCE_TOLERANCE)

    def point_free(self, point) -> bool:
        return bool(self.clearance([point])[0] >= -CLEARANCE_TOLERANCE)

    # ----------------------------------------------------------------- shapely verification

    def check(self, path) -> PathCheck:
        """Verify ``path`` with shapely only: each segment's distance to each raw polygon and the walls."""
        path = as_path(path)
        ends = path[:, None, :] if len(path) == 1 else np.stack([path[:-1], path[1:]], axis=1)
        still = np.all(ends[:, 0] == ends[:, -1], axis=1)
        pieces = np.where(still, shapely.points(ends[:, 0]), shapely.linestrings(ends if len(path) > 1 else np.repeat(ends, 2, axis=1)))
        x0, y0, x1, y1 = self.bounds
        walls = np.minimum.reduce([ends[..., 0] - x0, x1 - ends[..., 0], ends[..., 1] - y0, y1 - ends[..., 1]]).min(axis=1)
        clearances = walls - self.radius
        if self.obstacles:
            to_obstacles = shapely.distance(pieces[:, None], np.array(self.obstacles, dtype=object)[None, :])
            clearances = np.minimum(clearances, to_obstacles.min(axis=1) - self.radius)
            for piece, obstacle in np.argwhere(to_obstacles <= 0.0):
                geometry, polygon = pieces[piece], self.obstacles[obstacle]
                if shapely.relate_pattern(geometry, polygon, "T********"):  # interiors meet: as deep as it goes
                    depth = polygon.exterior.distance(geometry) if still[piece] else geometry.intersection(polygon).length
                    clearances[piece] = min(clearances[piece], -self.radius - depth)
        bad = np.flatnonzero(clearances < -CLEARANCE_TOLERANCE)
        return PathCheck(collision_free=not len(bad), min_clearance=float(clearances.min()),
                         first_collision=int(bad[0]) if len(bad) else None, clearances=clearances)


# --------------------------------------------------------------------------- kernels


@njit(cache=True, inline="always")
def _point_segment(px, py, ax, ay, bx, by):
    """Squared distance from p to segment ab, and the nearest point."""
    dx = bx - ax
    dy = by - ay
    length2 = dx * dx + dy * dy
    t = 0.0
    if length2 > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / length2
        t = min(1.0, max(0.0, t))
    qx = ax + t * dx
    qy = ay + t * dy
    return (px - qx) ** 2 + (py - qy) ** 2, qx, qy


@njit(cache=True, inline="always")
def _orientation(ax, ay, bx, by, cx, cy):
    cross = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    return 1 if cross > 0.0 else (-1 if cross < 0.0 else 0)


@njit(cache=True, inline="always")
def _on_segment(ax, ay, bx, by, px, py):
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@njit(cache=True)
def _segments_meet(ax, ay, bx, by, cx, cy, dx, dy):
    """True when segments ab and cd share a point (touching counts)."""
    o1 = _orientation(ax, ay, bx, by, cx, cy)
    o2 = _orientation(ax, ay, bx, by, dx, dy)
    o3 = _orientation(cx, cy, dx, dy, ax, ay)
    o4 = _orientation(cx, cy, dx, dy, bx, by)
    if o1 != o2 and o3 != o4:
        return True
    return ((o1 == 0 and _on_segment(ax, ay, bx, by, cx, cy)) or (o2 == 0 and _on_segment(ax, ay, bx, by, dx, dy))
            or (o3 == 0 and _on_segment(cx, cy, dx, dy, ax, ay)) or (o4 == 0 and _on_segment(cx, cy, dx, dy, bx, by)))


@njit(cache=True)
def inside_polygon(px, py, vertices, lo, hi):
    """Even-odd crossing test of p against the ring ``vertices[lo:hi]``."""
    inside = False
    j = hi - 1
    for i in range(lo, hi):
        xi, yi = vertices[i, 0], vertices[i, 1]
        xj, yj = vertices[j, 0], vertices[j, 1]
        if (yi > py) != (yj > py):
            if px < xj + (py - yj) * (xi - xj) / (yi - yj):
                inside = not inside
        j = i
    return inside


@njit(cache=True)
def nearest_on_polygon(px, py, vertices, lo, hi):
    """Distance from p to the polygon ``vertices[lo:hi]`` (0 inside) and the nearest boundary point."""
    distance, qx, qy = _boundary_distance(px, py, vertices, lo, hi)
    if inside_polygon(px, py, vertices, lo, hi):
        return 0.0, qx, qy
    return distance, qx, qy


@njit(cache=True)
def _wall_distance(px, py, bounds):
    return min(px - bounds[0], bounds[2] - px, py - bounds[1], bounds[3] - py)


@njit(cache=True)
def _box_gap2(ax, ay, bx, by, box):
    """Squared gap between the bounding box of segment ab and ``box`` (a lower bound of their distance)."""
    gx = max(0.0, max(box[0] - max(ax, bx), min(ax, bx) - box[2]))
    gy = max(0.0, max(box[1] - max(ay, by), min(ay, by) - box[3]))
    return gx * gx + gy * gy


@njit(cache=True)
def _inside_length(ax, ay, bx, by, vertices, lo, hi):
    """Length of segment ab inside the polygon ``vertices[lo:hi]`` (its boundary does not count).

    Between two consecutive points where ab meets the boundary, ab is wholly inside or
    wholly outside: a midpoint test per stretch decides.
    """
    ux = bx - ax
    uy = by - ay
    length2 = ux * ux + uy * uy
    if length2 == 0.0:
        return 0.0
    ts = np.empty(2 * (hi - lo) + 2)
    ts[0] = 0.0
    ts[1] = 1.0
    count = 2
    j = hi - 1
    for i in range(lo, hi):
        cx, cy = vertices[j, 0], vertices[j, 1]
        ex = vertices[i, 0] - cx
        ey = vertices[i, 1] - cy
        denominator = ux * ey - uy * ex
        wx = cx - ax
        wy = cy - ay
        if denominator != 0.0:
            t = (wx * ey - wy * ex) / denominator
            u = (wx * uy - wy * ux) / denominator
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                ts[count] = t
                count += 1
        elif wx * uy - wy * ux == 0.0:  # collinear: the overlap's ends
            for t in ((wx * ux + wy * uy) / length2, ((wx + ex) * ux + (wy + ey) * uy) / length2):
                ts[count] = min(1.0, max(0.0, t))
                count += 1
        j = i
    ts = np.sort(ts[:count])
    inside = 0.0
    scale = math.sqrt(length2)
    for k in range(count - 1):
        if ts[k + 1] - ts[k] <= 1e-12:
            continue
        t = 0.5 * (ts[k] + ts[k + 1])
        mx = ax + t * ux
        my = ay + t * uy
        boundary, _, _ = _boundary_distance(mx, my, vertices, lo, hi)
        if boundary > 1e-12 * max(1.0, scale) and inside_polygon(mx, my, vertices, lo, hi):
            inside += (ts[k + 1] - ts[k]) * scale
    return inside


@njit(cache=True)
def _boundary_distance(px, py, vertices, lo, hi):
    best = np.inf
    qx = px
    qy = py
    j = hi - 1
    for i in range(lo, hi):
        d2, x, y = _point_segment(px, py, vertices[j, 0], vertices[j, 1], vertices[i, 0], vertices[i, 1])
        if d2 < best:
            best = d2
            qx = x
            qy = y
        j = i
    return math.sqrt(best), qx, qy


@njit(cache=True)
def segment_clearance(ax, ay, bx, by, vertices, offsets, boxes, radius, bounds):
    """Clearance of the disc swept from a to b: distance to the polygons and walls less the radius.

    Negative in collision; a segment that enters a polygon gets ``-radius`` less the length
    it runs inside (a point inside: less its distance to the boundary), so a robot of radius
    0 may touch a polygon but not enter it.
    """
    walls = min(_wall_distance(ax, ay, bounds), _wall_distance(bx, by, bounds))
    best2 = np.inf
    for k in range(offsets.shape[0] - 1):
        if _box_gap2(ax, ay, bx, by, boxes[k]) >= best2:
            continue
        lo = offsets[k]
        hi = offsets[k + 1]
        met = inside_polygon(ax, ay, vertices, lo, hi) or inside_polygon(bx, by, vertices, lo, hi)
        j = hi - 1
        for i in range(lo, hi):
            cx, cy, dx, dy = vertices[j, 0], vertices[j, 1], vertices[i, 0], vertices[i, 1]
            if not met and _segments_meet(ax, ay, bx, by, cx, cy, dx, dy):
                met = True
            d2 = min(_point_segment(ax, ay, cx, cy, dx, dy)[0], _point_segment(bx, by, cx, cy, dx, dy)[0],
                     _point_segment(cx, cy, ax, ay, bx, by)[0], _point_segment(dx, dy, ax, ay, bx, by)[0])
            best2 = min(best2, d2)
            j = i
        if met:
            depth = _inside_length(ax, ay, bx, by, vertices, lo, hi)
            if ax == bx and ay == by and inside_polygon(ax, ay, vertices, lo, hi):
                depth = _boundary_distance(ax, ay, vertices, lo, hi)[0]
            if depth > 0.0:
                return -radius - depth
            best2 = 0.0
    return min(walls, math.sqrt(best2)) - radius


@njit(cache=True)
def segments_clearance(path, vertices, offsets, boxes, radius, bounds):
    out = np.empty(path.shape[0] - 1)
    for s in range(path.shape[0] - 1):
        out[s] = segment_clearance(path[s, 0], path[s, 1], path[s + 1, 0], path[s + 1, 1],
                                   vertices, offsets, boxes, radius, bounds)
    return out


@njit(cache=True)
def points_clearance(points, vertices, offsets, boxes, radius, bounds):
    out = np.empty(points.shape[0])
    for s in range(points.shape[0]):
        out[s] = segment_clearance(points[s, 0], points[s, 1], points[s, 0], points[s, 1],
                                   vertices, offsets, boxes, radius, bounds)
    return out
