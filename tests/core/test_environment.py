"""The environment model refuses bad input with a message naming the field."""

from __future__ import annotations

import json

import pytest

from planlab.core.environment import (MAX_DESCRIPTION_LENGTH, MAX_JSON_DEPTH, MAX_NAME_LENGTH, decode_json, json_depth,
                                    load_environment, parse_environment)
from planlab.core.errors import InvalidInput
from planlab.core.geometry import obstacle_geometry
from planlab.core.grid import make_grid

BASE = {
    "name": "t",
    "bounds": [0, 0, 100, 60],
    "obstacles": [
        {"id": "wall-north", "polygon": [[0, 35], [45, 35], [45, 60], [0, 60]]},
        {"id": "pillar", "polygon": [[60, 10], [70, 10], [70, 20], [60, 20]]},
    ],
    "robot": {"kind": "polygon", "footprint": [[-6, -3], [6, -3], [6, 3], [-6, 3]], "margin": 1.0},
    "start": [10, 10, 0],
    "goal": [90, 50, 90],
}


def with_changes(**changes) -> dict:
    data = json.loads(json.dumps(BASE))
    data.update(changes)
    return data


def refused(data) -> InvalidInput:
    with pytest.raises(InvalidInput) as info:
        parse_environment(data)
    return info.value


def test_the_design_example_loads():
    env = parse_environment(BASE)
    assert env.robot.kind == "polygon" and env.goal == (90.0, 50.0, 90.0)
    assert env.to_json()["obstacles"][1]["id"] == "pillar"


def test_every_shipped_environment_loads(environment_files):
    for path in environment_files:
        raw = json.loads(path.read_text())
        env = load_environment(path)
        assert env.name == path.stem, path
        # every shipped map has its default query, as written in the file
        assert env.start == tuple(raw["start"]) and env.goal == tuple(raw["goal"]), path
        assert env.to_json() == raw, path  # the files are canonical: loading drops, adds and changes nothing
        assert parse_environment(env.to_json()) == env, path


def test_self_intersecting_obstacle_is_named_by_index_and_id():
    obstacles = BASE["obstacles"] + [{"id": "bow", "polygon": [[0, 0], [4, 4], [4, 0], [0, 4]]}]
    error = refused(with_changes(obstacles=obstacles))
    assert str(error) == 'obstacles[2] (id "bow"): self-intersecting polygon'
    assert error.field == 'obstacles[2] (id "bow")'


def test_fewer_than_three_vertices():
    error = refused(with_changes(obstacles=[{"id": "stick", "polygon": [[1, 1], [2, 2], [1, 1]]}]))
    assert "obstacles[0]" in str(error) and "fewer than 3" in str(error)


def test_collinear_polygon_has_zero_area():
    assert "zero-area" in str(refused(with_changes(obstacles=[{"polygon": [[1, 1], [2, 2], [3, 3]]}])))


def test_non_finite_numbers_name_their_place():
    data = json.loads(json.dumps(BASE).replace("[60, 10]", "[NaN, 10]"))
    error = refused(data)
    assert error.field.startswith('obstacles[1] (id "pillar").polygon[0]')
    assert "non-finite" in str(error)
    assert "non-finite" in str(refused(with_changes(bounds=[0, 0, float("inf"), 60])))


def test_zero_area_bounds():
    error = refused(with_changes(bounds=[0, 0, 0, 60]))
    assert error.field == "bounds" and "zero" in str(error)


def test_start_outside_bounds_and_goal_in_collision():
    error = refused(with_changes(start=[-5, 10, 0]))
    assert error.field == "start" and "outside the bounds" in str(error)
    error = refused(with_changes(goal=[65, 15, 0]))
    assert error.field == "goal" and 'collides with obstacles[1] (id "pillar")' in str(error)


def test_margin_counts_for_collision_and_bounds():
    # the footprint edge is 0.5 from the pillar: free without margin, colliding with margin 1
    near = with_changes(start=[53.5, 15, 0])
    assert "collides" in str(refused(near))
    near["robot"]["margin"] = 0.0
    parse_environment(near)
    assert "leaves the bounds" in str(refused(with_changes(start=[6.5, 10, 0])))


