"""Health, readiness and the planner registry."""

from __future__ import annotations

from fastapi import APIRouter, Depends
from fastapi.responses import JSONResponse

from .. import __version__
from ..planners import PLANNERS
from ..service import Service
from .deps import COMMON, service_of
from .schemas import Health, Planner, Ready

router = APIRouter(tags=["system"], responses=COMMON)


@router.get("/healthz", response_model=Health)
def healthz():
    return {"status": "ok", "version": __version__}


@router.get("/readyz", response_model=Ready, responses={503: {"model": Ready}})
def readyz(service: Service = Depends(service_of)):
    state = service.ready()
    return JSONResponse(state, status_code=200 if state["status"] == "ok" else 503)


@router.get("/planners", response_model=list[Planner], tags=["planners"])
def planners():
    return [spec.describe() for spec in PLANNERS.values()]
