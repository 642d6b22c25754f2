"""Shared pieces of the routers: the service of the running app and the documented errors."""

from __future__ import annotations

from fastapi import Request

from ..service import Service
from .schemas import ErrorBody


def service_of(request: Request) -> Service:
    return request.app.state.service


def errors(*statuses: int) -> dict:
    """OpenAPI ``responses`` entries for error statuses (all share the error body)."""
    return {status: {"model": ErrorBody} for status in statuses}


#: Every route may answer these.
COMMON = errors(422, 500)
#: Routes that write may also answer these.
WRITES = errors(401, 413)
