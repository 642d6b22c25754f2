"""Map import: ROS ``map_server`` occupancy maps and SVG drawings as planlab environments.

Both importers return an environment document -- the JSON file format of DESIGN.md,
obstacles as simple polygons without holes -- so that an imported map gets the same
exact C-space treatment as a drawn one and can be edited in the workbench.  They check
their result with :func:`~planlab.core.environment.parse_environment` before returning
it (and return its canonical form, ``Environment.to_json()``), so what they give back
always loads.  Bad input is refused with :class:`~planlab.core.errors.InvalidInput`
naming where: ``yaml: resolution`` (missing), ``yaml: origin (line 4)``, ``image``,
``svg: <path id="wall"> (line 7)``.

ROS maps (:func:`from_ros_map`)
    A cell is occupied when its occupancy ``p = (255 - value) / 255`` (``value / 255``
    with ``negate``) is above ``occupied_thresh``, free when below ``free_thresh``, and
    unknown in between (in ``scale`` mode: a cell neither surely free nor surely occupied).
    Unknown cells are obstacles by default (``unknown="occupied"``: a planner must not
    route through space nobody has seen); ``unknown="free"`` treats them as free.
    Image row 0 is the top of the map, ``origin`` the world position of the lower-left
    pixel's lower-left corner; a non-zero yaw is refused.  The bounds are the image's
    extent.  The occupied cells become polygons in four steps (:func:`occupancy_polygons`):

    1. *trace*: the outlines of the occupied cells along cell edges (a compiled kernel),
       for the 4-connected components and for the 8-connected ones (cells that meet
       at a corner).  A 4-connected outline touches itself only at such corners, where
       it bounds a hole; it is split there into a shell and holes.
    2. *simplify*, conservatively: a run of outline corners is replaced by one segment
       only when the segment lies on the free side of all of them, every point the
       component gains is within half a cell (in x and in y) of an occupied cell, and
       no free cell's centre falls strictly inside: it may lie on one new edge (a 45°
       staircase becomes its diagonal through the free cells' centres), but not on two
       (from its two sides they would cover it).  So the simplified obstacle contains
       every occupied cell entirely, and a grid at the map's cells sees every free cell
       free or, at worst, touched on its centre.  The tolerance is exactly what a 45°
       staircase needs; steeper or shallower staircases keep their steps.  An outline
       whose simplification would touch itself is kept exact.
    3. *join touching pieces*: the cells of an 8-connected component that meet at a
       corner become one polygon when its simplified outline passes by every such
       corner (a line of cells touching diagonally becomes a 45° band); otherwise its
       4-connected components are simplified apart.  (Simplified components never
       overlap or share an edge: each gains only parts of free cells beside its own
       cells, and no two gains meet at a centre, so nothing else needs merging.)
    4. *split holes*: planlab's obstacles have no holes, so a polygon with holes is cut
       along a vertical line through a hole (the median one, so that cuts halve the
       work) until no piece has a hole; the pieces cover exactly the polygon.

SVG drawings (:func:`from_svg`)
    Every filled ``rect`` (with ``rx``/``ry``), ``circle``, ``ellipse``, ``polygon``,
    ``polyline`` (closed, as SVG fills it) and ``path`` (M L H V Z C S Q T A, absolute
    and relative) becomes one obstacle, or several when its filled area has holes or
    parts (by its ``fill-rule``).  ``transform`` (matrix, translate, scale, rotate,
    skewX, skewY) on shapes and groups is applied.  Curves are flattened with vertices
    on the curve and every chord within ``flatten_tolerance`` of it.  The bounds are the
    ``viewBox`` (else ``width`` and ``height``) with its lower-left corner at (0, 0):
    SVG's y axis points down, so y is flipped and the map reads the same way up.
    Shapes with ``fill="none"`` or ``display="none"`` are outlines or hidden and are
    skipped, as are ``defs``, ``title``, ``metadata`` and elements of other namespaces
    (Inkscape's); strokes are not obstacles.  Any other element (``line``, ``text``,
    ``use``, ``image``, ...) is refused unless named in ``ignore_elements``.

Defaults
    Without ``robot`` the robot is ``{"kind": "point"}``.  A ``start`` or ``goal`` not
    given is chosen in free space, far apart: at cell centres clear of every obstacle
    by the robot's radius and margin plus one cell (plus 3 % of the map's smaller side
    when the map leaves room for it), the two ends of a longest breadth-first path in
    the largest such region (one end is the given configuration when only one is
    given); known-free cells only for a ROS map.  Where no such place exists they are
    left out (the format allows it; a job then has to give its query).

>>> import numpy as np
>>> occupied = np.zeros((4, 6), dtype=bool)
>>> occupied[1:3, 1:5] = True
>>> polygons, stats = occupancy_polygons(occupied)
>>> polygons[0].tolist(), stats.components, stats.polygons
([[1, 1], [5, 1], [5, 3], [1, 3]], 1, 1)
"""

from __future__ import annotations

import io
import math
import re
import xml.parsers.expat
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import PurePosixPath

import numpy as np
import shapely
from numba import njit
from PIL import Image, ImageDraw, UnidentifiedImageError
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.geometry.polygon import orient

from .environment import MAX_NAME_LENGTH, MAX_VERTICES, parse_environment
from .errors import InvalidInput, TooLarge
from .geometry import clean_ring, footprint_radius
from .cspace_kernels import close_edges
from .lattice import VOXEL
from .search import wavefront

# --------------------------------------------------------------------------- constants

#: map_server's customary thresholds, used when the YAML leaves them out.
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196
#: The largest occupancy image read (cells): 4000 x 4000.
MAX_MAP_CELLS = 16_000_000
#: Decimals kept in world coordinates (well below any map's resolution).
COORDINATE_DECIMALS = 9
#: Most outline corners one simplified segment may replace.
SIMPLIFY_SPAN = 512
#: Consecutive refused candidates after which a segment stops growing (a 45° staircase alternates).
SIMPLIFY_MISSES = 4
#: The default flattening tolerance of an SVG, as a fraction of its viewBox's larger side.
FLATTEN_FRACTION = 1e-3
#: Most segments one flattened curve may have.
MAX_CURVE_SEGMENTS = 100_000
#: Extra clearance of a default start and goal, as a fraction of the grid's smaller side, when the map leaves room.
QUERY_MARGIN_FRACTION = 0.03
#: Cells along the larger side of the grid an SVG is rasterised on to place the default start and goal.
SVG_QUERY_CELLS = 256
#: CSS absolute units in SVG user units (px at 96 per inch).
SVG_UNITS = {"": 1.0, "px": 1.0, "mm": 96 / 25.4, "cm": 96 / 2.54, "in": 96.0, "pt": 96 / 72, "pc": 16.0}
SVG_NAMESPACE = "http://www.w3.org/2000/svg"
#: Elements with an area: each filled one is an obstacle.
SVG_SHAPES = ("rect", "circle", "ellipse", "polygon", "polyline", "path")
#: Elements that group others.
SVG_CONTAINERS = ("g", "a")
#: Elements that draw nothing where they stand: skipped with everything inside them.
SVG_SKIPPED = ("defs", "symbol", "title", "desc", "metadata", "style", "script", "clipPath", "mask", "marker",
               "pattern", "linearGradient", "radialGradient", "filter")

_ROS_MODES = ("trinary", "scale", "raw")
_UNKNOWN_CHOICES = ("occupied", "free")


# --------------------------------------------------------------------------- ROS map_server


@dataclass(frozen=True)
class RosMap:
    """A decoded ``map_server`` map; masks are ``[y, x]`` with row 0 at the bottom (``origin``'s row)."""

    occupied: np.ndarray
    unknown: np.ndarray
    resolution: float
    origin: tuple[float, float]
    image: str

    @property
    def bounds(self) -> list[float]:
        ny, nx = self.occupied.shape
        x0, y0 = self.origin
        return [_round(x0), _round(y0), _round(x0 + nx * self.resolution), _round(y0 + ny * self.resolution)]


@dataclass(frozen=True)
class _YamlEntry:
    value: str | list[str]
    line: int


_YAML_KEY = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*:(?:\s+(.*))?$")
_YAML_NUMBER = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$")
_YAML_BOOLEANS = {"0": False, "1": True, "false": False, "true": True, "no": False, "yes": True,
                  "off": False, "on": True}


def _strip_comment(line: str) -> str:
    quote = None
    for index, char in enumerate(line):
        if quote:
            quote = None if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char == "#" and (index == 0 or line[index - 1].isspace()):
            return line[:index]
    return line


def _yaml_scalar(text: str) -> str:
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    return text


