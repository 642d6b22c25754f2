"""Map import: ROS map_server maps and SVG drawings as planlab environments (core.mapimport).

The ROS maps are built in the tests (numpy + Pillow).  Every imported map is checked
against the image it came from, independently of the tracer: the obstacles are
rasterised back at the cell centres and compared with the occupied cells, the union of
the occupied cells (row runs as boxes) must be covered, and nothing may lie more than
half a cell (in x or y) beyond an occupied cell.
"""

from __future__ import annotations

import importlib.util
import io
import math
import re
from pathlib import Path

import numpy as np
import pytest
import shapely
from PIL import Image

from planlab.core.environment import check_configuration, parse_environment
from planlab.core.errors import InvalidInput, TooLarge
from planlab.core.mapimport import (DEFAULT_FREE_THRESH, DEFAULT_OCCUPIED_THRESH, from_ros_map, from_svg,
                                    hole_free_pieces, occupancy_polygons, read_ros_map)

ROOT = Path(__file__).resolve().parents[2]
IMPORTS = ROOT / "environments" / "imports"
OCCUPIED, FREE, UNKNOWN = 0, 254, 205
SVG_HEAD = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">'


# --------------------------------------------------------------------------- helpers


def ros_yaml(resolution=1.0, origin=(0.0, 0.0), extra: str = "", image: str = "map.pgm") -> str:
    return (f"image: {image}\nresolution: {resolution}\norigin: [{origin[0]}, {origin[1]}, 0.0]\n"
            f"negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}")


def pgm_p5(image: np.ndarray) -> bytes:
    height, width = image.shape
    return b"P5\n%d %d\n255\n" % (width, height) + image.astype(np.uint8).tobytes()


def pgm_p2(image: np.ndarray) -> bytes:
    height, width = image.shape
    rows = "\n".join(" ".join(str(v) for v in row) for row in image.astype(int))
    return f"P2\n# a comment\n{width} {height}\n255\n{rows}\n".encode()


def png(image: np.ndarray, mode: str = "L") -> bytes:
    buffer = io.BytesIO()
    picture = Image.fromarray(image.astype(np.uint8), "L")
    picture.convert(mode).save(buffer, format="PNG")
    return buffer.getvalue()


def image_of(occupied_rows_top_first: np.ndarray) -> np.ndarray:
    """A map_server image (row 0 at the top) with OCCUPIED where the mask is set, else FREE."""
    return np.where(occupied_rows_top_first, OCCUPIED, FREE).astype(np.uint8)


def cell_union(occupied: np.ndarray, resolution=1.0, origin=(0.0, 0.0)):
    """The occupied cells (row 0 at the bottom) as one geometry, built from row runs (not the tracer)."""
    boxes = []
    for j, row in enumerate(occupied):
        padded = np.concatenate([[False], row, [False]]).astype(np.int8)
        edges = np.flatnonzero(np.diff(padded))
        for begin, end in zip(edges[0::2], edges[1::2]):
            boxes.append(shapely.box(origin[0] + begin * resolution, origin[1] + j * resolution,
                                     origin[0] + end * resolution, origin[1] + (j + 1) * resolution))
    return shapely.union_all(boxes)


def assert_covers_exactly(env: dict, occupied: np.ndarray, resolution=1.0, origin=(0.0, 0.0)):
    """``occupied``: row 0 at the bottom.  The obstacles cover every occupied cell, no free cell's
    centre, and nothing beyond half a cell of an occupied cell; they are hole-free and disjoint."""
    geometries = [shapely.Polygon(o["polygon"]) for o in env["obstacles"]]
    assert all(g.is_valid and not g.interiors for g in geometries)
    union = shapely.union_all(geometries)
    ny, nx = occupied.shape
    jj, ii = np.mgrid[0:ny, 0:nx]
    centres_x, centres_y = origin[0] + (ii + 0.5) * resolution, origin[1] + (jj + 0.5) * resolution
    inside = shapely.contains_xy(union, centres_x, centres_y)  # strictly inside: a centre on an edge is not
    # a free centre on a diagonal edge is on it only up to the rounding of world coordinates
    on_edge = shapely.dwithin(union.boundary, shapely.points(centres_x, centres_y), 1e-9 * resolution)
    inside &= occupied | ~on_edge
    assert np.array_equal(inside, occupied), np.argwhere(inside != occupied)[:10].tolist()
    tiny = 1e-9 * resolution * resolution
    cells = cell_union(occupied, resolution, origin)
    if occupied.any():
        assert cells.difference(union).area < tiny, "an occupied cell is not covered"
        grown = cells.buffer(0.5 * resolution, join_style="mitre")
        assert union.difference(grown).area < tiny, "an obstacle reaches more than half a cell beyond the cells"
    assert sum(g.area for g in geometries) == pytest.approx(union.area, abs=1e-6 * resolution ** 2)


def import_mask(occupied_bottom_first: np.ndarray, **options) -> dict:
    """Import a mask (row 0 at the bottom) as a ROS map of 1 m cells at the origin."""
    return from_ros_map(ros_yaml(), pgm_p5(image_of(occupied_bottom_first[::-1])), **options)


def svg(body: str, head: str = SVG_HEAD) -> str:
    return f"{head}{body}</svg>"


def refused(call, *args, **kwargs) -> InvalidInput:
    with pytest.raises(InvalidInput) as info:
        call(*args, **kwargs)
    return info.value


