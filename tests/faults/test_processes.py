"""Process faults under a running API: a worker or the API killed, the worker's disk full, the Dask scheduler killed.

What each test holds the server to: no answered write (202) is lost, no job runs to
completion twice (one result row per succeeded job, no job rows but the submitted
ones), every job ends in a terminal state with a reason, ``/readyz`` tells the truth
within a few seconds, and the service recovers by itself where it can.  Every wait is
a bounded poll; the seconds measured are printed (``-s``) for docs/api.md's table,
never asserted.
"""

from __future__ import annotations

import os
import resource
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from apitools import ROOT, SMALL_ENV, SMALL_GRID, clean_environ, free_port, slow_job, small_env
from planlab.service.app import MAX_ATTEMPTS

#: A bound on a server's start (a worker warms up its compiled kernels): generous, for a loaded machine.
START_TIMEOUT_S = 240.0
#: "Within a few seconds": how long /readyz may take to tell a fault (a bound, not a measurement).
READYZ_TRUTH_S = 15.0
TERMINAL = {"succeeded", "failed", "cancelled"}


def until(predicate, what: str, timeout: float):
    """Poll ``predicate`` until it is true; (its value, seconds it took)."""
    begun = time.monotonic()
    while not (value := predicate()):
        assert time.monotonic() - begun < timeout, f"not within {timeout:g} s: {what}"
        time.sleep(0.1)
    return value, round(time.monotonic() - begun, 2)


def readyz(server) -> tuple[int, dict]:
    """/readyz's status and body; a probe that does not answer in 5 s counts as not ready."""
    try:
        response = httpx.get(f"{server.url}/readyz", timeout=5)
    except httpx.TransportError as error:
        return 0, {"error": type(error).__name__}
    return response.status_code, response.json()


def small_job() -> dict:
    return {"planners": ["rg"], "environment": small_env(), "grid": SMALL_GRID}


def running(client, job_id: str) -> bool:
    status = client.job(job_id)["status"]
    assert status in ("queued", "running"), f"job {job_id} ended before the fault: {status}"
    return status == "running"


def assert_ended_with_reason(job: dict) -> None:
    assert job["status"] in TERMINAL, job
    assert job["finished_at"] and job["message"], job
    if job["status"] == "failed":
        assert job["error"]["code"] and job["error"]["message"], job


def stored_jobs(data_dir: Path) -> tuple[dict[str, tuple[str, int]], list[str]]:
    """The store's own view, read from the SQLite file: ``{job id: (status, attempts)}``, result rows' job ids."""
    with sqlite3.connect(data_dir / "planlab.sqlite3") as connection:
        jobs = {row[0]: (row[1], row[2]) for row in connection.execute("SELECT id, status, attempts FROM jobs")}
        results = [row[0] for row in connection.execute("SELECT job_id FROM job_results")]
    connection.close()
    return jobs, results


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"  # a zombie has ended
    except (ProcessLookupError, FileNotFoundError):
        return False


# -- 1. a local worker kill -9 mid-job -----------------------------------------------------


def test_killed_workers_fail_their_jobs_with_the_reason_and_are_replaced(make_server):
    server = make_server(PLANLAB_WORKERS="2").start(timeout=START_TIMEOUT_S)
    with server.client() as client:
        doomed = [client.submit(**slow_job(queries=200)) for _ in range(2)]  # one on each worker
        until(lambda: all(running(client, job["id"]) for job in doomed), "both jobs running", 120)
        behind = client.submit(**small_job())  # queued: no worker is free
        assert client.job(behind["id"])["status"] == "queued"
        killed = server.worker_pids()
        assert len(killed) == 2
        for pid in killed:
            os.kill(pid, signal.SIGKILL)
        begun = time.monotonic()

        for job in doomed:  # the code's promise: failed with the reason, not retried
            final = client.wait(job["id"], timeout=60, poll=0.05)
            assert_ended_with_reason(final)
            assert final["status"] == "failed" and final["error"]["code"] == "worker_died", final
            assert "killed by signal 9" in final["error"]["message"]
        failed = round(time.monotonic() - begun, 2)
        # /readyz: 503 while no replacement is warm, then 200 with two new workers.
        (_, body), recovered = until(
            lambda: (state := readyz(server))[0] == 200 and state[1]["executor"]["ready"] == 2 and state,
            "/readyz ok with both workers replaced", 120)
        assert not set(body["executor"]["pids"]) & set(killed)
        assert client.wait(behind["id"], timeout=120)["status"] == "succeeded"  # the queued job was not lost
        after = client.wait(client.submit(**small_job())["id"], timeout=120)
        assert after["status"] == "succeeded"
        print(f"\nworker kill -9: both jobs failed within {failed} s; replaced and ready {recovered} s later")
    jobs, results = stored_jobs(server.data_dir)
    assert set(jobs) == {*(job["id"] for job in doomed), behind["id"], after["id"]}
    assert sorted(results) == sorted([behind["id"], after["id"]])


