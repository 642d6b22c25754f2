"""Shared pieces of the routers: the service of the running app and the documented errors."""

from __future__ import annotations

from functools import partial
from typing import Any, Callable

import anyio
from fastapi import Request, Response

from ..service import Service
from .schemas import ErrorBody


#: Submissions are CPU-bound Python (validation, SQLAlchemy) and the SQLite store takes one writer
#: at a time: run a few at once, not one per waiting client, or a burst of them keeps the GIL from
#: the event loop that answers ``GET /jobs/{id}``.
_SUBMISSIONS = anyio.CapacityLimiter(2)


async def submitting(function: Callable[..., Any], *args, **kwargs) -> Any:
    """``function(*args, **kwargs)`` in a thread, at most two submissions at a time."""
    return await anyio.to_thread.run_sync(partial(function, *args, **kwargs), limiter=_SUBMISSIONS)


async def service_of(request: Request) -> Service:
    # async: FastAPI would run a plain function in the thread pool, one hop per request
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