def one_polygon(env: dict) -> np.ndarray:
    assert len(env["obstacles"]) == 1, env["obstacles"]
    return np.array(env["obstacles"][0]["polygon"])


# --------------------------------------------------------------------------- ROS: shapes


def test_a_single_block_becomes_its_rectangle_in_world_coordinates():
    occupied = np.zeros((6, 8), bool)
    occupied[2:4, 3:6] = True  # rows 2-3 from the bottom, columns 3-5
    env = from_ros_map(ros_yaml(resolution=0.5), pgm_p5(image_of(occupied[::-1])))
    assert env["bounds"] == [0.0, 0.0, 4.0, 3.0]
    assert env["obstacles"] == [{"id": "obstacle-1", "polygon": [[1.5, 1.0], [3.0, 1.0], [3.0, 2.0], [1.5, 2.0]]}]
    assert env["robot"] == {"kind": "point", "margin": 0.0} and env["units"] == "m" and env["name"] == "map"
    assert "1 traced polygons (0 holes, 4 vertices) -> 1 obstacles (4 vertices)" in env["description"]
    assert parse_environment(env).to_json() == env


def test_an_l_keeps_its_six_corners_and_area():
    occupied = np.zeros((8, 8), bool)
    occupied[1:7, 1:3] = True
    occupied[1:3, 3:7] = True
    env = import_mask(occupied)
    polygon = one_polygon(env)
    assert polygon.tolist() == [[1, 1], [7, 1], [7, 3], [3, 3], [3, 7], [1, 7]]
    assert_covers_exactly(env, occupied)


def ring_mask(size=12, wall=2) -> np.ndarray:
    occupied = np.zeros((size, size), bool)
    occupied[2:size - 2, 2:size - 2] = True
    occupied[2 + wall:size - 2 - wall, 2 + wall:size - 2 - wall] = False
    return occupied


def test_a_ring_is_split_into_hole_free_pieces_and_its_inside_stays_free():
    occupied = ring_mask()
    polygons, stats = occupancy_polygons(occupied)
    assert (stats.components, stats.holes) == (1, 1)
    assert stats.polygons == len(polygons) >= 2
    env = import_mask(occupied)
    assert_covers_exactly(env, occupied)
    model = parse_environment(env)
    # every cell of the inside (4 x 4 cells, x and y in [4, 8]) is free, whole, for a point robot
    for x in np.arange(4.5, 8.0):
        for y in np.arange(4.5, 8.0):
            check_configuration(model, (x, y, 0.0), "probe")
    union = shapely.union_all([shapely.Polygon(o["polygon"]) for o in env["obstacles"]])
    assert union.area == pytest.approx(8 * 8 - 4 * 4)
    assert len(union.interiors) == 1 and shapely.Polygon(union.interiors[0]).area == pytest.approx(16)