# -- 2. the API kill -9 with jobs queued and running, restarted on the same data ---------


def test_api_killed_with_jobs_queued_and_running_resubmits_them_once(make_server):
    server = make_server(PLANLAB_WORKERS="1").start(timeout=START_TIMEOUT_S)
    with server.client() as client:
        running_job = client.submit(**slow_job(queries=6))
        queued = [client.submit(**small_job()) for _ in range(4)]
        until(lambda: running(client, running_job["id"]), "the first job running", 120)
        assert all(client.job(job["id"])["status"] == "queued" for job in queued)
        workers = server.worker_pids()
    server.kill()
    _, orphans_gone = until(lambda: not any(alive(pid) for pid in workers),
                            "the workers die with the API (no orphan finishes a job)", 30)
    # One job has already been resubmitted MAX_ATTEMPTS - 1 times (as if the service crashed on it before).
    abandoned = queued[-1]["id"]
    with sqlite3.connect(server.data_dir / "planlab.sqlite3") as connection:
        connection.execute("UPDATE jobs SET attempts = ? WHERE id = ?", (MAX_ATTEMPTS, abandoned))
    connection.close()

    begun = time.monotonic()
    server.start(timeout=START_TIMEOUT_S)
    ids = [running_job["id"], *(job["id"] for job in queued)]
    with server.client() as client:
        finals = {job_id: client.wait(job_id, timeout=180) for job_id in ids}
        recovered = round(time.monotonic() - begun, 2)
        for final in finals.values():
            assert_ended_with_reason(final)
        gave_up = finals.pop(abandoned)
        assert gave_up["status"] == "failed" and gave_up["error"]["code"] == "abandoned", gave_up
        assert str(MAX_ATTEMPTS) in gave_up["error"]["message"]
        assert [job["status"] for job in finals.values()] == ["succeeded"] * len(finals)
        assert len(client.result(running_job["id"])["results"]) == 6 * 7
        assert sorted(job["id"] for job in client.jobs()) == sorted(ids)
    print(f"\nAPI kill -9: workers gone {orphans_gone} s after; restart to all {len(ids)} jobs ended {recovered} s")
    jobs, results = stored_jobs(server.data_dir)
    assert set(jobs) == set(ids)  # nothing lost, no job row doubled
    assert sorted(results) == sorted(finals)  # one result per succeeded job: none completed twice
    assert {job_id: attempts for job_id, (_, attempts) in jobs.items() if job_id != abandoned} == dict.fromkeys(finals, 2)


# -- 3. disk full for the worker (RLIMIT_FSIZE) --------------------------------------------


def cache_files(data_dir: Path) -> list[Path]:
    return sorted(path for path in (data_dir / "cspace").rglob("*") if path.is_file() and path.parent.name != "cspace")


def test_worker_that_cannot_write_the_cache_still_answers_its_jobs(make_server):
    server = make_server(PLANLAB_WORKERS="1").start(timeout=START_TIMEOUT_S)
    (worker,) = server.worker_pids()
    query = {"start": SMALL_ENV["start"], "goal": SMALL_ENV["goal"]}
    with server.client() as client:
        before = cache_files(server.data_dir)
        # The C-space file (~300 KB) is over the limit: every cache write of this worker fails (EFBIG).
        # The soft limit only: raising a hard one again would need CAP_SYS_RESOURCE.
        _, hard = resource.prlimit(worker, resource.RLIMIT_FSIZE)
        resource.prlimit(worker, resource.RLIMIT_FSIZE, (4096, hard))
        try:
            job = client.wait(client.submit(planners=["rg", "astar_rr"], environment=small_env(),
                                            grid={"resolution": 0.1, "theta_steps": 72}, queries=[query])["id"],
                              timeout=120)
            assert_ended_with_reason(job)
            assert job["status"] == "succeeded", job  # planned without caching, not failed by the cache
            assert all(entry["found"] and entry["verified"] for entry in client.result(job["id"])["results"])
            assert cache_files(server.data_dir) == before  # nothing written, no temporary file left behind
            # A C-space layer read: the worker hands the bytes over and the API (its own disk) caches them.
            env = client.upload_environment(small_env())
            summary = httpx.get(f"{server.url}/environments/{env['id']}/cspace/summary",
                                params={"resolution": 0.15, "theta_steps": 72}, timeout=120)
            assert summary.status_code == 200, summary.text
            assert summary.json()["cache"] == "miss" and len(cache_files(server.data_dir)) == len(before) + 1
            before = cache_files(server.data_dir)
            status, body = readyz(server)
            assert status == 200 and body["executor"]["pids"] == [worker]  # true: the worker serves jobs
        finally:
            resource.prlimit(worker, resource.RLIMIT_FSIZE, (hard, hard))
        print(f"\nworker RLIMIT_FSIZE: job succeeded uncached in {job['timings_ms']['run'] / 1000:.2f} s")
        # Space again: the next build is cached, without a restart.
        job = client.wait(client.submit(planners=["rg"], environment=small_env(),
                                        grid={"resolution": 0.2, "theta_steps": 72}, queries=[query])["id"],
                          timeout=120)
        assert job["status"] == "succeeded", job
        assert len(cache_files(server.data_dir)) == len(before) + 1


