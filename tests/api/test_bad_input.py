"""Bad input answers 4xx naming the field, never a 500, and the connection stays usable.

Each case of the table is sent on one keep-alive ``httpx.Client``; a second request on the
same client must then succeed over the same connection (a 500 from an exception makes the
server close it).  A refused environment is never stored.
"""

from __future__ import annotations

import json

import httpx
import pytest

from planlab.core.environment import MAX_JSON_DEPTH, MAX_NAME_LENGTH

from apitools import SMALL_GRID, small_env

DEEP_ARRAY = b"[" * 100_000 + b"]" * 100_000
DEEP_OBJECT = b'{"a":' * 5_000 + b"1" + b"}" * 5_000
JUST_TOO_DEEP = b"[" * (MAX_JSON_DEPTH + 1) + b"]" * (MAX_JSON_DEPTH + 1)


def collection(coordinates=None, **members) -> dict:
    """A bare GeoJSON FeatureCollection of one Polygon feature, with ``members`` replaced."""
    feature = {"type": "Feature", "id": "block", "properties": {},
               "geometry": {"type": "Polygon", "coordinates": coordinates or [[[4, 4], [6, 4], [6, 6], [4, 6], [4, 4]]]}}
    return {"type": "FeatureCollection", "features": [feature], **members}


def with_feature(**members) -> dict:
    document = collection()
    document["features"][0].update(members)
    return document


def as_json(document) -> dict:
    return {"content": json.dumps(document).encode(), "headers": {"content-type": "application/json"}}


def as_file(document, name: str = "map.geojson") -> dict:
    return {"files": {"file": (name, json.dumps(document).encode(), "application/geo+json")}}


def raw(body: bytes, content_type: str = "application/json") -> dict:
    return {"content": body, "headers": {"content-type": content_type}}


FAR = {"id": "far", "polygon": [[500, 500], [510, 500], [510, 510], [500, 510]]}
STRINGS = [["a", "b", "c"]]
SHORT_POSITIONS = [[[1], [2], [3]]]

#: (case, method, path, request, status, code, field, words of the message)
CASES = [
    ("deep array", "POST", "/environments", raw(DEEP_ARRAY), 422, "invalid_input", "body", "100000 deep"),
    ("deep object", "POST", "/environments", raw(DEEP_OBJECT), 422, "invalid_input", "body", "5000 deep"),
    ("one level too deep", "POST", "/environments", raw(JUST_TOO_DEEP), 422, "invalid_input", "body", "limit of 64"),
    ("deep array, no content type", "POST", "/environments", {"content": DEEP_ARRAY}, 422, "invalid_input", "body",
     "deep"),
    ("deep array in a file", "POST", "/environments", {"files": {"file": ("deep.json", DEEP_ARRAY, "application/json")}},
     422, "invalid_input", "file", "deep"),
    ("deep array on PUT", "PUT", "/environments/{id}", raw(DEEP_ARRAY), 422, "invalid_input", "body", "deep"),
    ("deep array on a job", "POST", "/jobs", raw(DEEP_ARRAY), 422, "invalid_input", "body", "deep"),
    ("deep object on a benchmark", "POST", "/benchmarks", raw(DEEP_OBJECT), 422, "invalid_input", "body", "deep"),
    ("coordinates of strings", "POST", "/environments", as_json(collection(STRINGS)), 422, "invalid_input",
     "features[0].geometry.coordinates[0][0]", "position"),
    ("coordinates of strings in a file", "POST", "/environments", as_file(collection(STRINGS)), 422, "invalid_input",
     "features[0].geometry.coordinates[0][0]", "position"),
    ("one-number positions", "POST", "/environments", as_json(collection(SHORT_POSITIONS)), 422, "invalid_input",
     "features[0].geometry.coordinates[0][0]", "at least 2"),
    ("one-number positions in a file", "POST", "/environments", as_file(collection(SHORT_POSITIONS)), 422,
     "invalid_input", "features[0].geometry.coordinates[0][0]", "at least 2"),
    ("planlab member a list", "POST", "/environments", as_json(collection(planlab=[1, 2])), 422, "invalid_input",
     "planlab", "dictionary"),
    ("planlab member a list in a file", "POST", "/environments", as_file(collection(planlab=[1, 2]), "map.json"), 422,
     "invalid_input", "planlab", "dictionary"),
    ("properties a list", "POST", "/environments", as_json(with_feature(properties=[1, 2])), 422, "invalid_input",
     "features[0].properties", "dictionary"),
    ("properties a list in a file", "POST", "/environments", as_file(with_feature(properties=[1, 2])), 422,
     "invalid_input", "features[0].properties", "dictionary"),
    ("coordinates [1, 2]", "POST", "/environments", as_json(collection([1, 2])), 422, "invalid_input",
     "features[0].geometry.coordinates[0]", "expected a linear ring"),
    ("a Point", "POST", "/environments", as_json(with_feature(geometry={"type": "Point", "coordinates": [1, 2]})), 422,
     "invalid_input", "features[0].geometry", "'Point'"),
    ("planlab.start a boolean", "POST", "/environments",
     as_json(collection(planlab={"bounds": [0, 0, 10, 10], "start": [True, 1, 0]})), 422, "invalid_input",
     "planlab.start[0]", "got true"),
    ("text/plain", "POST", "/environments", raw(json.dumps(small_env()).encode(), "text/plain"), 415,
     "unsupported_media_type", "Content-Type", "text/plain"),
    ("text/plain on PUT", "PUT", "/environments/{id}", raw(json.dumps(small_env()).encode(), "text/plain"), 415,
     "unsupported_media_type", "Content-Type", "text/plain"),
    ("start a boolean", "POST", "/environments", as_json(small_env(start=[True, 1, 0])), 422, "invalid_input",
     "start[0]", "got true"),
    ("margin a boolean", "POST", "/environments",
     as_json(small_env(robot={"kind": "point", "margin": True})), 422, "invalid_input", "robot.margin", "got true"),
    ("bounds a string", "POST", "/environments", as_json(small_env(bounds=[0, 0, "20", 20])), 422, "invalid_input",
     "bounds[2]", "got a string"),
    ("footprint a boolean", "POST", "/environments",
     as_json(small_env(robot={"kind": "polygon", "footprint": [[-1, -1], [1, -1], [1, False]]})), 422,
     "invalid_input", "robot.footprint[2][1]", "got false"),
    ("theta_steps a boolean", "POST", "/environments",
     as_json(small_env(grid={"resolution": 0.5, "theta_steps": True})), 422, "invalid_input", "grid.theta_steps",
     "integer"),
    ("1 MB name", "POST", "/environments", as_json(small_env(name="x" * 1_000_000)), 422, "invalid_input", "name",
     f"at most {MAX_NAME_LENGTH}"),
    ("obstacle far outside the bounds", "POST", "/environments", as_json(small_env(obstacles=[FAR])), 422,
     "invalid_input", 'obstacles[0] (id "far")', "outside the bounds"),
    ("planners all and an unknown one", "POST", "/jobs", {"json": {"planners": ["all", "zzz"], "environment_id": "{id}"}},
     422, "invalid_input", "planners", "'zzz'"),
    ("query start a boolean", "POST", "/jobs",
     {"json": {"planners": ["rg"], "environment_id": "{id}", "queries": [{"start": [True, 1, 0], "goal": [18, 18, 0]}]}},
     422, "invalid_input", "queries.0.start.0", "valid number"),
    ("grid resolution a boolean", "POST", "/jobs",
     {"json": {"planners": ["rg"], "environment_id": "{id}", "grid": {"resolution": True}}}, 422, "invalid_input",
     "grid.resolution", "valid number"),
]


