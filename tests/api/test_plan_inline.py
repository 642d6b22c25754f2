"""``POST /plan``: the job of ``POST /jobs``, answered inline when it ends within ``wait_ms``."""

from __future__ import annotations

import time

import httpx
import pytest
from apitools import SMALL_ENV, SMALL_GRID, slow_job
from planlab.client import ApiError

BOX_PUSHING = ["wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg"]


def test_a_warm_small_query_answers_200_with_the_result_of_every_planner(client, stored_env):
    query = {"start": [2.3, 2.7, 10.0], "goal": [17.6, 18.2, 95.0]}  # off the voxel centres
    cold = client.plan(planners=["all"], environment_id=stored_env["id"], grid=SMALL_GRID, queries=[query], wait_ms=10_000)
    assert cold["job"]["status"] == "succeeded" and cold["result"] is not None
    warm = client.plan(planners=["all"], environment_id=stored_env["id"], grid=SMALL_GRID, queries=[query])
    assert warm["job"]["status"] == "succeeded"
    document = warm["result"]
    assert document["cache"] == "hit"
    assert [entry["planner"] for entry in document["results"]] == BOX_PUSHING
    for entry in document["results"]:
        assert entry["found"] and entry["verified"] is True
        assert entry["path"][0] == pytest.approx(query["start"]) and entry["path"][-1] == pytest.approx(query["goal"])
        assert entry["verify_ms"] >= 0.0
    assert set(document["timings_ms"]) == {"cspace", "cspace_build", "prepare", "plan", "verify"}
    assert {"queued", "run", "prepare", "plan", "verify"} <= set(warm["job"]["timings_ms"])
    # the job is an ordinary one: stored, listed, its result served again
    assert client.job(warm["job"]["id"])["status"] == "succeeded"
    assert client.result(warm["job"]["id"])["results"] == document["results"]


def test_work_that_does_not_end_within_wait_ms_answers_202_with_the_job(server):
    body = slow_job(queries=20) | {"wait_ms": 0}
    response = httpx.post(f"{server.url}/plan", json=body, timeout=30)
    assert response.status_code == 202
    job = response.json()
    assert response.headers["location"] == f"/jobs/{job['id']}" and job["status"] in ("queued", "running")
    with server.client() as api:
        assert api.cancel(job["id"])["status"] in ("cancelled", "succeeded")


def test_a_goal_in_collision_is_422_naming_the_obstacle_before_any_work(client, stored_env):
    with pytest.raises(ApiError) as error:
        client.plan(planners=["rg"], environment_id=stored_env["id"], grid=SMALL_GRID,
                    queries=[{"start": [2, 2, 0], "goal": [10, 10, 0]}])
    assert error.value.status == 422 and error.value.field == "goal" and "pillar" in str(error.value)


def test_a_polygon_robot_without_theta_is_422(client, stored_env):
    with pytest.raises(ApiError) as error:
        client.plan(planners=["rg"], environment_id=stored_env["id"], grid=SMALL_GRID,
                    queries=[{"start": [2, 2], "goal": [18, 18, 0]}])
    assert error.value.status == 422 and error.value.field == "start"


@pytest.mark.parametrize("wait_ms", [-1, 10_001, "soon"])
def test_wait_ms_out_of_range_is_422(server, wait_ms):
    body = {"planners": ["rg"], "environment": SMALL_ENV, "grid": SMALL_GRID, "wait_ms": wait_ms}
    response = httpx.post(f"{server.url}/plan", json=body, timeout=30)
    assert response.status_code == 422 and response.json()["error"]["field"] == "wait_ms"


def test_an_inline_environment_plans_inline_too(client):
    out = client.plan(planners=["astar_rr"], environment=SMALL_ENV, grid={"resolution": 1.0, "theta_steps": 8},
                      wait_ms=10_000)
    assert out["job"]["status"] == "succeeded" and out["result"]["results"][0]["found"]


def test_a_queued_plan_whose_client_left_is_cancelled(make_server):
    # A workbench drag moves on and drops its request: the job must not wait for a worker.
    server = make_server(PLANLAB_WORKERS="1").start()
    with server.client() as api:
        busy = api.submit(**slow_job(queries=40))
        env = api.upload_environment(SMALL_ENV)
        with pytest.raises(httpx.ReadTimeout):
            httpx.post(f"{server.url}/plan", timeout=1.0, json={
                "planners": ["rg"], "environment_id": env["id"], "grid": SMALL_GRID, "wait_ms": 10_000})
        deadline = time.monotonic() + 30
        while not api.jobs(status="cancelled", environment_id=env["id"]) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert len(api.jobs(status="cancelled", environment_id=env["id"])) == 1
        api.cancel(busy["id"])


def test_a_plan_someone_waits_for_runs_before_queued_batch_jobs(make_server):
    # The classroom demo drags the box while a benchmark's jobs fill the queue.
    import threading

    server = make_server(PLANLAB_WORKERS="1").start()
    with server.client() as api:
        env = api.upload_environment(SMALL_ENV)
        busy = api.submit(**slow_job(queries=40))
        batch = [api.submit(planners=["rg"], environment_id=env["id"], grid=SMALL_GRID) for _ in range(3)]
        answer = {}
        waiting = threading.Thread(target=lambda: answer.update(api.plan(
            planners=["rg"], environment_id=env["id"], grid=SMALL_GRID, wait_ms=10_000)))
        waiting.start()
        deadline = time.monotonic() + 30
        while len(api.jobs(status="queued")) < 4 and time.monotonic() < deadline:
            time.sleep(0.05)
        api.cancel(busy["id"])  # frees the worker (it is restarted)
        waiting.join(timeout=120)
        assert answer["job"]["status"] == "succeeded"
        for job in batch:
            ended = api.wait(job["id"], timeout=120)
            assert ended["status"] == "succeeded" and ended["started_at"] > answer["job"]["started_at"]
