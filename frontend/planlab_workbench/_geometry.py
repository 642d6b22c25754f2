"""Display geometry: turning environment JSON and API answers into arrays to draw.

Nothing here plans or decides collisions; it only converts what the API returned (or
what the user is drawing) into triangles, outlines and cell quads for the scene.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mapbox_earcut
import numpy as np
import shapely
from shapely.geometry import Polygon

#: Heights above the ground plane, so that overlapping flat layers do not z-fight.
Z_LAYER = 0.002
Z_WAVEFRONT = 0.003
Z_OBSTACLE = 0.006
Z_OUTLINE = 0.012
Z_PATH = 0.02
Z_DRAFT = 0.03


def triangulate(polygon: Sequence[Sequence[float]], z: float = Z_OBSTACLE) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(V, 3)`` and faces ``(F, 3)`` of a simple polygon (any winding, convex or not)."""
    ring = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    if len(ring) > 1 and np.allclose(ring[0], ring[-1]):
        ring = ring[:-1]
    faces = mapbox_earcut.triangulate_float64(ring, np.array([len(ring)], dtype=np.uint32)).reshape(-1, 3)
    vertices = np.column_stack([ring, np.full(len(ring), z)])
    return vertices, faces.astype(np.uint32)


def merge_meshes(meshes: Sequence[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """One mesh from many, so that all obstacles travel to the browser as one message."""
    vertices, faces, offset = [], [], 0
    for mesh_vertices, mesh_faces in meshes:
        vertices.append(mesh_vertices)
        faces.append(mesh_faces + offset)
        offset += len(mesh_vertices)
    if not vertices:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    return np.concatenate(vertices), np.concatenate(faces).astype(np.uint32)


def ring_segments(ring: Sequence[Sequence[float]], z: float, closed: bool = True) -> np.ndarray:
    """Line segments ``(N, 2, 3)`` along a polyline (closed back to its first point by default)."""
    points = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    if len(points) < 2:
        return np.zeros((0, 2, 3))
    ends = np.roll(points, -1, axis=0) if closed else points[1:]
    starts = points if closed else points[:-1]
    segments = np.zeros((len(starts), 2, 3))
    segments[:, 0, :2], segments[:, 1, :2] = starts, ends
    segments[:, :, 2] = z
    return segments


def expanded_footprint(robot: dict) -> np.ndarray:
    """The robot's outline in its own frame, grown by its margin (the paper's virtual size expansion)."""
    margin = float(robot.get("margin", 0.0) or 0.0)
    if robot.get("kind") == "polygon":
        shape = Polygon(robot["footprint"])
    else:
        shape = shapely.Point(0.0, 0.0).buffer(max(margin, 1e-9), quad_segs=8)
        margin = 0.0
    if margin > 0:
        shape = shape.buffer(margin, quad_segs=4)
    if shape.is_empty or shape.geom_type != "Polygon":
        shape = shape.convex_hull
    return np.asarray(shape.exterior.coords)[:-1]


def place(outline: np.ndarray, x: float, y: float, theta_deg: float) -> np.ndarray:
    """The outline rotated by θ (degrees) about the reference point, then moved to (x, y)."""
    angle = math.radians(theta_deg)
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    return outline @ rotation.T + np.array([x, y])


def ground_point(ray_origin: Sequence[float], ray_direction: Sequence[float]) -> tuple[float, float] | None:
    """Where a click ray meets the z = 0 plane, or None when it runs parallel to or away from it."""
    ox, oy, oz = ray_origin
    dx, dy, dz = ray_direction
    if abs(dz) < 1e-12 or -oz / dz < 0:
        return None
    t = -oz / dz
    return ox + t * dx, oy + t * dy


def snap(value: float, step: float) -> float:
    return round(value / step) * step if step > 0 else value


def obstacle_at(obstacles: Sequence[dict], x: float, y: float) -> int | None:
    """Index of the topmost (last drawn) obstacle containing (x, y)."""
    point = shapely.Point(x, y)
    for index in range(len(obstacles) - 1, -1, -1):
        polygon = Polygon(obstacles[index]["polygon"])
        if not polygon.is_valid:
            polygon = polygon.buffer(0)
        if polygon.covers(point):
            return index
    return None


def layer_runs(layer: dict) -> np.ndarray:
    """Blocked-cell runs of a C-space layer answer as ``(N, 3)`` rows of (j, start_i, length)."""
    runs = [(j, start, length) for j, row in enumerate(layer["rows"]) for start, length in row]
    return np.asarray(runs, dtype=np.int64).reshape(-1, 3)


def layer_image(runs: np.ndarray, shape: Sequence[int], colour: Sequence[int], alpha: int = 150) -> np.ndarray:
    """An RGBA image of a layer's blocked cells (row j of the image is grid row j, the smallest y first, as
    viser's image planes map it onto the map); free cells are clear."""
    ny, nx = int(shape[0]), int(shape[1])
    blocked = np.zeros((ny, nx), dtype=bool)
    for j, start, length in runs:
        blocked[j, start:start + length] = True
    rgba = np.zeros((ny, nx, 4), dtype=np.uint8)
    rgba[blocked, :3] = np.asarray(colour[:3], dtype=np.uint8)
    rgba[blocked, 3] = alpha
    return rgba


def run_quads(runs: np.ndarray, bounds: Sequence[float], resolution: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``(N, 3)`` and per-axis scales ``(N, 3)`` of one unit quad per run of blocked cells."""
    x0, y0 = bounds[0], bounds[1]
    j, start, length = runs[:, 0], runs[:, 1], runs[:, 2]
    centres = np.column_stack([x0 + (start + length / 2.0) * resolution, y0 + (j + 0.5) * resolution,
                               np.full(len(runs), z)])
    scales = np.column_stack([length * resolution, np.full(len(runs), resolution), np.ones(len(runs))])
    return centres, scales


def unit_square(z_thickness: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A unit square (or a unit box of the given height) centred at the origin, for batched instances."""
    if z_thickness <= 0:
        vertices = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], dtype=np.float32)
        return vertices, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
    corners = np.array([[x, y, z] for z in (-0.5, 0.5) for y in (-0.5, 0.5) for x in (-0.5, 0.5)], dtype=np.float32)
    faces = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                      [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]], dtype=np.uint32)
    return corners, faces