def diamond_ring_mask(radius=9, thickness=3) -> np.ndarray:
    """A ring with 45° walls (|x| + |y| between two radii): staircases to simplify, and a hole."""
    size = 2 * radius + 5
    jj, ii = np.mgrid[0:size, 0:size]
    distance = np.abs(ii - size // 2) + np.abs(jj - size // 2)
    return (distance <= radius) & (distance > radius - thickness)


def test_a_diamond_ring_is_simplified_to_diagonals_and_still_covers_exactly():
    occupied = diamond_ring_mask()
    exact, exact_stats = occupancy_polygons(occupied, simplify=False)
    simple, stats = occupancy_polygons(occupied)
    assert stats.holes == 1 and stats.exact_rings == 0
    assert stats.vertices < exact_stats.vertices / 4, (stats, exact_stats)
    env = import_mask(occupied)
    assert_covers_exactly(env, occupied)
    # the inside is one free diamond: its centre is free
    parse_environment({**env, "start": [11.5, 11.5, 0]})


def test_a_45_degree_staircase_becomes_its_diagonal_through_the_free_centres():
    occupied = np.tril(np.ones((10, 10), bool))  # row j (from the bottom), columns i <= j
    env = import_mask(occupied)
    polygon = one_polygon(env)
    assert polygon.tolist() == [[0, 0], [1, 0], [10, 9], [10, 10], [0, 10]]  # the nine steps are one edge
    assert_covers_exactly(env, occupied)
    # the free cells along the stair have their centre on that edge
    edge = shapely.Polygon(polygon).exterior
    assert all(edge.distance(shapely.Point(i + 1.5, i + 0.5)) < 1e-9 for i in range(9))


def test_a_free_cell_between_two_diagonal_walls_is_not_covered_from_both_sides():
    # free cell (2, 2) with occupied W, S (one component) and N, E (another): both could cut its diagonal
    occupied = np.zeros((5, 5), bool)
    for i, j in ((1, 2), (1, 1), (2, 1), (2, 3), (3, 3), (3, 2)):
        occupied[j, i] = True
    env = import_mask(occupied)
    assert_covers_exactly(env, occupied)


def test_a_line_of_cells_meeting_at_corners_becomes_one_band():
    occupied = np.zeros((12, 12), bool)
    for k in range(10):
        occupied[1 + k, 1 + k] = True
    polygons, stats = occupancy_polygons(occupied)
    assert (stats.components, stats.merged, stats.polygons) == (10, 9, 1)
    assert polygons[0].tolist() == [[1, 1], [2, 1], [11, 10], [11, 11], [10, 11], [1, 2]]
    assert_covers_exactly(import_mask(occupied), occupied)
    exact, exact_stats = occupancy_polygons(occupied, simplify=False)
    assert exact_stats.polygons == 10 and exact[0].tolist() == [[1, 1], [2, 1], [2, 2], [1, 2]]


def test_cells_meeting_at_a_corner_that_cannot_be_passed_by_stay_apart():
    # a steep line (two cells per column): no segment within half a cell passes its corners
    occupied = np.zeros((12, 8), bool)
    for k in range(10):
        occupied[1 + k, 1 + k // 2] = True
    polygons, stats = occupancy_polygons(occupied)
    assert (stats.components, stats.merged, stats.polygons) == (5, 0, 5)
    assert_covers_exactly(import_mask(occupied), occupied)
    # two cells touching at one corner are a short band, the free cells' centres on its edges
    occupied = np.zeros((4, 4), bool)
    occupied[1, 1] = occupied[2, 2] = True
    assert [o["polygon"] for o in import_mask(occupied)["obstacles"]] == [[[1, 1], [2, 1], [3, 2], [3, 3], [2, 3], [1, 2]]]
    assert [o["polygon"] for o in import_mask(occupied, simplify=False)["obstacles"]] == [
        [[1, 1], [2, 1], [2, 2], [1, 2]], [[2, 2], [3, 2], [3, 3], [2, 3]]]


def test_a_hole_that_touches_the_outline_at_a_corner_is_split_off():
    # a ring of cells whose inside meets the outside at one corner: the outline visits that corner twice
    occupied = ring_mask(size=9, wall=1)
    occupied[2, 2] = False  # the ring's lower-left corner cell: the inside (3, 3) now touches (2, 2) at a corner
    polygons, stats = occupancy_polygons(occupied, simplify=False)
    assert stats.holes == 1
    env = import_mask(occupied)
    assert_covers_exactly(env, occupied)


@pytest.mark.parametrize("seed", range(6))
def test_random_maps_are_covered_exactly(seed):
    rng = np.random.default_rng(seed)
    for _ in range(10):
        shape = rng.integers(4, 30, 2)
        occupied = rng.random(shape) < rng.uniform(0.2, 0.8)
        for simplify in (True, False):
            env = import_mask(occupied, simplify=simplify)
            assert_covers_exactly(env, occupied)


def test_blobs_lose_vertices_and_still_cover_exactly():
    rng = np.random.default_rng(3)
    jj, ii = np.mgrid[0:80, 0:80]
    occupied = np.zeros((80, 80), bool)
    for _ in range(30):
        cx, cy, r = rng.uniform(0, 80), rng.uniform(0, 80), rng.uniform(2, 8)
        occupied |= (ii - cx) ** 2 + (jj - cy) ** 2 <= r * r
    polygons, stats = occupancy_polygons(occupied)
    assert stats.vertices < stats.traced_vertices
    assert stats.polygons == len(polygons) and stats.vertices == sum(len(p) for p in polygons)
    env = import_mask(occupied)
    assert_covers_exactly(env, occupied)


# --------------------------------------------------------------------------- ROS: the format


def block_image() -> np.ndarray:
    image = np.full((4, 5), FREE, np.uint8)
    image[1, 1:4] = OCCUPIED  # image row 1 from the top = map row 2 from the bottom
    return image


def test_image_row_zero_is_the_top_and_origin_shifts_the_map():
    env = from_ros_map(ros_yaml(resolution=0.25, origin=(-3.0, 10.0)), pgm_p5(block_image()))
    assert env["bounds"] == [-3.0, 10.0, -1.75, 11.0]
    assert env["obstacles"][0]["polygon"] == [[-2.75, 10.5], [-2.0, 10.5], [-2.0, 10.75], [-2.75, 10.75]]


def test_p2_p5_and_png_images_give_the_same_map():
    image = block_image()
    imports = [from_ros_map(ros_yaml(), data) for data in
               (pgm_p5(image), pgm_p2(image), png(image), png(image, "RGB"), png(image, "RGBA"))]
    assert all(env == imports[0] for env in imports)
    assert imports[0]["obstacles"][0]["polygon"] == [[1, 2], [4, 2], [4, 3], [1, 3]]


def test_negate_swaps_white_and_black():
    image = block_image()
    plain = from_ros_map(ros_yaml(), pgm_p5(image))
    negated = from_ros_map(ros_yaml().replace("negate: 0", "negate: 1"), pgm_p5(255 - image))
    assert negated["obstacles"] == plain["obstacles"]


def test_thresholds_decide_occupied_free_and_unknown():
    image = np.full((3, 3), FREE, np.uint8)
    image[1, 1] = 128  # occupancy (255 - 128) / 255 = 0.498
    ros = read_ros_map(ros_yaml(), pgm_p5(image))
    assert not ros.occupied.any() and ros.unknown[1, 1] and ros.unknown.sum() == 1
    low = read_ros_map(ros_yaml().replace("occupied_thresh: 0.65", "occupied_thresh: 0.45"), pgm_p5(image))
    assert low.occupied[1, 1] and not low.unknown.any()
    high = read_ros_map(ros_yaml().replace("free_thresh: 0.196", "free_thresh: 0.55").replace("0.65", "0.6"),
                        pgm_p5(image))
    assert not high.occupied.any() and not high.unknown.any()
    # thresholds left out: map_server's customary ones
    bare = read_ros_map("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\n", pgm_p5(image))
    assert np.array_equal(bare.unknown, ros.unknown)
    assert (DEFAULT_OCCUPIED_THRESH, DEFAULT_FREE_THRESH) == (0.65, 0.196)


def test_unknown_cells_are_obstacles_unless_asked_otherwise():
    image = np.full((5, 5), FREE, np.uint8)
    image[2, 2] = UNKNOWN
    assert len(from_ros_map(ros_yaml(), pgm_p5(image))["obstacles"]) == 1
    assert from_ros_map(ros_yaml(), pgm_p5(image), unknown="free")["obstacles"] == []
    assert str(refused(from_ros_map, ros_yaml(), pgm_p5(image), unknown="maybe")) == \
        "unknown: expected one of occupied, free, got 'maybe'"


def test_scale_mode_and_raw_mode():
    image = np.full((3, 3), FREE, np.uint8)
    image[0, 0] = 128
    scale = read_ros_map(ros_yaml(extra="mode: scale\n"), pgm_p5(image))
    assert scale.unknown[2, 0] and scale.unknown.sum() == 1
    raw_image = np.zeros((2, 3), np.uint8)
    raw_image[0] = [0, 100, 255]  # percent occupied, 255 unknown
    raw = read_ros_map(ros_yaml(extra="mode: raw\n"), pgm_p5(raw_image))
    assert raw.occupied[1].tolist() == [False, True, False] and raw.unknown[1].tolist() == [False, False, True]


def test_a_name_comments_quotes_and_block_lists_in_the_yaml():
    text = ("# map_saver output\nimage: 'maps/store.pgm'  # next to this file\nresolution: 0.5\norigin:\n"
            "  - 1.0\n  - -2\n  - 0.0\nnegate: false\nmode: trinary\nunknown_key: [1, 2]\n")
    env = from_ros_map(text, pgm_p5(block_image()))
    assert env["name"] == "store" and env["bounds"] == [1.0, -2.0, 3.5, 0.0]
    assert from_ros_map(text, pgm_p5(block_image()), name="shop")["name"] == "shop"


@pytest.mark.parametrize("text, message", [
    ("image: m.pgm\norigin: [0, 0, 0]\n", "yaml: resolution: missing (map_server's YAML needs it)"),
    ("resolution: 1\norigin: [0, 0, 0]\n", "yaml: image: missing (map_server's YAML needs it)"),
    ("image: m.pgm\nresolution: fine\norigin: [0, 0, 0]\n", "yaml: resolution (line 2): expected a number, got 'fine'"),
    ("image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\n", "yaml: resolution (line 2): must be positive, got 0"),
    ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0.5]\n",
     "yaml: origin (line 3): yaw 0.5 is not supported: planlab's bounds are axis-aligned (rotate the image instead)"),
    ("image: m.pgm\nresolution: 1\norigin: [0, 0]\n", "yaml: origin (line 3): expected [x, y, yaw], got a list"),
    ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nmode: fancy\n",
     "yaml: mode (line 4): expected one of trinary, scale, raw, got 'fancy'"),
    ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: maybe\n",
     "yaml: negate (line 4): expected 0 or 1 (or true/false), got 'maybe'"),
    ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\noccupied_thresh: 1.5\n",
     "yaml: occupied_thresh (line 4): 1.5 is outside [0, 1]"),
    ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\noccupied_thresh: 0.3\nfree_thresh: 0.4\n",
     "yaml: free_thresh (line 5): 0.4 is above occupied_thresh 0.3"),
    ("image: m.pgm\nresolution: 1\nresolution: 2\norigin: [0, 0, 0]\n",
     "yaml: resolution (line 3): repeated key (first on line 2)"),
    ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nextra:\n  nested: 1\n",
     "yaml (line 5): nested values are not part of map_server's format: 'nested: 1'"),
    ("image: m.pgm\nresolution 1\n", "yaml (line 2): expected 'key: value', got 'resolution 1'"),
])
def test_bad_yaml_is_refused_naming_the_key_and_line(text, message):
    assert str(refused(from_ros_map, text, pgm_p5(block_image()))) == message


