"""The environment model refuses bad input with a message naming the field."""

from __future__ import annotations

import json

import pytest

from planlab.core.environment import load_environment, parse_environment
from planlab.core.errors import InvalidInput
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
        env = load_environment(path)
        assert env.start is not None and env.goal is not None, path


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
    env = parse_environment(with_changes(obstacles=[{"id": "cw", "polygon": clockwise}, {"id": "l", "polygon": l_shape}]))
    assert len(env.obstacles) == 2


def test_unknown_fields_and_robot_kinds_are_refused():
    assert "robot" in refused(with_changes(robot={"kind": "blimp"})).field
    assert "colour" in refused(with_changes(colour="red")).field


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
