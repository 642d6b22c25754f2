"""The environment model: bounds, polygon obstacles, robot, default start and goal.

This is the contract of the JSON files in ``environments/``, of uploads to the API
and of the CLI (see DESIGN.md).  Angles are in **degrees** here, as in every file and
API; the core converts to radians internally.

Two steps turn untrusted JSON into an :class:`Environment`:

1. pydantic checks the types (finite numbers, lists of pairs, robot kind);
2. :func:`check_environment` checks the geometry (polygons with at least three
   distinct vertices that do not cross themselves and meet the bounds, bounds of positive area, a start
   and goal inside the bounds and free of every obstacle).

Both raise :class:`~planlab.core.errors.InvalidInput` naming the field, e.g.
``obstacles[3] (id "pillar"): self-intersecting polygon``.  A GeoJSON FeatureCollection
goes through pydantic models of its own (:class:`GeoJSONFeatureCollection`) first, so its
errors name the place in the collection (``features[2].geometry.coordinates[0][1]``).
Raw JSON goes through :func:`decode_json`, which refuses documents nested deeper than
:data:`MAX_JSON_DEPTH` before the parser sees them.

>>> env = parse_environment({"name": "tiny", "bounds": [0, 0, 10, 10],
...     "obstacles": [{"id": "box", "polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}],
...     "robot": {"kind": "point"}, "start": [1, 1, 0], "goal": [9, 9, 0]})
>>> env.obstacles[0].id
'box'
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import shapely
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, field_validator
from pydantic_core import PydanticCustomError
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.validation import explain_validity

from .errors import InvalidInput, TooLarge
from .geometry import body_at, clean_ring, obstacle_geometry

#: A JSON number: strict, so that ``true`` and ``"1.5"`` are refused rather than read as 1.0 and 1.5.
FiniteFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Point2 = tuple[FiniteFloat, FiniteFloat]

#: Default upper bound on the number of obstacle and footprint vertices of one environment.
MAX_VERTICES = 10_000
#: Longest name, units or obstacle id (characters): they are shown in lists and messages.
MAX_NAME_LENGTH = 200
#: Longest description (characters).
MAX_DESCRIPTION_LENGTH = 10_000
#: Deepest nesting of arrays and objects in a JSON document (an environment needs 4, GeoJSON 7).
MAX_JSON_DEPTH = 64

Name = Annotated[str, Field(max_length=MAX_NAME_LENGTH)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Obstacle(_Model):
    """A polygon obstacle, convex or not, in either winding."""

    id: Name | None = None
    polygon: list[Point2] = Field(min_length=1)


class PointRobot(_Model):
    """A point (or a disc of radius ``margin``); its θ is ignored, its C-space has one layer."""

    kind: Literal["point"] = "point"
    margin: FiniteFloat = Field(default=0.0, ge=0.0)


class PolygonRobot(_Model):
    """A rigid footprint in the box frame, pushed by robots that need ``margin`` around it.

    ``margin`` is the paper's "virtual size expansion": the footprint is grown by this
    distance (a Minkowski sum with a disc) before the C-space is built, so that the
    pushing robots always fit between the box and the obstacles.
    """

    kind: Literal["polygon"] = "polygon"
    footprint: list[Point2] = Field(min_length=1)
    margin: FiniteFloat = Field(default=0.0, ge=0.0)


Robot = Annotated[Union[PointRobot, PolygonRobot], Field(discriminator="kind")]


class GridSpec(_Model):
    """The discretisation of the C-space: world units per cell and θ-layers over 360°."""

    resolution: FiniteFloat = Field(gt=0.0)
    theta_steps: int = Field(default=72, ge=1, le=3600, strict=True)


class Environment(_Model):
    """Bounds + obstacles + robot + default start/goal (``[x, y, theta_deg]``)."""

    name: Name = "unnamed"
    description: Annotated[str, Field(max_length=MAX_DESCRIPTION_LENGTH)] | None = None
    units: Name = "m"
    bounds: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
    obstacles: list[Obstacle] = Field(default_factory=list)
    robot: Robot = Field(default_factory=PointRobot)
    start: tuple[FiniteFloat, FiniteFloat, FiniteFloat] | None = None
    goal: tuple[FiniteFloat, FiniteFloat, FiniteFloat] | None = None
    grid: GridSpec | None = None

    @field_validator("start", "goal", mode="before")
    @classmethod
    def _theta_defaults_to_zero(cls, value: Any) -> Any:
        if isinstance(value, (list, tuple)) and len(value) == 2:
            return (*value, 0.0)
        return value

    def label(self, index: int) -> str:
        """How messages name obstacle ``index``: ``obstacles[3] (id "pillar")``."""
        obstacle_id = self.obstacles[index].id
        return f'obstacles[{index}] (id "{obstacle_id}")' if obstacle_id else f"obstacles[{index}]"

    def to_json(self) -> dict:
        """The environment as its JSON file (the inverse of :func:`parse_environment`)."""
        return self.model_dump(mode="json", exclude_none=True)


# --------------------------------------------------------------------------- JSON text

#: A JSON string, or an unterminated one running to the end: one match from each quote, never a retry.
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*(?:"|\\?\Z)', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")


def json_depth(text: bytes | str) -> int:
    """How deeply arrays and objects nest in JSON ``text`` (0 for a scalar), without parsing it.

    Brackets inside strings do not count.  Linear in the length of the text and exact for
    every prefix the parser would accept, so it bounds the parser's recursion.

    >>> json_depth('{"a": [[1, "]]]"], {}]}')
    3
    """
    if isinstance(text, bytes):
        text = text.decode(json.detect_encoding(text), "replace")
    brackets = _JSON_STRING.sub("", text).encode("utf-8", "replace").translate(None, _NOT_BRACKETS)
    if not brackets:
        return 0
    # "[" and "{" are 0x5B and 0x7B, "]" and "}" 0x5D and 0x7D: bit 2 (value 4) tells a closer.
    steps = 1 - ((np.frombuffer(brackets, dtype=np.uint8) & 4) >> 1).astype(np.int32)
    return int(np.cumsum(steps).max())


def check_json_depth(text: bytes | str, field: str = "body") -> None:
    """Refuse JSON ``text`` nested deeper than :data:`MAX_JSON_DEPTH` (:class:`InvalidInput` naming ``field``)."""
    depth = json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise InvalidInput(field, f"JSON nested {depth} deep, over the limit of {MAX_JSON_DEPTH}")


def decode_json(raw: bytes | str, field: str = "body") -> Any:
    """Parse JSON text; refuse invalid text and nesting deeper than :data:`MAX_JSON_DEPTH`.

    Raises :class:`InvalidInput` naming ``field``; the depth is checked before parsing, so
    no document makes the parser recurse without bound.
    """
    try:
        text = raw if isinstance(raw, str) else raw.decode(json.detect_encoding(raw), "surrogatepass")
    except UnicodeDecodeError as error:
        raise InvalidInput(field, f"not valid JSON ({error})") from None
    check_json_depth(text, field)
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise InvalidInput(field, f"not valid JSON (line {error.lineno}, column {error.colno}: {error.msg})") from None


# --------------------------------------------------------------------------- parsing

#: pydantic names the tag of a discriminated union in an error's location; a reader needs only the field.
_UNION_TAGS = {"robot": {"point", "polygon"}, "geometry": {"Polygon", "MultiPolygon"}}


def _pydantic_location(data: Any, loc: tuple) -> str:
    """``('obstacles', 3, 'polygon', 1)`` -> ``obstacles[3] (id "pillar").polygon[1]``."""
    text = ""
    node = data
    key = None
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
            if text.startswith("obstacles[") and text.count("[") == 1 and isinstance(node, list):
                if 0 <= part < len(node) and isinstance(node[part], dict) and node[part].get("id"):
                    text += f' (id "{node[part]["id"]}")'
        elif part in _UNION_TAGS.get(key, ()):
            continue
        else:
            text += ("." if text else "") + str(part)
        key = part
        node = node[part] if isinstance(node, (dict, list)) and _has(node, part) else None
    return text


def _has(node: Any, key: Any) -> bool:
    if isinstance(node, dict):
        return key in node
    return isinstance(key, int) and 0 <= key < len(node)


#: What each nesting level of a geometry's ``coordinates`` holds, for messages.
_COORDINATE_LEVELS = {
    "Polygon": ("a list of linear rings", "a linear ring (a list of [x, y] positions)", "a position [x, y]", "a number"),
    "MultiPolygon": ("a list of polygons", "a polygon (a list of linear rings)",
                     "a linear ring (a list of [x, y] positions)", "a position [x, y]", "a number"),
}


def _json_kind(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, (int, float)):
        return "a number"
    return {str: "a string", list: "a list", dict: "an object"}.get(type(value), type(value).__name__)


def _message(detail: dict) -> str:
    kind, loc, value = detail["type"], tuple(detail["loc"]), detail.get("input")
    if kind == "finite_number":
        return "non-finite number (NaN or infinity)"
    if kind in ("list_type", "float_type") and "coordinates" in loc:
        at = loc.index("coordinates")
        levels = _COORDINATE_LEVELS.get(loc[at - 1], ())
        if len(loc) - at - 1 < len(levels):
            return f"expected {levels[len(loc) - at - 1]}, got {_json_kind(value)}"
    if kind in ("float_type", "int_type"):
        return f"expected {'a number' if kind == 'float_type' else 'an integer'}, got {_json_kind(value)}"
    return detail["msg"]


def _first_error(data: Any, error: ValidationError, prefix: str = "") -> InvalidInput:
    detail = error.errors(include_url=False)[0]
    location = _pydantic_location(data, tuple(detail["loc"]))
    field = ".".join(part for part in (prefix, location) if part) or "environment"
    return InvalidInput(field, _message(detail))


def parse_environment(data: Any, *, max_vertices: int = MAX_VERTICES) -> Environment:
    """Validate a decoded JSON document (environment or GeoJSON) into an :class:`Environment`.

    Raises :class:`InvalidInput` for the first problem found, naming its field.
    """
    if not isinstance(data, dict):
        raise InvalidInput("environment", "expected a JSON object")
    data, origin = _from_geojson(data)
    try:
        try:
            env = Environment.model_validate(data)
        except ValidationError as error:
            raise _first_error(data, error) from None
        check_environment(env, max_vertices=max_vertices)
    except InvalidInput as error:
        raise origin.locate(error) from None
    return env


def load_environment(path: str | Path, *, max_vertices: int = MAX_VERTICES) -> Environment:
    """Read and validate an environment (or GeoJSON) file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InvalidInput("file", f"cannot read {path}: {error.strerror or error}") from None
    return parse_environment(decode_json(text, "file"), max_vertices=max_vertices)


