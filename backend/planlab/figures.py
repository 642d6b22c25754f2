"""Figures like the paper's: paths over the map (figures 8 and 10) and θ-layers (figure 5B).

Presentation only (matplotlib, Agg backend): everything drawn comes from an
environment, a C-space and result documents made elsewhere.  ``paths_figure`` and
``layer_figure`` return the matplotlib Figure (for notebooks and tests);
``plot_paths`` and ``plot_layer`` save it.  Paths are drawn as given: they need not
lie on voxel centres, and segments whose direction is ``"connect"`` (the short moves
from an exact start or goal onto the lattice) are not reconfigurations.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.patches import Polygon as PatchPolygon  # noqa: E402

from .core.environment import Environment, PolygonRobot  # noqa: E402
from .core.geometry import clean_ring  # noqa: E402
from .core.geometry import body_at, place, raw_footprint  # noqa: E402

COLOURS = {
    "wrn": "#9e9e9e", "wpn": "#795548", "astar_c": "#1f77b4", "astar_rr": "#d62728",
    "tcmr": "#2ca02c", "tclv": "#9467bd", "rg": "#ff7f0e",
}
OBSTACLE_COLOUR = "#37474f"
START_COLOUR = "#00c853"
GOAL_COLOUR = "#d50000"
FOOTPRINT_KEY_COLOUR = "#616161"
LAYER_FOOTPRINT_COLOUR = "#1565c0"
FREE_COLOUR = "#ffffff"
BLOCKED_COLOUR = "#e8a09a"

DPI = 110
FIGURE_WIDTH_IN = 8.0
TITLE_FONT_PT = 11
LEGEND_FONT_PT = 10
TITLE_WRAP_CHARS = 90
LEGEND_COLUMNS = 2
PATH_LINE_PT = 1.8
# centre-to-centre distance of paths drawn side by side: a little more than a line, so none hides another
LANE_SPACING_PT = 2.2
MAX_FOOTPRINTS_PER_PATH = 8
# paths are "the same" when their configurations agree to this many decimals
SAME_PATH_DECIMALS = 6
CONNECT = "connect"


# --------------------------------------------------------------------------- pure helpers


def grid_caption(shape, resolution: float | None = None, units: str = "") -> str:
    """``"200x200 cells of 0.5 m, 72 θ-layers"``; no θ wording for a single layer (point robots).

    >>> grid_caption([72, 200, 100]), grid_caption([1, 21, 21], 0.5, "m")
    ('100x200 cells, 72 θ-layers', '21x21 cells of 0.5 m')
    """
    nt, ny, nx = shape
    cells = f"{nx}x{ny} cells" + (f" of {resolution:g} {units}".rstrip() if resolution is not None else "")
    return cells if nt == 1 else f"{cells}, {plural(nt, 'θ-layer')}"


def plural(count: int, word: str) -> str:
    """``"1 θ-layer"``, ``"3 θ-layers"``."""
    return f"{count} {word}" if count == 1 else f"{count} {word}s"


def ordinal(n: int) -> str:
    """``1st, 2nd, 3rd, 4th, 11th, 12th, 21st``."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def footprint_stride(count: int, limit: int = MAX_FOOTPRINTS_PER_PATH) -> int:
    """Draw a footprint at every k-th of ``count`` reconfigurations so that at most ``limit`` (≥ 1) are drawn."""
    return max(1, math.ceil(count / limit))


def footprint_indices(count: int, limit: int = MAX_FOOTPRINTS_PER_PATH) -> list[int]:
    """Indices (0-based) of the reconfigurations that get a footprint: all of them up to
    ``limit``, else every k-th (the k-th, 2k-th, ...), never more than ``limit``.

    >>> footprint_indices(5), footprint_indices(20, 8)
    ([0, 1, 2, 3, 4], [2, 5, 8, 11, 14, 17])
    """
    stride = footprint_stride(count, limit)
    return list(range(stride - 1, count, stride))


