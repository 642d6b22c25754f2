"""Limits on servers of their own: time limits, 401/429/503, a graceful restart.

Process faults (a worker or the API killed, disk full, the Dask scheduler killed) are in
tests/faults/test_processes.py, database faults in tests/faults/test_database.py.
"""

from __future__ import annotations

import time

import httpx
import pytest

from apitools import SMALL_GRID, slow_job, small_env


def _wait_running(client, job_id: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while client.job(job_id)["status"] == "queued":
        assert time.monotonic() < deadline, "job never started"
        time.sleep(0.05)


def test_job_over_its_time_limit_is_stopped(make_server):
    server = make_server(PLANLAB_JOB_TIMEOUT_S="1", PLANLAB_WORKERS="1").start()
    with server.client() as client:
        job = client.wait(client.submit(**slow_job(queries=200))["id"], timeout=60)
        assert job["status"] == "failed" and job["error"]["code"] == "timeout"
        after = client.wait(client.submit(planners=["rg"], environment=small_env(), grid=SMALL_GRID)["id"], timeout=120)
        assert after["status"] == "succeeded"


def test_token_guards_writes_and_queue_limit_is_429(make_server):
    server = make_server(PLANLAB_API_TOKEN="s3cret", PLANLAB_MAX_QUEUED_JOBS="1", PLANLAB_WORKERS="1").start()
    anonymous = httpx.post(f"{server.url}/environments", json=small_env())
    assert anonymous.status_code == 401 and anonymous.json()["error"]["code"] == "unauthorized"
    wrong = httpx.post(f"{server.url}/jobs", json=slow_job(), headers={"Authorization": "Bearer nope"})
    assert wrong.status_code == 401
    assert httpx.get(f"{server.url}/environments").status_code == 200  # reads stay open
    with server.client(token="s3cret") as client:
        stored = client.upload_environment(small_env())
        running = client.submit(**slow_job(queries=200))
        _wait_running(client, running["id"])
        client.submit(planners=["rg"], environment_id=stored["id"], grid=SMALL_GRID)  # the one queued slot
        response = httpx.post(f"{server.url}/jobs", json={"planners": ["rg"], "environment_id": stored["id"]},
                              headers={"Authorization": "Bearer s3cret"})
        assert response.status_code == 429 and response.json()["error"]["code"] == "too_many_jobs"
        assert response.headers["Retry-After"]
        client.cancel(running["id"])


def test_no_workers_is_503(make_server):
    server = make_server(PLANLAB_WORKERS="0").start(ready_status=503)
    assert httpx.get(f"{server.url}/healthz").status_code == 200
    response = httpx.post(f"{server.url}/jobs", json={"planners": ["rg"], "environment": small_env()})
    assert response.status_code == 503 and response.json()["error"]["code"] == "no_workers"
    assert httpx.get(f"{server.url}/jobs").json()["total"] == 0  # a refused job leaves no row


@pytest.mark.parametrize("signal_name", ["SIGTERM"])
def test_graceful_stop_and_restart_keeps_stored_data(make_server, signal_name):
    server = make_server(PLANLAB_WORKERS="1").start()
    with server.client() as client:
        stored = client.upload_environment(small_env(name="kept"))
        job = client.wait(client.submit(planners=["rg"], environment_id=stored["id"], grid=SMALL_GRID)["id"])
    server.stop()
    server.start()
    with server.client() as client:
        assert client.get_environment(stored["id"])["name"] == "kept"
        assert client.result(job["id"])["results"][0]["found"]
