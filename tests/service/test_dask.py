"""The Dask executor on a real ``distributed.LocalCluster``: a planning job and a benchmark."""

from __future__ import annotations

import distributed  # a hard dependency of planlab (pyproject)
import pytest

from planlab.bench import SMALL_ENVIRONMENT
from planlab.planners import BOX_PUSHING
from planlab.service import Service, Settings
from planlab.service.executors.dask_executor import DaskExecutor


ENV = {**SMALL_ENVIRONMENT, "name": "dask-small"}


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None, protocol="tcp",
                                  host="127.0.0.1", scheduler_port=0) as running:
        yield running


@pytest.fixture
def service(cluster, tmp_path):
    running = Service(Settings(data_dir=tmp_path, executor=cluster.scheduler_address),
                      executor=DaskExecutor(cluster.scheduler_address)).start()
    yield running
    running.stop()


def test_dask_runs_a_planning_job(service):
    assert service.ready()["executor"]["workers"] == 2
    env = service.create_environment(ENV)
    job = service.submit_plan(planners=["astar_rr", "rg"], environment_id=env["id"], resolution=0.5, theta_steps=36)
    final = service.wait(job["id"], timeout=120)
    assert final["status"] == "succeeded", final["error"]
    result = service.result(job["id"])
    assert [r["planner"] for r in result["results"]] == ["astar_rr", "rg"]
    assert all(r["found"] and r["verified"] for r in result["results"])


def test_dask_fans_out_a_benchmark(service):
    ids = [service.create_environment(ENV | {"name": name})["id"] for name in ("dask-a", "dask-b")]
    job = service.submit_benchmark(environment_ids=ids, queries=2, seed=1, resolutions=[1.0, 0.5], theta_steps=12)
    final = service.wait(job["id"], timeout=180)
    assert final["status"] == "succeeded", final["error"]
    result = service.result(job["id"])
    assert set(result["tables"]["reconfigurations"]) == set(BOX_PUSHING)
    assert len({(r["environment"], r["resolution"]) for r in result["rows"]}) == 4


def test_dask_reports_invalid_input_from_the_worker(service):
    # Valid at submission, refused on the worker: a stored copy edited behind the service's back.
    job = service.store.create_job("plan", {"environment": {"bounds": [0, 0, 1]}, "planners": ["rg"]})
    service._enqueue(job, service._tasks("plan", service.store.job_request(job["id"])))
    final = service.wait(job["id"], timeout=60)
    assert final["status"] == "failed" and final["error"]["code"] == "invalid_input"
