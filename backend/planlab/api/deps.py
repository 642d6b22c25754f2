"""Shared pieces of the routers: the service of the running app and the documented errors."""

from __future__ import annotations

from fastapi import Request, Response

from ..service import Service
from .schemas import ErrorBody


def service_of(request: Request) -> Service:
    return request.app.state.service


def accepted(job: dict, response: Response) -> dict:
    """A submitted job, with ``Location`` pointing at it (the route answers 202)."""
    response.headers["Location"] = f"/jobs/{job['id']}"
    return job


def errors(*statuses: int) -> dict:
    """OpenAPI ``responses`` entries for error statuses (all share the error body)."""
    return {status: {"model": ErrorBody} for status in statuses}


#: Every route may answer these.
COMMON = errors(422, 500)
#: Routes that write may also answer these.
WRITES = errors(401, 413)
#: Routes that submit a job may also answer these.
SUBMIT_ERRORS = WRITES | errors(404, 429, 503)
