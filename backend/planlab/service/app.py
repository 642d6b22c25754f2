"""The service: environments, jobs and C-spaces over the store, the cache and an executor.

Job lifecycle: ``submit`` validates the request completely (so that a job that is
accepted can only fail for reasons of its run), commits the job row as ``queued``
and only then hands the tasks to the executor, so a ``202`` is never answered for a
job the store does not hold.  The executor's events move the job to ``running`` and
to ``succeeded`` or ``failed``; a watchdog fails jobs over their time limit; on
start-up, jobs a crash left ``queued`` or ``running`` are submitted again.

The job objects of this process's active jobs, and of the last few thousand ended
ones, live in memory, so ``GET /jobs/{id}`` is a dictionary look-up, not a database
round trip.  Every change is written through: the store first (conditional on the
status, as always), then the object in memory under the same condition, so memory
never shows a state the store does not hold.  Progress is the exception: memory has
every report, the store one per ``PROGRESS_WRITE_INTERVAL_S`` (what another process
or a restart would see).

C-space layers and wavefronts are computed by the executor as jobs of kind
``cspace`` that the request waits for; their results land in the C-space cache (and
an in-memory LRU for wavefronts), so the next request for the same grid is served
without the pool.  ``submit_cspace`` starts the same build as a job nobody waits for
(``POST /environments/{id}/cspace/jobs``), whose result is the summary.
"""

from __future__ import annotations

import json
import logging
import threading
import time
import zlib
from collections import OrderedDict
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np

from ..core import cspace as cspace_module
from ..core.cspace import CSpace
from ..core.environment import Environment, parse_environment
from ..core.errors import InvalidInput
from ..core.grid import Grid, make_grid
from ..pipeline import validate_plan
from . import tasks as task_functions
from .cache import CSpaceCache
from .errors import Conflict, ServiceError, TooBusy, TooLarge, Unavailable, refine
from .executors import Executor, Task, make_executor
from .settings import Settings
from .store import TERMINAL, UNFINISHED, Store, iso, now

log = logging.getLogger("planlab.service")
#: Jobs that crashed the service this many times are not resubmitted again.
MAX_ATTEMPTS = 3
#: How often a running job's progress is written to the store (memory has it at once).
PROGRESS_WRITE_INTERVAL_S = 1.0
#: Ended jobs kept in memory for ``GET /jobs/{id}`` (an ended job never changes again).
ENDED_JOBS_KEPT = 4096


def _public(values: dict) -> dict:
    """The columns of a job transition as fields of the job object (see :func:`store.job_json`)."""
    shown = {}
    for name, value in values.items():
        if name == "timings":
            shown["timings_ms"] = value
        elif isinstance(value, datetime):
            shown[name] = iso(value)
        else:
            shown[name] = value
    return shown


@dataclass
class _Active:
    """What the service remembers of a job between its submission and its end."""

    #: The job object as ``GET /jobs/{id}`` serves it; replaced on every change, never
    #: mutated, so a reader may serialise the dict it got without a lock.
    job: dict
    tasks: int
    sync: bool = False  # a request of the API waits for it (C-space layers, wavefronts) and takes its output
    submitted: float = field(default_factory=time.monotonic)
    started: float | None = None
    outputs: dict[int, dict] = field(default_factory=dict)
    #: When progress was last written to the store (``time.monotonic()``); None until the
    #: first report, which always goes through: a monotonic clock's origin is arbitrary.
    last_write: float | None = None
    done: threading.Event = field(default_factory=threading.Event)


