"""The service's job state in memory, written through to the store (an executor driven by hand)."""

from __future__ import annotations

import pytest

from planlab.service import Service, Settings, TooBusy
from planlab.service import app as service_app

ENV = {"name": "state", "bounds": [0, 0, 10, 10],
       "robot": {"kind": "polygon", "footprint": [[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]]},
       "obstacles": [{"id": "block", "polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}], "start": [1.5, 1.5, 0],
       "goal": [8.5, 8.5, 0]}
DOCUMENT = {"results": [{"found": True}], "timings_ms": {"cspace": 1.0}}


class HandDriven:
    """An executor that runs nothing: the test plays its events."""

    kind = "local"

    def __init__(self):
        self.submitted: list[str] = []
        self.cancelled: list[str] = []

    def start(self, events) -> None:
        pass

    def submit(self, job_id, tasks, urgent=False) -> None:
        self.submitted.append(job_id)

    def cancel(self, job_id) -> None:
        self.cancelled.append(job_id)

    def status(self) -> dict:
        return {"kind": self.kind, "workers": 1}

    def shutdown(self) -> None:
        pass


@pytest.fixture
def service(tmp_path):
    running = Service(Settings(data_dir=tmp_path, max_queued_jobs=3), executor=HandDriven()).start()
    yield running
    running.stop()


def _submit(service: Service) -> dict:
    return service.submit_plan(planners=["rg"], environment=ENV, resolution=0.5, theta_steps=12)


def _same_but_progress(memory: dict, stored: dict) -> None:
    assert {k: v for k, v in memory.items() if k not in ("progress", "message")} == \
           {k: v for k, v in stored.items() if k not in ("progress", "message")}


def test_every_transition_is_in_the_store_before_memory_shows_it(service):
    job = _submit(service)
    assert service.store.get_job(job["id"])["status"] == "queued"  # committed before submit returned
    service.started(job["id"])
    running = service.get_job(job["id"])
    assert running["status"] == "running" and running["started_at"]
    assert service.store.get_job(job["id"]) == running
    service.progress(job["id"], 0, 0.5, "half way")
    assert (service.get_job(job["id"])["progress"], service.get_job(job["id"])["message"]) == (0.5, "half way")
    service.task_done(job["id"], 0, DOCUMENT)
    done = service.get_job(job["id"])
    assert done["status"] == "succeeded" and done["progress"] == 1.0 and done["timings_ms"]["cspace"] == 1.0
    assert service.store.get_job(job["id"]) == done
    assert service.result(job["id"]) == DOCUMENT


def test_progress_reaches_memory_at_once_and_the_store_at_most_every_interval(service, monkeypatch):
    monkeypatch.setattr(service_app, "PROGRESS_WRITE_INTERVAL_S", 3600.0)
    job = _submit(service)
    service.started(job["id"])
    service.progress(job["id"], 0, 0.25, "first")  # the first report is written
    service.progress(job["id"], 0, 0.75, "second")  # this one only in memory
    assert service.get_job(job["id"])["progress"] == 0.75
    stored = service.store.get_job(job["id"])
    assert (stored["progress"], stored["message"]) == (0.25, "first")
    _same_but_progress(service.get_job(job["id"]), stored)
    listed = service.list_jobs()["items"]
    assert [item["progress"] for item in listed if item["id"] == job["id"]] == [0.75]


def test_the_first_progress_report_reaches_the_store_whatever_the_clock_origin(service, monkeypatch):
    # A machine booted seconds ago: time.monotonic() is small (regression: the first
    # report was held back while uptime was under the write interval).
    monkeypatch.setattr(service_app, "PROGRESS_WRITE_INTERVAL_S", 3600.0)
    monkeypatch.setattr(service_app.time, "monotonic", lambda: 5.0)
    job = _submit(service)
    service.started(job["id"])
    service.progress(job["id"], 0, 0.25, "first")
    stored = service.store.get_job(job["id"])
    assert (stored["progress"], stored["message"]) == (0.25, "first")


def test_ended_jobs_are_served_without_the_store(service, monkeypatch):
    job = _submit(service)
    service.started(job["id"])
    service.task_done(job["id"], 0, DOCUMENT)

    def no_store(job_id):
        raise AssertionError("GET of a known job went to the store")

    monkeypatch.setattr(service.store, "get_job", no_store)
    assert service.get_job(job["id"])["status"] == "succeeded"
    assert service.job_snapshot(job["id"])["status"] == "succeeded"


def test_a_late_event_never_undoes_a_cancellation_in_memory(service):
    job = _submit(service)
    assert service.cancel(job["id"])["status"] == "cancelled"
    service.started(job["id"])
    service.progress(job["id"], 0, 0.5, "late")
    service.task_done(job["id"], 0, DOCUMENT)
    service.failed(job["id"], "task_failed", "late")
    for view in (service.get_job(job["id"]), service.store.get_job(job["id"])):
        assert view["status"] == "cancelled" and view["progress"] == 0.0 and view["error"] is None


def test_a_new_service_on_the_same_store_reads_ended_jobs_from_it(service, tmp_path):
    job = _submit(service)
    service.started(job["id"])
    service.task_done(job["id"], 0, DOCUMENT)
    other = Service(Settings(data_dir=tmp_path), executor=HandDriven())
    try:
        assert other.job_snapshot(job["id"]) is None
        assert other.get_job(job["id"]) == service.get_job(job["id"])
        assert other.job_snapshot(job["id"])["status"] == "succeeded"  # kept after the first read
    finally:
        other.store.close()


def test_the_queue_limit_counts_the_queued_jobs_in_memory(service):
    jobs = [_submit(service) for _ in range(3)]
    with pytest.raises(TooBusy):
        _submit(service)
    service.started(jobs[0]["id"])  # running, no longer queued: a slot is free
    _submit(service)
    assert len(service.executor.submitted) == 4


def test_the_memory_of_ended_jobs_is_bounded(service, monkeypatch):
    monkeypatch.setattr(service_app, "ENDED_JOBS_KEPT", 2)
    ids = []
    for _ in range(3):
        job = _submit(service)
        service.cancel(job["id"])
        ids.append(job["id"])
    assert service.job_snapshot(ids[0]) is None and service.job_snapshot(ids[2])["status"] == "cancelled"
    assert service.get_job(ids[0])["status"] == "cancelled"  # from the store