def _read_map_yaml(text: str) -> dict[str, _YamlEntry]:
    """The flat ``key: value`` YAML of map_server: scalars, quoted strings, flow or block lists of scalars."""
    entries: dict[str, _YamlEntry] = {}
    listing = None  # the key whose block list the next "- item" lines belong to
    for number, raw in enumerate(text.lstrip("\ufeff").splitlines(), start=1):
        line = _strip_comment(raw).rstrip()
        stripped = line.strip()
        if not stripped or (stripped in ("---", "...") and line == stripped):
            continue
        where = f"yaml (line {number})"
        if stripped == "-" or stripped.startswith("- "):
            if listing is None:
                raise InvalidInput(where, f"a list item outside a key: {stripped!r}")
            entries[listing].value.append(_yaml_scalar(stripped[1:].strip()))
            continue
        if line[0].isspace():
            raise InvalidInput(where, f"nested values are not part of map_server's format: {stripped!r}")
        match = _YAML_KEY.match(line)
        if not match:
            raise InvalidInput(where, f"expected 'key: value', got {stripped!r}")
        key, value = match[1], (match[2] or "").strip()
        if key in entries:
            raise InvalidInput(f"yaml: {key} (line {number})", f"repeated key (first on line {entries[key].line})")
        listing = None
        if not value:
            entries[key] = _YamlEntry([], number)
            listing = key
        elif value.startswith("["):
            if not value.endswith("]"):
                raise InvalidInput(f"yaml: {key} (line {number})", f"unterminated list {value!r}")
            inner = value[1:-1].strip()
            entries[key] = _YamlEntry([_yaml_scalar(v.strip()) for v in inner.split(",")] if inner else [], number)
        else:
            entries[key] = _YamlEntry(_yaml_scalar(value), number)
    return entries


def _yaml_entry(entries: dict[str, _YamlEntry], key: str, required: bool) -> tuple[_YamlEntry | None, str]:
    entry = entries.get(key)
    if entry is None:
        if required:
            raise InvalidInput(f"yaml: {key}", "missing (map_server's YAML needs it)")
        return None, f"yaml: {key}"
    return entry, f"yaml: {key} (line {entry.line})"


def _yaml_float(text, where: str) -> float:
    if not isinstance(text, str) or not _YAML_NUMBER.match(text.strip()):
        raise InvalidInput(where, f"expected a number, got {_shown(text)}")
    return float(text)


def _shown(value) -> str:
    if isinstance(value, list):
        return "a list" if value else "an empty value"
    return repr(value)


def _yaml_number(entries, key: str, default: float | None = None, low: float = -math.inf,
                 high: float = math.inf) -> float:
    entry, where = _yaml_entry(entries, key, required=default is None)
    if entry is None:
        return default
    value = _yaml_float(entry.value, where)
    if not low <= value <= high:
        raise InvalidInput(where, f"{value:g} is outside [{low:g}, {high:g}]")
    return value


def _yaml_origin(entries) -> tuple[float, float]:
    entry, where = _yaml_entry(entries, "origin", required=True)
    if not isinstance(entry.value, list) or len(entry.value) != 3:
        raise InvalidInput(where, f"expected [x, y, yaw], got {_shown(entry.value)}")
    x, y, yaw = (_yaml_float(v, where) for v in entry.value)
    if yaw != 0.0:
        raise InvalidInput(where, f"yaw {yaw:g} is not supported: planlab's bounds are axis-aligned "
                                  "(rotate the image instead)")
    return x, y


def _yaml_choice(entries, key: str, choices: tuple[str, ...], default: str) -> str:
    entry, where = _yaml_entry(entries, key, required=False)
    if entry is None:
        return default
    if not isinstance(entry.value, str) or entry.value.lower() not in choices:
        raise InvalidInput(where, f"expected one of {', '.join(choices)}, got {_shown(entry.value)}")
    return entry.value.lower()


def _yaml_bool(entries, key: str) -> bool:
    entry, where = _yaml_entry(entries, key, required=False)
    if entry is None:
        return False
    value = _YAML_BOOLEANS.get(entry.value.lower()) if isinstance(entry.value, str) else None
    if value is None:
        raise InvalidInput(where, f"expected 0 or 1 (or true/false), got {_shown(entry.value)}")
    return value


def _read_gray(image_bytes: bytes) -> tuple[np.ndarray, np.ndarray | None]:
    """map_server's value of each pixel (the mean of the colour channels) and its alpha, if any."""
    try:
        image = Image.open(io.BytesIO(image_bytes))
    except UnidentifiedImageError:
        raise InvalidInput("image", "not a PGM or PNG image (cannot identify it)") from None
    if image.format not in ("PPM", "PNG"):
        raise InvalidInput("image", f"expected a PGM or PNG image, got {image.format}")
    width, height = image.size
    if width * height > MAX_MAP_CELLS:
        raise TooLarge("image", f"{width} x {height} pixels, over the limit of {MAX_MAP_CELLS} cells")
    try:
        image.load()
    except (OSError, ValueError) as error:
        raise InvalidInput("image", f"cannot decode the {image.format} image: {error}") from None
    if image.mode == "P":
        image = image.convert("RGBA")
    elif image.mode == "1":
        image = image.convert("L")
    if image.mode not in ("L", "LA", "RGB", "RGBA"):
        raise InvalidInput("image", f"pixel format {image.mode} is not supported (save the map as 8-bit gray)")
    pixels = np.asarray(image, dtype=np.int32)
    if pixels.ndim == 2:
        return pixels, None
    colours = 1 if image.mode == "LA" else 3
    alpha = pixels[..., colours] if image.mode in ("LA", "RGBA") else None
    return pixels[..., :colours].sum(axis=-1) // colours, alpha


def read_ros_map(yaml_text: str, image_bytes: bytes) -> RosMap:
    """Decode a ``map_server`` map: its YAML text and the bytes of its image (PGM P5/P2 or PNG).

    Reads ``image`` (its name), ``resolution``, ``origin`` (yaw must be 0),
    ``occupied_thresh`` and ``free_thresh`` (default 0.65 and 0.196), ``negate``
    (default 0) and ``mode`` (trinary, the default, scale or raw: raw values are
    occupancy percentages and above 100 unknown).  Other keys are ignored.
    """
    if isinstance(yaml_text, bytes):
        yaml_text = yaml_text.decode("utf-8", "replace")
    entries = _read_map_yaml(yaml_text)
    image_entry, image_where = _yaml_entry(entries, "image", required=True)
    if not isinstance(image_entry.value, str) or not image_entry.value:
        raise InvalidInput(image_where, f"expected the image's file name, got {_shown(image_entry.value)}")
    resolution = _yaml_number(entries, "resolution")
    if not (resolution > 0 and math.isfinite(resolution)):
        raise InvalidInput(_yaml_entry(entries, "resolution", True)[1], f"must be positive, got {resolution:g}")
    origin = _yaml_origin(entries)
    occupied_thresh = _yaml_number(entries, "occupied_thresh", DEFAULT_OCCUPIED_THRESH, 0.0, 1.0)
    free_thresh = _yaml_number(entries, "free_thresh", DEFAULT_FREE_THRESH, 0.0, 1.0)
    if free_thresh > occupied_thresh:
        raise InvalidInput(_yaml_entry(entries, "free_thresh", False)[1],
                           f"{free_thresh:g} is above occupied_thresh {occupied_thresh:g}")
    negate = _yaml_bool(entries, "negate")
    mode = _yaml_choice(entries, "mode", _ROS_MODES, "trinary")

    value, alpha = _read_gray(image_bytes)
    if negate:
        value = 255 - value
    if mode == "raw":
        known = value <= 100
        occupancy = value / 100.0
    else:
        known = np.ones(value.shape, dtype=bool) if alpha is None or mode != "scale" else alpha == 255
        occupancy = (255 - value) / 255.0
    occupied = known & (occupancy > occupied_thresh)
    free = known & (occupancy < free_thresh)
    # Image row 0 is the top of the map; the masks put origin's row first.
    return RosMap(occupied=np.ascontiguousarray(occupied[::-1]), unknown=np.ascontiguousarray(~(occupied | free)[::-1]),
                  resolution=resolution, origin=origin, image=image_entry.value)


# --------------------------------------------------------------------------- occupancy -> polygons: kernels

# Directions of outline edges: 0 east, 1 north, 2 west, 3 south (y up).
_STEP_X = np.array([1, 0, -1, 0], dtype=np.int64)
_STEP_Y = np.array([0, 1, 0, -1], dtype=np.int64)


# Neighbour offsets (dj, di): the four sides, then the four corners.
_NEIGHBOURS = np.array([(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)], dtype=np.int64)


@njit(cache=True)
def _label(mask, corners):
    """Connected components of ``mask`` (through corners too with ``corners``): labels (-1 outside) and count."""
    ny, nx = mask.shape
    reach = 8 if corners else 4
    labels = np.full((ny, nx), -1, dtype=np.int32)
    stack = np.empty(ny * nx, dtype=np.int64)
    count = 0
    for j0 in range(ny):
        for i0 in range(nx):
            if not mask[j0, i0] or labels[j0, i0] >= 0:
                continue
            labels[j0, i0] = count
            stack[0] = j0 * nx + i0
            top = 1
            while top > 0:
                top -= 1
                j, i = divmod(stack[top], nx)
                for k in range(reach):
                    jj, ii = j + _NEIGHBOURS[k, 0], i + _NEIGHBOURS[k, 1]
                    if 0 <= jj < ny and 0 <= ii < nx and mask[jj, ii] and labels[jj, ii] < 0:
                        labels[jj, ii] = count
                        stack[top] = jj * nx + ii
                        top += 1
            count += 1
    return labels, count


