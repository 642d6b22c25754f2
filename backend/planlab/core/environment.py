"""The environment model: bounds, polygon obstacles, robot, default start and goal.

This is the contract of the JSON files in ``environments/``, of uploads to the API
and of the CLI (see DESIGN.md).  Angles are in **degrees** here, as in every file and
API; the core converts to radians internally.

Two steps turn untrusted JSON into an :class:`Environment`:

1. pydantic checks the types (finite numbers, lists of pairs, robot kind);
2. :func:`check_environment` checks the geometry (polygons with at least three
   distinct vertices that do not cross themselves, bounds of positive area, a start
   and goal inside the bounds and free of every obstacle).

Both raise :class:`~planlab.core.errors.InvalidInput` naming the field, e.g.
``obstacles[3] (id "pillar"): self-intersecting polygon``.

>>> env = parse_environment({"name": "tiny", "bounds": [0, 0, 10, 10],
...     "obstacles": [{"id": "box", "polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}],
...     "robot": {"kind": "point"}, "start": [1, 1, 0], "goal": [9, 9, 0]})
>>> env.obstacles[0].id
'box'
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import shapely
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.validation import explain_validity

from .errors import InvalidInput, TooLarge
from .geometry import body_at, clean_ring, obstacle_geometry

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Point2 = tuple[FiniteFloat, FiniteFloat]

#: Default upper bound on the number of obstacle and footprint vertices of one environment.
MAX_VERTICES = 10_000


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Obstacle(_Model):
    """A polygon obstacle, convex or not, in either winding."""

    id: str | None = None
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
    theta_steps: int = Field(default=72, ge=1, le=3600)


class Environment(_Model):
    """Bounds + obstacles + robot + default start/goal (``[x, y, theta_deg]``)."""

    name: str = "unnamed"
    description: str | None = None
    units: str = "m"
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


# --------------------------------------------------------------------------- parsing


def _pydantic_location(data: Any, loc: tuple) -> str:
    """``('obstacles', 3, 'polygon', 1)`` -> ``obstacles[3] (id "pillar").polygon[1]``."""
    text = ""
    node = data
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
            if text.startswith("obstacles[") and text.count("[") == 1 and isinstance(node, list):
                if 0 <= part < len(node) and isinstance(node[part], dict) and node[part].get("id"):
                    text += f' (id "{node[part]["id"]}")'
        elif part in ("point", "polygon") and text == "robot":
            continue  # the discriminated union's tag adds nothing for a reader
        else:
            text += ("." if text else "") + str(part)
        node = node[part] if isinstance(node, (dict, list)) and _has(node, part) else None
    return text


def _has(node: Any, key: Any) -> bool:
    if isinstance(node, dict):
        return key in node
    return isinstance(key, int) and 0 <= key < len(node)


def _first_error(data: Any, error: ValidationError) -> InvalidInput:
    detail = error.errors(include_url=False)[0]
    message = detail["msg"]
    if detail["type"] in ("finite_number",):
        message = "non-finite number (NaN or infinity)"
    return InvalidInput(_pydantic_location(data, tuple(detail["loc"])) or "environment", message)


def parse_environment(data: Any, *, max_vertices: int = MAX_VERTICES) -> Environment:
    """Validate a decoded JSON document (environment or GeoJSON) into an :class:`Environment`.

    Raises :class:`InvalidInput` for the first problem found, naming its field.
    """
    if not isinstance(data, dict):
        raise InvalidInput("environment", "expected a JSON object")
    data = _from_geojson(data)
    try:
        env = Environment.model_validate(data)
    except ValidationError as error:
        raise _first_error(data, error) from None
    check_environment(env, max_vertices=max_vertices)
    return env


def load_environment(path: str | Path, *, max_vertices: int = MAX_VERTICES) -> Environment:
    """Read and validate an environment (or GeoJSON) file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InvalidInput("file", f"cannot read {path}: {error.strerror or error}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise InvalidInput("file", f"not valid JSON (line {error.lineno}, column {error.colno}: {error.msg})") from None
    return parse_environment(data, max_vertices=max_vertices)


# --------------------------------------------------------------------------- GeoJSON


def _from_geojson(data: dict) -> dict:
    """Accept a GeoJSON FeatureCollection of Polygons, bare or as the ``obstacles`` field.

    A bare collection may carry the rest of the environment in a foreign member
    ``"planlab": {"bounds", "robot", "start", "goal", "name"}``; without it the bounds
    are the obstacles' bounding box grown by 5 % and the robot is a point.
    """
    if data.get("type") == "FeatureCollection":
        extra = dict(data.get("planlab") or {})
        obstacles = _geojson_obstacles(data, "features")
        if "bounds" not in extra:
            if not obstacles:
                raise InvalidInput("features", "a FeatureCollection without obstacles needs planlab.bounds")
            xs = [p[0] for o in obstacles for p in o["polygon"] if _is_number(p[0])]
            ys = [p[1] for o in obstacles for p in o["polygon"] if _is_number(p[1])]
            if not xs or not ys:
                raise InvalidInput("features", "no finite coordinates")
            pad = 0.05 * max(max(xs) - min(xs), max(ys) - min(ys), 1e-9)
            extra["bounds"] = [min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad]
        extra.setdefault("name", (data.get("properties") or {}).get("name", "imported"))
        return {**extra, "obstacles": obstacles}
    obstacles = data.get("obstacles")
    if isinstance(obstacles, dict) and obstacles.get("type") == "FeatureCollection":
        return {**data, "obstacles": _geojson_obstacles(obstacles, "obstacles.features")}
    return data


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _geojson_obstacles(collection: dict, field: str) -> list[dict]:
    features = collection.get("features")
    if not isinstance(features, list):
        raise InvalidInput(field, "expected a list of GeoJSON features")
    obstacles: list[dict] = []
    for index, feature in enumerate(features):
        where = f"{field}[{index}]"
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        if not isinstance(geometry, dict):
            raise InvalidInput(where, "feature without a geometry")
        props = feature.get("properties") or {}
        base_id = feature.get("id", props.get("id"))
        kind = geometry.get("type")
        if kind == "Polygon":
            polygons = [geometry.get("coordinates")]
        elif kind == "MultiPolygon":
            polygons = geometry.get("coordinates") or []
        else:
            raise InvalidInput(where, f"geometry type {kind!r} is not a Polygon")
        for part, rings in enumerate(polygons):
            if not isinstance(rings, list) or not rings:
                raise InvalidInput(where, "polygon without coordinates")
            if len(rings) > 1:
                raise InvalidInput(where, "polygons with holes are not supported; give each solid part as a polygon")
            ring = rings[0]
            obstacle_id = None if base_id is None else str(base_id)
            if obstacle_id is not None and len(polygons) > 1:
                obstacle_id = f"{obstacle_id}-{part}"
            obstacles.append({"id": obstacle_id, "polygon": [p[:2] if isinstance(p, list) else p for p in ring]})
    return obstacles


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
