"""What the figures of ``planlab plan --png``, ``planlab cspace`` and ``make figures`` show.

Documents are written by hand (no planning), so each test names the situation it
draws: coinciding paths, many reconfigurations, a wide map, a point robot, paths off
the voxel centres with ``"connect"`` segments, a planner without a path.
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.legend import Legend

from planlab.core.cspace import build
from planlab.core.environment import parse_environment
from planlab.core.grid import make_grid
from planlab.figures import (
    LEGEND_FONT_PT, MAX_FOOTPRINTS_PER_PATH, PATH_LINE_PT, coincident_groups, footprint_indices, grid_caption,
    layer_figure, offset_polyline, paths_figure, plural, reconfiguration_points, save,
)

BOX = {"kind": "polygon", "footprint": [[-2, -1], [2, -1], [2, 1], [-2, 1]], "margin": 0.5}


def box_env(bounds=(0, 0, 60, 40), obstacles=()):
    return parse_environment({"name": "test-map", "bounds": list(bounds), "robot": BOX,
                              "obstacles": [{"polygon": p} for p in obstacles],
                              "start": [5, 5, 0], "goal": [bounds[2] - 5, bounds[3] - 5, 0]})


def result(planner, path, directions=None, found=True, start=None, goal=None):
    """A result entry for ``path``; its segments are its straight runs (or ``directions``, one per move)."""
    path = [list(map(float, q)) for q in path]
    if directions is None:
        directions = [_direction(a, b) for a, b in zip(path, path[1:])]
    segments = []
    for a, b, d in zip(path, path[1:], directions):
        if segments and segments[-1]["direction"] == d and d != "connect":
            segments[-1].update(end=b, moves=segments[-1]["moves"] + 1)
        else:
            segments.append({"direction": d, "moves": 1, "start": a, "end": b})
    return {"planner": planner, "found": found, "reason": None if found else "start and goal apart",
            "path": path if found else [], "segments": segments if found else [],
            "metrics": {"reconfigurations": max(len(segments) - 1, 0), "length": 0.0},
            "verified": True if found else None, "query": 0,
            "start": start or (path[0] if path else [5.0, 5.0, 0.0]), "goal": goal or (path[-1] if path else [55.0, 35.0, 0.0])}


def _direction(a, b):
    for axis, name in ((0, "x"), (1, "y"), (2, "theta")):
        if b[axis] != a[axis]:
            return ("+" if b[axis] > a[axis] else "-") + name
    raise ValueError("repeated configuration")


def document(results, shape=(8, 40, 60), resolution=1.0):
    return {"environment": "test-map", "grid": {"resolution": resolution, "theta_steps": shape[0], "shape": list(shape)},
            "results": results}


def straight(y, x0=5, x1=55):
    return [(x, y, 0) for x in range(x0, x1 + 1)]


def staircase(steps, x0=5, y0=5):
    """``steps`` unit steps alternating +x and +y: ``2 * steps - 1`` reconfigurations."""
    path, (x, y) = [(x0, y0, 0)], (x0, y0)
    for _ in range(steps):
        x += 1
        path.append((x, y, 0))
        y += 1
        path.append((x, y, 0))
    return path


def legend_of(fig) -> Legend:
    (legend,) = fig.legends
    return legend


def labels_of(fig) -> list[str]:
    return [t.get_text() for t in legend_of(fig).get_texts()]


def lines_with(fig, prefix):
    return [line for ax in fig.axes for line in ax.lines if (line.get_gid() or "").startswith(prefix)]


# --------------------------------------------------------------------------- coinciding paths


def test_coincident_groups_compare_rounded_configurations():
    a = result("astar_rr", straight(20))
    noisy = result("tcmr", [(x + 1e-9, y - 1e-9, th + 360) for x, y, th in straight(20)])
    other = result("wpn", straight(21))
    missing = result("tclv", [], found=False)
    assert coincident_groups([a, noisy, other, missing, dict(a, planner="rg")]) == [None, 0, None, None, 0]


def test_identical_paths_say_so_in_the_legend_and_lie_side_by_side():
    env = box_env()
    fig = paths_figure(env, document([result("astar_rr", straight(20)), result("tcmr", straight(20)),
                                      result("rg", straight(20))]))
    labels = labels_of(fig)
    assert any(label.startswith("tcmr = astar_rr:") for label in labels), labels
    assert any(label.startswith("rg = astar_rr:") for label in labels), labels
    assert not any(label.startswith("astar_rr =") for label in labels), labels

    fig.draw_without_rendering()
    ax = fig.axes[0]
    units_per_point = (ax.get_xlim()[1] - ax.get_xlim()[0]) / (ax.get_window_extent().width * 72 / fig.dpi)
    heights = sorted(float(np.mean(line.get_ydata())) for line in lines_with(fig, "path:"))
    assert len(heights) == 3
    # each horizontal line is at least a line width away from its neighbour: none hides another
    assert min(np.diff(heights)) >= PATH_LINE_PT * units_per_point * 0.99, heights


def test_offset_keeps_each_run_parallel_to_the_planned_one():
    # one point per lattice move, and an inner corner nearer than the offset to those points
    path = [(x, 10.0) for x in np.arange(0, 5.5, 0.5)] + [(5.0, y) for y in np.arange(9.5, 4.5, -0.5)]
    shifted = offset_polyline(path, -1.0)
    runs = np.diff(shifted, axis=0)
    assert np.all(runs[:, 0] >= 0) and np.all(runs[:, 1] <= 0), shifted  # never folds back
    assert np.allclose(shifted, [(0, 9), (4, 9), (4, 5)])


def test_a_planner_without_a_path_is_listed_as_no_path():
    fig = paths_figure(box_env(), document([result("rg", straight(20)), result("tclv", [], found=False)]))
    assert "tclv: no path" in labels_of(fig)


# --------------------------------------------------------------------------- footprints


@pytest.mark.parametrize("count", [0, 1, 7, 8, 9, 40, 81, 133, 1000])
def test_footprint_indices_are_bounded_and_spread(count):
    indices = footprint_indices(count)
    assert len(indices) <= MAX_FOOTPRINTS_PER_PATH
    assert indices == sorted(set(indices)) and all(0 <= i < count for i in indices)
    if count <= MAX_FOOTPRINTS_PER_PATH:
        assert indices == list(range(count))
    else:
        assert len(set(np.diff(indices))) == 1 and indices[-1] >= count - np.diff(indices)[0]


def test_a_winding_path_draws_few_footprints_and_says_which():
    winding = result("wrn", staircase(20))  # 39 reconfigurations
    few = result("rg", [(5, 5, 0), (30, 5, 0), (30, 30, 0)])  # 1
    fig = paths_figure(box_env(), document([winding, few]))
    assert 0 < len(lines_with(fig, "footprint:0")) <= MAX_FOOTPRINTS_PER_PATH
    assert len(lines_with(fig, "footprint:1")) == 1
    labels = labels_of(fig)
    assert any(label.startswith("wrn:") and "every 5th" in label for label in labels), labels
    assert any(f"≤ {MAX_FOOTPRINTS_PER_PATH} per path" in label for label in labels), labels


def test_paths_off_the_voxel_centres_with_connect_segments():
    start, goal = [5.3, 4.8, 0.0], [30.2, 29.7, 90.0]
    path = [start, [5.5, 5.5, 0.0], [30.5, 5.5, 0.0], [30.5, 29.5, 0.0], [30.5, 29.5, 90.0], goal]
    entry = result("rg", path, directions=["connect", "+x", "+y", "+theta", "connect"], start=start, goal=goal)
    points = reconfiguration_points(entry["segments"])
    assert points == [[30.5, 5.5, 0.0], [30.5, 29.5, 0.0]]  # the joints with "connect" are start and goal
    fig = paths_figure(box_env(), document([entry]))
    (line,) = lines_with(fig, "path:0")
    drawn = np.column_stack([line.get_xdata(), line.get_ydata()])
    assert np.allclose(drawn[0], start[:2]) and np.allclose(drawn[-1], goal[:2])
    assert len(lines_with(fig, "footprint:0")) == 2


# --------------------------------------------------------------------------- legend and title


def test_legend_is_readable_and_explains_start_and_goal():
    fig = paths_figure(box_env(), document([result("rg", straight(20))]))
    legend = legend_of(fig)
    assert all(text.get_fontsize() >= 9 for text in legend.get_texts())
    assert LEGEND_FONT_PT >= 9
    labels = labels_of(fig)
    assert any(label.startswith("start") for label in labels) and any(label.startswith("goal") for label in labels)
    assert any(label.startswith("footprint at a reconfiguration") for label in labels), labels
    assert lines_with(fig, "start") and lines_with(fig, "goal")


@pytest.mark.parametrize("bounds", [(0, 0, 300, 40), (0, 0, 60, 40), (0, 0, 40, 120)])
def test_title_and_legend_are_inside_the_saved_image(tmp_path, bounds):
    env = box_env(bounds)
    x1, y1 = bounds[2], bounds[3]
    fig = paths_figure(env, document([result(p, [(5, 5, 0), (x1 - 5, 5, 0), (x1 - 5, y1 - 5, 0)])
                                      for p in ("wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg")],
                                     shape=(8, y1, x1)))
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    page = fig.bbox  # the figure itself, before any cropping
    for artist in (fig.axes[0].title, legend_of(fig)):
        box = artist.get_window_extent(renderer)
        assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0 and box.y1 <= page.y1, (artist, box, page)
    legend_box = legend_of(fig).get_window_extent(renderer)
    assert not fig.axes[0].title.get_window_extent(renderer).overlaps(legend_box)
    assert not fig.axes[0].get_tightbbox(renderer).overlaps(legend_box)  # the legend covers neither map nor ticks
    png = save(fig, tmp_path / "wide.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------- point robots and layers


def test_grid_caption_pluralises_and_has_no_layers_for_one():
    assert grid_caption([1, 21, 21], 0.5, "m") == "21x21 cells of 0.5 m"
    assert grid_caption([72, 200, 100]) == "100x200 cells, 72 θ-layers"
    assert grid_caption([2, 3, 3]).endswith("2 θ-layers") and plural(1, "θ-layer") == "1 θ-layer"


def test_point_robot_figures_have_no_theta_layers():
    env = parse_environment({"name": "point-map", "bounds": [0, 0, 10, 10], "robot": {"kind": "point"},
                             "obstacles": [{"polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}],
                             "start": [1, 1, 0], "goal": [9, 9, 0]})
    planar = result("rg", [(1, 1), (9, 1), (9, 9)])  # a point's configurations may come without θ
    fig = paths_figure(env, document([result("wpn", [(1, 1, 0), (9, 1, 0), (9, 9, 0)]), planar], shape=(1, 20, 20),
                                     resolution=0.5))
    assert "rg = wpn: 1 reconf., 0.0 m" in labels_of(fig)
    title = fig.axes[0].get_title()
    assert "θ" not in title and "layer" not in title, title
    assert not any("θ" in label for label in labels_of(fig))
    layer = layer_figure(env, build(env, make_grid(env, 0.5)), 0)
    title = layer.axes[0].get_title()
    assert "θ" not in title and "layer" not in title, title


def test_layer_figure_has_a_key_and_puts_the_footprint_in_free_space():
    # a wall across the top middle, where the old label sat
    env = box_env((0, 0, 60, 40), [[[10, 28], [50, 28], [50, 36], [10, 36]]])
    space = build(env, make_grid(env, 1.0, 8))
    fig = layer_figure(env, space, 2)
    labels = labels_of(fig)
    for word in ("obstacle", "blocked", "free", "robot at θ = 90°"):
        assert any(label.startswith(word) for label in labels), (word, labels)
    assert "θ-layer 2 of 8 (θ = 90°)" in fig.axes[0].get_title()
    (centre,) = lines_with(fig, "footprint-centre")
    k, j, i = space.grid.voxel_of((centre.get_xdata()[0], centre.get_ydata()[0], 90.0))
    assert k == 2 and not space.occupancy[k, j, i]
    assert not any(t.get_text() for t in fig.axes[0].texts)  # no label over the map
