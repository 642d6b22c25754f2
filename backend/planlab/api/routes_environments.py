"""``/environments``: upload (JSON, a .json/.geojson file, an SVG drawing or a ROS map), list, get, replace, delete.

A multipart upload's ``file`` picks the format by its suffix (the name is never used as
a path): ``.json``/``.geojson`` as the environment file; ``.svg`` traced by
:func:`planlab.core.mapimport.from_svg`; ``.yaml``/``.yml`` a ROS ``map_server`` map whose
image comes as a second part ``image`` (``.pgm``/``.png``), traced by
:func:`planlab.core.mapimport.from_ros_map`.  Optional form fields for the two imports:
``name``, ``robot`` (JSON, e.g. ``{"kind": "point", "margin": 0.2}``), ``start`` and
``goal`` (JSON lists); ``scale`` and ``units`` (SVG); ``unknown`` (ROS: ``occupied`` or
``free``).  Errors name the line, key or element.
"""

from __future__ import annotations

from fastapi import APIRouter, Depends, Header, Query, Request, Response
from fastapi.concurrency import run_in_threadpool

from ..service import Service
from ..service.errors import ServiceError
from .deps import COMMON, WRITES, errors, service_of
from .errors import UnsupportedMediaType, is_json_media_type, parse_json_body
from .schemas import EnvironmentPage, StoredEnvironment

router = APIRouter(prefix="/environments", tags=["environments"], responses=COMMON)

UPLOAD_SUFFIXES = (".json", ".geojson", ".svg", ".yaml", ".yml")
IMAGE_SUFFIXES = (".pgm", ".png")
ENVIRONMENT_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            "application/json": {"schema": {"type": "object", "description": "an environment file or a GeoJSON FeatureCollection"}},
            "multipart/form-data": {
                "schema": {"type": "object", "properties": {
                    "file": {"type": "string", "format": "binary", "description": ".json, .geojson, .svg or a ROS map's .yaml"},
                    "image": {"type": "string", "format": "binary", "description": "the ROS map's .pgm or .png"},
                    "name": {"type": "string"}, "robot": {"type": "string", "description": "JSON"},
                    "start": {"type": "string", "description": "JSON [x, y(, theta)]"},
                    "goal": {"type": "string", "description": "JSON [x, y(, theta)]"},
                    "scale": {"type": "number"}, "units": {"type": "string"},
                    "unknown": {"type": "string", "enum": ["occupied", "free"]}},
                           "required": ["file"]}
            },
        },
    }
}


async def _environment_document(request: Request):
    content_type = request.headers.get("content-type", "")
    if content_type.lower().startswith("multipart/form-data"):
        form = await request.form()
        upload = form.get("file")
        if upload is None or isinstance(upload, str):
            raise ServiceError("a multipart upload needs a file part named 'file'", "file", "invalid_input")
        # The file name only picks the format; it is never used as a path.
        name = (upload.filename or "").lower()
        if not name.endswith(UPLOAD_SUFFIXES):
            raise ServiceError("upload a .json, .geojson or .svg file, or a ROS map's .yaml with its image",
                               "file", "invalid_input")
        if name.endswith((".json", ".geojson")):
            return parse_json_body(await upload.read(), "file")
        return await _imported(form, name, await upload.read())
    if not is_json_media_type(content_type):
        raise UnsupportedMediaType(f"send the environment as application/json or as a multipart/form-data file, "
                                   f"not {content_type.split(';')[0].strip()}", "Content-Type")
    return parse_json_body(await request.body())


def _form_json(form, key: str):
    value = form.get(key)
    if value is None:
        return None
    if not isinstance(value, str):
        raise ServiceError(f"'{key}' is a form field, not a file", key, "invalid_input")
    return parse_json_body(value.encode(), key)


def _form_number(form, key: str, default: float) -> float:
    value = form.get(key)
    if value is None:
        return default
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ServiceError(f"must be a number, got {value!r}", key, "invalid_input") from None
    if not (number > 0 and number < float("inf")):
        raise ServiceError(f"must be a positive finite number, got {value!r}", key, "invalid_input")
    return number


async def _imported(form, name: str, data: bytes) -> dict:
    """The environment document of an uploaded SVG drawing or ROS map (traced in a worker thread)."""
    from ..core import mapimport

    options = {"robot": _form_json(form, "robot"), "start": _form_json(form, "start"), "goal": _form_json(form, "goal")}
    if isinstance(form.get("name"), str):
        options["name"] = form.get("name")
    if name.endswith(".svg"):
        units = form.get("units")
        return await run_in_threadpool(mapimport.from_svg, data, scale=_form_number(form, "scale", 1.0),
                                       units=units if isinstance(units, str) else "px", **options)
    image = form.get("image")
    if image is None or isinstance(image, str):
        raise ServiceError("a ROS map's .yaml needs its image as a second file part named 'image'", "image", "invalid_input")
    if not (image.filename or "").lower().endswith(IMAGE_SUFFIXES):
        raise ServiceError("the ROS map's image must be a .pgm or .png file", "image", "invalid_input")
    unknown = form.get("unknown", "occupied")
    if unknown not in ("occupied", "free"):
        raise ServiceError(f"must be 'occupied' or 'free', got {unknown!r}", "unknown", "invalid_input")
    try:
        yaml_text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ServiceError("the ROS map's .yaml is not UTF-8 text", "file", "invalid_input") from None
    return await run_in_threadpool(mapimport.from_ros_map, yaml_text, await image.read(), unknown=unknown, **options)


@router.post("", status_code=201, response_model=StoredEnvironment, openapi_extra=ENVIRONMENT_BODY,
             responses=WRITES | errors(415))
async def create_environment(request: Request, response: Response, service: Service = Depends(service_of)):
    document = await _environment_document(request)
    stored = await run_in_threadpool(service.create_environment, document)
    response.headers["Location"] = f"/environments/{stored['id']}"
    response.headers["ETag"] = f'"{stored["revision"]}"'
    return stored


@router.get("", response_model=EnvironmentPage)
def list_environments(offset: int = Query(0, ge=0, le=10**9), limit: int = Query(50, ge=1, le=500),
                      service: Service = Depends(service_of)):
    return service.list_environments(offset, limit)


@router.get("/{env_id}", response_model=StoredEnvironment, responses=errors(404))
def get_environment(env_id: str, response: Response, service: Service = Depends(service_of)):
    stored = service.get_environment(env_id)
    response.headers["ETag"] = f'"{stored["revision"]}"'
    return stored


def _revision(if_match: str | None) -> int | None:
    if if_match is None:
        return None
    value = if_match.strip().removeprefix("W/").strip('"')
    if not value.isdigit():
        raise ServiceError("If-Match must be the environment's revision number", "If-Match", "invalid_input")
    return int(value)


@router.put("/{env_id}", response_model=StoredEnvironment, openapi_extra=ENVIRONMENT_BODY,
            responses=WRITES | errors(404, 409, 415))
async def replace_environment(env_id: str, request: Request, response: Response,
                              if_match: str | None = Header(None, description="revision the edit is based on"),
                              service: Service = Depends(service_of)):
    revision = _revision(if_match)
    document = await _environment_document(request)
    stored = await run_in_threadpool(service.update_environment, env_id, document, revision)
    response.headers["ETag"] = f'"{stored["revision"]}"'
    return stored


@router.delete("/{env_id}", status_code=204, response_class=Response, responses=WRITES | errors(404))
def delete_environment(env_id: str, service: Service = Depends(service_of)):
    service.delete_environment(env_id)
    return Response(status_code=204)