def reconfiguration_points(segments: list[dict]) -> list:
    """Configurations where a path changes direction: the joints between two lattice
    segments (a joint with a ``"connect"`` segment is the start or goal, drawn anyway)."""
    return [after["start"] for before, after in zip(segments, segments[1:])
            if before["direction"] != CONNECT and after["direction"] != CONNECT]


def pose(configuration) -> tuple[float, float, float]:
    """``(x, y, theta_deg)`` of a configuration written ``[x, y, theta]`` or ``[x, y]`` (θ 0)."""
    x, y, *theta = configuration
    return (float(x), float(y), float(theta[0]) if theta else 0.0)


def _path_key(path) -> tuple:
    return tuple((round(x, SAME_PATH_DECIMALS), round(y, SAME_PATH_DECIMALS),
                  round(theta % 360.0, SAME_PATH_DECIMALS) % 360.0) for x, y, theta in map(pose, path))


def coincident_groups(results: list[dict]) -> list[int | None]:
    """For each result, the index of the first earlier found result with the same path
    (same list of configurations, rounded), else None.

    >>> a = {"found": True, "path": [[0, 0, 0], [1, 0, 0]]}
    >>> coincident_groups([a, {"found": False, "path": []}, dict(a), {"found": True, "path": [[0, 0, 0]]}])
    [None, None, 0, None]
    """
    first_with: dict[tuple, int] = {}
    same_as: list[int | None] = []
    for index, result in enumerate(results):
        if not result["found"] or not result["path"]:
            same_as.append(None)
            continue
        key = _path_key(result["path"])
        same_as.append(first_with.get(key))
        first_with.setdefault(key, index)
    return same_as


def lane_offsets(turns: list[int], same_as: list[int | None]) -> list[int]:
    """Lane of each path (in lane spacings; 0 = as planned), given its number of turns and
    :func:`coincident_groups`.  Identical paths take adjacent lanes.  The most winding
    path starts in the middle, because a staircase of short steps cannot be offset by
    more than a step without folding; the other groups, largest first, go to the side
    that is narrower so far; then the bundle is re-centred (to a whole lane).
    """
    groups: dict[int, list[int]] = {}
    for index, earlier in enumerate(same_as):
        groups.setdefault(index if earlier is None else earlier, []).append(index)
    if not groups:
        return []
    middle = max(groups, key=lambda g: (turns[g], -g))
    lanes = [0] * len(turns)
    left, right = -1, len(groups[middle])
    for lane, index in enumerate(groups[middle]):
        lanes[index] = lane
    for first in sorted((g for g in groups if g != middle), key=lambda g: (-len(groups[g]), g)):
        members = groups[first]
        if right <= -left:
            begin, right = right, right + len(members)
        else:
            begin, left = left - len(members) + 1, left - len(members)
        for lane, index in enumerate(members, start=begin):
            lanes[index] = lane
    shift = round(sum(lanes) / len(lanes))
    return [lane - shift for lane in lanes]


