"""Fixtures of the continuous planners' tests: random maps of disjoint polygons, an independent shapely check."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from planlab.core.environment import load_environment
from planlab.core.geometry import obstacle_geometry

ENVIRONMENTS = Path(__file__).resolve().parents[3] / "environments"
#: The environments this family ships (point robots whose margin is their radius).
CONTINUOUS_MAPS = ("chapter-map-1", "chapter-map-2", "maze", "u-trap", "enclosed-goal")


@dataclass(frozen=True)
class Map:
    """What every continuous planner takes: raw polygons, bounds, start, goal, radius."""

    name: str
    obstacles: tuple[Polygon, ...]
    bounds: tuple[float, float, float, float]
    start: tuple[float, float]
    goal: tuple[float, float]
    radius: float

    @property
    def args(self):
        return self.obstacles, self.bounds, self.start, self.goal


def shipped_map(name: str) -> Map:
    env = load_environment(ENVIRONMENTS / f"{name}.json")
    return Map(name, tuple(obstacle_geometry(env)), tuple(env.bounds), tuple(env.start[:2]), tuple(env.goal[:2]),
               env.robot.margin)


def star_polygon(rng, center, size) -> Polygon:
    """A simple polygon, star-shaped about ``center`` (sorted angles), often not convex."""
    count = int(rng.integers(3, 10))
    angles = np.sort(rng.uniform(0, 2 * math.pi, count))
    angles += np.linspace(0, 0.3, count)  # keep the angles distinct
    radii = size * rng.uniform(0.4, 1.0, count)
    ring = np.column_stack([center[0] + radii * np.cos(angles), center[1] + radii * np.sin(angles)])
    polygon = Polygon(ring)
    return polygon if polygon.is_valid and polygon.area > 0.05 else shapely.convex_hull(polygon)


def random_map(seed: int, *, radius: float = 0.2, gap: float = 0.8, count: int = 6, size=(0.6, 2.2)) -> Map:
    """Disjoint simple polygons in [0, 20]², farther than ``gap`` from each other, the walls, start and goal."""
    rng = np.random.default_rng(seed)
    bounds = (0.0, 0.0, 20.0, 20.0)
    walls = box(*bounds).exterior
    start = (float(rng.uniform(1, 4)), float(rng.uniform(1, 19)))
    goal = (float(rng.uniform(16, 19)), float(rng.uniform(1, 19)))
    ends = [Point(start), Point(goal)]
    obstacles: list[Polygon] = []
    for _ in range(200):
        if len(obstacles) == count:
            break
        candidate = star_polygon(rng, rng.uniform(2, 18, 2), rng.uniform(*size))
        if candidate.distance(walls) <= gap or not box(*bounds).contains(candidate):
            continue
        if any(candidate.distance(other) <= gap for other in obstacles + ends):
            continue
        obstacles.append(candidate)
    return Map(f"random-{seed}", tuple(obstacles), bounds, start, goal, radius)


def segment_clearances(path, obstacles, radius, bounds) -> np.ndarray:
    """Independent check: each segment's distance to every raw polygon and to the walls, less the radius.

    A segment that enters a polygon's interior (or leaves the bounds) gets -1 - radius: a robot of
    radius 0 may touch a polygon, never enter it.
    """
    path = np.asarray(path, dtype=float)
    ends = np.stack([path[:-1], path[1:]], axis=1) if len(path) > 1 else np.stack([path, path], axis=1)
    segments = np.array([LineString(e) if np.any(e[0] != e[1]) else Point(e[0]) for e in ends], dtype=object)
    inside = box(*bounds)
    distance = np.where(shapely.covers(inside, segments), shapely.distance(inside.exterior, segments), -1.0)
    for polygon in obstacles:
        distance = np.minimum(distance, shapely.distance(polygon, segments))
        distance[shapely.relate_pattern(segments, polygon, "T********")] = -1.0
    return distance - radius


def assert_collision_free(path, obstacles, radius, bounds):
    clearances = segment_clearances(path, obstacles, radius, bounds)
    worst = int(np.argmin(clearances))
    assert clearances[worst] >= -1e-9, f"segment {worst} of {len(clearances)} collides (clearance {clearances[worst]:.3g})"


@pytest.fixture(scope="session")
def chapter_maps() -> dict[str, Map]:
    return {name: shipped_map(name) for name in CONTINUOUS_MAPS}


@pytest.fixture(scope="session")
def kit() -> SimpleNamespace:
    """The helpers above, for test modules (pytest's importlib mode does not import a conftest by name)."""
    return SimpleNamespace(Map=Map, random_map=random_map, shipped_map=shipped_map, star_polygon=star_polygon,
                           segment_clearances=segment_clearances, assert_collision_free=assert_collision_free)