def test_footprint_must_be_valid_but_need_not_contain_reference_point():
    data = with_changes(robot={"kind": "polygon", "footprint": [[2, 2], [4, 2], [4, 4], [2, 4]], "margin": 0})
    parse_environment(data)
    error = refused(with_changes(robot={"kind": "polygon", "footprint": [[0, 0], [2, 2], [2, 0], [0, 2]]}))
    assert error.field == "robot.footprint" and "self-intersecting" in str(error)


def test_either_winding_and_non_convex_obstacles_are_accepted():
    clockwise = [[60, 20], [70, 20], [70, 10], [60, 10]]
    l_shape = [[75, 30], [95, 30], [95, 34], [79, 34], [79, 45], [75, 45]]
    obstacles = [{"id": "cw", "polygon": clockwise}, {"id": "l", "polygon": l_shape}]
    # the start stands in the L's notch: free, as the L is not replaced by its convex hull
    env = parse_environment(with_changes(obstacles=obstacles, start=[87, 40, 0]))
    assert env.to_json()["obstacles"] == obstacles  # kept as given: winding, vertex order and the reflex vertex
    assert [geometry.area for geometry in obstacle_geometry(env)] == [100.0, 124.0]  # both solid, clockwise or not
    error = refused(with_changes(obstacles=obstacles, start=[65, 15, 0]))  # inside the clockwise square
    assert (error.field, error.reason) == ("start", 'the robot (with margin 1) at (65, 15, 0°) collides with obstacles[0] (id "cw")')


def test_unknown_fields_and_robot_kinds_are_refused():
    error = refused(with_changes(robot={"kind": "blimp"}))
    assert error.field == "robot"
    assert error.reason == "Input tag 'blimp' found using 'kind' does not match any of the expected tags: 'point', 'polygon'"
    error = refused(with_changes(colour="red"))
    assert (error.field, error.reason) == ("colour", "Extra inputs are not permitted")
    error = refused(with_changes(robot={"kind": "point", "colour": "red"}))  # nested: the path to the field
    assert (error.field, error.reason) == ("robot.colour", "Extra inputs are not permitted")


def test_geojson_feature_collection_as_obstacles_and_bare():
    collection = {
        "type": "FeatureCollection",
        "features": [
            {"type": "Feature", "id": "pillar", "properties": {},
             "geometry": {"type": "Polygon", "coordinates": [[[60, 10], [70, 10], [70, 20], [60, 20], [60, 10]]]}},
        ],
    }
    env = parse_environment(with_changes(obstacles=collection))
    assert env.obstacles[0].id == "pillar" and len(env.obstacles[0].polygon) == 5
    bare = parse_environment(collection)
    assert bare.bounds[0] < 60 and bare.bounds[2] > 70 and bare.robot.kind == "point"
    holes = json.loads(json.dumps(collection))
    holes["features"][0]["geometry"]["coordinates"].append([[62, 12], [64, 12], [64, 14], [62, 12]])
    assert "holes" in str(refused(holes))


def test_grid_over_the_voxel_limit_says_its_size():
    env = parse_environment(BASE)
    with pytest.raises(InvalidInput) as info:
        make_grid(env, 0.01, 72)
    message = str(info.value)
    assert info.value.field == "grid" and "4,320,000,000 voxels" in message and "50,000,000" in message
    with pytest.raises(InvalidInput):
        make_grid(env, 1.0, 72, max_voxels=1000)
    with pytest.raises(InvalidInput) as info:
        make_grid(env, -1.0)
    assert info.value.field == "grid.resolution"