def offset_polyline(points, distance: float) -> np.ndarray:
    """The polyline ``points`` (n x 2) moved sideways by ``distance`` (to the left of its
    direction of travel), with mitred corners; a sharp turn or a reversal gets a bevel.
    Repeated points (rotations in place) and points inside straight runs are dropped.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return pts
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(pts, axis=0)) > 1e-12, axis=1)
    pts = pts[keep]
    if len(pts) < 2 or distance == 0.0:
        return pts.copy()
    direction = np.diff(pts, axis=0)
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    # only corners: a point in the middle of a straight run, offset on its own, would
    # land behind the mitre of a nearby inner corner and fold the line
    corner = np.ones(len(pts), dtype=bool)
    corner[1:-1] = np.einsum("ij,ij->i", direction[:-1], direction[1:]) < 1.0 - 1e-9
    pts = pts[corner]
    direction = np.diff(pts, axis=0)
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    normal = np.column_stack([-direction[:, 1], direction[:, 0]])
    out = [pts[0] + distance * normal[0]]
    for k in range(1, len(pts) - 1):
        n1, n2 = normal[k - 1], normal[k]
        cos_turn = float(n1 @ n2)
        if cos_turn > -0.5:  # turns up to 120°: one mitred corner
            out.append(pts[k] + distance * (n1 + n2) / (1.0 + cos_turn))
        else:
            out.extend([pts[k] + distance * n1, pts[k] + distance * n2])
    out.append(pts[-1] + distance * normal[-1])
    return np.array(out)


def clearest_free_cell(blocked: np.ndarray) -> tuple[int, int] | None:
    """``(j, i)`` of a free cell farthest (in 4-neighbour steps) from any blocked cell or
    the grid's edge; None when every cell is blocked."""
    free = ~np.asarray(blocked, dtype=bool)
    if not free.any():
        return None
    while True:
        inner = free.copy()
        inner[0, :] = inner[-1, :] = inner[:, 0] = inner[:, -1] = False
        inner[1:, :] &= free[:-1, :]
        inner[:-1, :] &= free[1:, :]
        inner[:, 1:] &= free[:, :-1]
        inner[:, :-1] &= free[:, 1:]
        if not inner.any():
            break
        free = inner
    js, is_ = np.nonzero(free)
    middle = len(js) // 2
    return int(js[middle]), int(is_[middle])


# --------------------------------------------------------------------------- drawing


def _map_figure(env: Environment, title: str, legend_rows: int):
    x0, y0, x1, y1 = env.bounds
    map_height = (FIGURE_WIDTH_IN - 0.8) * (y1 - y0) / (x1 - x0)
    title = textwrap.fill(title, TITLE_WRAP_CHARS)
    title_lines = title.count("\n") + 1
    height = map_height + 0.6 + 0.25 * title_lines + 0.25 * legend_rows
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, height), dpi=DPI, layout="constrained")
    ax = fig.add_subplot()
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=TITLE_FONT_PT)
    ax.add_patch(PatchPolygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], closed=True, fill=False, lw=1.5, ec="black"))
    for obstacle in env.obstacles:
        ax.add_patch(PatchPolygon(clean_ring(obstacle.polygon), closed=True, fc=OBSTACLE_COLOUR, ec="black", lw=0.6))
    return fig, ax


def _outline(ax, env: Environment, configuration, colour, lw=0.9, alpha=1.0, with_margin=True, gid=None):
    configuration = pose(configuration)
    shape = body_at(env.robot, configuration, epsilon=0.0) if with_margin else place(raw_footprint(env.robot), configuration)
    if shape.geom_type == "Point":
        return None
    xs, ys = shape.exterior.xy
    return ax.plot(xs, ys, color=colour, lw=lw, alpha=alpha, zorder=3, gid=gid)[0]


def _legend(fig, handles, labels):
    rows = math.ceil(len(handles) / LEGEND_COLUMNS)
    # row-major order: matplotlib fills legend columns first
    order = [r * LEGEND_COLUMNS + c for c in range(LEGEND_COLUMNS) for r in range(rows) if r * LEGEND_COLUMNS + c < len(handles)]
    return fig.legend([handles[i] for i in order], [labels[i] for i in order], loc="outside lower center",
                      ncol=LEGEND_COLUMNS, fontsize=LEGEND_FONT_PT, frameon=False, handlelength=2.4)


def _units_per_point(fig, ax) -> float:
    """World units per typographic point once the layout is done (equal aspect: x = y)."""
    fig.draw_without_rendering()
    x0, x1 = ax.get_xlim()
    return (x1 - x0) / (ax.get_window_extent().width * 72.0 / fig.dpi)


