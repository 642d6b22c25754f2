"""``/environments``: upload (JSON or a .json/.geojson file), list, get, replace, delete."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Header, Query, Request, Response
from fastapi.concurrency import run_in_threadpool

from ..service import Service
from ..service.errors import ServiceError
from .deps import COMMON, WRITES, errors, service_of
from .errors import UnsupportedMediaType, is_json_media_type, parse_json_body
from .schemas import EnvironmentPage, StoredEnvironment

router = APIRouter(prefix="/environments", tags=["environments"], responses=COMMON)

UPLOAD_SUFFIXES = (".json", ".geojson")
ENVIRONMENT_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            "application/json": {"schema": {"type": "object", "description": "an environment file or a GeoJSON FeatureCollection"}},
            "multipart/form-data": {
                "schema": {"type": "object", "properties": {"file": {"type": "string", "format": "binary"}},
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
            raise ServiceError("upload a .json or .geojson file", "file", "invalid_input")
        return parse_json_body(await upload.read(), "file")
    if not is_json_media_type(content_type):
        raise UnsupportedMediaType(f"send the environment as application/json or as a multipart/form-data file, "
                                   f"not {content_type.split(';')[0].strip()}", "Content-Type")
    return parse_json_body(await request.body())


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