def test_load_environment_reports_bad_json(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    with pytest.raises(InvalidInput) as info:
        load_environment(path)
    assert info.value.field == "file" and "line 1" in str(info.value)


# -- GeoJSON import, strict numbers, limits ------------------------------------


def feature_collection(coordinates=None, geometry_type="Polygon", **members) -> dict:
    geometry = {"type": geometry_type, "coordinates": coordinates or [[[4, 4], [6, 4], [6, 6], [4, 6], [4, 4]]]}
    return {"type": "FeatureCollection",
            "features": [{"type": "Feature", "id": "block", "properties": {}, "geometry": geometry}], **members}


@pytest.mark.parametrize(("document", "field", "words"), [
    (feature_collection([["a", "b", "c"]]), "features[0].geometry.coordinates[0][0]", "expected a position [x, y], got a string"),
    (feature_collection([[[1], [2], [3]]]), "features[0].geometry.coordinates[0][0]", "at least 2 items"),
    (feature_collection([1, 2]), "features[0].geometry.coordinates[0]", "expected a linear ring"),
    (feature_collection([[[True, 4], [6, 4], [6, 6]]]), "features[0].geometry.coordinates[0][0][0]", "got true"),
    (feature_collection([[[4, 4], [6, 4], [6, "6"]]]), "features[0].geometry.coordinates[0][2][1]", "got a string"),
    (feature_collection([[[[4, 4], [6, 4], [6, 6]]], 7], "MultiPolygon"), "features[0].geometry.coordinates[1]",
     "expected a polygon"),
    (feature_collection([[[4, 4], [6, 4], [6, 6]], [[4.5, 4.5], [5, 4.5], [5, 5]]]),
     "features[0].geometry.coordinates[1]", "holes are not supported"),
    (feature_collection([1, 2], "Point"), "features[0].geometry", "'Point'"),
    (feature_collection(planlab=[1, 2]), "planlab", "valid dictionary"),
    (feature_collection(planlab={"bounds": [0, 0, 10, 10], "start": [True, 1, 0]}), "planlab.start[0]", "got true"),
    (feature_collection(planlab={"bounds": [100, 100, 110, 110]}), 'features[0] (id "block")', "outside the bounds"),
    (feature_collection(planlab={"obstacles": []}), "planlab.obstacles", "its features"),
    (feature_collection(properties={"name": "n" * 201}), "properties.name", "at most 200"),
    (feature_collection([[[0, 0], [4, 4], [4, 0], [0, 4]]]), 'features[0] (id "block")', "self-intersecting"),
    ({"type": "FeatureCollection", "features": {}}, "features", "valid list"),
    ({"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": None}]}, "features[0].geometry",
     "valid dictionary"),
    ({"type": "FeatureCollection", "features": [{"type": "Feature", "properties": [1], "geometry": {}}]},
     "features[0].properties", "valid dictionary"),
    ({"type": "FeatureCollection", "features": [{"id": [1], "geometry": {}}]}, "features[0].id", "a string or a number"),
    ({"type": "FeatureCollection", "features": [{"properties": {"id": True}, "geometry": {}}]},
     "features[0].properties.id", "got true"),
    (with_changes(obstacles=feature_collection([["a"]])), "obstacles.features[0].geometry.coordinates[0][0]", "position"),
])
def test_geojson_errors_name_the_place_in_the_collection(document, field, words):
    error = refused(document)
    assert error.field == field and words in error.reason, str(error)


def test_geojson_ids_parts_altitudes_and_foreign_members():
    square = [[[0, 0], [2, 0], [2, 2], [0, 2], [0, 0]]]
    moved = [[[x + 5, y, 1.5] for x, y in square[0]]]  # an altitude is ignored
    document = feature_collection(bbox=[0, 0, 7, 2], properties={"name": "parts", "colour": "red"})
    document["features"] = [
        {"type": "Feature", "id": 7, "geometry": {"type": "MultiPolygon", "coordinates": [square, moved]}},
        {"properties": {"id": "from-properties"}, "geometry": {"type": "Polygon", "coordinates": square}, "x": 1},
        {"type": "Feature", "geometry": {"type": "MultiPolygon", "coordinates": []}},
    ]
    env = parse_environment(document)
    assert [o.id for o in env.obstacles] == ["7-0", "7-1", "from-properties"] and env.name == "parts"
    assert env.obstacles[1].polygon[0] == (5.0, 0.0)