def test_bad_images_are_refused_naming_the_image():
    assert str(refused(from_ros_map, ros_yaml(), b"not an image")) == \
        "image: not a PGM or PNG image (cannot identify it)"
    jpeg = io.BytesIO()
    Image.fromarray(block_image()).save(jpeg, format="JPEG")
    assert str(refused(from_ros_map, ros_yaml(), jpeg.getvalue())) == "image: expected a PGM or PNG image, got JPEG"
    error = refused(from_ros_map, ros_yaml(), pgm_p5(np.zeros((20, 20)))[:-50])
    assert error.field == "image" and error.reason.startswith("cannot decode the PPM image")
    sixteen = b"P5\n2 1\n65535\n\x00\x01\xff\xff"
    assert str(refused(from_ros_map, ros_yaml(), sixteen)) == \
        "image: pixel format I is not supported (save the map as 8-bit gray)"


def test_too_many_vertices_for_the_limit():
    occupied = np.zeros((20, 20), bool)
    occupied[::2, ::2] = True  # 100 separate cells, 400 vertices
    error = refused(import_mask, occupied, max_vertices=100)
    assert isinstance(error, TooLarge) and str(error) == "obstacles: 400 vertices, over the limit of 100"
    assert len(import_mask(occupied, max_vertices=400)["obstacles"]) == 100


