"""Request and response models of the REST API (their JSON schemas are the OpenAPI document)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from ..core.environment import FiniteFloat

#: An integer of a request body: strict, so that ``true`` is refused rather than read as 1.
StrictInt = Annotated[int, Field(strict=True)]


class ErrorDetail(BaseModel):
    code: str
    message: str
    field: str | None = None


class ErrorBody(BaseModel):
    error: ErrorDetail


class StoredEnvironment(BaseModel):
    id: str
    revision: int
    name: str
    created_at: str
    updated_at: str
    environment: dict[str, Any] = Field(description="The environment file JSON (see DESIGN.md)")


class EnvironmentPage(BaseModel):
    items: list[StoredEnvironment]
    total: int
    offset: int
    limit: int


JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class Job(BaseModel):
    id: str
    kind: Literal["plan", "benchmark", "cspace"]
    status: JobStatus
    progress: float
    message: str
    created_at: str
    started_at: str | None
    finished_at: str | None
    timings_ms: dict[str, float]
    error: ErrorDetail | None
    environment_id: str | None
    environment_revision: int | None = None


class JobPage(BaseModel):
    items: list[Job]
    total: int
    offset: int
    limit: int


class Planner(BaseModel):
    id: str
    title: str
    family: str
    paper: str
    section: str
    robot_kinds: list[str]
    optimises: str
    params_schema: dict[str, Any]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class GridRequest(_Strict):
    resolution: FiniteFloat | None = Field(default=None, gt=0, description="world units per cell")
    theta_steps: StrictInt | None = Field(default=None, ge=1, le=3600, description="θ-layers over 360°")


class Query(_Strict):
    start: list[FiniteFloat] = Field(min_length=2, max_length=3, description="[x, y, theta_deg]")
    goal: list[FiniteFloat] = Field(min_length=2, max_length=3, description="[x, y, theta_deg]")


class PlanRequest(_Strict):
    environment_id: str | None = None
    environment: dict[str, Any] | None = Field(default=None, description="an inline environment file")
    planners: list[str] = Field(min_length=1, max_length=32,
                                description='planner ids, or ["all"]: every planner for the robot kind (of `family`, when given)')
    family: Annotated[str, Field(min_length=1, max_length=64)] | None = Field(
        default=None, description="a planner family (GET /planners: `family`): `all` means its planners only")
    grid: GridRequest | None = None
    queries: list[Query] | None = Field(default=None, description="default: the environment's start and goal")
    params: dict[str, dict[str, Any]] | None = None
    cspace_mode: Literal["exact", "paper"] = "exact"


#: How long ``POST /plan`` waits by default for its job before answering 202.
DEFAULT_PLAN_WAIT_MS = 2000
MAX_PLAN_WAIT_MS = 10_000


class PlanNowRequest(PlanRequest):
    wait_ms: StrictInt = Field(default=DEFAULT_PLAN_WAIT_MS, ge=0, le=MAX_PLAN_WAIT_MS,
                         description="answer 200 with the result if the job ends within this many ms, else 202 with the job")


class PlanNowResponse(BaseModel):
    job: Job
    result: dict[str, Any] | None = Field(description="the `planlab plan --json` document; null when the job failed")


class CSpaceBuildRequest(_Strict):
    grid: GridRequest | None = None
    cspace_mode: Literal["exact", "paper"] = "exact"


class BenchmarkRequest(_Strict):
    environment_ids: list[str] | None = Field(default=None, max_length=100, description="default: every stored one")
    queries: StrictInt = Field(default=10, ge=1, le=1000)
    seed: StrictInt = Field(default=0, ge=0, le=2**31 - 1)
    resolutions: list[FiniteFloat] | None = Field(default=None, min_length=1, max_length=4)
    theta_steps: StrictInt = Field(default=72, ge=1, le=3600)


class CSpaceGrid(BaseModel):
    resolution: float
    theta_steps: int
    shape: list[int]


class CSpaceSummary(BaseModel):
    environment_id: str
    revision: int
    key: str
    mode: str
    grid: CSpaceGrid
    bounds: list[float]
    theta_deg: list[float]
    free_fraction: list[float]
    build_ms: float
    cache: str


class CSpaceLayer(BaseModel):
    layer: int
    theta_deg: float
    shape: list[int]
    resolution: float
    bounds: list[float]
    rows: list[list[list[int]]] = Field(description="per row j, the runs [start_i, length] of blocked cells")


class WavefrontLayer(BaseModel):
    layer: int
    theta_deg: float
    shape: list[int]
    goal: list[float]
    goal_voxel: list[int]
    values: list[list[int]] = Field(description="moves to the goal; -1 where blocked or unreachable")


class Health(BaseModel):
    status: str
    version: str


class CacheStats(BaseModel):
    items: int = Field(description="C-space files in the cache directory")
    bytes: int = Field(description="their total size")
    max_bytes: int | None = Field(description="the budget (PLANLAB_CACHE_MAX_BYTES); beyond it the least recently used files go")
    evictions: int = Field(description="files deleted to keep the budget, by any process writing to the directory")


class Ready(BaseModel):
    status: str
    database: str
    executor: dict[str, Any]
    cache: CacheStats