#: The wavefront's colour ramp (viridis-like ends, readable under the map): the goal (distance 0), half-way, the farthest.
WAVEFRONT_RAMP = ((68, 1, 84), (33, 145, 140), (253, 231, 37))


def wavefront_image(values: Sequence[Sequence[int]]) -> np.ndarray:
    """An RGBA image colouring wavefront distances (0 dark, the farthest yellow); unreachable is clear.

    Row j of the image is grid row j, the smallest y first, as for :func:`layer_image`: viser's image
    plane puts the image's first row at the bottom (smallest y) of the map."""
    grid = np.asarray(values, dtype=np.float64)
    reachable = grid >= 0
    top = grid[reachable].max() if reachable.any() else 1.0
    t = np.where(reachable, grid / max(top, 1.0), 0.0)
    low, mid, high = (np.array(colour) for colour in WAVEFRONT_RAMP)
    rgb = np.where(t[..., None] < 0.5, low + (mid - low) * (t[..., None] * 2), mid + (high - mid) * ((t[..., None] - 0.5) * 2))
    rgba = np.zeros((*grid.shape, 4), dtype=np.uint8)
    rgba[..., :3] = rgb.astype(np.uint8)
    rgba[..., 3] = np.where(reachable, 170, 0)
    return rgba


def path_segments_3d(path: Sequence[Sequence[float]], height_per_degree: float) -> np.ndarray:
    """Segments of a path in (x, y, θ) space; a step across the 0/360° seam is not drawn as a long jump."""
    points = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(points) < 2:
        return np.zeros((0, 2, 3))
    theta = np.mod(points[:, 2], 360.0)
    segments = []
    for a, b, ta, tb in zip(points[:-1], points[1:], theta[:-1], theta[1:]):
        if abs(tb - ta) > 180.0:
            continue
        segments.append([[a[0], a[1], ta * height_per_degree], [b[0], b[1], tb * height_per_degree]])
    return np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)


def reconfiguration_points(result: dict) -> list[list[float]]:
    """Start of the path, each point where the direction changes, and the end."""
    segments = result.get("segments") or []
    if segments:
        return [list(segments[0]["start"])] + [list(segment["end"]) for segment in segments]
    path = result.get("path") or []
    return [list(path[0]), list(path[-1])] if path else []


def interpolate(path: Sequence[Sequence[float]], t: float) -> tuple[float, float, float]:
    """The configuration at fraction ``t`` (0..1) of the path's steps, θ interpolated the short way."""
    if not path:
        return 0.0, 0.0, 0.0
    position = min(max(t, 0.0), 1.0) * (len(path) - 1)
    index = min(int(position), len(path) - 2) if len(path) > 1 else 0
    if len(path) == 1:
        return tuple(path[0])  # type: ignore[return-value]
    frac = position - index
    (xa, ya, ta), (xb, yb, tb) = path[index], path[index + 1]
    dtheta = (tb - ta + 180.0) % 360.0 - 180.0
    return xa + (xb - xa) * frac, ya + (yb - ya) * frac, ta + dtheta * frac


def thumbnail(environment: dict, size: int = 96) -> np.ndarray:
    """A small RGB picture of an environment for the gallery: free space, obstacles, start and goal."""
    from PIL import Image, ImageDraw

    x0, y0, x1, y1 = environment["bounds"]
    scale = (size - 4) / max(x1 - x0, y1 - y0, 1e-9)
    width, height = max(int((x1 - x0) * scale) + 4, 8), max(int((y1 - y0) * scale) + 4, 8)
    image = Image.new("RGB", (width, height), (245, 245, 240))
    draw = ImageDraw.Draw(image)

    def pixel(point: Sequence[float]) -> tuple[float, float]:
        return 2 + (point[0] - x0) * scale, height - 2 - (point[1] - y0) * scale

    draw.rectangle([1, 1, width - 2, height - 2], outline=(120, 120, 120))
    for obstacle in environment.get("obstacles", []):
        if len(obstacle.get("polygon", [])) >= 3:
            draw.polygon([pixel(p) for p in obstacle["polygon"]], fill=(70, 70, 80))
    for key, colour in (("start", (30, 160, 60)), ("goal", (210, 50, 50))):
        if environment.get(key):
            cx, cy = pixel(environment[key])
            draw.ellipse([cx - 3, cy - 3, cx + 3, cy + 3], fill=colour)
    return np.asarray(image)


def default_resolution(width: float, height: float) -> float:
    """About 100 cells along the longer side, rounded to a 1-2-5 step."""
    raw = max(width, height) / 100.0
    exponent = math.floor(math.log10(raw))
    for factor in (1, 2, 5, 10):
        if raw <= factor * 10 ** exponent:
            return float(factor * 10 ** exponent)
    return raw