@njit(cache=True)
def _trace(occ, labels, corners):
    """The outlines of the occupied cells, occupied side on the left (shells counter-clockwise).

    Vertices are cell corners ``(x, y)``; only corners where the outline turns are kept.
    At a corner where two occupied cells meet diagonally the outline turns right onto the
    other cell with ``corners`` (the outline of an 8-connected component, touching itself
    there), else left, hugging the cell it follows (4-connected components keep separate
    outlines).  Returns the corners of all rings (``xs``, ``ys``), where each ring starts
    (``starts``, one more entry than rings), the component of ``labels`` each ring bounds
    and whether it passed such a corner.
    """
    ny, nx = occ.shape
    out = np.zeros((ny + 1, nx + 1), dtype=np.uint8)  # bit d: an outline edge leaves corner (x, y) in direction d
    edges = 0
    for j in range(ny):
        for i in range(nx):
            if not occ[j, i]:
                continue
            if j == 0 or not occ[j - 1, i]:
                out[j, i] |= 1
                edges += 1
            if i == nx - 1 or not occ[j, i + 1]:
                out[j, i + 1] |= 2
                edges += 1
            if j == ny - 1 or not occ[j + 1, i]:
                out[j + 1, i + 1] |= 4
                edges += 1
            if i == 0 or not occ[j, i - 1]:
                out[j + 1, i] |= 8
                edges += 1
    todo = out.copy()
    xs = np.empty(edges + 1, dtype=np.int64)
    ys = np.empty(edges + 1, dtype=np.int64)
    starts = np.empty(edges // 4 + 2, dtype=np.int64)
    ring_labels = np.empty(edges // 4 + 1, dtype=np.int32)
    pinched = np.zeros(edges // 4 + 1, dtype=np.bool_)
    count = 0
    rings = 0
    for y0 in range(ny + 1):
        for x0 in range(nx + 1):
            while todo[y0, x0]:
                bits = todo[y0, x0]
                d0 = 0
                while not (bits >> d0) & 1:
                    d0 += 1
                starts[rings] = count
                # the cell on the left of the first edge
                ci = x0 if d0 == 0 or d0 == 3 else x0 - 1
                cj = y0 if d0 == 0 or d0 == 1 else y0 - 1
                ring_labels[rings] = labels[cj, ci]
                x, y, d = x0, y0, d0
                while True:
                    todo[y, x] &= np.uint8(255 - (1 << d))
                    x += _STEP_X[d]
                    y += _STEP_Y[d]
                    here = out[y, x]
                    if here & (here - 1):
                        pinched[rings] = True
                    first, last = ((d + 3) & 3, (d + 1) & 3) if corners else ((d + 1) & 3, (d + 3) & 3)
                    if (here >> first) & 1:
                        nd = first
                    elif (here >> d) & 1:
                        nd = d
                    else:
                        nd = last
                    if nd != d:
                        xs[count] = x
                        ys[count] = y
                        count += 1
                    if x == x0 and y == y0 and nd == d0:
                        break
                    d = nd
                rings += 1
    starts[rings] = count
    return xs[:count], ys[:count], starts[:rings + 1], ring_labels[:rings], pinched[:rings]


@njit(cache=True)
def _segment_clear(px, py, qx, qy, allowed, occ, claimed, claim):
    """Whether segment P->Q (cell corners) may be an edge of a simplified outline.

    It must run only through allowed quarters of free cells, leave no free cell's centre
    strictly on its left within a quarter cell, and pass through no free cell's centre
    that an accepted edge already passes through (two edges through one centre, from its
    two sides, would cover it).  With ``claim`` (an owner, > 0), mark the centres it
    passes through as taken by that owner instead.  Works in doubled coordinates, where quarter cells are unit squares:
    the segment is cut where it crosses a grid line and each piece tested at its midpoint.
    """
    nqy, nqx = allowed.shape
    x0, y0 = 2 * px, 2 * py
    dx, dy = 2 * (qx - px), 2 * (qy - py)
    ax, ay = abs(dx), abs(dy)
    length2 = dx * dx + dy * dy
    i, j = 1, 1  # next crossings: t = i / ax (x lines), t = j / ay (y lines)
    t_prev = 0.0
    while True:
        # the nearest next crossing, as a fraction (numerator, denominator)
        num, den = 1, 1
        if ax > 0 and i < ax and i * den < num * ax:
            num, den = i, ax
        if ay > 0 and j < ay and j * den < num * ay:
            num, den = j, ay
        t_next = num / den
        t = 0.5 * (t_prev + t_next)
        qi0 = int(math.floor(x0 + t * dx))
        qj0 = int(math.floor(y0 + t * dy))
        qi_count = 2 if dx == 0 else 1  # along a grid line: the quarters on both sides
        qj_count = 2 if dy == 0 else 1
        if dx == 0:
            qi0 -= 1
        if dy == 0:
            qj0 -= 1
        clear = False
        for qi in range(qi0, qi0 + qi_count):
            for qj in range(qj0, qj0 + qj_count):
                if qi < 0 or qj < 0 or qi >= nqx or qj >= nqy:
                    continue
                ci, cj = qi // 2, qj // 2
                if occ[cj, ci]:
                    continue
                if allowed[qj, qi]:
                    clear = True
                cross = dx * (2 * cj + 1 - y0) - dy * (2 * ci + 1 - x0)
                if cross == 0:  # through the cell's centre
                    if claim:
                        claimed[cj, ci] = claim
                    elif claimed[cj, ci]:
                        return False
                elif cross > 0 and 4 * cross * cross <= length2:
                    return False
        if not clear and not claim:
            return False
        if num == den:
            return True
        if ax > 0 and i * den == num * ax:
            i += 1
        if ay > 0 and j * den == num * ay:
            j += 1
        t_prev = t_next


@njit(cache=True)
def _shortcut_ok(xs, ys, a, b, n, allowed, occ, claimed):
    """Whether the segment from corner ``a`` to corner ``b`` (indices mod n) may replace the corners between.

    The corners must lie on its left (the occupied side) or on it, at most 3/4 cell from
    its line, in order along it; with the segment test this keeps every point gained within
    half a cell of an occupied cell and every free cell's centre outside (see the module).
    """
    px, py = xs[a % n], ys[a % n]
    qx, qy = xs[b % n], ys[b % n]
    dx, dy = qx - px, qy - py
    length2 = dx * dx + dy * dy
    if length2 == 0:
        return False
    along = 0
    for k in range(a + 1, b):
        vx, vy = xs[k % n] - px, ys[k % n] - py
        cross = dx * vy - dy * vx
        if cross < 0 or 16 * cross * cross > 9 * length2:
            return False
        t = dx * vx + dy * vy
        if t < along or t > length2:
            return False
        along = t
    return _segment_clear(px, py, qx, qy, allowed, occ, claimed, 0)


@njit(cache=True)
def _simplify_ring(xs, ys, allowed, occ, claimed, owner, span, misses):
    """Indices of the corners kept: from each kept corner, the farthest one a segment may reach.

    The free cells' centres its new edges pass through are marked ``owner`` in ``claimed``."""
    n = xs.shape[0]
    keep = np.empty(n, dtype=np.int64)
    kept = 0
    a = 0
    while a < n:
        keep[kept] = a
        kept += 1
        best = a + 1
        b = a + 2
        missed = 0
        while b <= n and b - a <= span and missed <= misses:
            if _shortcut_ok(xs, ys, a, b, n, allowed, occ, claimed):
                best = b
                missed = 0
            else:
                missed += 1
            b += 1
        if best > a + 1:
            _segment_clear(xs[a], ys[a], xs[best % n], ys[best % n], allowed, occ, claimed, owner)
        a = best
    return keep[:kept]


# --------------------------------------------------------------------------- occupancy -> polygons


@dataclass(frozen=True)
class TraceStats:
    """What :func:`occupancy_polygons` did: polygons and vertices before and after simplification."""

    #: 4-connected components of occupied cells: the polygons traced (exact cell outlines, with their holes).
    components: int
    #: Holes of those components (free regions they enclose, also through a corner).
    holes: int
    #: Corners of those outlines (shells and holes).
    traced_vertices: int
    #: Components united with one they touch at a corner: a simplified outline passes by the corner.
    merged: int
    #: Outlines kept exact because their simplification would have touched itself.
    exact_rings: int
    #: Hole-free obstacle polygons in the result, and their vertices.
    polygons: int
    vertices: int

    def summary(self) -> str:
        return (f"{self.components} traced polygons ({self.holes} holes, {self.traced_vertices} vertices) -> "
                f"{self.polygons} obstacles ({self.vertices} vertices) after conservative simplification "
                f"(within half a cell), {self.merged} joined at corners and holes split")


def _shoelace2(xs: np.ndarray, ys: np.ndarray) -> int:
    return int(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1)))


def _split_pinches(xs: np.ndarray, ys: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """A closed walk that visits corners more than once, as simple cycles (split at the repeated corners)."""
    stack: list[tuple[int, int]] = []
    where: dict[tuple[int, int], int] = {}
    cycles = []
    for point in zip(xs.tolist(), ys.tolist()):
        if point in where:
            first = where[point]
            cycles.append(stack[first:])
            for later in stack[first + 1:]:
                del where[later]
            del stack[first + 1:]
        else:
            where[point] = len(stack)
            stack.append(point)
    cycles.append(stack)
    return [(np.array([p[0] for p in c], dtype=np.int64), np.array([p[1] for p in c], dtype=np.int64))
            for c in cycles]


def _allowed_quarters(occ: np.ndarray) -> np.ndarray:
    """Quarter cells within half a cell (in x and y) of an occupied cell: ``[2 ny, 2 nx]``, row 0 at the bottom."""
    ny, nx = occ.shape
    p = np.zeros((ny + 2, nx + 2), dtype=bool)
    p[1:-1, 1:-1] = occ
    centre = p[1:-1, 1:-1]
    west, east, south, north = p[1:-1, :-2], p[1:-1, 2:], p[:-2, 1:-1], p[2:, 1:-1]
    quarters = np.zeros((2 * ny, 2 * nx), dtype=bool)
    quarters[0::2, 0::2] = centre | west | south | p[:-2, :-2]
    quarters[0::2, 1::2] = centre | east | south | p[:-2, 2:]
    quarters[1::2, 0::2] = centre | west | north | p[2:, :-2]
    quarters[1::2, 1::2] = centre | east | north | p[2:, 2:]
    return quarters


def _drop_collinear(ring: np.ndarray) -> np.ndarray:
    before, after = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
    cross = (ring[:, 0] - before[:, 0]) * (after[:, 1] - ring[:, 1]) - (ring[:, 1] - before[:, 1]) * (after[:, 0] - ring[:, 0])
    return ring[cross != 0]


def _simplified(xs, ys, allowed, occ, claimed, owner) -> np.ndarray | None:
    """The ring simplified, or None when that would make it touch itself."""
    keep = _simplify_ring(xs, ys, allowed, occ, claimed, owner, SIMPLIFY_SPAN, SIMPLIFY_MISSES)
    ring = _drop_collinear(np.column_stack([xs[keep], ys[keep]]))
    return ring if len(ring) >= 3 and shapely.LinearRing(ring).is_simple else None


def _polygon(shells: list, holes: list) -> ShapelyPolygon:
    if len(shells) == 1:
        return ShapelyPolygon(shells[0], holes)
    # Not expected (a component has one outer outline); kept general.
    solid = shapely.union_all([ShapelyPolygon(s) for s in shells])
    return solid.difference(shapely.union_all([ShapelyPolygon(h) for h in holes])) if holes else solid


@dataclass
class _Simplifier:
    """The state shared by the outlines of one map: its cells, the allowed quarters, the claimed centres."""

    occ: np.ndarray
    allowed: np.ndarray
    claimed: np.ndarray  # owner (> 0) of each free cell's centre a simplified edge passes through
    exact_rings: int = 0

    def component(self, shells: list, holes: list, owner: int) -> ShapelyPolygon:
        """A 4-connected component simplified ring by ring (a ring that would touch itself stays exact)."""
        simple_shells, simple_holes = [], []
        for exact_rings, simple_rings in ((shells, simple_shells), (holes, simple_holes)):
            for ring in exact_rings:
                candidate = _simplified(ring[:, 0], ring[:, 1], self.allowed, self.occ, self.claimed, owner)
                self.exact_rings += candidate is None
                simple_rings.append(ring if candidate is None else candidate)
        polygon = _polygon(simple_shells, simple_holes)
        if polygon.is_valid:
            return polygon
        self.exact_rings += len(shells) + len(holes)
        return _polygon(shells, holes)

    def joined(self, rings: list[np.ndarray], owner: int) -> ShapelyPolygon | None:
        """One simplified polygon for the outlines of an 8-connected component, or None when some
        corner where its cells meet diagonally is not passed by (its claims are then withdrawn)."""
        shells, holes = [], []
        for ring in rings:
            candidate = _simplified(ring[:, 0], ring[:, 1], self.allowed, self.occ, self.claimed, owner)
            if candidate is None:
                break
            (shells if _shoelace2(ring[:, 0], ring[:, 1]) > 0 else holes).append(candidate)
        else:
            if len(shells) == 1:
                polygon = ShapelyPolygon(shells[0], holes)
                if polygon.is_valid:
                    return polygon
        corners = np.vstack(rings)
        (x0, y0), (x1, y1) = corners.min(axis=0), corners.max(axis=0)
        window = self.claimed[max(y0 - 1, 0):y1 + 1, max(x0 - 1, 0):x1 + 1]
        window[window == owner] = 0
        return None


def _traced(occ: np.ndarray, corners: bool) -> tuple[np.ndarray, int, list[list[np.ndarray]], int]:
    """Labels, count, the exact outlines of each component (``(n, 2)`` corner arrays) and their corners."""
    labels, count = _label(occ, corners)
    xs, ys, starts, ring_labels, pinched = _trace(occ, labels, corners)
    rings: list[list[np.ndarray]] = [[] for _ in range(count)]
    for ring in range(len(ring_labels)):
        begin, end = starts[ring], starts[ring + 1]
        cycles = [(xs[begin:end], ys[begin:end])]
        if pinched[ring] and not corners:  # a 4-connected outline touches itself only where it bounds a hole
            cycles = _split_pinches(*cycles[0])
        rings[ring_labels[ring]].extend(np.column_stack(cycle) for cycle in cycles)
    return labels, count, rings, len(xs)


def _polygon_parts(geometry) -> list[ShapelyPolygon]:
    return [g for g in shapely.get_parts(geometry) if isinstance(g, ShapelyPolygon) and g.area > 0]


def hole_free_pieces(polygon: ShapelyPolygon) -> list[ShapelyPolygon]:
    """``polygon`` as polygons without holes that cover exactly the same area.

    Cut along a vertical line through the hole whose centre is the median (in x) of the
    holes, which opens every hole the line crosses, and recurse on both sides.

    >>> ring = shapely.box(0, 0, 4, 4).difference(shapely.box(1, 1, 3, 3))
    >>> sorted(p.area for p in hole_free_pieces(ring))
    [5.0, 7.0]
    """
    if not polygon.interiors:
        return [polygon]
    holes = sorted(polygon.interiors, key=lambda h: h.bounds[0] + h.bounds[2])
    low, _, high, _ = holes[len(holes) // 2].bounds
    cut = math.floor((low + high) / 2) + 0.5
    if not low < cut < high:  # a hole narrower than a cell (not on the cell lattice)
        cut = (low + high) / 2
    x0, y0, x1, y1 = polygon.bounds
    pieces = []
    for side in (shapely.box(x0 - 1, y0 - 1, cut, y1 + 1), shapely.box(cut, y0 - 1, x1 + 1, y1 + 1)):
        for part in _polygon_parts(polygon.intersection(side)):
            pieces.extend(hole_free_pieces(part))
    return pieces


def _exterior(polygon: ShapelyPolygon) -> np.ndarray:
    """The outline, counter-clockwise, from its lowest (then leftmost) vertex."""
    ring = np.asarray(orient(polygon, 1.0).exterior.coords)[:-1]
    return np.roll(ring, -int(np.lexsort((ring[:, 0], ring[:, 1]))[0]), axis=0)


def occupancy_polygons(occupied, *, simplify: bool = True) -> tuple[list[np.ndarray], TraceStats]:
    """The occupied cells of a grid as hole-free polygons, in cell units (cell ``(i, j)`` is ``[i, i+1] x [j, j+1]``).

    ``occupied``: a boolean ``[y, x]`` array, row 0 at the bottom.  The polygons
    (counter-clockwise ``(n, 2)`` arrays) cover every occupied cell; with ``simplify``
    they may also cover up to half a cell beyond, never a free cell's centre (it may lie
    on an edge), and components that meet at a corner become one polygon where the
    simplified outline passes by the corner (a diagonal line of cells becomes a band);
    without it they are the exact outlines of the 4-connected components.  See the
    module for the steps.  Returns the polygons, in the order of their lowest-leftmost
    corner, and a :class:`TraceStats`.
    """
    occ = np.ascontiguousarray(occupied, dtype=bool)
    if occ.ndim != 2:
        raise InvalidInput("occupied", f"expected a 2-D grid, got {occ.ndim} dimensions")
    labels4, count4, rings4, traced_vertices = _traced(occ, corners=False)
    shells4 = [[r for r in rings if _shoelace2(r[:, 0], r[:, 1]) > 0] for rings in rings4]
    holes4 = [[r for r in rings if _shoelace2(r[:, 0], r[:, 1]) < 0] for rings in rings4]
    merged = 0
    simplifier = None
    if not simplify:
        components = [_polygon(shells4[k], holes4[k]) for k in range(count4)]
    else:
        simplifier = _Simplifier(occ, _allowed_quarters(occ), np.zeros(occ.shape, dtype=np.int32))
        labels8, count8, rings8, _ = _traced(occ, corners=True)
        # the 4-connected components of each 8-connected one, by a cell of each
        values, first_cells = np.unique(labels4.ravel(), return_index=True)
        first_cells = first_cells[values >= 0]  # -1: free cells
        members: list[list[int]] = [[] for _ in range(count8)]
        for k4, cell in enumerate(first_cells.tolist()):
            members[labels8.ravel()[cell]].append(k4)
        fallback = count8 + 1  # the owner of claims that are never withdrawn
        components = []
        for k in range(count8):
            polygon = simplifier.joined(rings8[k], owner=k + 1) if len(members[k]) > 1 else None
            if polygon is not None:
                components.append(polygon)
                merged += len(members[k]) - 1
            else:
                components.extend(simplifier.component(shells4[k4], holes4[k4], fallback) for k4 in members[k])
    pieces = [piece for component in components for piece in hole_free_pieces(component)]
    rings = [_exterior(p) for p in pieces]
    rings.sort(key=lambda r: (r[:, 1].min(), r[:, 0].min()))
    rings = [r.astype(np.int64) if np.all(r == np.round(r)) else r for r in rings]
    stats = TraceStats(components=count4, holes=sum(len(h) for h in holes4), traced_vertices=traced_vertices,
                       merged=merged, exact_rings=simplifier.exact_rings if simplifier else 0, polygons=len(rings),
                       vertices=sum(len(r) for r in rings))
    return rings, stats


# --------------------------------------------------------------------------- default start and goal


def _dilate(mask: np.ndarray, steps: int) -> np.ndarray:
    """``mask`` grown by ``steps`` cells in x and y (a square), cells beyond the grid counting as set."""
    grown = np.ones((mask.shape[0] + 2, mask.shape[1] + 2), dtype=bool)
    grown[1:-1, 1:-1] = mask
    for _ in range(steps):
        grown[:, 1:] |= grown[:, :-1].copy()
        grown[:, :-1] |= grown[:, 1:].copy()
    for _ in range(steps):
        grown[1:, :] |= grown[:-1, :].copy()
        grown[:-1, :] |= grown[1:, :].copy()
    return grown[1:-1, 1:-1]


def _distances(region: np.ndarray, seed: int) -> np.ndarray:
    """Breadth-first distances (4-neighbourhood) from flat cell ``seed`` over ``region``; -1 elsewhere."""
    ny, nx = region.shape
    bits = np.where(region, 0, VOXEL).astype(np.uint8).reshape(1, ny, nx)
    close_edges(bits)
    return wavefront(bits.ravel(), seed, 1, ny, nx)


def _default_query(blocked: np.ndarray, cell: float, origin: tuple[float, float], clearance: float,
                   start, goal) -> tuple:
    """``start`` and ``goal``, each chosen when None: far apart in the largest region the robot can reach.

    The region is where the robot's clearance (plus a cell) fits; its ends are taken
    among the cells with a few percent more clearance when the region has such cells.
    """
    if start is not None and goal is not None:
        return start, goal
    needed = 1 + math.ceil(clearance / cell - 1e-9)
    free = ~_dilate(blocked, needed)
    roomy = ~_dilate(blocked, needed + round(QUERY_MARGIN_FRACTION * min(blocked.shape)))
    labels, count = _label(free, False)
    if count == 0:
        return start, goal
    ny, nx = free.shape
    x0, y0 = origin

    def cell_of(configuration) -> int | None:
        try:
            i = math.floor((float(configuration[0]) - x0) / cell)
            j = math.floor((float(configuration[1]) - y0) / cell)
        except (TypeError, ValueError, IndexError, OverflowError):
            return None  # parse_environment says what is wrong with it
        return j * nx + i if 0 <= i < nx and 0 <= j < ny and free[j, i] else None

    def centre(flat: int) -> list[float]:
        j, i = divmod(int(flat), nx)
        return [_round(x0 + (i + 0.5) * cell), _round(y0 + (j + 0.5) * cell), 0.0]

    given = start if start is not None else goal
    seed = cell_of(given) if given is not None else None
    if seed is None:
        given = None
        largest = int(np.argmax(np.bincount(labels[labels >= 0])))
        seed = int(np.flatnonzero(labels.ravel() == largest)[0])
    region = labels == labels.ravel()[seed]
    ends = (region & roomy).ravel() if (region & roomy).any() else region.ravel()

    def farthest(source: int) -> int:
        distance = _distances(region, source)
        return int(np.argmax(np.where(ends, distance, -1)))

    far = farthest(seed)
    if given is not None:
        return (start, centre(far)) if start is not None else (centre(far), goal)
    farther = farthest(far)
    return (centre(far) if start is None else start), (centre(farther) if goal is None else goal)


# --------------------------------------------------------------------------- documents


def _round(value: float) -> float:
    return round(float(value), COORDINATE_DECIMALS) + 0.0


def _parsed_robot(robot: dict | None, bounds: list[float]):
    """The robot as the environment model reads it (its errors name ``robot...``)."""
    document = {"bounds": bounds} if robot is None else {"bounds": bounds, "robot": robot}
    return parse_environment(document).robot


def _finish(document: dict, blocked: np.ndarray, cell: float, origin: tuple[float, float], robot_model,
            start, goal, max_vertices: int) -> dict:
    clearance = footprint_radius(robot_model) + robot_model.margin
    start, goal = _default_query(blocked, cell, origin, clearance, start, goal)
    for key, value in (("start", start), ("goal", goal)):
        if value is not None:
            document[key] = value
    return parse_environment(document, max_vertices=max_vertices).to_json()


def _checked_name(name: str | None, default: str) -> str:
    if name is None:
        return (default or "imported")[:MAX_NAME_LENGTH]
    return name


def from_ros_map(yaml_text: str, image_bytes: bytes, *, robot: dict | None = None, name: str | None = None,
                 start=None, goal=None, unknown: str = "occupied", simplify: bool = True,
                 max_vertices: int = MAX_VERTICES) -> dict:
    """A ROS ``map_server`` map (YAML text and image bytes) as an environment document.

    ``robot``, ``start``, ``goal``: as in the environment file (defaults: a point robot,
    start and goal chosen far apart in known free space).  ``name`` defaults to the
    image's file name without its extension.  ``unknown``: "occupied" (default) or
    "free", what cells between the thresholds are.  ``simplify``: conservative
    simplification (default) or the exact cell outlines.  ``max_vertices``: the
    environment's vertex limit (a :class:`~planlab.core.errors.TooLarge` beyond it).
    The description says how many polygons were traced and kept (:class:`TraceStats`).

    Raises :class:`~planlab.core.errors.InvalidInput` naming the YAML key and line
    (``yaml: origin (line 3)``), ``image``, or the environment field (``robot.margin``,
    ``start``) -- the API can answer it as it answers a bad environment.

    >>> yaml_text = "image: box.pgm\\nresolution: 0.5\\norigin: [1.0, 2.0, 0.0]\\n"
    >>> pgm = b"P2 4 3 255  255 255 255 255  255 0 0 255  255 255 255 255"
    >>> env = from_ros_map(yaml_text, pgm)
    >>> env["bounds"], env["obstacles"]
    ([1.0, 2.0, 3.0, 3.5], [{'id': 'obstacle-1', 'polygon': [[1.5, 2.5], [2.5, 2.5], [2.5, 3.0], [1.5, 3.0]]}])
    """
    if unknown not in _UNKNOWN_CHOICES:
        raise InvalidInput("unknown", f"expected one of {', '.join(_UNKNOWN_CHOICES)}, got {unknown!r}")
    ros = read_ros_map(yaml_text, image_bytes)
    occupied = ros.occupied | ros.unknown if unknown == "occupied" else ros.occupied
    polygons, stats = occupancy_polygons(occupied, simplify=simplify)
    x0, y0 = ros.origin
    obstacles = [{"id": f"obstacle-{k}",
                  "polygon": [[_round(x0 + x * ros.resolution), _round(y0 + y * ros.resolution)] for x, y in ring.tolist()]}
                 for k, ring in enumerate(polygons, start=1)]
    ny, nx = occupied.shape
    document = {
        "name": _checked_name(name, PurePosixPath(ros.image.replace("\\", "/")).stem),
        "description": (f"Imported from the ROS map {ros.image[:MAX_NAME_LENGTH]} ({nx} x {ny} cells of {ros.resolution:g} m, "
                        f"origin ({x0:g}, {y0:g})), unknown cells {unknown}: {stats.summary()}."),
        "units": "m",
        "bounds": ros.bounds,
        "obstacles": obstacles,
    }
    robot_model = _parsed_robot(robot, ros.bounds)
    if robot is not None:
        document["robot"] = robot
    # The default query goes to known free cells only, whatever unknown cells are.
    return _finish(document, ros.occupied | ros.unknown, ros.resolution, ros.origin, robot_model, start, goal,
                   max_vertices)


# --------------------------------------------------------------------------- SVG: document tree


@dataclass
class _Element:
    tag: str
    namespace: str
    attributes: dict[str, str]
    line: int
    children: list = field(default_factory=list)
    text: str = ""

    @property
    def label(self) -> str:
        identifier = self.attributes.get("id")
        shown = f'<{self.tag} id="{identifier}">' if identifier else f"<{self.tag}>"
        return f"svg: {shown} (line {self.line})"


def _parse_xml(svg_text: str | bytes) -> _Element:
    """The SVG as a tree of elements with their line numbers (expat: no DTD, no entity declarations)."""
    parser = xml.parsers.expat.ParserCreate(namespace_separator=" ")
    root: list[_Element] = []
    stack: list[_Element] = []

    def start(name: str, attributes: dict[str, str]):
        namespace, _, tag = name.rpartition(" ")
        element = _Element(tag, namespace, dict(attributes), parser.CurrentLineNumber)
        (stack[-1].children if stack else root).append(element)
        stack.append(element)

    def end(name: str):
        stack.pop()

    def text(data: str):
        if stack and stack[-1].tag == "title":
            stack[-1].text += data

    def refuse_entities(*_):
        raise InvalidInput(f"svg (line {parser.CurrentLineNumber})", "entity declarations are not accepted")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    parser.EntityDeclHandler = refuse_entities
    try:
        parser.Parse(svg_text, True)
    except xml.parsers.expat.ExpatError as error:
        raise InvalidInput(f"svg (line {error.lineno})", f"not well-formed XML: "
                                                         f"{xml.parsers.expat.ErrorString(error.code)}") from None
    if not root or root[0].tag != "svg" or root[0].namespace not in ("", SVG_NAMESPACE):
        shown = f"<{root[0].tag}>" if root else "nothing"
        raise InvalidInput("svg", f"expected an <svg> root element, got {shown}")
    return root[0]


# --------------------------------------------------------------------------- SVG: attributes

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_LENGTH = re.compile(rf"\s*({_NUMBER.pattern})\s*([a-z%]*)\s*$")
_SEPARATOR = re.compile(r"\s*,?\s*")
_TRANSFORM = re.compile(r"\s*,?\s*([A-Za-z]+)\s*\(([^)]*)\)")
_TRANSFORM_ARITY = {"matrix": (6,), "translate": (1, 2), "scale": (1, 2), "rotate": (1, 3), "skewX": (1,),
                    "skewY": (1,)}

Matrix = tuple[float, float, float, float, float, float]  # SVG's (a, b, c, d, e, f): x' = a x + c y + e
IDENTITY: Matrix = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)


def _numbers(text: str, where: str, what: str) -> list[float]:
    values, position = [], 0
    text = text.strip()
    while position < len(text):
        match = _NUMBER.match(text, position)
        if not match:
            raise InvalidInput(where, f"{what}: expected a number at {text[position:position + 20]!r}")
        values.append(float(match[0]))
        position = _SEPARATOR.match(text, match.end()).end()
    if not all(math.isfinite(v) for v in values):
        raise InvalidInput(where, f"{what}: non-finite number")
    return values


def _length(element: _Element, name: str, default: float | None = None) -> float:
    text = element.attributes.get(name)
    if text is None:
        if default is None:
            raise InvalidInput(element.label, f"needs the attribute {name}")
        return default
    match = _LENGTH.match(text)
    if not match or match[2] not in SVG_UNITS:
        raise InvalidInput(element.label, f"{name}={text!r}: expected a number with an absolute unit "
                                          f"({', '.join(u for u in SVG_UNITS if u)} or none)")
    value = float(match[1]) * SVG_UNITS[match[2]]
    if not math.isfinite(value):
        raise InvalidInput(element.label, f"{name}={text!r}: non-finite number")
    return value


def _compose(outer: Matrix, inner: Matrix) -> Matrix:
    a1, b1, c1, d1, e1, f1 = outer
    a2, b2, c2, d2, e2, f2 = inner
    return (a1 * a2 + c1 * b2, b1 * a2 + d1 * b2, a1 * c2 + c1 * d2, b1 * c2 + d1 * d2,
            a1 * e2 + c1 * f2 + e1, b1 * e2 + d1 * f2 + f1)


def _apply(matrix: Matrix, points) -> np.ndarray:
    a, b, c, d, e, f = matrix
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack([a * p[:, 0] + c * p[:, 1] + e, b * p[:, 0] + d * p[:, 1] + f])


def _stretch(matrix: Matrix) -> float:
    """The largest factor by which ``matrix`` lengthens a vector (its largest singular value)."""
    a, b, c, d, _, _ = matrix
    half = (a * a + b * b + c * c + d * d) / 2
    det = a * d - b * c
    return math.sqrt(half + math.sqrt(max(half * half - det * det, 0.0)))


def _transform(element: _Element) -> Matrix:
    text = element.attributes.get("transform", "").strip()
    matrix, position = IDENTITY, 0
    while position < len(text):
        match = _TRANSFORM.match(text, position)
        if not match:
            raise InvalidInput(element.label, f"cannot read transform {text[position:].strip()!r}")
        kind, args = match[1], _numbers(match[2], element.label, f"transform {match[1]}")
        if kind not in _TRANSFORM_ARITY:
            raise InvalidInput(element.label, f"unsupported transform {kind!r}")
        if len(args) not in _TRANSFORM_ARITY[kind]:
            raise InvalidInput(element.label, f"transform {kind} takes {' or '.join(map(str, _TRANSFORM_ARITY[kind]))} "
                                              f"numbers, got {len(args)}")
        if kind == "matrix":
            step = tuple(args)
        elif kind == "translate":
            step = (1.0, 0.0, 0.0, 1.0, args[0], args[1] if len(args) > 1 else 0.0)
        elif kind == "scale":
            step = (args[0], 0.0, 0.0, args[1] if len(args) > 1 else args[0], 0.0, 0.0)
        elif kind == "rotate":
            cos, sin = math.cos(math.radians(args[0])), math.sin(math.radians(args[0]))
            cx, cy = (args[1], args[2]) if len(args) == 3 else (0.0, 0.0)
            step = (cos, sin, -sin, cos, cx - cos * cx + sin * cy, cy - sin * cx - cos * cy)
        elif kind == "skewX":
            step = (1.0, 0.0, math.tan(math.radians(args[0])), 1.0, 0.0, 0.0)
        else:
            step = (1.0, math.tan(math.radians(args[0])), 0.0, 1.0, 0.0, 0.0)
        matrix = _compose(matrix, step)
        position = match.end()
    return matrix


def _style(element: _Element) -> dict[str, str]:
    """The presentation properties planlab reads (fill, fill-rule, display, visibility), ``style`` winning."""
    properties = {k: element.attributes[k].strip() for k in ("fill", "fill-rule", "display", "visibility")
                  if k in element.attributes}
    for declaration in element.attributes.get("style", "").split(";"):
        key, _, value = declaration.partition(":")
        if key.strip() in ("fill", "fill-rule", "display", "visibility"):
            properties[key.strip()] = value.strip()
    return properties


# --------------------------------------------------------------------------- SVG: curves


def _segment_distance(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    length2 = float(ab @ ab)
    t = 0.0 if length2 == 0 else min(1.0, max(0.0, float((point - a) @ ab) / length2))
    return float(np.hypot(*(a + t * ab - point)))


class _Flattener:
    """Curves in world coordinates as chords within ``tolerance`` of them, vertices on them."""

    def __init__(self, tolerance: float, where: str):
        self.tolerance = tolerance
        self.where = where
        self.segments = 0

    def _count(self, segments: int):
        self.segments += segments
        if self.segments > MAX_CURVE_SEGMENTS:
            raise InvalidInput(self.where, f"flattening needs more than {MAX_CURVE_SEGMENTS} segments: "
                                           "raise flatten_tolerance")

    def cubic(self, p0, p1, p2, p3, out: list):
        """Subdivide until both control points are within tolerance of the chord: the curve is then too."""
        stack = [(np.asarray(p0), np.asarray(p1), np.asarray(p2), np.asarray(p3))]
        while stack:
            a, b, c, d = stack.pop()
            if (_segment_distance(b, a, d) <= self.tolerance and _segment_distance(c, a, d) <= self.tolerance):
                out.append(d)
                self._count(1)
                continue
            ab, bc, cd = (a + b) / 2, (b + c) / 2, (c + d) / 2
            abc, bcd = (ab + bc) / 2, (bc + cd) / 2
            middle = (abc + bcd) / 2
            stack.append((middle, bcd, cd, d))
            stack.append((a, ab, abc, middle))
            if len(stack) > 64:
                raise InvalidInput(self.where, "a curve cannot be flattened (degenerate control points)")

    def ellipse_arc(self, matrix: Matrix, cx, cy, rx, ry, phi, theta, sweep, out: list):
        """Points of an elliptical arc (local coordinates, angles in radians) mapped by ``matrix``.

        A chord over a parameter step ``s`` is within ``R (1 - cos(s / 2))`` of the arc, ``R`` the
        ellipse's largest radius after ``matrix`` (an affine image of a circle's chord and arc).
        """
        radius = _stretch(matrix) * max(rx, ry)
        ratio = 1.0 - self.tolerance / radius if radius > 0 else -1.0
        step = min(math.pi / 2, 2 * math.acos(ratio)) if ratio > -1.0 else math.pi / 2
        count = max(1, math.ceil(abs(sweep) / step - 1e-12))
        self._count(count)
        angles = theta + sweep * np.arange(1, count + 1) / count
        cos, sin = math.cos(phi), math.sin(phi)
        x = cx + rx * cos * np.cos(angles) - ry * sin * np.sin(angles)
        y = cy + rx * sin * np.cos(angles) + ry * cos * np.sin(angles)
        out.extend(_apply(matrix, np.column_stack([x, y])))


def _angle(ux, uy, vx, vy) -> float:
    return math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)


def _arc_to(flattener: _Flattener, matrix: Matrix, start, rx, ry, rotation, large, sweep, end, out: list):
    """SVG's endpoint arc (implementation notes F.6.5 and F.6.6), flattened."""
    (x1, y1), (x2, y2) = start, end
    if (x1, y1) == (x2, y2):
        return
    rx, ry = abs(rx), abs(ry)
    if rx == 0 or ry == 0:
        out.append(_apply(matrix, [end])[0])
        return
    phi = math.radians(rotation)
    cos, sin = math.cos(phi), math.sin(phi)
    hx, hy = (x1 - x2) / 2, (y1 - y2) / 2
    x1p, y1p = cos * hx + sin * hy, -sin * hx + cos * hy
    scale = (x1p / rx) ** 2 + (y1p / ry) ** 2
    if scale > 1:
        rx, ry = rx * math.sqrt(scale), ry * math.sqrt(scale)
    numerator = rx * rx * ry * ry - rx * rx * y1p * y1p - ry * ry * x1p * x1p
    denominator = rx * rx * y1p * y1p + ry * ry * x1p * x1p
    factor = math.sqrt(max(numerator / denominator, 0.0))
    if large == sweep:
        factor = -factor
    cxp, cyp = factor * rx * y1p / ry, -factor * ry * x1p / rx
    cx = cos * cxp - sin * cyp + (x1 + x2) / 2
    cy = sin * cxp + cos * cyp + (y1 + y2) / 2
    ux, uy = (x1p - cxp) / rx, (y1p - cyp) / ry
    vx, vy = (-x1p - cxp) / rx, (-y1p - cyp) / ry
    theta = _angle(1.0, 0.0, ux, uy)
    delta = _angle(ux, uy, vx, vy)
    if not sweep and delta > 0:
        delta -= 2 * math.pi
    elif sweep and delta < 0:
        delta += 2 * math.pi
    flattener.ellipse_arc(matrix, cx, cy, rx, ry, phi, theta, delta, out)
    out[-1] = _apply(matrix, [end])[0]  # exactly the endpoint, as the next command starts there


# --------------------------------------------------------------------------- SVG: shapes to rings

_PATH_COMMANDS = "MmLlHhVvCcSsQqTtAaZz"
_PATH_ARITY = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}


class _PathReader:
    def __init__(self, data: str, where: str):
        self.data = data
        self.position = 0
        self.where = where

    def skip(self):
        self.position = _SEPARATOR.match(self.data, self.position).end()

    def at_end(self) -> bool:
        self.skip()
        return self.position >= len(self.data)

    def command(self) -> str | None:
        """The next command letter, consumed, or None when a number (or the end) comes next."""
        self.skip()
        if self.position < len(self.data) and self.data[self.position].isalpha():
            letter = self.data[self.position]
            if letter not in _PATH_COMMANDS:
                raise InvalidInput(self.where, f"unsupported command {letter!r}")
            self.position += 1
            return letter
        return None

    def has_number(self) -> bool:
        self.skip()
        return self.position < len(self.data) and _NUMBER.match(self.data, self.position) is not None

    def numbers(self, command: str) -> list[float]:
        values = []
        for index in range(_PATH_ARITY[command.upper()]):
            self.skip()
            if command in "Aa" and index in (3, 4):  # arc flags: one digit, maybe without a separator
                if self.position < len(self.data) and self.data[self.position] in "01":
                    values.append(float(self.data[self.position]))
                    self.position += 1
                    continue
                raise InvalidInput(self.where, f"command {command!r}: expected a flag 0 or 1 at "
                                               f"{self.data[self.position:self.position + 20]!r}")
            match = _NUMBER.match(self.data, self.position)
            if not match:
                shown = self.data[self.position:self.position + 20] or "the end"
                raise InvalidInput(self.where, f"command {command!r} needs {_PATH_ARITY[command.upper()]} numbers, "
                                               f"got {shown!r} after {len(values)}")
            values.append(float(match[0]))
            self.position = match.end()
        if not all(math.isfinite(v) for v in values):
            raise InvalidInput(self.where, f"command {command!r}: non-finite number")
        return values


def _path_rings(data: str, matrix: Matrix, flattener: _Flattener, where: str) -> list[np.ndarray]:
    """The subpaths of path ``data`` as rings in world coordinates (each closed, as SVG fills it)."""
    reader = _PathReader(data, where)
    rings: list[list] = []
    current: list | None = None
    x = y = start_x = start_y = 0.0
    cubic_control = quad_control = None  # the last control point, for S and T
    if reader.at_end():
        return []
    letter = reader.command()
    if letter not in ("M", "m"):
        raise InvalidInput(where, "path data must begin with a moveto (M or m)")
    while letter is not None:
        while True:
            relative = letter.islower()
            command = letter.upper()
            args = reader.numbers(letter)
            ox, oy = (x, y) if relative else (0.0, 0.0)
            if command != "M" and current is None:  # drawing on after Z starts at the subpath's start
                current = [_apply(matrix, [(x, y)])[0]]
                rings.append(current)
            next_cubic = next_quad = None
            if command == "M":
                x, y = ox + args[0], oy + args[1]
                start_x, start_y = x, y
                current = [_apply(matrix, [(x, y)])[0]]
                rings.append(current)
            elif command == "Z":
                x, y = start_x, start_y
                current = None
            elif command in "LHV":
                if command == "L":
                    x, y = ox + args[0], oy + args[1]
                elif command == "H":
                    x = ox + args[0]
                else:
                    y = oy + args[0]
                current.append(_apply(matrix, [(x, y)])[0])
            elif command in "CS":
                if command == "C":
                    c1 = (ox + args[0], oy + args[1])
                    c2, end = (ox + args[2], oy + args[3]), (ox + args[4], oy + args[5])
                else:
                    c1 = (2 * x - cubic_control[0], 2 * y - cubic_control[1]) if cubic_control else (x, y)
                    c2, end = (ox + args[0], oy + args[1]), (ox + args[2], oy + args[3])
                points = _apply(matrix, [(x, y), c1, c2, end])
                flattener.cubic(*points, current)
                next_cubic, (x, y) = c2, end
            elif command in "QT":
                if command == "Q":
                    control, end = (ox + args[0], oy + args[1]), (ox + args[2], oy + args[3])
                else:
                    control = (2 * x - quad_control[0], 2 * y - quad_control[1]) if quad_control else (x, y)
                    end = (ox + args[0], oy + args[1])
                p0, pc, p3 = _apply(matrix, [(x, y), control, end])
                flattener.cubic(p0, p0 + 2 / 3 * (pc - p0), p3 + 2 / 3 * (pc - p3), p3, current)
                next_quad, (x, y) = control, end
            else:
                end = (ox + args[5], oy + args[6])
                _arc_to(flattener, matrix, (x, y), args[0], args[1], args[2], bool(args[3]), bool(args[4]), end,
                        current)
                x, y = end
            cubic_control, quad_control = next_cubic, next_quad
            if command == "Z" or not reader.has_number():
                break
            letter = {"M": "L", "m": "l"}.get(letter, letter)
        if reader.at_end():
            break
        letter = reader.command()
        if letter is None:
            raise InvalidInput(where, f"unexpected {reader.data[reader.position:reader.position + 20]!r}")
    return [np.asarray(ring) for ring in rings]


def _shape_rings(element: _Element, matrix: Matrix, flattener: _Flattener) -> list[np.ndarray]:
    """The rings (world coordinates) of one shape element."""
    where = element.label
    tag = element.tag
    if tag == "path":
        return _path_rings(element.attributes.get("d", ""), matrix, flattener, where)
    if tag in ("polygon", "polyline"):
        values = _numbers(element.attributes.get("points", ""), where, "points")
        if len(values) % 2:
            raise InvalidInput(where, f"points: an odd count of numbers ({len(values)})")
        return [_apply(matrix, np.reshape(values, (-1, 2)))] if values else []
    if tag in ("circle", "ellipse"):
        cx, cy = _length(element, "cx", 0.0), _length(element, "cy", 0.0)
        if tag == "circle":
            rx = ry = _length(element, "r")
        else:
            rx, ry = _length(element, "rx"), _length(element, "ry")
        if rx < 0 or ry < 0:
            raise InvalidInput(where, "a negative radius")
        points: list = []
        if rx > 0 and ry > 0:
            flattener.ellipse_arc(matrix, cx, cy, rx, ry, 0.0, 0.0, 2 * math.pi, points)
        return [np.asarray(points)] if points else []
    # rect
    x, y = _length(element, "x", 0.0), _length(element, "y", 0.0)
    width, height = _length(element, "width"), _length(element, "height")
    if width < 0 or height < 0:
        raise InvalidInput(where, "a negative width or height")
    rx_text, ry_text = element.attributes.get("rx"), element.attributes.get("ry")
    rx = _length(element, "rx") if rx_text is not None else None
    ry = _length(element, "ry") if ry_text is not None else None
    rx, ry = (rx if rx is not None else ry or 0.0), (ry if ry is not None else rx or 0.0)
    rx, ry = min(abs(rx), width / 2), min(abs(ry), height / 2)
    if rx == 0 or ry == 0:
        return [_apply(matrix, [(x, y), (x + width, y), (x + width, y + height), (x, y + height)])]
    points = []
    for cx, cy, theta in ((x + width - rx, y + ry, -math.pi / 2), (x + width - rx, y + height - ry, 0.0),
                          (x + rx, y + height - ry, math.pi / 2), (x + rx, y + ry, math.pi)):
        points.append(_apply(matrix, [(cx + rx * math.cos(theta), cy + ry * math.sin(theta))])[0])
        flattener.ellipse_arc(matrix, cx, cy, rx, ry, 0.0, theta, math.pi / 2, points)
    return [np.asarray(points)]


def _winding(ring: np.ndarray, x: float, y: float) -> int:
    x0, y0 = ring[:, 0], ring[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    side = (x1 - x0) * (y - y0) - (x - x0) * (y1 - y0)
    upward = (y0 <= y) & (y1 > y) & (side > 0)
    downward = (y0 > y) & (y1 <= y) & (side < 0)
    return int(upward.sum() - downward.sum())


def _filled_area(rings: list[np.ndarray], rule: str):
    """The area SVG fills inside ``rings`` under ``rule`` (nonzero or evenodd), as a shapely geometry."""
    rings = [np.asarray(clean_ring(r.tolist())) for r in rings]
    rings = [r for r in rings if len(r) >= 3]
    if not rings:
        return ShapelyPolygon()
    if len(rings) == 1 and shapely.LinearRing(rings[0]).is_simple:
        return ShapelyPolygon(rings[0])
    noded = shapely.union_all([shapely.LineString(np.vstack([r, r[:1]])) for r in rings])
    kept = []
    for face in shapely.get_parts(shapely.polygonize(shapely.get_parts(noded))):
        inside = face.representative_point()
        winding = sum(_winding(r, inside.x, inside.y) for r in rings)
        if (winding % 2 == 1) if rule == "evenodd" else winding != 0:
            kept.append(face)
    return shapely.union_all(kept) if kept else ShapelyPolygon()


# --------------------------------------------------------------------------- SVG: document


def _viewport(root: _Element) -> tuple[float, float, float, float]:
    """The SVG's user-space rectangle (x, y, width, height): its viewBox, else its width and height."""
    if "viewBox" in root.attributes:
        values = _numbers(root.attributes["viewBox"], root.label, "viewBox")
        if len(values) != 4 or values[2] <= 0 or values[3] <= 0:
            raise InvalidInput(root.label, f"viewBox={root.attributes['viewBox']!r}: expected x y width height, "
                                           "width and height positive")
        return tuple(values)
    if "width" not in root.attributes or "height" not in root.attributes:
        raise InvalidInput(root.label, "needs a viewBox, or a width and a height, for the bounds")
    width, height = _length(root, "width"), _length(root, "height")
    if width <= 0 or height <= 0:
        raise InvalidInput(root.label, "width and height must be positive")
    return 0.0, 0.0, width, height


def _unique(identifier: str, used: set[str]) -> str:
    candidate, suffix = identifier, 2
    while candidate in used:
        candidate, suffix = f"{identifier}-{suffix}", suffix + 1
    used.add(candidate)
    return candidate


def from_svg(svg_text: str, *, flatten_tolerance: float | None = None, scale: float = 1.0, units: str = "px",
             robot: dict | None = None, name: str | None = None, start=None, goal=None,
             ignore_elements: Iterable[str] = (), max_vertices: int = MAX_VERTICES) -> dict:
    """An SVG drawing as an environment document: each filled shape an obstacle (see the module).

    ``flatten_tolerance``: the largest distance, in the SVG's user units, of a curve from
    its chords (default: 1/1000 of the viewBox's larger side).  ``scale``: world units
    per user unit, ``units`` their name.  ``robot``, ``start``, ``goal``: as in the
    environment file (defaults: a point robot, start and goal far apart in free space).
    ``name`` defaults to the SVG's ``<title>``.  ``ignore_elements``: tag names to skip
    (e.g. ``("text", "line")``) rather than refuse.  Obstacle ids are the elements' ids
    (``wall``, ``wall-1``, ``wall-2`` for pieces), else ``rect-3`` (the third shape).
    ``svg_text`` may also be the file's bytes (its XML declaration gives the encoding).

    Raises :class:`~planlab.core.errors.InvalidInput` naming the element and its line
    (``svg: <path id="wall"> (line 7): unsupported command 'X'``), or the option or
    environment field.  The size of an upload is the caller's to bound.

    >>> env = from_svg('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
    ...                '<rect id="box" x="2" y="1" width="3" height="2"/></svg>')
    >>> env["bounds"], env["obstacles"]
    ([0.0, 0.0, 10.0, 10.0], [{'id': 'box', 'polygon': [[2.0, 7.0], [5.0, 7.0], [5.0, 9.0], [2.0, 9.0]]}])
    """
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise InvalidInput("scale", f"must be a positive number, got {scale!r}")
    root = _parse_xml(svg_text)
    vx, vy, vw, vh = _viewport(root)
    if flatten_tolerance is None:
        flatten_tolerance = FLATTEN_FRACTION * max(vw, vh)
    if not (isinstance(flatten_tolerance, (int, float)) and math.isfinite(flatten_tolerance) and flatten_tolerance > 0):
        raise InvalidInput("flatten_tolerance", f"must be a positive number, got {flatten_tolerance!r}")
    ignored = set(ignore_elements)
    # World coordinates: the viewBox's lower-left corner at (0, 0), y up, ``scale`` world units per user unit.
    world: Matrix = (scale, 0.0, 0.0, -scale, -vx * scale, (vy + vh) * scale)
    bounds = [0.0, 0.0, _round(vw * scale), _round(vh * scale)]
    bounds_box = shapely.box(*bounds)
    obstacles: list[dict] = []
    used: set[str] = set()
    shapes = 0
    title = next((" ".join(c.text.split()) for c in root.children if c.tag == "title" and c.namespace in ("", SVG_NAMESPACE)), "")

    def visit(element: _Element, matrix: Matrix, inherited: dict[str, str]):
        nonlocal shapes
        if element.namespace not in ("", SVG_NAMESPACE) or element.tag in SVG_SKIPPED or element.tag in ignored:
            return
        own = _style(element)
        if own.get("display") == "none":
            return
        style = {**inherited, **{k: v for k, v in own.items() if k != "display"}}  # display is not inherited
        matrix = _compose(matrix, _transform(element))
        if element is root or element.tag in SVG_CONTAINERS:
            for child in element.children:
                visit(child, matrix, style)
            return
        if element.tag not in SVG_SHAPES:
            raise InvalidInput(element.label, "unsupported element (planlab reads rect, circle, ellipse, polygon, "
                                              "polyline and path; pass ignore_elements to skip it)")
        shapes += 1
        if style.get("fill") == "none" or style.get("visibility") in ("hidden", "collapse"):
            return
        flattener = _Flattener(flatten_tolerance * scale, element.label)
        area = _filled_area(_shape_rings(element, matrix, flattener), style.get("fill-rule", "nonzero"))
        if area.is_empty or area.area <= 0:
            raise InvalidInput(element.label, "encloses no area (planlab reads filled shapes, not strokes)")
        if not area.intersects(bounds_box):
            raise InvalidInput(element.label, "lies entirely outside the viewBox")
        pieces = [piece for part in _polygon_parts(area) for piece in hole_free_pieces(part)]
        base = element.attributes.get("id") or f"{element.tag}-{shapes}"
        for k, piece in enumerate(pieces, start=1):
            identifier = _unique(base if len(pieces) == 1 else f"{base}-{k}", used)
            obstacles.append({"id": identifier, "polygon": [[_round(px), _round(py)] for px, py in
                                                            _exterior(piece).tolist()]})

    visit(root, world, {})
    document = {"name": _checked_name(name, title[:MAX_NAME_LENGTH]), "units": units, "bounds": bounds,
                "obstacles": obstacles}
    robot_model = _parsed_robot(robot, bounds)
    if robot is not None:
        document["robot"] = robot
    cell = max(bounds[2], bounds[3]) / SVG_QUERY_CELLS
    return _finish(document, _rasterised(obstacles, cell, bounds), cell, (0.0, 0.0), robot_model, start, goal,
                   max_vertices)


def _rasterised(obstacles: list[dict], cell: float, bounds: list[float]) -> np.ndarray:
    """The cells (row 0 at the bottom) that obstacles touch or nearly touch (drawn with their outlines)."""
    nx, ny = max(1, math.ceil(bounds[2] / cell)), max(1, math.ceil(bounds[3] / cell))
    image = Image.new("1", (nx, ny), 0)
    draw = ImageDraw.Draw(image)
    for obstacle in obstacles:
        draw.polygon([(x / cell, y / cell) for x, y in obstacle["polygon"]], fill=1, outline=1)
    return np.asarray(image, dtype=bool)