# --------------------------------------------------------------------------- defaults: robot, start, goal


def open_room(size=40) -> np.ndarray:
    occupied = np.zeros((size, size), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    occupied[10:30, 18:22] = True
    return occupied


def test_default_start_and_goal_are_free_and_far_apart():
    env = import_mask(open_room())
    model = parse_environment(env)
    assert model.robot.kind == "point"
    (sx, sy, st), (gx, gy, gt) = env["start"], env["goal"]
    assert st == gt == 0.0
    assert math.hypot(gx - sx, gy - sy) > 25  # in a 40 m room: near opposite corners
    obstacles = shapely.union_all([shapely.Polygon(o["polygon"]) for o in env["obstacles"]])
    assert obstacles.distance(shapely.Point(sx, sy)) >= 1 and obstacles.distance(shapely.Point(gx, gy)) >= 1


def test_a_given_robot_keeps_its_clearance_and_a_given_start_is_kept():
    robot = {"kind": "polygon", "footprint": [[-2, -1], [2, -1], [2, 1], [-2, 1]], "margin": 0.5}
    env = import_mask(open_room(), robot=robot, start=[8, 20, 90])
    assert env["robot"] == robot and env["start"] == [8.0, 20.0, 90.0]
    model = parse_environment(env)
    for angle in range(0, 360, 15):  # the goal is clear of everything whatever the box's heading
        check_configuration(model, (*env["goal"][:2], angle), "goal")
    assert env["goal"][0] > 20  # beyond the central wall: the far end of the room from the start
    both = import_mask(open_room(), start=[5, 5], goal=[35, 35])
    assert (both["start"], both["goal"]) == ([5.0, 5.0, 0.0], [35.0, 35.0, 0.0])


def test_no_room_for_a_default_query_leaves_it_out():
    env = import_mask(np.ones((5, 5), bool))
    assert "start" not in env and "goal" not in env and len(env["obstacles"]) == 1


def test_a_bad_robot_or_start_is_named():
    assert refused(import_mask, open_room(), robot={"kind": "wheel"}).field.startswith("robot")
    error = refused(import_mask, open_room(), start=[20, 20, 0])
    assert error.field == "start" and "collides with obstacles" in error.reason


# --------------------------------------------------------------------------- SVG: elements


def test_a_rect_is_flipped_so_that_the_map_reads_the_same_way_up():
    env = from_svg(svg('<rect id="top-left" x="10" y="5" width="20" height="10"/>'))
    assert env["bounds"] == [0.0, 0.0, 100.0, 100.0] and env["units"] == "px"
    # near the top of the drawing (small SVG y) is near the top of the map (large world y)
    assert env["obstacles"] == [{"id": "top-left", "polygon": [[10.0, 85.0], [30.0, 85.0], [30.0, 95.0], [10.0, 95.0]]}]


def test_polygon_and_closed_polyline():
    env = from_svg(svg('<polygon points="10,10 40,10 40,40"/><polyline id="open" points="60 60, 90 60, 90 90"/>'))
    assert [o["id"] for o in env["obstacles"]] == ["polygon-1", "open"]
    assert shapely.Polygon(env["obstacles"][1]["polygon"]).area == pytest.approx(450)
    assert sorted(map(tuple, env["obstacles"][0]["polygon"])) == [(10.0, 90.0), (40.0, 60.0), (40.0, 90.0)]


def test_circle_ellipse_and_rounded_rect_are_flattened_within_tolerance():
    env = from_svg(svg('<circle cx="20" cy="20" r="10"/><ellipse cx="70" cy="30" rx="20" ry="8"/>'
                       '<rect x="10" y="60" width="40" height="30" rx="6"/>'), flatten_tolerance=0.05)
    circle, ellipse, rounded = (shapely.Polygon(o["polygon"]) for o in env["obstacles"])
    t = np.linspace(0, 2 * np.pi, 4000)
    assert max_deviation(circle, np.column_stack([20 + 10 * np.cos(t), 80 + 10 * np.sin(t)])) <= 0.05 + 1e-9
    assert max_deviation(ellipse, np.column_stack([70 + 20 * np.cos(t), 70 + 8 * np.sin(t)])) <= 0.05 + 1e-9
    true_rounded = shapely.box(16, 16, 44, 34).buffer(6, quad_segs=256)  # x 10..50, y 10..40, corners of radius 6
    assert max_deviation(rounded, np.asarray(true_rounded.exterior.coords)[:-1]) <= 0.05 + 1e-3  # a fine buffer


def max_deviation(flattened: shapely.Polygon, curve: np.ndarray) -> float:
    """The distance between the flattened outline and the true curve (dense samples ``curve``), both ways:
    every curve sample to the chords, and points all along the chords to the curve."""
    chords = np.asarray(flattened.exterior.coords)
    steps = np.linspace(0, 1, 32, endpoint=False)[:, None, None]
    along = (chords[:-1] + steps * (chords[1:] - chords[:-1])).reshape(-1, 2)
    outline = shapely.LineString(np.vstack([curve, curve[:1]]))
    return max(shapely.distance(flattened.exterior, shapely.points(curve)).max(),
               shapely.distance(outline, shapely.points(along)).max())


def test_transforms_on_elements_and_groups_compose():
    body = ('<g transform="translate(50, 0)"><g transform="scale(2)">'
            '<rect id="a" x="0" y="0" width="5" height="5" transform="matrix(1 0 0 1 1 1)"/></g></g>'
            '<rect id="b" x="0" y="0" width="10" height="10" transform="rotate(90 5 5) translate(20)"/>')
    env = from_svg(svg(body))
    a, b = (sorted(map(tuple, o["polygon"])) for o in env["obstacles"])
    # a: (1..6)^2, scaled by 2 -> (2..12)^2, moved right by 50 -> x 52..62, y 2..12 -> flipped 88..98
    assert a == [(52.0, 88.0), (52.0, 98.0), (62.0, 88.0), (62.0, 98.0)]
    # b: moved to x 20..30, then turned 90° about (5, 5): (x, y) -> (10 - y, x), so x 0..10, y 20..30 -> 70..80
    assert b == [(0.0, 70.0), (0.0, 80.0), (10.0, 70.0), (10.0, 80.0)]


def test_path_lines_absolute_and_relative_give_the_same_shape():
    absolute = from_svg(svg('<path d="M 10 10 L 50 10 H 60 V 40 L 10 40 Z"/>'))
    relative = from_svg(svg('<path d="m10,10 l40,0 h10 v30 l-50 0 z"/>'))
    implicit = from_svg(svg('<path d="M10 10 50 10 60 10 60 40 10 40z"/>'))
    assert absolute["obstacles"] == relative["obstacles"] == implicit["obstacles"]
    assert shapely.Polygon(absolute["obstacles"][0]["polygon"]).area == pytest.approx(50 * 30)


def test_relative_moveto_after_close_starts_from_the_subpath_start():
    env = from_svg(svg('<path d="M 10 10 h 10 v 10 h -10 z m 30 0 h 10 v 10 h -10 z"/>'))
    boxes = sorted(shapely.Polygon(o["polygon"]).bounds for o in env["obstacles"])
    assert boxes == [(10.0, 80.0, 20.0, 90.0), (40.0, 80.0, 50.0, 90.0)]


@pytest.mark.parametrize("d, curve", [
    ("M 10 50 C 10 10, 90 10, 90 50 Z",
     lambda t: bezier(t, [(10, 50), (10, 10), (90, 10), (90, 50)])),
    ("M 10 50 Q 50 0 90 50 Z", lambda t: bezier(t, [(10, 50), (50, 0), (90, 50)])),
    ("M 10 50 c 0 -40 80 -40 80 0 s 0 40 -40 40 z",
     lambda t: np.vstack([bezier(t, [(10, 50), (10, 10), (90, 10), (90, 50)]),
                          bezier(t, [(90, 50), (90, 90), (90, 90), (50, 90)])])),
    ("M 10 50 Q 30 10 50 30 t 40 20 V 90 H 10 Z",  # T reflects Q's control point: (70, 50)
     lambda t: np.vstack([bezier(t, [(10, 50), (30, 10), (50, 30)]), bezier(t, [(50, 30), (70, 50), (90, 50)]),
                          [(90, 90), (10, 90)]])),
    ("M 20 50 A 30 20 0 1 1 80 50 Z",  # the upper half of an ellipse (SVG y down), large arc
     lambda t: np.column_stack([50 - 30 * np.cos(np.pi * t), 50 - 20 * np.sin(np.pi * t)])),
    ("M 20 50 a 30 20 0 0 0 60 0 Z",  # the lower half, counter-clockwise sweep
     lambda t: np.column_stack([50 - 30 * np.cos(np.pi * t), 50 + 20 * np.sin(np.pi * t)])),
])
def test_curves_are_flattened_within_the_tolerance(d, curve):
    true = curve(np.linspace(0, 1, 4000))
    true = shapely.Polygon(np.column_stack([true[:, 0], 100 - true[:, 1]]))  # the y flip; Z closes it
    vertices = []
    for tolerance in (1.0, 0.1, 0.01):
        env = from_svg(svg(f'<path d="{d}"/>'), flatten_tolerance=tolerance)
        flattened = shapely.Polygon(one_polygon(env))
        vertices.append(len(flattened.exterior.coords))
        # vertices on the curve (up to the dense sampling's own chords), chords within the tolerance
        assert shapely.distance(true.exterior, shapely.points(flattened.exterior.coords)).max() < 1e-3
        assert max_deviation(flattened, np.asarray(true.exterior.coords)[:-1]) <= tolerance * 1.001 + 1e-4
    assert vertices[0] < vertices[1] < vertices[2], vertices


def bezier(t: np.ndarray, points) -> np.ndarray:
    p = np.asarray(points, float)
    n = len(p) - 1
    weights = np.stack([math.comb(n, k) * t ** k * (1 - t) ** (n - k) for k in range(n + 1)], axis=1)
    return weights @ p


def test_an_arc_under_a_non_uniform_scale_stays_within_the_tolerance():
    env = from_svg(svg('<circle cx="10" cy="10" r="8" transform="scale(4 1)"/>'), flatten_tolerance=0.02)
    flattened = shapely.Polygon(env["obstacles"][0]["polygon"])
    t = np.linspace(0, 2 * np.pi, 20000)
    true = np.column_stack([40 + 32 * np.cos(t), 90 + 8 * np.sin(t)])
    assert max_deviation(flattened, true) <= 0.02 + 1e-6


def test_fill_rules_decide_the_holes():
    outer, inner_same, inner_reversed = "M 10 10 H 90 V 90 H 10 Z", "M 30 30 H 70 V 70 H 30 Z", "M 30 30 V 70 H 70 V 30 Z"
    area = lambda env: sum(shapely.Polygon(o["polygon"]).area for o in env["obstacles"])  # noqa: E731
    assert area(from_svg(svg(f'<path fill-rule="evenodd" d="{outer} {inner_same}"/>'))) == pytest.approx(6400 - 1600)
    assert area(from_svg(svg(f'<path d="{outer} {inner_same}"/>'))) == pytest.approx(6400)  # nonzero: filled
    holed = from_svg(svg(f'<path id="frame" d="{outer} {inner_reversed}"/>'))
    assert area(holed) == pytest.approx(6400 - 1600)
    assert [o["id"] for o in holed["obstacles"]] == ["frame-1", "frame-2"]  # the hole split into two pieces
    bow = from_svg(svg('<polygon id="bow" points="10,10 90,90 90,10 10,90"/>'))  # self-crossing: two triangles
    assert area(bow) == pytest.approx(2 * 1600)


def test_unfilled_hidden_defs_and_foreign_elements_are_skipped():
    body = ('<rect width="100" height="100" fill="none" stroke="black"/>'
            '<rect width="5" height="5" style="stroke:red; fill: none"/>'
            '<g display="none"><rect width="5" height="5"/></g>'
            '<defs><rect id="template" width="5" height="5"/></defs>'
            '<title>a plan</title><desc>x</desc><metadata><anything/></metadata>'
            '<sodipodi:namedview xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"/>'
            '<g fill="none"><rect id="inherits" width="5" height="5"/><rect id="own" x="50" width="5" height="5" fill="#000"/></g>')
    env = from_svg(svg(body))
    assert [o["id"] for o in env["obstacles"]] == ["own"] and env["name"] == "a plan"


def test_bounds_from_width_and_height_with_units_and_a_scale():
    env = from_svg('<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="5mm">'
                   '<rect width="1" height="1"/></svg>', scale=0.5, units="half-px")
    assert env["bounds"] == pytest.approx([0, 0, 0.5 * 96 / 2.54, 0.5 * 48 / 2.54])
    assert env["units"] == "half-px"
    env = from_svg(svg('<rect x="0" y="90" width="10" height="10"/>'), scale=0.01, units="m")
    assert env["bounds"] == [0.0, 0.0, 1.0, 1.0] and one_polygon(env).tolist() == [[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]]


def test_ids_stay_unique_and_unnamed_shapes_are_numbered():
    env = from_svg(svg('<rect id="x" width="5" height="5"/><rect id="x" x="10" width="5" height="5"/>'
                       '<circle cx="50" cy="50" r="5"/>'))
    assert [o["id"] for o in env["obstacles"]] == ["x", "x-2", "circle-3"]


def test_without_a_name_or_title_the_import_is_called_imported():
    assert from_svg(svg('<rect width="5" height="5"/>'))["name"] == "imported"
    assert from_svg(svg('<rect width="5" height="5"/>'), name="mine")["name"] == "mine"


# --------------------------------------------------------------------------- SVG: errors


def test_an_unsupported_path_command_is_named_with_the_element_and_line():
    text = SVG_HEAD + "\n" * 6 + '<path id="wall" d="M 0 0 L 10 0 X 5 5 Z"/></svg>'
    assert str(refused(from_svg, text)) == "svg: <path id=\"wall\"> (line 7): unsupported command 'X'"


@pytest.mark.parametrize("body, message", [
    ('\n<text x="1" y="1">Kitchen</text>',
     "svg: <text> (line 2): unsupported element (planlab reads rect, circle, ellipse, polygon, polyline and path; "
     "pass ignore_elements to skip it)"),
    ('<line id="l" x1="0" y1="0" x2="5" y2="5"/>', 'svg: <line id="l"> (line 1): unsupported element'),
    ('<use href="#a"/>', "svg: <use> (line 1): unsupported element"),
    ('<rect width="5" height="5" transform="perspective(2)"/>', "svg: <rect> (line 1): unsupported transform 'perspective'"),
    ('<rect width="5" height="5" transform="translate(1 2 3)"/>',
     "svg: <rect> (line 1): transform translate takes 1 or 2 numbers, got 3"),
    ('<rect width="5"/>', "svg: <rect> (line 1): needs the attribute height"),
    ('<rect width="5" height="50%"/>', "svg: <rect> (line 1): height='50%': expected a number with an absolute unit"),
    ('<rect width="-5" height="5"/>', "svg: <rect> (line 1): a negative width or height"),
    ('<rect width="0" height="5"/>', "svg: <rect> (line 1): encloses no area (planlab reads filled shapes, not strokes)"),
    ('<path d="M 0 0 L 10 10"/>', "svg: <path> (line 1): encloses no area"),
    ('<path d="L 0 0 L 10 10"/>', "svg: <path> (line 1): path data must begin with a moveto (M or m)"),
    ('<path d="M 0 0 L 10"/>', "svg: <path> (line 1): command 'L' needs 2 numbers"),
    ('<path d="M 0 0 A 5 5 0 2 0 10 10 Z"/>', "svg: <path> (line 1): command 'A': expected a flag 0 or 1"),
    ('<polygon points="1 2 3"/>', "svg: <polygon> (line 1): points: an odd count of numbers (3)"),
    ('<rect x="200" width="5" height="5"/>', "svg: <rect> (line 1): lies entirely outside the viewBox"),
    ('<svg><rect width="1" height="1"/></svg>', "svg: <svg> (line 1): unsupported element"),
])
def test_bad_elements_are_named(body, message):
    assert str(refused(from_svg, svg(body))).startswith(message)


def test_ignored_elements_are_skipped():
    env = from_svg(svg('<text>Kitchen</text><line x2="5" y2="5"/><rect width="5" height="5"/>'),
                   ignore_elements=("text", "line"))
    assert len(env["obstacles"]) == 1


@pytest.mark.parametrize("text, message", [
    ("<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 10 10'>\n<rect></svg>",
     "svg (line 2): not well-formed XML: mismatched tag"),
    ("<html/>", "svg: expected an <svg> root element, got <html>"),
    ("<svg xmlns='http://www.w3.org/2000/svg'><rect width='1' height='1'/></svg>",
     "svg: <svg> (line 1): needs a viewBox, or a width and a height, for the bounds"),
    ("<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 0 10'/>",
     "svg: <svg> (line 1): viewBox='0 0 0 10': expected x y width height, width and height positive"),
    ('<!DOCTYPE svg [<!ENTITY boom "boom">]><svg/>', "svg (line 1): entity declarations are not accepted"),
])
def test_bad_documents_are_refused(text, message):
    assert str(refused(from_svg, text)) == message


def test_bad_options_are_named():
    assert refused(from_svg, svg(""), flatten_tolerance=0).field == "flatten_tolerance"
    assert refused(from_svg, svg(""), scale=-1).field == "scale"
    assert refused(from_svg, svg('<circle r="40" cx="50" cy="50"/>'), flatten_tolerance=1e-12).reason.startswith(
        "flattening needs more than")


# --------------------------------------------------------------------------- the shared pieces


def test_hole_free_pieces_cover_a_polygon_with_many_holes_exactly():
    plate = shapely.box(0, 0, 30, 10)
    for k in range(7):
        plate = plate.difference(shapely.box(1 + 4 * k, 2 + (k % 3), 3 + 4 * k, 5 + (k % 3)))
    pieces = hole_free_pieces(plate)
    assert all(not p.interiors and p.is_valid for p in pieces)
    assert sum(p.area for p in pieces) == pytest.approx(plate.area)
    assert shapely.union_all(pieces).symmetric_difference(plate).area < 1e-9


# --------------------------------------------------------------------------- the samples


def sample_script():
    spec = importlib.util.spec_from_file_location("make_sample_maps", ROOT / "benchmarks" / "make_sample_maps.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_warehouse_sample_imports_and_covers_its_cells_exactly():
    yaml_text = (IMPORTS / "warehouse.yaml").read_text()
    image = (IMPORTS / "warehouse.pgm").read_bytes()
    env = from_ros_map(yaml_text, image)
    assert parse_environment(env).to_json() == env
    ros = read_ros_map(yaml_text, image)
    assert ros.occupied.shape == (150, 200) and ros.resolution == 0.05 and env["bounds"] == [-1.0, -2.0, 9.0, 5.5]
    assert_covers_exactly(env, ros.occupied | ros.unknown, 0.05, (-1.0, -2.0))
    _, stats = occupancy_polygons(ros.occupied | ros.unknown)
    assert (stats.components, stats.holes, stats.traced_vertices) == (49, 2, 386)
    # the handrail's 18 cells are one band; the building's wall, with two holes, is cut into pieces
    assert (stats.polygons, stats.vertices, stats.merged, stats.exact_rings) == (36, 243, 17, 0)
    assert "start" in env and "goal" in env


def test_the_floorplan_sample_imports_with_its_rooms():
    env = from_svg((IMPORTS / "floorplan.svg").read_text(), scale=0.01, units="m")
    assert parse_environment(env).to_json() == env
    assert env["name"] == "floorplan" and env["bounds"] == [0.0, 0.0, 12.0, 8.0]
    ids = [o["id"] for o in env["obstacles"]]
    assert len(ids) == 16 and ids[:2] == ["exterior-1", "exterior-2"]  # the exterior wall's hole, split
    assert {"curved-wall", "counter", "table", "pillar", "bath-tub", "wardrobe"} <= set(ids)
    walls = shapely.union_all([shapely.Polygon(o["polygon"]) for o in env["obstacles"] if o["id"].startswith("exterior")])
    assert walls.area == pytest.approx(11.6 * 7.6 - 11.2 * 7.2)  # 20 cm thick, its hole the rooms
    assert len(walls.interiors) == 1


def test_the_samples_are_what_the_script_draws_and_no_json_joins_environments():
    script = sample_script()
    rng = np.random.default_rng(script.SEED)
    assert script.pgm(script.warehouse(rng)) == (IMPORTS / "warehouse.pgm").read_bytes()
    assert script.map_yaml("warehouse.pgm", (-1.0, -2.0)) == (IMPORTS / "warehouse.yaml").read_text()
    assert script.FLOORPLAN == (IMPORTS / "floorplan.svg").read_text()
    assert sorted(p.name for p in IMPORTS.iterdir()) == ["floorplan.svg", "warehouse.pgm", "warehouse.yaml"]
    assert not any(p.parent == IMPORTS for p in (ROOT / "environments").glob("*.json"))