# -- 4. the Dask scheduler kill -9 -----------------------------------------------------------


class DaskCluster:
    """A ``dask scheduler`` and ``dask worker`` as processes of their own, on a fixed port."""

    def __init__(self, directory: Path):
        self.directory = directory
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scheduler: subprocess.Popen | None = None
        self.workers: list[subprocess.Popen] = []

    def _run(self, *arguments: str) -> subprocess.Popen:
        with (self.directory / "dask.log").open("ab") as log:
            return subprocess.Popen([sys.executable, "-m", *arguments], stdout=log, stderr=subprocess.STDOUT,
                                    cwd=ROOT, start_new_session=True,
                                    env=clean_environ(PLANLAB_DATA_DIR=str(self.directory / "worker-data")))

    def start_scheduler(self) -> None:
        self.scheduler = self._run("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port",
                                   str(self.port), "--no-dashboard")

    def start_worker(self) -> None:
        self.workers.append(self._run("distributed.cli.dask_worker", self.address, "--nthreads", "1",
                                      "--no-nanny", "--no-dashboard"))

    def kill_scheduler(self) -> None:
        self.scheduler.send_signal(signal.SIGKILL)
        self.scheduler.wait(timeout=10)

    def stop(self) -> None:
        for process in [*self.workers, self.scheduler]:
            if process is not None and process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=10)


@pytest.fixture
def dask_cluster(tmp_path):
    cluster = DaskCluster(tmp_path)
    cluster.start_scheduler()
    cluster.start_worker()
    try:
        yield cluster
    finally:
        cluster.stop()


def executor_state(server) -> bool | str:
    """/readyz's executor error when it reports the executor unavailable, else False."""
    status, body = readyz(server)
    error = body.get("executor", {}).get("error", "")
    return status == 503 and body["executor"]["workers"] == 0 and error


def test_dask_scheduler_killed_fails_jobs_in_flight_and_recovers_when_one_is_back(make_server, dask_cluster):
    server = make_server(PLANLAB_EXECUTOR=dask_cluster.address).start(timeout=START_TIMEOUT_S)
    with server.client() as client:
        warm = client.wait(client.submit(**small_job())["id"], timeout=180)  # the worker compiles its kernels
        assert warm["status"] == "succeeded", warm
        in_flight = [client.submit(**slow_job(queries=200)) for _ in range(2)]  # one runs, one waits in Dask
        until(lambda: all(running(client, job["id"]) for job in in_flight), "jobs handed to Dask", 60)
        dask_cluster.kill_scheduler()
        begun = time.monotonic()
        state, detected = until(lambda: executor_state(server), "/readyz reports the scheduler gone", READYZ_TRUTH_S)
        assert dask_cluster.address in state and "unreachable" in state
        for job in in_flight:
            final = client.wait(job["id"], timeout=60, poll=0.05)
            assert_ended_with_reason(final)
            assert final["status"] == "failed" and final["error"]["code"] == "executor_unavailable", final
            assert dask_cluster.address in final["error"]["message"]
        failed = round(time.monotonic() - begun, 2)
        refused = httpx.post(f"{server.url}/jobs", json=small_job(), timeout=30)
        assert refused.status_code == 503 and refused.json()["error"]["code"] == "no_workers"

        # The Dask client gives up on the old scheduler (after its connect timeout); then a new one comes up.
        until(lambda: "closed" in (executor_state(server) or ""), "the Dask client gave up", 60)
        begun = time.monotonic()
        dask_cluster.start_scheduler()
        dask_cluster.start_worker()  # a worker does not outlive its scheduler: the operator starts new ones
        _, recovered = until(lambda: readyz(server)[0] == 200, "/readyz ok with the new scheduler", 120)
        after = client.wait(client.submit(**small_job())["id"], timeout=180)
        assert after["status"] == "succeeded", after
        print(f"\nDask scheduler kill -9: /readyz 503 after {detected} s, both jobs failed within {failed} s;"
              f" ok {recovered} s after a new scheduler"
              f" (+ worker) started, {round(time.monotonic() - begun, 2)} s to a succeeded job")
        ids = {warm["id"], after["id"], *(job["id"] for job in in_flight)}
        assert {job["id"] for job in client.jobs()} == ids  # the refused submission left no row
    jobs, results = stored_jobs(server.data_dir)
    assert set(jobs) == ids and sorted(results) == sorted([warm["id"], after["id"]])
