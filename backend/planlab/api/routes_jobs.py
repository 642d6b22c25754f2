"""``/jobs`` and ``/benchmarks``: submit (202), inspect, list, cancel, result, progress events."""

from __future__ import annotations

import asyncio
import json
import time

from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, StreamingResponse

from ..service import Service
from ..service.store import TERMINAL
from .deps import COMMON, SUBMIT_ERRORS, WRITES, accepted, errors, service_of, submitting
from .schemas import BenchmarkRequest, Job, JobPage, JobStatus, PlanNowRequest, PlanNowResponse, PlanRequest

router = APIRouter(tags=["jobs"], responses=COMMON)
EVENT_POLL_S = 0.05  # memory only: a change reaches the stream within 50 ms
#: How often POST /plan looks whether its client is still there while it waits.
PLAN_POLL_S = 0.05
HEARTBEAT_S = 10.0


def _plan_options(body: PlanRequest) -> dict:
    grid = body.grid.model_dump() if body.grid else {}
    return dict(planners=body.planners, environment_id=body.environment_id, environment=body.environment,
                resolution=grid.get("resolution"), theta_steps=grid.get("theta_steps"),
                queries=[q.model_dump() for q in body.queries] if body.queries else None,
                params=body.params, mode=body.cspace_mode, family=body.family)


@router.post("/jobs", status_code=202, response_model=Job, responses=SUBMIT_ERRORS)
async def submit_job(body: PlanRequest, response: Response, service: Service = Depends(service_of)):
    job = await submitting(service.submit_plan, **_plan_options(body))
    return accepted(job, response)


@router.post("/plan", status_code=200, response_model=PlanNowResponse, responses=SUBMIT_ERRORS | {
    202: {"model": Job, "description": "the job did not end within `wait_ms`: follow it as any job"}},
    description="Plan and answer inline: the same job as `POST /jobs`, answered 200 with its result when it ends "
                "within `wait_ms` (a warm C-space and a few queries take tens of ms), else 202 with the job.")
async def plan_now(body: PlanNowRequest, request: Request, service: Service = Depends(service_of)):
    job = await submitting(service.submit_plan, **_plan_options(body), sync=True)
    deadline = time.monotonic() + body.wait_ms / 1000.0
    while True:
        remaining = deadline - time.monotonic()
        state = await run_in_threadpool(service.wait, job["id"], max(0.0, min(PLAN_POLL_S, remaining)))
        if state["status"] in TERMINAL or remaining <= PLAN_POLL_S:
            break
        if state["status"] == "queued" and await request.is_disconnected():
            # Nobody will read it (e.g. a workbench drag moved on): free its place in the queue.
            # A running job is left to finish: stopping it would cost its worker a restart.
            await run_in_threadpool(service.cancel, job["id"])
            return Response(status_code=204)
    job, document = await run_in_threadpool(service.await_result, job["id"], 0.0)
    if job["status"] in TERMINAL:
        return JSONResponse({"job": job, "result": document})
    return JSONResponse(job, status_code=202, headers={"Location": f"/jobs/{job['id']}"})


@router.post("/benchmarks", status_code=202, response_model=Job, responses=SUBMIT_ERRORS, tags=["benchmarks"])
async def submit_benchmark(body: BenchmarkRequest, response: Response, service: Service = Depends(service_of)):
    job = await submitting(service.submit_benchmark, environment_ids=body.environment_ids, queries=body.queries,
                           seed=body.seed, resolutions=body.resolutions, theta_steps=body.theta_steps)
    return accepted(job, response)


@router.get("/jobs", response_model=JobPage)
def list_jobs(status: JobStatus | None = None, environment_id: str | None = None,
              offset: int = Query(0, ge=0, le=10**9), limit: int = Query(100, ge=1, le=1000),
              service: Service = Depends(service_of)):
    return service.list_jobs(status, environment_id, offset, limit)


@router.get("/jobs/{job_id}", response_model=Job, responses=errors(404))
async def get_job(job_id: str, service: Service = Depends(service_of)):
    # The hot path of every polling client: an active or recently ended job is served from
    # the service's memory on the event loop, already in the shape of Job (no validation pass).
    job = service.job_snapshot(job_id)
    if job is None:
        job = await run_in_threadpool(service.get_job, job_id)
    return JSONResponse(job)


@router.get("/jobs/{job_id}/result", responses=errors(404, 409),
            response_model=dict, description="The `planlab plan --json` document (or the benchmark's tables and rows).")
def get_result(job_id: str, service: Service = Depends(service_of)):
    return service.result(job_id)


@router.delete("/jobs/{job_id}", response_model=Job, responses=WRITES | errors(404))
def cancel_job(job_id: str, service: Service = Depends(service_of)):
    return service.cancel(job_id)


@router.get("/jobs/{job_id}/events", response_class=StreamingResponse, responses=errors(404) | {
    200: {"description": "server-sent events, one job object per change, until the job ends",
          "content": {"text/event-stream": {"schema": {"type": "string"}}}}})
async def job_events(job_id: str, request: Request, service: Service = Depends(service_of)):
    async def current() -> dict:
        return service.job_snapshot(job_id) or await run_in_threadpool(service.get_job, job_id)

    job = await current()  # 404 before the stream starts

    async def stream():
        nonlocal job
        last, quiet = None, 0.0
        while True:
            state = (job["status"], job["progress"], job["message"])
            if state != last:
                yield f"event: {job['status']}\ndata: {json.dumps(job)}\n\n"
                last, quiet = state, 0.0
            if job["status"] in TERMINAL or await request.is_disconnected():
                return
            if quiet >= HEARTBEAT_S:
                yield ": keep-alive\n\n"
                quiet = 0.0
            await asyncio.sleep(EVENT_POLL_S)
            quiet += EVENT_POLL_S
            job = await current()

    return StreamingResponse(stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"})