@pytest.fixture(scope="module")
def env_id(client) -> str:
    return client.upload_environment(small_env(name="bad-input-target"))["id"]


@pytest.fixture(scope="module")
def http(server):
    with httpx.Client(base_url=server.url, timeout=60) as session:
        yield session


def _local_address(response: httpx.Response):
    return response.extensions["network_stream"].get_extra_info("client_addr")


def _filled(value, env_id: str):
    if isinstance(value, str):
        return value.replace("{id}", env_id)
    if isinstance(value, dict):
        return {k: _filled(v, env_id) for k, v in value.items()}
    return value


def _stored_count(http: httpx.Client) -> int:
    return http.get("/environments", params={"limit": 1}).json()["total"]


@pytest.mark.parametrize(("method", "path", "request_kwargs", "status", "code", "field", "words"),
                         [case[1:] for case in CASES], ids=[case[0] for case in CASES])
def test_bad_input_is_refused_naming_the_field_and_the_connection_survives(http, env_id, method, path, request_kwargs,
                                                                           status, code, field, words):
    stored = _stored_count(http)
    response = http.request(method, path.format(id=env_id), **_filled(request_kwargs, env_id))
    connection = _local_address(response)  # now: once the server closes it, the socket is gone
    assert response.status_code == status, response.text[:500]
    error = response.json()["error"]
    assert (error["code"], error["field"]) == (code, field), error
    assert words in error["message"] and "Traceback" not in response.text
    assert len(error["message"]) < 1000  # the refused input is not echoed back
    after = http.get("/healthz")
    assert after.status_code == 200
    assert _local_address(after) == connection, "the server closed the connection after the refusal"
    assert _stored_count(http) == stored


def test_all_with_known_planners_still_expands(http, env_id):
    response = http.post("/plan", json={"planners": ["rg", "all"], "environment_id": env_id, "grid": SMALL_GRID})
    assert response.status_code == 200, response.text[:500]
    planners = [entry["planner"] for entry in response.json()["result"]["results"]]
    assert planners[0] == "rg" and len(planners) == len(set(planners)) == 7


def test_geojson_media_type_and_the_deepest_allowed_document_are_accepted(http):
    accepted = http.post("/environments", content=json.dumps(collection()).encode(),
                         headers={"content-type": "application/geo+json; charset=utf-8"})
    assert accepted.status_code == 201, accepted.text[:500]
    assert accepted.json()["environment"]["obstacles"][0]["id"] == "block"
    deepest = b'{"name": "deep", "description": "' + b"[" * 100 + b'", "bounds": [0, 0, 1, 1], "units": "m"' + \
        b', "x": ' + b"[" * (MAX_JSON_DEPTH - 1) + b"]" * (MAX_JSON_DEPTH - 1) + b"}"
    # depth 64 passes the depth guard (brackets inside strings do not count); the unknown field is then refused
    error = http.post("/environments", content=deepest, headers={"content-type": "application/json"}).json()["error"]
    assert error["field"] == "x"


def test_bearer_scheme_is_case_insensitive_and_the_token_exact(make_server):
    server = make_server("token", PLANLAB_API_TOKEN="s3cret", PLANLAB_WORKERS="1").start()
    with httpx.Client(base_url=server.url, timeout=60) as session:
        for authorization in ("Bearer s3cret", "bearer s3cret", "BEARER s3cret", "bEaReR  s3cret"):
            response = session.post("/environments", json=small_env(), headers={"Authorization": authorization})
            assert response.status_code == 201, (authorization, response.text[:300])
        for authorization in ("Bearer S3CRET", "Basic s3cret", "Bearers3cret", "s3cret", "Bearer s3cret extra", ""):
            response = session.post("/environments", json=small_env(), headers={"Authorization": authorization})
            assert response.status_code == 401, authorization
            assert response.json()["error"]["field"] == "Authorization"