def _path_label(result: dict, same_as: str | None, stride: int, multi_query: bool, units: str) -> str:
    name = result["planner"] + (f" (query {result.get('query', 0)})" if multi_query else "")
    if not result["found"]:
        return f"{name}: no path"
    metrics = result["metrics"]
    label = f"{name}{' = ' + same_as if same_as else ''}: {metrics['reconfigurations']} reconf., {metrics['length']:.1f} {units}"
    if stride > 1:
        label += f", footprint at every {ordinal(stride)}"
    if not result.get("verified"):
        label += " (UNVERIFIED)"
    return label


def paths_figure(env: Environment, document: dict) -> Figure:
    """The map with each planner's path and the footprint at its reconfiguration points
    (at most ``MAX_FOOTPRINTS_PER_PATH`` per path).  Paths drawn over each other are
    set side by side, and a path identical to an earlier one says ``= that planner``."""
    results = document["results"]
    polygon_robot = isinstance(env.robot, PolygonRobot)
    queries = {(pose(r["start"]), pose(r["goal"])) for r in results}
    multi_query = len({r.get("query", 0) for r in results}) > 1
    legend_entries = len(results) + 1 + (3 if polygon_robot else 2)
    grid = document["grid"]
    fig, ax = _map_figure(env, f"{env.name}: {grid_caption(grid['shape'], grid['resolution'], env.units)}",
                          math.ceil(legend_entries / LEGEND_COLUMNS))
    same_as = coincident_groups(results)
    found = [index for index, result in enumerate(results) if result["found"] and result["path"]]
    lanes = dict(zip(found, lane_offsets([len(results[i]["segments"]) for i in found],
                                         [found.index(same_as[i]) if same_as[i] is not None else None for i in found])))

    handles, labels, lines = [], [], []
    strided = False
    for index, result in enumerate(results):
        colour = COLOURS.get(result["planner"], f"C{index % 10}")
        stride = 1
        if index in lanes:
            points = np.array([q[:2] for q in result["path"]], dtype=float)
            line, = ax.plot(points[:, 0], points[:, 1], color=colour, lw=PATH_LINE_PT, alpha=0.95,
                            solid_joinstyle="miter", solid_capstyle="butt", zorder=4, gid=f"path:{index}")
            lines.append((line, points, lanes[index]))
            if polygon_robot:
                reconfigurations = reconfiguration_points(result["segments"])
                stride = footprint_stride(len(reconfigurations))
                strided |= stride > 1
                for k in footprint_indices(len(reconfigurations)):
                    _outline(ax, env, reconfigurations[k], colour, lw=0.7, alpha=0.8, with_margin=False,
                             gid=f"footprint:{index}")
            handle = line
        else:
            handle = Line2D([], [], color=colour, lw=PATH_LINE_PT, ls=":")
        earlier = same_as[index]
        handles.append(handle)
        labels.append(_path_label(result, results[earlier]["planner"] if earlier is not None else None, stride, multi_query, env.units))

    if len(handles) % LEGEND_COLUMNS:  # the key starts on a row of its own
        handles.append(Patch(fill=False, ec="none"))
        labels.append("")
    for start, goal in sorted(queries):
        _outline(ax, env, start, START_COLOUR, lw=1.6, gid="start")
        _outline(ax, env, goal, GOAL_COLOUR, lw=1.6, gid="goal")
        ax.plot([start[0]], [start[1]], "o", color=START_COLOUR, ms=6, mec="black", mew=0.6, zorder=6)
        ax.plot([goal[0]], [goal[1]], "X", color=GOAL_COLOUR, ms=7, mec="black", mew=0.6, zorder=6)
    body = "footprint + margin" if polygon_robot or env.robot.margin > 0 else None
    for name, colour, marker in (("start", START_COLOUR, "o"), ("goal", GOAL_COLOUR, "X")):
        centre = Line2D([], [], ls="", marker=marker, color=colour, ms=7, mec="black", mew=0.6)
        if body:
            handles.append((Patch(fill=False, ec=colour, lw=1.6), centre))
            labels.append(f"{name}: {body}, {'●' if marker == 'o' else '✕'} centre")
        else:
            handles.append(centre)
            labels.append(name)
    if polygon_robot:
        handles.append(Patch(fill=False, ec=FOOTPRINT_KEY_COLOUR, lw=0.7))
        labels.append("footprint at a reconfiguration" + (f" (≤ {MAX_FOOTPRINTS_PER_PATH} per path)" if strided else ""))
    _legend(fig, handles, labels)

    if len(lines) > 1:
        units_per_point = _units_per_point(fig, ax)
        for line, points, lane in lines:
            shifted = offset_polyline(points, lane * LANE_SPACING_PT * units_per_point)
            line.set_data(shifted[:, 0], shifted[:, 1])
    return fig


