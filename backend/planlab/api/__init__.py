"""The REST API: thin FastAPI routers over :class:`planlab.service.Service`.

``create_app()`` builds the app; its lifespan starts the service (store, cache,
executor, resubmission of unfinished jobs) and stops it on shutdown.
"""

from __future__ import annotations

import logging
import sys
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from .. import __version__
from ..service import Service, Settings
from . import routes_cspace, routes_environments, routes_jobs, routes_system
from .errors import GuardMiddleware, install_error_handlers

log = logging.getLogger("planlab.api")
#: The GIL switch interval while the API serves (Python's default: 5 ms).  Submissions and the
#: executor's events are CPU-bound Python in threads; at 1 ms the event loop that answers
#: ``GET /jobs/{id}`` gets the GIL back sooner: p95 of those polls during a burst of 300
#: submissions fell by about a third (``benchmarks/burst_probe.py``, docs/api.md).
SWITCH_INTERVAL_S = 0.001


def create_app(settings: Settings | None = None, *, service: Service | None = None,
               preload: Path | None = None) -> FastAPI:
    """The API app; ``preload`` is a directory of environment files stored when the database is empty."""
    settings = settings or (service.settings if service else Settings.from_env())

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        previous_switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        running = service or Service(settings)
        running.start()
        if preload is not None and running.store.count_environments() == 0:
            log.info("loaded %d environments from %s", running.load_directory(preload), preload)
        app.state.service = running
        try:
            yield
        finally:
            running.stop()
            sys.setswitchinterval(previous_switch_interval)

    app = FastAPI(
        title="planlab",
        version=__version__,
        description="Robot path planning as a service: environments, planning jobs on a worker pool, C-space layers.",
        lifespan=lifespan,
    )
    install_error_handlers(app)
    for module in (routes_system, routes_environments, routes_jobs, routes_cspace):
        app.include_router(module.router)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=list(settings.cors_origins), allow_methods=["*"],
                           allow_headers=["*"], expose_headers=["Location", "ETag"])
    app.add_middleware(GuardMiddleware, max_body_bytes=settings.max_body_bytes, token=settings.api_token)
    return app


__all__ = ["create_app"]
