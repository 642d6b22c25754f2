"""Bug1 and Bug2 in continuous space, for point and disc robots on polygon maps.

Paper: *Obstacle Avoidance in Mobile Robots: Algorithms, Optimization Techniques, and
Analysis* (``../shared/papers/obstacle-avoidance-algorithms-survey.txt``), section
"C. BUG Algorithm", eqs. (12)-(16): the robot heads straight for the goal (eq. 13) in
steps ``Δs`` (eqs. 15-16); when the nearest obstacle comes closer than a threshold
``d_threshold`` it switches to wall following at a desired distance ``d_w`` (eq. 14),
and resumes direct navigation when it may.  The survey does not say *when* it may; the
two classic answers (Lumelsky and Stepanov's) are the two functions here:

* :func:`bug1` circumnavigates the whole boundary it hit, returns along the shorter way
  to the boundary point closest to the goal, and leaves there (path length at most
  ``D + 1.5 Σ p_i``, ``D`` the start–goal distance and ``p_i`` the perimeters met);
* :func:`bug2` leaves at the first point of the *m-line* (the segment start → goal)
  that is closer to the goal than the hit point and from which it can move toward the
  goal (at most ``D + ½ Σ n_i p_i``, ``n_i`` the m-line's crossings of boundary ``i``).

Readings chosen where the survey is vague:

* **Inputs**: raw obstacle polygons and the robot's ``radius`` (see
  :class:`~planlab.core.workspace.Workspace`); the bounds are walls.
* **Wall following** keeps the robot on the *offset curve*: the boundary of the union
  of the obstacles grown by ``radius + offset`` (and of the walls moved in by as much),
  so ``d_threshold = d_w = radius + offset``, with ``offset`` = the step ``Δs`` by
  default.  The curve is a shapely buffer with enough segments per quarter circle that
  its chords stay farther than ``radius + offset / 2`` from the obstacles, so the robot
  keeps a distance ≥ ``radius`` everywhere.  Obstacles closer than
  ``2 (radius + offset)`` merge into one boundary: a gap that narrow is closed to the bug.
  :func:`offset_boundaries` returns these curves (to draw them, or to check the bounds).
* **Blocked**: a straight move toward the goal is taken whole when the exact distance
  of the segment to every obstacle is ≥ ``radius`` (so a goal closer to a wall than
  ``radius + offset`` is still reached); otherwise the robot stops where the segment
  enters the offset curve's region just before the first point within
  ``radius + offset / 2`` of an obstacle: the *hit point*.
* **Hand**: ``hand="left"`` keeps the obstacle at the robot's left (it turns right at a
  hit and goes round an obstacle counter-clockwise); ``"right"`` the mirror.
* **Unreachable**: Bug1 stops when the move toward the goal from its leave point (the
  boundary's closest point to the goal) is blocked at once; Bug2 when it comes back to
  its hit point without a leave point.  Both also stop at ``max_steps`` steps.
* **Steps**: the path is sampled every ``Δs`` at most (every vertex of the offset curve
  kept), and ``steps`` counts its moves; straight moves and boundary arcs are exact.
* A start closer than ``radius + offset`` to an obstacle first steps straight out to
  the nearest point of the offset curve (when that move is free); a goal that close is
  as good as on the boundary: Bug2 may also leave for it from the boundary point
  nearest to it (Bug1's leave point is that point anyway).
* ``hits`` counts the hit points (boundary-following episodes); ``obstacles_met`` the
  distinct boundaries among them (Bug2 may meet one boundary several times).

>>> from shapely.geometry import box
>>> result = bug2([box(4, 4, 6, 6)], (0, 0, 10, 10), (1, 5), (9, 5), radius=0.2)
>>> result.found, result.hits, result.reason
(True, 1, 'reached the goal')
>>> result.length > 8
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import shapely
from shapely.geometry import LinearRing, LineString, Point, box
from shapely.geometry.polygon import orient

from ...core.workspace import Workspace, path_length

#: Default step ``Δs`` (world units): also the default wall-following offset.
DEFAULT_STEP = 0.05
#: Default cap on the number of steps of one run.
DEFAULT_MAX_STEPS = 200_000

Hand = Literal["left", "right"]


@dataclass(frozen=True)
class BugResult:
    """What :func:`bug1` and :func:`bug2` report."""

    found: bool
    #: "reached the goal", or why the run stopped (unreachable goal, step cap, blocked start).
    reason: str
    #: The robot's positions ``[n, 2]``, from the start, at most a step apart.
    path: np.ndarray
    length: float
    #: Number of hit points (times an obstacle was met).
    hits: int
    #: Number of distinct boundaries followed.
    obstacles_met: int
    #: Moves of the sampled path (``len(path) - 1``).
    steps: int
    hit_points: np.ndarray
    leave_points: np.ndarray
    #: Length travelled along boundaries.
    boundary_length: float
    collision_free: bool
    min_clearance: float


def bug1(obstacles, bounds, start, goal, *, radius: float = 0.0, step: float = DEFAULT_STEP,
         offset: float | None = None, hand: Hand = "left", max_steps: int = DEFAULT_MAX_STEPS) -> BugResult:
    """Bug1: circumnavigate each boundary met, leave at its point closest to the goal.

    ``obstacles`` are raw shapely polygons, ``bounds`` ``(x0, y0, x1, y1)``, ``start`` and
    ``goal`` ``(x, y)``; the robot is a disc of ``radius``.  See the module docstring.
    """
    return _Bug(obstacles, bounds, start, goal, radius, step, offset, hand, max_steps).run(leave="closest")


def bug2(obstacles, bounds, start, goal, *, radius: float = 0.0, step: float = DEFAULT_STEP,
         offset: float | None = None, hand: Hand = "left", max_steps: int = DEFAULT_MAX_STEPS) -> BugResult:
    """Bug2: follow a boundary until the m-line is met closer to the goal than the hit point.

    Same inputs as :func:`bug1`.
    """
    return _Bug(obstacles, bounds, start, goal, radius, step, offset, hand, max_steps).run(leave="m-line")


def offset_boundaries(obstacles, bounds, *, radius: float = 0.0, offset: float = DEFAULT_STEP) -> list[np.ndarray]:
    """The closed curves a bug follows (``[m + 1, 2]`` each, first point repeated).

    Each is oriented so that walking forward keeps the obstacle on the left (``hand="left"``).
    """
    return [ring.coords for ring in _boundaries(Workspace(tuple(obstacles), tuple(bounds), radius), offset)[2]]


# --------------------------------------------------------------------------- geometry


@dataclass
class _Ring:
    """One offset curve: closed coordinates, cumulative arc length, shapely ring."""

    coords: np.ndarray
    arc: np.ndarray
    ring: LinearRing

    @property
    def perimeter(self) -> float:
        return float(self.arc[-1])

    def at(self, position: float) -> np.ndarray:
        return np.array(self.ring.interpolate(position % self.perimeter).coords[0])

    def position(self, point) -> float:
        return float(self.ring.project(Point(point)))

    def walk(self, start: float, distance: float, direction: int) -> np.ndarray:
        """Points from ``start`` along ``distance`` in ``direction`` (+1 forward), every vertex in between."""
        perimeter = self.perimeter
        laps = np.arange(-math.ceil(distance / perimeter) - 1, math.ceil(distance / perimeter) + 2)
        along = (self.arc[:-1][None, :] + perimeter * laps[:, None]).ravel()
        index = np.tile(np.arange(len(self.arc) - 1), len(laps))
        if direction > 0:
            keep = (along > start) & (along < start + distance)
        else:
            keep = (along < start) & (along > start - distance)
        order = np.argsort(direction * along[keep], kind="stable")
        between = self.coords[index[keep][order]]
        return np.vstack([self.at(start), between, self.at(start + direction * distance)])


def _quad_segs(radius: float, offset: float) -> int:
    """Segments per quarter circle so that a buffer of ``radius + offset`` sags by at most ``offset / 4``."""
    grown = radius + offset
    sag = min(offset / 4 / grown, 1.0)
    return max(8, math.ceil(math.pi / 4 / math.acos(1 - sag)))


def _boundaries(ws: Workspace, offset: float):
    """Region inside the offset curves, the region a move must not enter, and the curves."""
    x0, y0, x1, y1 = ws.bounds
    pad = ws.diagonal
    outer = box(x0 - pad, y0 - pad, x1 + pad, y1 + pad)

    def grown(distance: float):
        segments = _quad_segs(ws.radius, offset)
        parts = [o.buffer(distance, quad_segs=segments) for o in ws.obstacles]
        inner = box(x0 + distance, y0 + distance, x1 - distance, y1 - distance) if min(x1 - x0, y1 - y0) > 2 * distance else None
        parts.append(outer if inner is None else outer.difference(inner))
        return shapely.union_all(parts)

    region = grown(ws.radius + offset)
    danger = grown(ws.radius + offset / 2)
    rings = []
    for polygon in shapely.get_parts(region):
        polygon = orient(polygon, 1.0)
        for ring in [polygon.exterior, *polygon.interiors]:
            coords = np.asarray(ring.coords)
            if coords[:, 0].min() < x0 - pad / 2:  # the outside of the frame: never reached
                continue
            arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(coords, axis=0).T))])
            rings.append(_Ring(coords, arc, LinearRing(coords)))
    return region, danger, rings


def _intervals(segment: LineString, geometry) -> list[tuple[float, float]]:
    """Intervals of arc length along ``segment`` where it meets ``geometry``."""
    shared = segment.intersection(geometry)
    out = []
    for part in shapely.get_parts(shared):
        coords = shapely.get_coordinates(part)
        if len(coords):
            along = shapely.line_locate_point(segment, shapely.points(coords))
            out.append((float(along.min()), float(along.max())))
    return sorted(out)


def _densify(points: np.ndarray, step: float) -> np.ndarray:
    """``points`` with points added so that consecutive ones are at most ``step`` apart (first point dropped)."""
    out = []
    for a, b in zip(points[:-1], points[1:]):
        pieces = max(1, math.ceil(float(np.hypot(*(b - a))) / step - 1e-9))
        t = np.arange(1, pieces + 1)[:, None] / pieces
        out.append(a + t * (b - a))
    return np.concatenate(out) if out else np.zeros((0, 2))


class _StepCap(Exception):
    pass


class _Bug:
    def __init__(self, obstacles, bounds, start, goal, radius, step, offset, hand, max_steps):
        if not (step > 0 and math.isfinite(step)):
            raise ValueError(f"step must be positive, got {step}")
        if hand not in ("left", "right"):
            raise ValueError(f"hand must be 'left' or 'right', got {hand!r}")
        self.ws = Workspace(tuple(obstacles), tuple(bounds), radius)
        self.start = np.asarray(start, dtype=float)[:2]
        self.goal = np.asarray(goal, dtype=float)[:2]
        for name, point in (("start", self.start), ("goal", self.goal)):
            if not self.ws.point_free(point):
                raise ValueError(f"the {name} {tuple(point)} is in collision (radius {radius:g})")
        self.step = float(step)
        self.offset = float(step if offset is None else offset)
        if not self.offset > 0:
            raise ValueError(f"offset must be positive, got {offset}")
        self.direction = 1 if hand == "left" else -1
        self.max_steps = int(max_steps)
        self.tolerance = 1e-9 * max(1.0, self.ws.diagonal)
        self.region, self.danger, self.rings = _boundaries(self.ws, self.offset)
        self.goal_in_band = bool(self.region.covers(Point(self.goal)))
        self.points = [self.start]
        self.count = 0
        self.hit_points: list[np.ndarray] = []
        self.leave_points: list[np.ndarray] = []
        self.met: set[int] = set()
        self.boundary_length = 0.0

    # ----------------------------------------------------------------- the trace

    def go(self, polyline: np.ndarray, *, boundary: bool = False):
        dense = _densify(np.asarray(polyline), self.step)
        room = self.max_steps - self.count
        if len(dense) > room:
            self.points.extend(dense[:room])
            self.count = self.max_steps
            raise _StepCap
        self.points.extend(dense)
        self.count += len(dense)
        if boundary:
            self.boundary_length += path_length(polyline)

    # ----------------------------------------------------------------- phases

    def toward_goal(self, p: np.ndarray):
        """``None`` when the straight move to the goal is free, else the hit point on it."""
        if self.ws.segment_free(p, self.goal):
            return None
        segment = LineString([p, self.goal])
        danger = _intervals(segment, self.danger)
        region = _intervals(segment, self.region)
        if not danger:
            danger = region[:1] or [(0.0, 0.0)]
        first = danger[0][0]
        entry = max((a for a, _ in region if a <= first + self.tolerance), default=0.0)
        return np.array(segment.interpolate(entry).coords[0])

    def nearest_ring(self, point) -> int:
        return int(np.argmin([r.ring.distance(Point(point)) for r in self.rings]))

    def meet(self, hit: np.ndarray) -> tuple[int, float]:
        """Arrive at a hit point: which boundary and where along it."""
        index = self.nearest_ring(hit)
        ring = self.rings[index]
        on = ring.at(ring.position(hit))
        if np.hypot(*(on - hit)) > self.tolerance * 10:  # a start inside the offset band steps out
            if not self.ws.segment_free(hit, on):
                raise _Blocked(f"blocked: the start {_xy(hit)} is too close to an obstacle to reach its offset curve")
            self.go(np.array([hit, on]))
            hit = on
        self.hit_points.append(hit)
        self.met.add(index)
        return index, ring.position(hit)

    def leave_closest(self, index: int, position: float) -> np.ndarray:
        """Bug1: full circuit, then the shorter way to the closest point to the goal."""
        ring = self.rings[index]
        perimeter = ring.perimeter
        self.go(ring.walk(position, perimeter, self.direction), boundary=True)
        target = ring.position(self.goal)
        ahead = (self.direction * (target - position)) % perimeter
        if ahead <= perimeter - ahead:
            self.go(ring.walk(position, ahead, self.direction), boundary=True)
        else:
            self.go(ring.walk(position, perimeter - ahead, -self.direction), boundary=True)
        return ring.at(target)

    def can_leave(self, point: np.ndarray) -> bool:
        hit = self.toward_goal(point)
        return hit is None or float(np.hypot(*(hit - point))) > self.tolerance * 10

    def leave_on_m_line(self, index: int, position: float, hit: np.ndarray):
        """Bug2: the first m-line point ahead, closer than the hit point, from which the goal is approachable."""
        ring = self.rings[index]
        perimeter = ring.perimeter
        m_line = LineString([self.start, self.goal])
        crossings = shapely.get_coordinates(ring.ring.intersection(m_line))
        if self.goal_in_band:  # the goal is as good as on the boundary: leave for it from its nearest point
            crossings = np.vstack([crossings, ring.at(ring.position(self.goal))])
        hit_distance = float(np.hypot(*(self.goal - hit)))
        candidates = []
        for point in crossings:
            ahead = (self.direction * (ring.position(point) - position)) % perimeter
            if ahead > self.tolerance and float(np.hypot(*(self.goal - point))) < hit_distance - self.tolerance:
                candidates.append((ahead, point))
        for ahead, point in sorted(candidates, key=lambda c: c[0]):
            if self.can_leave(point):
                self.go(ring.walk(position, ahead, self.direction), boundary=True)
                return point
        self.go(ring.walk(position, perimeter, self.direction), boundary=True)
        return None

    def run(self, leave: str) -> BugResult:
        p = self.start
        found, reason = False, ""
        try:
            while True:
                hit = self.toward_goal(p)
                if hit is None:
                    self.go(np.array([p, self.goal]))
                    found, reason = True, "reached the goal"
                    break
                if self.leave_points and float(np.hypot(*(hit - p))) <= self.tolerance * 10:
                    reason = (f"goal unreachable: from {_xy(p)}, the boundary's closest point to the goal, "
                              "the way toward the goal is blocked")
                    break
                self.go(np.array([p, hit]))
                index, position = self.meet(hit)
                hit = self.hit_points[-1]
                if leave == "closest":
                    p = self.leave_closest(index, position)
                else:
                    p = self.leave_on_m_line(index, position, hit)
                    if p is None:
                        reason = f"goal unreachable: back at the hit point {_xy(hit)} without a leave point on the m-line"
                        break
                self.leave_points.append(p)
        except _StepCap:
            reason = f"step cap reached ({self.max_steps} steps)"
        except _Blocked as error:
            reason = str(error)
        path = np.array(self.points)
        check = self.ws.check(path)
        return BugResult(found=found, reason=reason, path=path, length=path_length(path), hits=len(self.hit_points),
                         obstacles_met=len(self.met), steps=len(path) - 1, hit_points=np.array(self.hit_points).reshape(-1, 2),
                         leave_points=np.array(self.leave_points).reshape(-1, 2), boundary_length=self.boundary_length,
                         collision_free=check.collision_free, min_clearance=check.min_clearance)


class _Blocked(Exception):
    pass


def _xy(point) -> str:
    return f"({point[0]:.4g}, {point[1]:.4g})"