def test_booleans_and_strings_are_not_numbers():
    assert refused(with_changes(start=[True, 1, 0])).field == "start[0]"
    assert refused(with_changes(goal=[90, 50, False])).field == "goal[2]"
    assert refused(with_changes(bounds=[0, 0, True, 60])).field == "bounds[2]"
    assert refused(with_changes(bounds=[0, 0, "100", 60])).field == "bounds[2]"
    assert refused(with_changes(robot={"kind": "point", "margin": True})).field == "robot.margin"
    robot = {"kind": "polygon", "footprint": [[-6, -3], [6, -3], [6, 3], [-6, True]]}
    assert refused(with_changes(robot=robot)).field == "robot.footprint[3][1]"
    assert refused(with_changes(grid={"resolution": True})).field == "grid.resolution"
    assert refused(with_changes(grid={"resolution": 1, "theta_steps": True})).field == "grid.theta_steps"
    pillar = {"id": "pillar", "polygon": [[60, 10], [70, 10], [70, 20], [60, False]]}
    assert refused(with_changes(obstacles=[pillar])).field == 'obstacles[0] (id "pillar").polygon[3][1]'
    assert parse_environment(with_changes(start=[10, 10])).start == (10.0, 10.0, 0.0)  # integers are numbers


def test_names_ids_and_descriptions_have_a_length_limit():
    assert refused(with_changes(name="x" * (MAX_NAME_LENGTH + 1))).field == "name"
    parse_environment(with_changes(name="x" * MAX_NAME_LENGTH))
    obstacle = {"id": "i" * (MAX_NAME_LENGTH + 1), "polygon": [[60, 10], [70, 10], [70, 20]]}
    assert refused(with_changes(obstacles=[obstacle])).field.endswith(".id")
    assert refused(with_changes(description="d" * (MAX_DESCRIPTION_LENGTH + 1))).field == "description"


def test_an_obstacle_entirely_outside_the_bounds_is_refused_one_that_overlaps_them_is_kept():
    far = {"id": "far", "polygon": [[500, 500], [510, 500], [510, 510]]}
    error = refused(with_changes(obstacles=[far]))
    assert error.field == 'obstacles[0] (id "far")' and "outside the bounds [0, 0, 100, 60]" in error.reason
    overlapping = {"id": "edge", "polygon": [[95, 55], [120, 55], [120, 80], [95, 80]]}
    assert parse_environment(with_changes(obstacles=[overlapping])).obstacles[0].id == "edge"


@pytest.mark.parametrize(("text", "depth"), [
    ("1", 0), ("[]", 1), ('{"a": [[1, "]]]"], {}]}', 3), ('["[[[", "\\"[", "\\\\"]', 1), ('"[[[', 0),
    ("[" * 1000, 1000), ('["\\', 1),
])
def test_json_depth_counts_brackets_outside_strings(text, depth):
    assert json_depth(text) == depth == json_depth(text.encode("utf-16"))


def test_decode_json_refuses_deep_nesting_before_parsing():
    for deep in (b"[" * 100_000 + b"]" * 100_000, b'{"a":' * 5_000 + b"1" + b"}" * 5_000):
        with pytest.raises(InvalidInput) as info:
            decode_json(deep, "file")
        assert info.value.field == "file" and f"limit of {MAX_JSON_DEPTH}" in info.value.reason
    at_limit = "[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH
    assert json_depth(json.dumps(decode_json(at_limit))) == MAX_JSON_DEPTH
    with pytest.raises(InvalidInput, match="limit"):
        decode_json("[" + at_limit + "]")
    with pytest.raises(InvalidInput, match="not valid JSON"):
        decode_json(b"\xff\xfe\xfa")


def test_load_environment_refuses_a_deep_file(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000)
    with pytest.raises(InvalidInput) as info:
        load_environment(path)
    assert info.value.field == "file" and "deep" in info.value.reason
