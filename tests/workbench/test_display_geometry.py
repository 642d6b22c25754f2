"""Display geometry of the workbench: triangulation, outlines, layer quads, click rays."""

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from planlab_workbench import _geometry as geo

L_SHAPE = [[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]]


@pytest.mark.parametrize("ring", [L_SHAPE, L_SHAPE[::-1], [[0, 0], [2, 0], [1, 2]]])
def test_triangulation_covers_the_polygon_exactly(ring):
    vertices, faces = geo.triangulate(ring, z=0.01)
    triangles = [Polygon(vertices[face, :2]) for face in faces]
    assert np.allclose(vertices[:, 2], 0.01)
    assert sum(t.area for t in triangles) == pytest.approx(Polygon(ring).area)
    assert shapely.union_all(triangles).symmetric_difference(Polygon(ring)).area < 1e-9


def test_merged_meshes_keep_every_face_on_its_own_vertices():
    a, b = geo.triangulate(L_SHAPE), geo.triangulate([[10, 10], [12, 10], [12, 12]])
    vertices, faces = geo.merge_meshes([a, b])
    assert len(vertices) == len(a[0]) + len(b[0])
    assert faces.max() == len(vertices) - 1
    assert sorted(map(tuple, vertices[faces[-1]][:, :2].tolist())) == [(10, 10), (12, 10), (12, 12)]
    assert len(faces) == len(a[1]) + len(b[1])


def test_ring_segments_close_the_ring_and_open_polylines_do_not():
    closed = geo.ring_segments([[0, 0], [1, 0], [1, 1]], z=0.5)
    assert closed.shape == (3, 2, 3)
    assert np.allclose(closed[-1, 1, :2], [0, 0])
    assert geo.ring_segments([[0, 0], [1, 0], [1, 1]], z=0.5, closed=False).shape == (2, 2, 3)


def test_expanded_footprint_grows_by_the_margin_and_rotates_about_the_reference_point():
    robot = {"kind": "polygon", "footprint": [[-2, -1], [2, -1], [2, 1], [-2, 1]], "margin": 0.5}
    outline = geo.expanded_footprint(robot)
    assert outline[:, 0].max() == pytest.approx(2.5) and outline[:, 1].max() == pytest.approx(1.5)
    turned = geo.place(outline, 10, 20, 90)
    assert turned[:, 0].max() - 10 == pytest.approx(1.5) and turned[:, 1].max() - 20 == pytest.approx(2.5)


def test_ground_point_of_a_click_ray():
    assert geo.ground_point((1, 2, 10), (0.1, -0.2, -1)) == pytest.approx((2, 0))
    assert geo.ground_point((0, 0, 10), (1, 0, 0)) is None
    assert geo.ground_point((0, 0, 10), (0, 0, 1)) is None


def test_obstacle_at_picks_the_topmost_containing_polygon():
    obstacles = [{"polygon": [[0, 0], [10, 0], [10, 10], [0, 10]]}, {"polygon": [[2, 2], [4, 2], [4, 4], [2, 4]]}]
    assert geo.obstacle_at(obstacles, 3, 3) == 1
    assert geo.obstacle_at(obstacles, 8, 8) == 0
    assert geo.obstacle_at(obstacles, 20, 20) is None


def test_layer_runs_become_quads_over_exactly_the_blocked_cells():
    layer = {"rows": [[[0, 2]], [], [[1, 1], [3, 2]]], "bounds": [10, 20, 15, 23], "resolution": 1.0}
    runs = geo.layer_runs(layer)
    assert runs.tolist() == [[0, 0, 2], [2, 1, 1], [2, 3, 2]]
    centres, scales = geo.run_quads(runs, layer["bounds"], 1.0, z=0.0)
    assert centres[:, :2].tolist() == [[11.0, 20.5], [11.5, 22.5], [14.0, 22.5]]
    assert scales[:, 0].tolist() == [2.0, 1.0, 2.0]
    assert geo.layer_runs({"rows": [[], []]}).shape == (0, 3)


def test_wavefront_image_rows_are_grid_rows_and_unreachable_is_clear():
    # The goal near the top of the map (row j=2 of 3, the largest y): viser's image plane draws the image's
    # first row at the smallest y, so the image's row j must be grid row j for the zero to land on the goal.
    values = [[6, 5, 4], [-1, 2, 3], [2, 0, 1]]
    image = geo.wavefront_image(values)
    assert image.shape == (3, 3, 4)
    assert tuple(image[2, 1, :3]) == geo.WAVEFRONT_RAMP[0] and image[2, 1, 3] > 0  # the goal's cell: the zero colour
    assert tuple(image[0, 0, :3]) == geo.WAVEFRONT_RAMP[2]                         # the farthest cell
    assert image[1, 0, 3] == 0 and (image[..., 3] > 0).sum() == 8                  # only the unreachable cell is clear
    assert tuple(image[0, 1, :3]) != tuple(image[2, 1, :3])


def test_three_d_path_skips_the_seam_at_360_degrees():
    path = [[0, 0, 350], [0, 0, 355], [0, 0, 0], [1, 0, 0]]
    segments = geo.path_segments_3d(path, height_per_degree=0.1)
    assert len(segments) == 2
    assert segments[0, 0, 2] == pytest.approx(35.0)


def test_reconfiguration_points_and_interpolation():
    result = {"segments": [{"start": [0, 0, 0], "end": [5, 0, 0]}, {"start": [5, 0, 0], "end": [5, 5, 0]}],
              "path": [[0, 0, 0], [5, 0, 0], [5, 5, 0]]}
    assert geo.reconfiguration_points(result) == [[0, 0, 0], [5, 0, 0], [5, 5, 0]]
    assert geo.interpolate(result["path"], 0.25) == pytest.approx((2.5, 0, 0))
    assert geo.interpolate([[0, 0, 350], [0, 0, 10]], 0.5)[2] == pytest.approx(360.0)


def test_thumbnail_draws_obstacles_dark():
    env = {"bounds": [0, 0, 10, 5], "obstacles": [{"polygon": [[4, 1], [6, 1], [6, 4], [4, 4]]}],
           "start": [1, 1, 0], "goal": [9, 4, 0]}
    image = geo.thumbnail(env, size=64)
    assert image.shape[1] > image.shape[0]
    h, w = image.shape[:2]
    assert image[h // 2, w // 2].max() < 100  # centre lies in the obstacle
    assert image[h // 2, 8].min() > 200       # free space is light


def test_a_layer_image_colours_exactly_the_blocked_cells_row_by_row():
    layer = {"rows": [[[1, 2]], [], [[0, 1]]]}
    image = geo.layer_image(geo.layer_runs(layer), (3, 4), (200, 10, 10))
    assert image.shape == (3, 4, 4)
    assert (image[..., 3] > 0).tolist() == [[False, True, True, False], [False] * 4, [True, False, False, False]]