# --------------------------------------------------------------------------- GeoJSON


class _GeoJSON(BaseModel):
    # RFC 7946 §6.1: a GeoJSON object may carry foreign members; they are ignored.
    model_config = ConfigDict(extra="ignore")


def _feature_id(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return str(value)
    raise PydanticCustomError("feature_id", "expected a string or a number, got {kind}", {"kind": _json_kind(value)})


#: RFC 7946 §3.2: a feature's id is a string or a number; planlab keeps it as a string.
FeatureId = Annotated[str, BeforeValidator(_feature_id)]
#: x, y and, ignored, an altitude.
Position = Annotated[list[FiniteFloat], Field(min_length=2)]
LinearRing = Annotated[list[Position], Field(min_length=1)]
PolygonRings = Annotated[list[LinearRing], Field(min_length=1)]


class GeoJSONPolygon(_GeoJSON):
    type: Literal["Polygon"]
    coordinates: PolygonRings


class GeoJSONMultiPolygon(_GeoJSON):
    type: Literal["MultiPolygon"]
    coordinates: list[PolygonRings]


class GeoJSONProperties(_GeoJSON):
    """The members planlab reads: a feature's ``id`` (when the feature has none) and a collection's ``name``."""

    id: FeatureId | None = None
    name: str | None = None


class GeoJSONFeature(_GeoJSON):
    type: Literal["Feature"] = "Feature"
    id: FeatureId | None = None
    properties: GeoJSONProperties | None = None
    geometry: Annotated[Union[GeoJSONPolygon, GeoJSONMultiPolygon], Field(discriminator="type")]

    def obstacle_id(self) -> str | None:
        return self.id if self.id is not None else (self.properties.id if self.properties else None)


class GeoJSONFeatureCollection(_GeoJSON):
    """A FeatureCollection of Polygons and MultiPolygons, each solid part an obstacle.

    ``planlab`` is the foreign member that carries the rest of an environment (``bounds``,
    ``robot``, ``start``, ``goal``, ``name`` ...); the environment model checks its fields.
    """

    type: Literal["FeatureCollection"]
    features: list[GeoJSONFeature]
    properties: GeoJSONProperties | None = None
    planlab: dict[str, Any] | None = None

    def obstacles(self, field: str) -> tuple[list[dict], list[str]]:
        """The obstacles of the collection, and where each comes from (``features[2]``) for messages."""
        obstacles: list[dict] = []
        sources: list[str] = []
        for index, feature in enumerate(self.features):
            where = f"{field}[{index}]"
            geometry = feature.geometry
            single = geometry.type == "Polygon"
            parts = [geometry.coordinates] if single else geometry.coordinates
            base_id = feature.obstacle_id()
            for part, rings in enumerate(parts):
                part_where = where if single else f"{where}.geometry.coordinates[{part}]"
                if len(rings) > 1:
                    hole = f"{where}.geometry.coordinates" + ("[1]" if single else f"[{part}][1]")
                    raise InvalidInput(hole, "polygons with holes are not supported; give each solid part as a polygon")
                obstacle_id = base_id if base_id is None or single or len(parts) == 1 else f"{base_id}-{part}"
                obstacles.append({"id": obstacle_id, "polygon": [position[:2] for position in rings[0]]})
                sources.append(part_where)
        return obstacles, sources


_OBSTACLE_FIELD = re.compile(r"obstacles\[(\d+)\]")
_FIELD_HEAD = re.compile(r"[A-Za-z_]*")


class _Origin:
    """Where the fields of an environment built from GeoJSON are in the document, to name them in errors."""

    def __init__(self, fields: dict[str, str] | None = None, obstacles: list[str] | None = None):
        self.fields = fields or {}
        self.obstacles = obstacles or []

    def locate(self, error: InvalidInput) -> InvalidInput:
        field = error.field
        obstacle = _OBSTACLE_FIELD.match(field)
        if obstacle and int(obstacle[1]) < len(self.obstacles):
            field = self.obstacles[int(obstacle[1])] + field[obstacle.end():]
        else:
            head = _FIELD_HEAD.match(field)[0]
            field = self.fields.get(head, head) + field[len(head):]
        return error if field == error.field else type(error)(field, error.reason)


def _validate_geojson(collection: dict, field: str) -> GeoJSONFeatureCollection:
    try:
        return GeoJSONFeatureCollection.model_validate(collection)
    except ValidationError as error:
        raise _first_error(collection, error, field) from None


def _from_geojson(data: dict) -> tuple[dict, _Origin]:
    """Accept a GeoJSON FeatureCollection of Polygons, bare or as the ``obstacles`` field.

    A bare collection may carry the rest of the environment in a foreign member
    ``"planlab": {"bounds", "robot", "start", "goal", "name"}``; without it the bounds
    are the obstacles' bounding box grown by 5 % and the robot is a point.
    """
    if data.get("type") == "FeatureCollection":
        collection = _validate_geojson(data, "")
        extra = dict(collection.planlab or {})
        if "obstacles" in extra:
            raise InvalidInput("planlab.obstacles", "the obstacles of a FeatureCollection are its features")
        obstacles, sources = collection.obstacles("features")
        fields = {key: f"planlab.{key}" for key in extra} | {"obstacles": "features"}
        if "bounds" not in extra:
            if not obstacles:
                raise InvalidInput("features", "a FeatureCollection without obstacles needs planlab.bounds")
            xs = [p[0] for o in obstacles for p in o["polygon"]]
            ys = [p[1] for o in obstacles for p in o["polygon"]]
            pad = 0.05 * max(max(xs) - min(xs), max(ys) - min(ys), 1e-9)
            extra["bounds"] = [min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad]
        if "name" not in extra:
            name = collection.properties.name if collection.properties else None
            extra["name"] = "imported" if name is None else name
            fields["name"] = "properties.name"
        return {**extra, "obstacles": obstacles}, _Origin(fields, sources)
    embedded = data.get("obstacles")
    if isinstance(embedded, dict) and embedded.get("type") == "FeatureCollection":
        obstacles, sources = _validate_geojson(embedded, "obstacles").obstacles("obstacles.features")
        return {**data, "obstacles": obstacles}, _Origin(obstacles=sources)
    return data, _Origin()


# --------------------------------------------------------------------------- geometry checks


def polygon_problem(points) -> str | None:
    """Why ``points`` is not a usable simple polygon, or None when it is."""
    ring = clean_ring(points)
    if len(ring) < 3:
        return f"fewer than 3 distinct vertices ({len(ring)})"
    polygon = ShapelyPolygon(ring)
    if polygon.convex_hull.area <= 0.0:
        return "zero-area polygon (all vertices on one line)"
    if not polygon.is_valid or polygon.area <= 0.0:
        reason = explain_validity(polygon)
        if "Self-intersection" in reason or "self-intersection" in reason.lower():
            return "self-intersecting polygon"
        return f"invalid polygon ({reason})"
    return None


def check_environment(env: Environment, *, max_vertices: int = MAX_VERTICES) -> None:
    """Check the geometry of ``env``; raise :class:`InvalidInput` for the first problem."""
    x0, y0, x1, y1 = env.bounds
    if not (x1 > x0 and y1 > y0):
        raise InvalidInput("bounds", f"zero or negative area: [{x0}, {y0}, {x1}, {y1}] needs x1 > x0 and y1 > y0")
    vertices = sum(len(o.polygon) for o in env.obstacles)
    if isinstance(env.robot, PolygonRobot):
        vertices += len(env.robot.footprint)
    if vertices > max_vertices:
        raise TooLarge("obstacles", f"{vertices} vertices, over the limit of {max_vertices}")
    for index, obstacle in enumerate(env.obstacles):
        problem = polygon_problem(obstacle.polygon)
        if problem:
            raise InvalidInput(env.label(index), problem)
    ids = [o.id for o in env.obstacles if o.id]
    duplicate = next((i for i in ids if ids.count(i) > 1), None)
    if duplicate is not None:
        raise InvalidInput("obstacles", f'id "{duplicate}" is used by more than one obstacle')
    if isinstance(env.robot, PolygonRobot):
        problem = polygon_problem(env.robot.footprint)
        if problem:
            raise InvalidInput("robot.footprint", problem)
    obstacles = obstacle_geometry(env)
    bounds_box = shapely.box(x0, y0, x1, y1)
    for index, geometry in enumerate(obstacles):
        if not geometry.intersects(bounds_box):  # a typo in a coordinate or in the bounds, most likely
            raise InvalidInput(env.label(index), f"lies entirely outside the bounds [{x0:g}, {y0:g}, {x1:g}, {y1:g}]")
    for field in ("start", "goal"):
        configuration = getattr(env, field)
        if configuration is not None:
            check_configuration(env, configuration, field, obstacles=obstacles, bounds_box=bounds_box)


def check_configuration(env: Environment, configuration, field: str, *, obstacles=None, bounds_box=None) -> None:
    """Refuse a configuration outside the bounds or in collision (naming the obstacle)."""
    if obstacles is None:
        obstacles = obstacle_geometry(env)
    x, y, theta = configuration
    if not all(math.isfinite(v) for v in (x, y, theta)):
        raise InvalidInput(field, "non-finite number (NaN or infinity)")
    x0, y0, x1, y1 = env.bounds
    if bounds_box is None:
        bounds_box = shapely.box(x0, y0, x1, y1)
    where = f"({x:g}, {y:g}, {theta:g}°)"
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise InvalidInput(field, f"{where} lies outside the bounds [{x0:g}, {y0:g}, {x1:g}, {y1:g}]")
    body = body_at(env.robot, (x, y, theta))
    margin_text = f" (with margin {env.robot.margin:g})" if env.robot.margin else ""
    if not bounds_box.covers(body):
        raise InvalidInput(field, f"the robot{margin_text} at {where} leaves the bounds")
    for index, geometry in enumerate(obstacles):
        if geometry.intersects(body):
            raise InvalidInput(field, f"the robot{margin_text} at {where} collides with {env.label(index)}")