class Service:
    def __init__(self, settings: Settings | None = None, executor: Executor | None = None):
        self.settings = settings or Settings.from_env()
        self.settings.data_dir.mkdir(parents=True, exist_ok=True)
        self.store = Store(self.settings.url)
        self.cache = CSpaceCache(self.settings.cache_dir, max_bytes=self.settings.cache_max_bytes)
        self.executor = executor or make_executor(self.settings.executor, self.settings.workers)
        self._active: dict[str, _Active] = {}
        self._ended: dict[str, dict] = {}  # insertion order: the oldest is dropped first
        self._sync_outputs: dict[str, dict] = {}
        self._wavefronts: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._watchdog: threading.Thread | None = None

    # -- lifecycle ------------------------------------------------------------

    def start(self) -> "Service":
        self.store.start_checks(self.settings.db_check_interval_s)
        self.executor.start(self)
        self.resubmit_unfinished()
        self._watchdog = threading.Thread(target=self._watch_time_limits, name="planlab-watchdog", daemon=True)
        self._watchdog.start()
        return self

    def stop(self) -> None:
        self._stopping.set()
        self.executor.shutdown()
        self.store.close()

    def resubmit_unfinished(self) -> int:
        """Submit again the jobs a crash left queued or running; returns how many."""
        count = 0
        for job in self.store.unfinished_jobs():
            if job["attempts"] >= MAX_ATTEMPTS:
                self.store.transition(job["id"], status="failed", finished_at=now(), message="abandoned",
                                      error={"code": "abandoned", "field": None,
                                             "message": f"the service stopped {MAX_ATTEMPTS} times while running this job"})
                continue
            self.store.requeue(job["id"])
            request = self.store.job_request(job["id"])
            self._enqueue(self.store.get_job(job["id"]), self._tasks(job["kind"], request))
            count += 1
        if count:
            log.info("resubmitted %d unfinished jobs", count)
        return count

    def ready(self) -> dict:
        try:
            self.store.ping()
            database = "ok"
        except Unavailable as error:  # the store's DatabaseUnavailable: its file deleted or damaged, or unreachable
            database = f"unavailable: {error.message}"
        except Exception as error:  # reported, not raised: this is the readiness probe
            database = f"unreachable: {type(error).__name__}"
        try:
            executor = self.executor.status()
        except Exception as error:
            executor = {"kind": getattr(self.executor, "kind", "?"), "workers": 0, "error": type(error).__name__}
        ok = database == "ok" and executor.get("ready", executor.get("workers", 0)) > 0
        return {"status": "ok" if ok else "unavailable", "database": database, "executor": executor,
                "cache": self.cache.stats()}

    # -- environments ---------------------------------------------------------

    def parse(self, data) -> Environment:
        try:
            return parse_environment(data, max_vertices=self.settings.max_vertices)
        except InvalidInput as error:
            raise refine(error) from None

    def create_environment(self, data) -> dict:
        return self.store.create_environment(self.parse(data).to_json())

    def update_environment(self, env_id: str, data, if_match: int | None = None) -> dict:
        document = self.parse(data).to_json()
        return self.store.update_environment(env_id, document, if_match)

    def get_environment(self, env_id: str) -> dict:
        return self.store.get_environment(env_id)

    def list_environments(self, offset: int, limit: int) -> dict:
        items, total = self.store.list_environments(offset, limit)
        return {"items": items, "total": total, "offset": offset, "limit": limit}

    def delete_environment(self, env_id: str) -> None:
        self.store.delete_environment(env_id)

    def load_directory(self, directory: Path) -> int:
        """Store every ``*.json`` environment of ``directory`` (skipping invalid files, with a warning)."""
        count = 0
        for path in sorted(Path(directory).glob("*.json")):
            try:
                self.create_environment(json.loads(path.read_text()))
                count += 1
            except (ServiceError, ValueError) as error:
                log.warning("skipping %s: %s", path.name, error)
        return count

    # -- jobs -----------------------------------------------------------------

    def submit_plan(
        self,
        *,
        planners: list[str],
        environment_id: str | None = None,
        environment: dict | None = None,
        resolution: float | None = None,
        theta_steps: int | None = None,
        queries: list[dict] | None = None,
        params: dict | None = None,
        mode: str = "exact",
        family: str | None = None,
        sync: bool = False,
    ) -> dict:
        """Validate and submit a planning job; ``sync``: a caller will :meth:`await_result` it."""
        if (environment_id is None) == (environment is None):
            raise ServiceError("give exactly one of environment_id and environment", "environment", "invalid_input")
        if queries and len(queries) > self.settings.max_queries:
            raise TooLarge(f"{len(queries)} queries, over the limit of {self.settings.max_queries}", "queries")
        revision = None
        if environment_id is not None:
            stored = self.store.get_environment(environment_id)
            env, revision = self.parse(stored["environment"]), stored["revision"]
        else:
            env = self.parse(environment)
        request = {
            "environment": env.to_json(),
            "planners": list(planners),
            "resolution": resolution,
            "theta_steps": theta_steps,
            "queries": [{"start": list(q["start"]), "goal": list(q["goal"])} for q in queries] if queries else None,
            "params": params or {},
            "mode": mode,
            "family": family,
            "max_voxels": self.settings.max_voxels,
        }
        self._validate_plan(env, request)
        return self._submit("plan", request, environment_id, revision, sync=sync)

    def _validate_plan(self, env: Environment, request: dict) -> None:
        queries = [(q["start"], q["goal"]) for q in request["queries"]] if request["queries"] else None
        try:
            validate_plan(env, request["planners"], resolution=request["resolution"], theta_steps=request["theta_steps"],
                          queries=queries, params=request["params"], mode=request["mode"],
                          max_voxels=request["max_voxels"], family=request.get("family"))
        except InvalidInput as error:
            raise refine(error) from None

    def submit_benchmark(
        self, *, environment_ids: list[str] | None, queries: int, seed: int, resolutions: list[float] | None,
        theta_steps: int,
    ) -> dict:
        try:
            from .. import bench
        except ImportError:
            raise Unavailable("the benchmark module (planlab.bench) is not installed", None, "not_available") from None
        if environment_ids is None:
            environment_ids = [e["id"] for e in self.store.list_environments(0, 1000)[0]]
        if not environment_ids:
            raise ServiceError("no environments to benchmark: upload one first", "environment_ids", "invalid_input")
        environments = [self.parse(self.store.get_environment(env_id)["environment"]) for env_id in environment_ids]
        options = {"queries": queries, "seed": seed, "theta_steps": theta_steps}
        if resolutions:
            options["resolutions"] = list(resolutions)
        try:
            bench_tasks = bench.make_tasks(environments, environment_ids=environment_ids, **options)
        except InvalidInput as error:
            raise refine(error) from None
        request = {"tasks": bench_tasks, "environment_ids": environment_ids, **options}
        return self._submit("benchmark", request, environment_ids[0] if len(environment_ids) == 1 else None, None)

    def _check_capacity(self) -> None:
        try:
            workers = self.executor.status().get("workers", 0)
        except Exception:
            workers = 0
        if workers <= 0:
            raise Unavailable(f"the {self.executor.kind} executor has no workers", None)
        with self._lock:  # every unfinished job of the store is active here (resubmitted at start-up)
            queued = sum(1 for active in self._active.values() if active.job["status"] == "queued")
        if queued >= self.settings.max_queued_jobs:
            raise TooBusy(f"{queued} jobs are queued, the limit is {self.settings.max_queued_jobs}; retry later", None)

    def _submit(self, kind: str, request: dict, environment_id: str | None, revision: int | None,
                sync: bool = False) -> dict:
        self._check_capacity()
        job = self.store.create_job(kind, request, environment_id, revision)  # committed before anyone answers 202
        self._enqueue(job, self._tasks(kind, request), sync)
        return job

    def _tasks(self, kind: str, request: dict) -> list[Task]:
        # Local workers share this process's cache directory; Dask workers use their own PLANLAB_DATA_DIR.
        cache_dir = str(self.settings.cache_dir.resolve()) if self.executor.kind == "local" else None
        if kind == "benchmark":
            return [("bench", {"task": task}) for task in request["tasks"]]
        if kind == "cspace":
            return [(request["task"], request | {"cache_dir": cache_dir})]
        return [("plan", request | {"cache_dir": cache_dir})]

    def _enqueue(self, job: dict, tasks: list[Task], sync: bool = False) -> None:
        with self._lock:
            self._active[job["id"]] = _Active(job=job, tasks=len(tasks), sync=sync)
        self.executor.submit(job["id"], tasks, urgent=sync)

    def job_snapshot(self, job_id: str) -> dict | None:
        """The job object if memory has it (active, or ended recently), else None; never waits.

        The dict is shared: read it, do not change it.
        """
        active = self._active.get(job_id)
        if active is not None:
            return active.job
        return self._ended.get(job_id)

    def get_job(self, job_id: str) -> dict:
        job = self.job_snapshot(job_id)
        if job is None:
            job = self.store.get_job(job_id)
            if job["status"] in TERMINAL:
                with self._lock:
                    self._keep_ended(job)
        return dict(job)

    def list_jobs(self, status: str | None = None, environment_id: str | None = None, offset: int = 0,
                  limit: int = 100) -> dict:
        items, total = self.store.list_jobs(status, environment_id, offset, limit)
        items = [self.job_snapshot(item["id"]) or item for item in items]  # progress newer than the store's
        return {"items": items, "total": total, "offset": offset, "limit": limit}

    def result(self, job_id: str) -> dict:
        document = self.store.result(job_id)
        if document is None:
            job = self.get_job(job_id)
            raise Conflict(f"job {job_id} is {job['status']}: it has no result", "job_id", "no_result")
        return document

    def cancel(self, job_id: str) -> dict:
        job = self.get_job(job_id)
        if job["status"] in TERMINAL:
            return job
        self.executor.cancel(job_id)
        if self._transition(job_id, status="cancelled", message="cancelled", finished_at=now()):
            self._forget(job_id)
        return self.get_job(job_id)

    def await_result(self, job_id: str, timeout: float) -> tuple[dict, dict | None]:
        """Wait up to ``timeout`` s for a job submitted with ``sync``; ``(job, document)``.

        The document is handed over from memory (no store read) when the job succeeded in
        time, else None; after the wait the job is an ordinary one, followed as any other.
        """
        job = self.wait(job_id, timeout)
        with self._lock:
            active = self._active.get(job_id)
            if active is not None:
                active.sync = False  # nobody takes its output any more
            output = self._sync_outputs.pop(job_id, None)
        if job["status"] != "succeeded":
            return job, None
        return job, output if output is not None else self.store.result(job_id)

    def wait(self, job_id: str, timeout: float) -> dict:
        with self._lock:
            active = self._active.get(job_id)
        if active is not None:
            active.done.wait(timeout)
        return self.get_job(job_id)

    # -- C-space --------------------------------------------------------------

    def _environment_and_grid(self, env_id: str, resolution, theta_steps) -> tuple[dict, Environment, Grid]:
        stored = self.store.get_environment(env_id)
        env = self.parse(stored["environment"])
        try:
            grid = make_grid(env, resolution, theta_steps, max_voxels=self.settings.max_voxels)
        except InvalidInput as error:
            raise refine(error) from None
        return stored, env, grid

    def submit_cspace(self, env_id: str, resolution=None, theta_steps=None, mode: str = "exact") -> dict:
        """A job that builds (or finds cached) the C-space of a stored environment in the pool.

        Its result is the summary document of :meth:`cspace`; once it succeeded, the
        layers and the summary of the same grid are served from the cache.
        """
        stored, env, grid = self._environment_and_grid(env_id, resolution, theta_steps)
        request = self._cspace_request(stored, env, "cspace", resolution, theta_steps, mode)
        return self._submit("cspace", request, env_id, stored["revision"])

    def cspace(self, env_id: str, resolution=None, theta_steps=None, mode: str = "exact", *,
               compute: bool = True) -> tuple[CSpace, dict] | None:
        """The C-space of a stored environment (from the cache, else built by the pool) and its summary.

        ``compute=False``: None instead of a build when it is not cached (a read that
        would start work in the pool; the API asks for the token then).
        """
        stored, env, grid = self._environment_and_grid(env_id, resolution, theta_steps)
        key = cspace_module.content_key(env, grid, mode)
        space = self.cache.get(key, grid)
        status = "hit"
        if space is None:
            if not compute:
                return None
            request = self._cspace_request(stored, env, "cspace", resolution, theta_steps, mode)
            output = self._run_sync(request, env_id, stored["revision"])
            space = self.cache.get(key, grid)
            if space is None:
                raise Unavailable("the C-space was built but could not be read from the cache", None, "cache_error")
            status = output["summary"]["cache"]
        summary = task_functions.summary(space, status)
        summary.update(environment_id=env_id, revision=stored["revision"])
        return space, summary

    def wavefront(self, env_id: str, goal: tuple[float, float, float], resolution=None, theta_steps=None,
                  mode: str = "exact", *, compute: bool = True) -> tuple[np.ndarray, Grid] | None:
        """The wavefront ``[theta, y, x]`` of ``goal`` over a stored environment's C-space, and its grid.

        ``compute=False``: None when it is not among the last few computed (see :meth:`cspace`).
        """
        stored, env, grid = self._environment_and_grid(env_id, resolution, theta_steps)
        memory_key = (cspace_module.content_key(env, grid, mode), grid.voxel_of(goal))
        with self._lock:
            if memory_key in self._wavefronts:
                self._wavefronts.move_to_end(memory_key)
                return self._wavefronts[memory_key], grid
        if not compute:
            return None
        request = self._cspace_request(stored, env, "wavefront", resolution, theta_steps, mode) | {"goal": list(goal)}
        output = self._run_sync(request, env_id, stored["revision"])
        values = np.frombuffer(zlib.decompress(output["values"]), dtype=np.int32).reshape(output["shape"])
        with self._lock:
            self._wavefronts[memory_key] = values
            while len(self._wavefronts) > 4:
                self._wavefronts.popitem(last=False)
        return values, grid

    def _cspace_request(self, stored: dict, env: Environment, task: str, resolution, theta_steps, mode) -> dict:
        if mode not in ("exact", "paper"):
            raise ServiceError(f"must be 'exact' or 'paper', got {mode!r}", "cspace_mode", "invalid_input")
        return {"task": task, "environment": env.to_json(), "resolution": resolution, "theta_steps": theta_steps,
                "mode": mode, "max_voxels": self.settings.max_voxels}

    def _run_sync(self, request: dict, env_id: str, revision: int) -> dict:
        job = self._submit("cspace", request, env_id, revision, sync=True)
        final = self.wait(job["id"], self.settings.sync_wait_s)
        with self._lock:
            output = self._sync_outputs.pop(job["id"], None)
        if final["status"] == "succeeded" and output is not None:
            return output
        if final["status"] in ("queued", "running"):
            self.cancel(job["id"])
            raise Unavailable(f"the pool did not compute this within {self.settings.sync_wait_s:g} s", None, "timeout")
        error = final.get("error") or {"code": "failed", "message": f"job {final['status']}", "field": None}
        if error["code"] == "invalid_input":
            raise ServiceError(error["message"], error["field"], "invalid_input")
        raise Unavailable(error["message"], error["field"], error["code"])

    # -- job state: the store, written through to memory ------------------------

    def _transition(self, job_id: str, *, only_from: tuple[str, ...] = UNFINISHED, **values) -> bool:
        """Change the job in the store if its status is in ``only_from``, then in memory; True if it changed."""
        if not self.store.transition(job_id, only_from=only_from, **values):
            return False
        self._show(job_id, only_from, values)
        return True

    def _show(self, job_id: str, only_from: tuple[str, ...], values: dict) -> None:
        # The same condition as the store's, so a late event cannot undo an end in memory either.
        with self._lock:
            active = self._active.get(job_id)
            if active is not None and active.job["status"] in only_from:
                active.job = active.job | _public(values)

    def _report(self, job_id: str, active: _Active, overall: float, message: str) -> None:
        """A running job's progress: in memory at once, in the store at most every PROGRESS_WRITE_INTERVAL_S."""
        values = {"progress": round(overall, 4), "message": message[:500]}
        self._show(job_id, ("running",), values)
        moment = time.monotonic()
        with self._lock:
            due = active.last_write is None or moment - active.last_write >= PROGRESS_WRITE_INTERVAL_S
            if due:
                active.last_write = moment
        if due:
            self.store.transition(job_id, only_from=("running",), **values)

    def _keep_ended(self, job: dict) -> None:
        """Remember an ended job (caller holds the lock); the oldest go first."""
        self._ended[job["id"]] = job
        while len(self._ended) > ENDED_JOBS_KEPT:
            del self._ended[next(iter(self._ended))]

    # -- executor events (called from the executor's threads) ----------------

    def started(self, job_id: str) -> None:
        with self._lock:
            active = self._active.get(job_id)
            if active is not None and active.started is None:
                active.started = time.monotonic()
        self._transition(job_id, only_from=("queued",), status="running", started_at=now(), message="running")

    def progress(self, job_id: str, index: int, fraction: float, message: str) -> None:
        with self._lock:
            active = self._active.get(job_id)
            if active is None:
                return
            overall = (len(active.outputs) + min(max(fraction, 0.0), 1.0)) / active.tasks
        self._report(job_id, active, overall, message)

    def task_done(self, job_id: str, index: int, output: dict) -> None:
        with self._lock:
            active = self._active.get(job_id)
            if active is None:
                return
            active.outputs[index] = output
            done = len(active.outputs)
        if done < active.tasks:
            self._report(job_id, active, done / active.tasks, f"{done} of {active.tasks} tasks done")
            return
        with self._lock:  # a waiting request takes the output from memory (see await_result)
            if active.sync:
                self._sync_outputs[job_id] = active.outputs[0]
        try:
            document, message = self._document(job_id, active)
        except Exception as error:  # a bug in summarising: the job fails, the service stays up
            log.exception("could not finish job %s", job_id)
            self.failed(job_id, "task_failed", f"{type(error).__name__}: {error}")
            return
        timings = {"queued": round(((active.started or time.monotonic()) - active.submitted) * 1000.0, 3),
                   "run": round((time.monotonic() - (active.started or active.submitted)) * 1000.0, 3)}
        timings.update(document.get("timings_ms", {}) if active.job["kind"] == "plan" else {})
        finished = now()
        if self.store.finish(job_id, document, timings, message, finished_at=finished):
            self._show(job_id, UNFINISHED, {"status": "succeeded", "progress": 1.0, "message": message,
                                            "timings": timings, "finished_at": finished})
        self._forget(job_id)

    def _document(self, job_id: str, active: _Active) -> tuple[dict, str]:
        outputs = [active.outputs[i] for i in range(active.tasks)]
        kind = active.job["kind"]
        if kind == "plan":
            found = sum(1 for r in outputs[0]["results"] if r["found"])
            return outputs[0], f"done: {found} of {len(outputs[0]['results'])} found a path"
        if kind == "benchmark":
            from .. import bench

            return bench.summarise(outputs), f"done: {len(outputs)} tasks"
        output = outputs[0]
        if "summary" in output:
            if "blob" in output:  # a worker with a cache of its own (Dask): keep a copy in ours
                self.cache.put_blob(output["summary"]["key"], output["blob"])
            job = active.job
            summary = output["summary"] | {"environment_id": job["environment_id"], "revision": job["environment_revision"]}
            return summary, f"C-space ready (cache {output['summary']['cache']})"
        return {"shape": output["shape"], "goal_voxel": output["goal_voxel"], "cache": output["cache"]}, "wavefront ready"

    def failed(self, job_id: str, code: str, message: str, field: str | None = None) -> None:
        self._transition(job_id, status="failed", message=message[:500], finished_at=now(),
                         error={"code": code, "message": message, "field": field})
        self._forget(job_id)

    def _forget(self, job_id: str) -> None:
        with self._lock:
            active = self._active.get(job_id)
            if active is None:
                return
            if active.job["status"] in TERMINAL:
                self._keep_ended(active.job)  # before it leaves the active table: readers always find it
            del self._active[job_id]
        active.done.set()

    def _watch_time_limits(self) -> None:
        limit = self.settings.job_timeout_s
        while not self._stopping.wait(0.2):
            moment = time.monotonic()
            with self._lock:
                late = [job_id for job_id, a in self._active.items() if a.started and moment - a.started > limit]
            for job_id in late:
                self.executor.cancel(job_id)
                self.failed(job_id, "timeout", f"the job ran over its time limit of {limit:g} s (PLANLAB_JOB_TIMEOUT_S)")