def layer_figure(env: Environment, space, layer: int) -> Figure:
    """One θ-layer of the C-space (configurations in collision shaded), with the robot's
    footprint at that angle drawn in the layer's most open free spot."""
    grid = space.grid
    theta = grid.theta_of(layer)
    free_pct = 100 * space.free_fraction()[layer]
    where = f"θ-layer {layer} of {grid.nt} (θ = {theta:g}°), " if grid.nt > 1 else ""
    polygon_robot = isinstance(env.robot, PolygonRobot)
    fig, ax = _map_figure(env, f"{env.name}: {where}{space.mode} C-space, {free_pct:.1f} % free",
                          legend_rows=math.ceil((4 if polygon_robot else 3) / LEGEND_COLUMNS))
    x0, y0 = grid.bounds[0], grid.bounds[1]
    blocked = space.occupancy[layer]
    ax.imshow(blocked, origin="lower", cmap=ListedColormap([FREE_COLOUR, BLOCKED_COLOUR]), vmin=0, vmax=1,
              interpolation="nearest", extent=(x0, x0 + grid.nx * grid.resolution, y0, y0 + grid.ny * grid.resolution),
              zorder=0)
    at = " at this θ" if grid.nt > 1 else ""
    handles = [Patch(fc=OBSTACLE_COLOUR, ec="black", lw=0.6),
               Patch(fc=BLOCKED_COLOUR, ec="none"),
               Patch(fc=FREE_COLOUR, ec="black", lw=0.6)]
    labels = ["obstacle",
              f"blocked: the robot centred here{at} collides",
              f"free: the robot centred here{at} fits"]
    if polygon_robot:
        cell = clearest_free_cell(blocked)
        cx, cy = (grid.x_of(cell[1]), grid.y_of(cell[0])) if cell else ((env.bounds[0] + env.bounds[2]) / 2,
                                                                       (env.bounds[1] + env.bounds[3]) / 2)
        _outline(ax, env, (cx, cy, theta), LAYER_FOOTPRINT_COLOUR, lw=1.4)
        _outline(ax, env, (cx, cy, theta), LAYER_FOOTPRINT_COLOUR, lw=0.8, with_margin=False)
        ax.plot([cx], [cy], "+", color=LAYER_FOOTPRINT_COLOUR, ms=7, zorder=5, gid="footprint-centre")
        handles.append((Patch(fill=False, ec=LAYER_FOOTPRINT_COLOUR, lw=1.4),
                        Line2D([], [], ls="", marker="+", color=LAYER_FOOTPRINT_COLOUR, ms=7)))
        labels.append(f"robot at θ = {theta:g}° (footprint and margin), + its centre")
    _legend(fig, handles, labels)
    return fig


def plot_paths(env: Environment, document: dict, path: str | Path) -> Path:
    """Save :func:`paths_figure` as a PNG."""
    return save(paths_figure(env, document), path)


def plot_layer(env: Environment, space, layer: int, path: str | Path) -> Path:
    """Save :func:`layer_figure` as a PNG."""
    return save(layer_figure(env, space, layer), path)


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` (cropped to everything drawn, title and legend included) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    return path
