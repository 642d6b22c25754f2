"""C-space builds (as jobs), layers (run-length JSON or PNG), summary, and wavefront layers of stored environments.

The reads are public when what they show is cached; one that would compute (a C-space
or a wavefront not cached) starts work in the pool, so with ``PLANLAB_API_TOKEN`` set
it needs the token as a write does (401 otherwise, before any job or file exists).
"""

from __future__ import annotations

import io
import math
from typing import Literal

import numpy as np
from fastapi import APIRouter, Depends, Path, Query, Request, Response

from ..service import Service
from ..service.errors import ServiceError
from .deps import COMMON, SUBMIT_ERRORS, accepted, errors, service_of, submitting
from .errors import authorized, token_required
from .schemas import CSpaceBuildRequest, CSpaceLayer, CSpaceSummary, GridRequest, Job, WavefrontLayer

router = APIRouter(prefix="/environments/{env_id}", tags=["cspace"], responses=COMMON | errors(404, 413, 429, 503))

Resolution = Query(None, gt=0, allow_inf_nan=False, description="world units per cell (default: the file's or 200 cells)")
ThetaSteps = Query(None, ge=1, le=3600, description="θ-layers over 360° (default: the file's or 72)")
Mode = Query("exact", description="exact (safe moves) or paper (voxel centres only)")
Layer = Path(..., ge=0, le=3599)
#: What the reads answer without the token when they would start a computation.
COMPUTING_READ = "this read is not cached: answering it starts a computation in the worker pool"
#: The reads may also answer these (401: see COMPUTING_READ).
READ_ERRORS = errors(401)


async def may_compute(request: Request, service: Service = Depends(service_of)) -> bool:
    """Whether this request may start work in the pool: no token configured, or the right one given."""
    return authorized(request.headers.get("authorization"), service.settings.api_token)


def blocked_runs(occupancy: np.ndarray) -> list[list[list[int]]]:
    """Per row, the runs ``[start_i, length]`` of True cells of a boolean ``[ny, nx]`` layer."""
    ny, nx = occupancy.shape
    padded = np.zeros((ny, nx + 2), dtype=np.int8)
    padded[:, 1:-1] = occupancy
    steps = np.diff(padded, axis=1)
    starts, ends = np.argwhere(steps == 1), np.argwhere(steps == -1)  # row-major: starts and ends pair up
    rows: list[list[list[int]]] = [[] for _ in range(ny)]
    for (j, i), (_, end) in zip(starts.tolist(), ends.tolist()):
        rows[j].append([i, end - i])
    return rows


def layer_png(occupancy: np.ndarray) -> bytes:
    """Blocked cells dark, free cells white; north up (row 0 of the grid at the bottom)."""
    from PIL import Image

    pixels = np.where(occupancy[::-1], 40, 255).astype(np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(pixels, mode="L").save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def _check_layer(k: int, nt: int) -> None:
    if k >= nt:
        raise ServiceError(f"layer {k} does not exist: the grid has {nt} θ-layers (0..{nt - 1})", "k", "invalid_input")


@router.post("/cspace/jobs", status_code=202, response_model=Job, responses=SUBMIT_ERRORS)
async def build_cspace(env_id: str, response: Response, body: CSpaceBuildRequest | None = None,
                       service: Service = Depends(service_of)):
    """Build (or find cached) the C-space of this environment on a grid, as a job of kind ``cspace``.

    Its result (``GET /jobs/{id}/result``) is the document of ``GET .../cspace/summary``;
    once it succeeded, the summary and the layers of the same grid are cache hits.
    """
    body = body or CSpaceBuildRequest()
    grid = body.grid or GridRequest()
    job = await submitting(service.submit_cspace, env_id, grid.resolution, grid.theta_steps, body.cspace_mode)
    return accepted(job, response)


@router.get("/cspace/summary", response_model=CSpaceSummary, responses=READ_ERRORS)
def cspace_summary(env_id: str, resolution: float | None = Resolution, theta_steps: int | None = ThetaSteps,
                   mode: Literal["exact", "paper"] = Mode, service: Service = Depends(service_of),
                   compute: bool = Depends(may_compute)):
    found = service.cspace(env_id, resolution, theta_steps, mode, compute=compute)
    return token_required(COMPUTING_READ) if found is None else found[1]


@router.get("/cspace/layers/{k}", response_model=CSpaceLayer, responses=READ_ERRORS | {
    200: {"content": {"application/json": {}, "image/png": {"schema": {"type": "string", "format": "binary"}}}}})
def cspace_layer(env_id: str, k: int = Layer, resolution: float | None = Resolution,
                 theta_steps: int | None = ThetaSteps, format: Literal["json", "png"] = "json",
                 mode: Literal["exact", "paper"] = Mode, service: Service = Depends(service_of),
                 compute: bool = Depends(may_compute)):
    found = service.cspace(env_id, resolution, theta_steps, mode, compute=compute)
    if found is None:
        return token_required(COMPUTING_READ)
    space, _ = found
    grid = space.grid
    _check_layer(k, grid.nt)
    occupancy = space.occupancy[k]
    if format == "png":
        return Response(layer_png(occupancy), media_type="image/png")
    return {"layer": k, "theta_deg": grid.theta_of(k), "shape": [grid.ny, grid.nx], "resolution": grid.resolution,
            "bounds": list(grid.bounds), "rows": blocked_runs(occupancy)}


def _goal(text: str) -> tuple[float, float, float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) == 2:
        values.append(0.0)
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ServiceError("goal must be x,y,theta (three finite numbers, theta in degrees)", "goal", "invalid_input")
    return values[0], values[1], values[2]


@router.get("/wavefront/layers/{k}", response_model=WavefrontLayer, responses=READ_ERRORS)
def wavefront_layer(env_id: str, k: int = Layer, goal: str = Query(..., max_length=200, description="x,y,theta_deg"),
                    resolution: float | None = Resolution, theta_steps: int | None = ThetaSteps,
                    mode: Literal["exact", "paper"] = Mode, service: Service = Depends(service_of),
                    compute: bool = Depends(may_compute)):
    target = _goal(goal)
    found = service.wavefront(env_id, target, resolution, theta_steps, mode, compute=compute)
    if found is None:
        return token_required(COMPUTING_READ)
    values, grid = found
    _check_layer(k, grid.nt)
    return {"layer": k, "theta_deg": grid.theta_of(k), "shape": [grid.ny, grid.nx], "goal": list(target),
            "goal_voxel": list(grid.voxel_of(target)), "values": values[k].tolist()}
