"""Start-up recovery, in process: the jobs a crash left unfinished are submitted again, once per start,
and a job that was running through ``MAX_ATTEMPTS`` starts is abandoned.

The "crash" is a store written by hand: a SQLite file in ``tmp_path`` holding job rows as a
service that died would have left them (queued, running, ended, some already resubmitted).
The executor is driven by hand: it records what is submitted and runs nothing.  The start-up
path tested is the real one — :meth:`Service.start`, and the API app's lifespan, which calls
it — not :meth:`Service.resubmit_unfinished` alone.  Milliseconds, no subprocess.
"""

from __future__ import annotations

from datetime import datetime, timedelta, timezone

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import update

from planlab.api import create_app
from planlab.service import Service, Settings
from planlab.service.app import MAX_ATTEMPTS
from planlab.service.models import JobRow
from planlab.service.store import Store

ENV = {"name": "recovery", "bounds": [0, 0, 10, 10],
       "robot": {"kind": "polygon", "footprint": [[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]]},
       "obstacles": [{"id": "block", "polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}]}
PLAN = {"environment": ENV, "planners": ["rg"], "resolution": 0.5, "theta_steps": 12, "queries": None, "params": {},
        "mode": "exact", "max_voxels": 50_000_000}
CSPACE = {"task": "cspace", "environment": ENV, "resolution": 0.5, "theta_steps": 12, "mode": "exact",
          "max_voxels": 50_000_000}
BENCHMARK = {"tasks": [{"n": 1}, {"n": 2}], "environment_ids": ["e"], "queries": 2, "seed": 0, "theta_steps": 12}
DOCUMENT = {"results": [{"found": True}], "timings_ms": {"cspace": 1.0}}
EPOCH = datetime(2026, 1, 1, tzinfo=timezone.utc)


class HandDriven:
    """An executor that runs nothing: it records each submission (job id, tasks, urgency)."""

    kind = "local"

    def __init__(self):
        self.submissions: list[tuple[str, list, bool]] = []
        self.started_with = None

    @property
    def submitted(self) -> list[str]:
        return [job_id for job_id, _, _ in self.submissions]

    def start(self, events) -> None:
        self.started_with = events

    def submit(self, job_id, tasks, urgent=False) -> None:
        self.submissions.append((job_id, tasks, urgent))

    def cancel(self, job_id) -> None:
        pass

    def status(self) -> dict:
        return {"kind": self.kind, "workers": 1}

    def shutdown(self) -> None:
        pass


def settings_for(tmp_path) -> Settings:
    return Settings(data_dir=tmp_path, db_check_interval_s=0)


def crashed_store(tmp_path) -> dict[str, str]:
    """The store a service that died mid-work leaves behind; returns the job ids by role.

    Rows are made in order of ``created_at`` (set explicitly, a second apart): the service
    resubmits the oldest first.
    """
    store = Store(settings_for(tmp_path).url)
    jobs = {}
    plan = [("queued_once", "plan", PLAN, "queued", 1),
            ("running_once", "cspace", CSPACE, "running", 1),
            ("finished", "plan", PLAN, "succeeded", 1),
            ("running_twice", "benchmark", BENCHMARK, "running", MAX_ATTEMPTS - 1),
            ("cancelled", "plan", PLAN, "cancelled", 1),
            ("exhausted", "plan", PLAN, "running", MAX_ATTEMPTS),
            ("queued_late", "plan", PLAN, "queued", MAX_ATTEMPTS - 1)]
    try:
        for index, (role, kind, request, status, attempts) in enumerate(plan):
            job = store.create_job(kind, request, None, None)
            values = {"status": status, "attempts": attempts, "created_at": EPOCH + timedelta(seconds=index),
                      "message": status}
            if status != "queued":
                values["started_at"] = EPOCH + timedelta(seconds=index, milliseconds=500)
            if status in ("succeeded", "cancelled"):
                values["finished_at"] = EPOCH + timedelta(seconds=index + 1)
            if status == "running":
                values["progress"] = 0.5
            with store.session() as session, session.begin():
                session.execute(update(JobRow).where(JobRow.id == job["id"]).values(**values))
            jobs[role] = job["id"]
    finally:
        store.close()
    return jobs


def rows_of(tmp_path) -> list[JobRow]:
    """The job rows, read with a store of their own (before any service starts)."""
    store = Store(settings_for(tmp_path).url)
    try:
        with store.session() as session:
            return list(session.query(JobRow))
    finally:
        store.close()


def rows(service: Service) -> dict[str, JobRow]:
    with service.store.session() as session:
        return {row.id: row for row in session.query(JobRow)}


RESUBMITTED = ("queued_once", "running_once", "running_twice", "queued_late")  # oldest first


@pytest.fixture
def jobs(tmp_path):
    return crashed_store(tmp_path)


def test_start_resubmits_the_unfinished_jobs_and_abandons_the_exhausted_one(tmp_path, jobs):
    before = {row.id: (row.status, row.attempts) for row in rows_of(tmp_path)}
    executor = HandDriven()
    service = Service(settings_for(tmp_path), executor=executor).start()
    try:
        assert executor.started_with is service  # the executor was started before anything was submitted
        assert executor.submitted == [jobs[role] for role in RESUBMITTED]
        assert all(urgent is False for _, _, urgent in executor.submissions)  # nobody waits for them
        after = rows(service)
        for role in RESUBMITTED:
            row = after[jobs[role]]
            assert (row.status, row.attempts) == ("queued", before[jobs[role]][1] + 1), role
            assert row.message == "resubmitted after a restart" and row.started_at is None and row.progress == 0.0
            assert row.finished_at is None and row.error is None
        exhausted = after[jobs["exhausted"]]
        assert exhausted.status == "failed" and exhausted.message == "abandoned"
        assert exhausted.attempts == MAX_ATTEMPTS and exhausted.finished_at is not None
        assert exhausted.error == {"code": "abandoned", "field": None,
                                   "message": f"the service stopped {MAX_ATTEMPTS} times while running this job"}
        assert jobs["exhausted"] not in executor.submitted
        for role in ("finished", "cancelled"):  # ended jobs are left as they were
            row = after[jobs[role]]
            assert (row.status, row.attempts, row.message) == (before[jobs[role]][0], 1, before[jobs[role]][0])
            assert jobs[role] not in executor.submitted
        # memory has the resubmitted jobs as the store does, and serves the abandoned one from the store
        for role in RESUBMITTED:
            assert service.job_snapshot(jobs[role]) == service.store.get_job(jobs[role])
        assert service.get_job(jobs["exhausted"])["error"]["code"] == "abandoned"
    finally:
        service.stop()


def test_the_resubmitted_tasks_are_the_stored_requests(tmp_path, jobs):
    executor = HandDriven()
    service = Service(settings_for(tmp_path), executor=executor).start()
    try:
        tasks = {job_id: job_tasks for job_id, job_tasks, _ in executor.submissions}
        cache_dir = str(service.settings.cache_dir.resolve())  # a local executor shares this process's cache
        assert tasks[jobs["queued_once"]] == [("plan", PLAN | {"cache_dir": cache_dir})]
        assert tasks[jobs["running_once"]] == [("cspace", CSPACE | {"cache_dir": cache_dir})]
        assert tasks[jobs["running_twice"]] == [("bench", {"task": {"n": 1}}), ("bench", {"task": {"n": 2}})]
    finally:
        service.stop()


def test_a_resubmitted_job_runs_to_its_end_like_any_other(tmp_path, jobs):
    executor = HandDriven()
    service = Service(settings_for(tmp_path), executor=executor).start()
    try:
        job_id = jobs["running_once"]
        service.started(job_id)
        assert service.get_job(job_id)["status"] == "running"
        service.task_done(job_id, 0, {"summary": {"key": "k", "cache": "miss"}})
        done = service.get_job(job_id)
        assert done["status"] == "succeeded" and service.store.get_job(job_id) == done
        plan_id = jobs["queued_once"]
        service.started(plan_id)
        service.task_done(plan_id, 0, DOCUMENT)
        assert service.result(plan_id) == DOCUMENT
    finally:
        service.stop()


def test_each_start_is_one_more_attempt_until_the_job_is_abandoned(tmp_path, jobs):
    """A job that is never finished (the service dies each time) is resubmitted at each start, its
    attempts counted, and abandoned at the start after its MAX_ATTEMPTS-th."""
    job_id = jobs["queued_once"]  # attempts 1
    history = []
    for _ in range(MAX_ATTEMPTS):
        executor = HandDriven()
        service = Service(settings_for(tmp_path), executor=executor).start()
        try:
            row = rows(service)[job_id]
            history.append((job_id in executor.submitted, row.status, row.attempts))
            if row.status == "queued":
                service.started(job_id)  # it was running when the service died
        finally:
            service.stop()
    assert history == [(True, "queued", 2), (True, "queued", 3), (False, "failed", 3)]
    assert MAX_ATTEMPTS == 3  # the history above is written for three


def test_the_api_lifespan_runs_the_recovery(tmp_path, jobs):
    """The app's start-up (its lifespan, as uvicorn runs it) resubmits: GET /jobs shows the outcome."""
    executor = HandDriven()
    service = Service(settings_for(tmp_path), executor=executor)
    assert executor.submitted == []  # constructing the service does nothing yet
    with TestClient(create_app(service=service)) as client:
        assert executor.submitted == [jobs[role] for role in RESUBMITTED]
        queued = client.get(f"/jobs/{jobs['running_twice']}").json()
        assert queued["status"] == "queued" and queued["message"] == "resubmitted after a restart"
        abandoned = client.get(f"/jobs/{jobs['exhausted']}").json()
        assert abandoned["status"] == "failed" and abandoned["error"]["code"] == "abandoned"
