"""Convex decomposition and Minkowski sums against shapely."""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Polygon

from planlab.core import cspace_kernels
from planlab.core.geometry import convex_pieces, disc_polygon, is_convex


def star_polygon(radii: list[float], centre=(0.0, 0.0)) -> list[tuple[float, float]]:
    """A simple (star-shaped, possibly non-convex) polygon with the given radii."""
    n = len(radii)
    return [(centre[0] + r * math.cos(2 * math.pi * k / n), centre[1] + r * math.sin(2 * math.pi * k / n)) for k, r in enumerate(radii)]


radii_lists = st.lists(st.floats(0.3, 5.0), min_size=3, max_size=12)


@settings(max_examples=60, deadline=None)
@given(radii_lists, st.booleans())
def test_convex_pieces_cover_the_polygon_exactly(radii, clockwise):
    ring = star_polygon(radii)
    if clockwise:
        ring = ring[::-1]
    polygon = Polygon(ring)
    pieces = convex_pieces(ring)
    assert all(is_convex(p) for p in pieces)
    union = shapely.union_all([Polygon(p) for p in pieces])
    assert abs(union.area - polygon.area) <= 1e-9 * max(polygon.area, 1)
    assert union.symmetric_difference(polygon).area <= 1e-9 * max(polygon.area, 1)
    assert math.isclose(sum(Polygon(p).area for p in pieces), polygon.area, rel_tol=1e-9)  # no overlaps


def _hull(points):
    hull = MultiPoint(points).convex_hull
    # proper polygons only: slivers whose hull degenerates in floating point are not polygons
    return np.asarray(hull.exterior.coords[:-1]) if hull.geom_type == "Polygon" and hull.area > 1e-3 else None


convex = st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), min_size=3, max_size=10).map(_hull).filter(
    lambda a: a is not None
)


@settings(max_examples=80, deadline=None)
@given(convex, convex)
def test_minkowski_sum_matches_shapely(a, b):
    ours = Polygon(cspace_kernels.minkowski_sum(a, b))
    sums = [(p[0] + q[0], p[1] + q[1]) for p in a for q in b]
    expected = MultiPoint(sums).convex_hull
    assert ours.is_valid
    assert ours.symmetric_difference(expected).area <= 1e-9 * max(expected.area, 1)


@settings(max_examples=80, deadline=None)
@given(convex, convex)
def test_minkowski_merge_equals_the_hull_of_sums(a, b):
    merged = Polygon(cspace_kernels.minkowski_merge(np.ascontiguousarray(a[::-1] if Polygon(a).exterior.is_ccw is False else a), b
                                             if Polygon(b).exterior.is_ccw else np.ascontiguousarray(b[::-1])))
    expected = Polygon(cspace_kernels.minkowski_sum(a, b))
    assert merged.symmetric_difference(expected).area <= 1e-9 * max(expected.area, 1)


def test_disc_polygon_is_circumscribed():
    poly = Polygon(disc_polygon(2.0))
    assert poly.buffer(1e-9).covers(shapely.Point(0, 0).buffer(2.0, quad_segs=64))
    assert poly.area < math.pi * 4 * 1.01


@settings(max_examples=40, deadline=None)
@given(convex, st.floats(0.1, 2.0), st.floats(-1, 1), st.floats(-1, 1))
def test_raster_marks_exactly_the_sample_points_inside(poly, res, ox, oy):
    nx, ny = 40, 40
    out = np.zeros((ny, nx), dtype=np.uint8)
    x0, y0 = -20 * res + ox, -20 * res + oy
    cspace_kernels.raster_convex(np.ascontiguousarray(poly, dtype=float), x0, y0, res, nx, ny, out, np.uint8(1))
    shape = Polygon(poly)
    for j in range(ny):
        for i in range(nx):
            point = shapely.Point(x0 + i * res, y0 + j * res)
            distance = shape.exterior.distance(point)
            if distance < 1e-7:
                continue  # on the boundary: either answer is within the kernel's epsilon
            assert bool(out[j, i]) == shape.contains(point), (i, j)
