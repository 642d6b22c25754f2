"""Figures like the paper's: paths over the map (figures 8 and 10) and θ-layers (figure 5B).

Presentation only (matplotlib, Agg backend): everything drawn comes from an
environment, a C-space and result documents made elsewhere.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon as PatchPolygon  # noqa: E402

from .core.environment import Environment, PolygonRobot  # noqa: E402
from .core.geometry import clean_ring  # noqa: E402
from .core.geometry import body_at, place, raw_footprint  # noqa: E402

COLOURS = {
    "wrn": "#9e9e9e", "wpn": "#795548", "astar_c": "#1f77b4", "astar_rr": "#d62728",
    "tcmr": "#2ca02c", "tclv": "#9467bd", "rg": "#ff7f0e",
}


def _axes(env: Environment, title: str):
    x0, y0, x1, y1 = env.bounds
    width = 8.0
    fig, ax = plt.subplots(figsize=(width, width * (y1 - y0) / (x1 - x0) + 0.6), dpi=110)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.add_patch(PatchPolygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], closed=True, fill=False, lw=1.5, ec="black"))
    for obstacle in env.obstacles:
        ax.add_patch(PatchPolygon(clean_ring(obstacle.polygon), closed=True, fc="#37474f", ec="black", lw=0.6))
    return fig, ax


def _outline(ax, env: Environment, configuration, colour, lw=0.9, alpha=1.0, with_margin=True):
    shape = body_at(env.robot, configuration, epsilon=0.0) if with_margin else place(raw_footprint(env.robot), configuration)
    if shape.geom_type == "Point":
        ax.plot([shape.x], [shape.y], "o", color=colour, ms=3, alpha=alpha)
        return
    xs, ys = shape.exterior.xy
    ax.plot(xs, ys, color=colour, lw=lw, alpha=alpha)


def plot_paths(env: Environment, document: dict, path: str | Path) -> Path:
    """The map with each planner's path, footprints at every reconfiguration point."""
    fig, ax = _axes(env, f"{env.name}: {document['grid']['shape'][2]}x{document['grid']['shape'][1]} cells, "
                         f"{document['grid']['theta_steps']} θ-layers")
    handles = []
    for index, result in enumerate(document["results"]):
        if not result["found"]:
            continue
        colour = COLOURS.get(result["planner"], f"C{index % 10}")
        xs = [q[0] for q in result["path"]]
        ys = [q[1] for q in result["path"]]
        # later planners drawn thinner on top, so that paths sharing cells stay visible
        line, = ax.plot(xs, ys, color=colour, lw=max(3.2 - 0.35 * index, 0.8), alpha=0.9,
                        label=f"{result['planner']}: {result['metrics']['reconfigurations']} reconf., "
                              f"length {result['metrics']['length']:.1f}" + ("" if result.get("verified") else " (UNVERIFIED)"))
        handles.append(line)
        for segment in result["segments"][1:]:
            _outline(ax, env, segment["start"], colour, lw=0.7, alpha=0.8, with_margin=False)
    if document["results"]:
        first = document["results"][0]
        _outline(ax, env, first["start"], "#00c853", lw=1.6)
        _outline(ax, env, first["goal"], "#d50000", lw=1.6)
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=2, fontsize=7, frameon=False)
    return _save(fig, path)


def plot_layer(env: Environment, space, layer: int, path: str | Path) -> Path:
    """One θ-layer of the C-space (blocked cells dark), with the footprint at that angle."""
    grid = space.grid
    theta = grid.theta_of(layer)
    fig, ax = _axes(env, f"{env.name}: θ-layer {layer} ({theta:g}°), {space.mode} C-space, "
                         f"free {100 * space.free_fraction()[layer]:.1f} %")
    x0, y0 = grid.bounds[0], grid.bounds[1]
    ax.imshow(space.occupancy[layer], origin="lower", cmap="Reds", alpha=0.45, interpolation="nearest",
              extent=(x0, x0 + grid.nx * grid.resolution, y0, y0 + grid.ny * grid.resolution), zorder=0)
    if isinstance(env.robot, PolygonRobot):
        cx, cy = (env.bounds[0] + env.bounds[2]) / 2, env.bounds[3] - 0.12 * (env.bounds[3] - env.bounds[1])
        _outline(ax, env, (cx, cy, theta), "#1565c0", lw=1.4)
        _outline(ax, env, (cx, cy, theta), "#1565c0", lw=0.8, with_margin=False)
        ax.annotate("footprint at θ", (cx, cy), fontsize=7, color="#1565c0", ha="center", va="center")
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path

