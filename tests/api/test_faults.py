"""Limits on servers of their own: time limits, 401/429/503, a graceful restart.

Process faults (a worker or the API killed, disk full, the Dask scheduler killed) are in
tests/faults/test_processes.py, database faults in tests/faults/test_database.py.
"""

from __future__ import annotations

import os
import signal
import time
from datetime import datetime, timezone

import httpx
import pytest

from planlab.planners import BOX_PUSHING

from apitools import SMALL_GRID, slow_job, small_env


def _wait_running(client, job_id: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while client.job(job_id)["status"] == "queued":
        assert time.monotonic() < deadline, "job never started"
        time.sleep(0.05)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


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


@pytest.mark.parametrize("signal_name", ["SIGTERM", "SIGINT"])  # what docker/systemd send, and Ctrl-C
def test_graceful_stop_and_restart_keeps_stored_data(make_server, signal_name):
    server = make_server(PLANLAB_WORKERS="1").start()
    with server.client() as client:
        stored = client.upload_environment(small_env(name="kept"))
        job = client.wait(client.submit(planners=["rg"], environment_id=stored["id"], grid=SMALL_GRID)["id"])
        assert job["status"] == "succeeded"
        unfinished = client.submit(**slow_job(queries=8))  # runs for seconds (even on a warm cache): the signal comes in the middle
        _wait_running(client, unfinished["id"])
        workers = server.worker_pids()
        assert workers
    sent = getattr(signal, signal_name)
    server.process.send_signal(sent)
    # uvicorn shuts down (the app's lifespan stops the service and its pool), then re-raises
    # the signal; where the signal is ignored (a background job's SIGINT) it exits 0.
    assert server.process.wait(timeout=30) in (-sent, 0)
    log = server.log.read_text()
    assert "Application shutdown complete." in log and "Traceback" not in log, log[-3000:]
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers):  # the pool went with it
        assert time.monotonic() < deadline, f"workers {workers} outlived the server"
        time.sleep(0.1)
    # The pool is stopped gracefully: the interrupted job either ended before the process did,
    # or its row was left unfinished for the next start to run again; which one, the store says.
    from planlab.service.settings import Settings
    from planlab.service.store import Store

    store = Store(Settings(data_dir=server.data_dir).url)
    left = store.get_job(unfinished["id"])
    store.close()
    restarted = datetime.now(timezone.utc)
    server.start()
    with server.client() as client:
        assert client.get_environment(stored["id"])["name"] == "kept"
        assert client.result(job["id"])["results"][0]["found"]
        assert client.job(job["id"])["finished_at"] == job["finished_at"]  # an ended job is not run again
        # the job the signal interrupted is run again after the restart, to its end
        final = client.wait(unfinished["id"], timeout=120)
        assert final["status"] == "succeeded", final["error"]
        if left["status"] in ("queued", "running"):  # run again after the restart, once
            assert datetime.fromisoformat(final["started_at"]) >= restarted
        else:  # it ended during the graceful stop: not run again
            assert left["status"] == "succeeded" and final["finished_at"] == left["finished_at"]
        assert len(client.result(unfinished["id"])["results"]) == 8 * len(BOX_PUSHING)  # "all" on the box: the paper's seven
