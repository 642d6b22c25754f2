"""The REST API against a real uvicorn server: environments, jobs, results, C-space layers."""

from __future__ import annotations

import json
import os
import threading
import time

import httpx
import pytest
import uvicorn

from planlab.api import create_app
from planlab.client import ApiError, Client
from planlab.core.environment import parse_environment
from planlab.planners import BOX_PUSHING, PLANNERS
from planlab.service import Service, Settings
from planlab.service import tasks as task_functions
from planlab.service.executors.local import WORKER_NICENESS

from apitools import ROOT, SMALL_ENV, SMALL_GRID, free_port, slow_job, small_env


def test_health_and_readiness(client):
    assert client.healthz()["status"] == "ok"
    ready = client.readyz()
    assert ready["database"] == "ok" and ready["executor"]["workers"] == 2


def test_workers_run_below_the_api_priority(server):
    api = os.getpriority(os.PRIO_PROCESS, server.process.pid)
    pids = server.worker_pids()
    assert pids and all(os.getpriority(os.PRIO_PROCESS, pid) == min(api + WORKER_NICENESS, 19) for pid in pids)


def test_planners_lists_every_registered_planner_with_its_schema(client):
    listed = {p["id"]: p for p in client.planners()}
    assert set(listed) == set(PLANNERS)
    for spec in listed.values():
        assert spec["paper"] and spec["robot_kinds"] and spec["params_schema"]["type"] == "object"


def test_upload_json_answers_201_with_id_location_and_revision_1(server):
    response = httpx.post(f"{server.url}/environments", json=small_env(name="uploaded"))
    assert response.status_code == 201
    stored = response.json()
    assert response.headers["Location"] == f"/environments/{stored['id']}"
    assert stored["revision"] == 1 and stored["name"] == "uploaded"
    assert stored["environment"]["obstacles"][0]["id"] == "pillar"


def test_upload_file_json_and_geojson(client, tmp_path):
    plain = tmp_path / "map.json"
    plain.write_text(json.dumps(small_env(name="from-file")))
    stored = client.upload_environment(plain)
    assert (stored["name"], stored["revision"]) == ("from-file", 1)
    assert stored["environment"] == parse_environment(small_env(name="from-file")).to_json()
    collection = {
        "type": "FeatureCollection",
        "features": [{"type": "Feature", "properties": {"id": "block"},
                      "geometry": {"type": "Polygon", "coordinates": [[[4, 4], [6, 4], [6, 6], [4, 6], [4, 4]]]}}],
    }
    geo = tmp_path / "map.geojson"
    geo.write_text(json.dumps(collection))
    # A bare FeatureCollection is a whole environment: its obstacles' bounding box grown by 5 % is
    # the bounds, the robot is a point, the name "imported"; no start or goal.
    stored = client.upload_environment(geo)
    assert (stored["name"], stored["revision"]) == ("imported", 1)
    environment = stored["environment"]
    assert environment.pop("bounds") == pytest.approx([3.9, 3.9, 6.1, 6.1])
    assert environment == {"name": "imported", "units": "m", "robot": {"kind": "point", "margin": 0.0},
                           "obstacles": [{"id": "block", "polygon": [[4, 4], [6, 4], [6, 6], [4, 6], [4, 4]]}]}
    assert client.get_environment(stored["id"])["environment"]["bounds"] == pytest.approx([3.9, 3.9, 6.1, 6.1])


def test_an_uploaded_file_name_only_picks_the_format(server, tmp_path):
    # Up to the root from any directory, then down to a place of this test's, which exists: a
    # server that joined the name to a directory of its own would write the file there.
    (tmp_path / "etc").mkdir()
    target = tmp_path / "etc" / "passwd.json"
    hostile = "../" * 32 + str(target).lstrip("/")
    body = json.dumps(small_env(name="named-inside")).encode()
    response = httpx.post(f"{server.url}/environments", files={"file": (hostile, body, "application/json")})
    assert response.status_code == 201, response.text
    stored = response.json()
    # stored under a new id and the document's name: the file name is neither echoed nor kept
    assert (stored["name"], stored["revision"]) == ("named-inside", 1)
    assert stored["environment"] == parse_environment(small_env(name="named-inside")).to_json()
    assert response.headers["Location"] == f"/environments/{stored['id']}" and "passwd" not in response.text
    fetched = httpx.get(f"{server.url}/environments/{stored['id']}")
    assert fetched.json() == stored and "passwd" not in fetched.text
    # ... nor used as a path: nothing written where it points, nor under its last part in the data directory
    assert (server.data_dir / hostile).resolve() == (ROOT / hostile).resolve() == target
    assert not target.exists() and list((tmp_path / "etc").iterdir()) == []
    assert [path for path in server.data_dir.rglob("*") if "passwd" in path.name] == []
    # the suffix is what counts: the same hostile path with another one is refused
    refused = httpx.post(f"{server.url}/environments", files={"file": (hostile[:-len(".json")], body, "application/json")})
    assert refused.status_code == 422 and refused.json()["error"]["field"] == "file"


def test_upload_with_other_suffix_is_refused(server, tmp_path):
    response = httpx.post(f"{server.url}/environments", files={"file": ("map.txt", b"{}", "text/plain")})
    assert response.status_code == 422
    assert response.json()["error"]["field"] == "file"


def test_invalid_environment_is_422_naming_the_field(client):
    bad = small_env(obstacles=[{"id": "bow", "polygon": [[0, 0], [4, 4], [4, 0], [0, 4]]}])
    with pytest.raises(ApiError) as caught:
        client.upload_environment(bad)
    assert caught.value.status == 422 and caught.value.code == "invalid_input"
    assert "obstacles[0]" in caught.value.field and "bow" in caught.value.message


def test_edit_bumps_revision_and_if_match_conflicts(client, stored_env):
    edited = client.update_environment(stored_env["id"], small_env(name="edited"), if_match=1)
    assert edited["revision"] == 2 and edited["name"] == "edited"
    with pytest.raises(ApiError) as caught:
        client.update_environment(stored_env["id"], small_env(name="stale"), if_match=1)
    assert caught.value.status == 409
    assert client.update_environment(stored_env["id"], small_env(name="blind"))["revision"] == 3
    assert client.get_environment(stored_env["id"])["name"] == "blind"


def test_delete_then_404(client, stored_env):
    client.delete_environment(stored_env["id"])
    with pytest.raises(ApiError) as caught:
        client.get_environment(stored_env["id"])
    assert caught.value.status == 404 and caught.value.code == "not_found"
    with pytest.raises(ApiError) as caught:
        client.delete_environment(stored_env["id"])
    assert caught.value.status == 404


def test_pagination_walks_every_environment_once(client):
    ids = {client.upload_environment(small_env(name=f"page-{i}"))["id"] for i in range(5)}
    total = client.list_environments(limit=1)["total"]
    seen: list[str] = []
    for offset in range(0, total, 2):
        page = client.list_environments(offset=offset, limit=2)
        assert page["total"] == total and page["limit"] == 2 and len(page["items"]) <= 2
        seen.extend(item["id"] for item in page["items"])
    assert len(seen) == len(set(seen)) == total
    assert ids <= set(seen)


@pytest.mark.parametrize("planner", BOX_PUSHING)
def test_upload_job_result_for_every_planner(client, stored_env, planner):
    job = client.submit(planners=[planner], environment_id=stored_env["id"], grid=SMALL_GRID)
    assert job["status"] in ("queued", "running") and job["kind"] == "plan"
    final = client.wait(job["id"], timeout=120)
    assert final["status"] == "succeeded", final["error"]
    assert final["progress"] == 1.0 and final["finished_at"] and final["environment_id"] == stored_env["id"]
    result = client.result(job["id"])
    assert result["grid"]["shape"] == [36, 40, 40]
    (entry,) = result["results"]
    assert entry["planner"] == planner and entry["query"] == 0
    assert entry["found"] and entry["verified"]
    # from the asked start (2, 2) to the centre of the cell that holds it, then on the grid
    assert entry["path"][0][:2] == pytest.approx([2.0, 2.0]) and entry["path"][1][:2] == pytest.approx([2.25, 2.25])
    assert entry["metrics"]["moves"] > 0


@pytest.mark.parametrize("planner", [p for p, spec in PLANNERS.items() if spec.space == "continuous"])
def test_a_continuous_planner_runs_as_a_job_on_a_disc_robot(client, planner):
    env = client.upload_environment(small_env(name=f"disc-{planner}", robot={"kind": "point", "margin": 0.3},
                                              start=[2, 9], goal=[18, 12]))  # around the pillar, off its axis
    job = client.submit(planners=[planner], environment_id=env["id"])
    final = client.wait(job["id"], timeout=120)
    assert final["status"] == "succeeded", final["error"]
    (entry,) = client.result(job["id"])["results"]
    assert entry["planner"] == planner and entry["found"] and entry["verified"] is True, entry.get("reason")
    assert entry["path"][0] == [2.0, 9.0, 0.0] and entry["path"][-1] == [18.0, 12.0, 0.0]  # exactly as asked
    assert entry["metrics"]["length"] > (16**2 + 3**2) ** 0.5 and entry["metrics"]["min_clearance"] >= -1e-9
    assert set(PLANNERS[planner].metrics) <= set(entry["metrics"])


def test_record_expansion_puts_the_settle_order_in_the_result(client, stored_env):
    params = {"astar_c": {"record_expansion": 1_000_000}, "astar_rr": {"record_expansion": 25}}
    job = client.submit(planners=["astar_c", "astar_rr", "rg"], environment_id=stored_env["id"], grid=SMALL_GRID,
                        params=params)
    assert client.wait(job["id"], timeout=120)["status"] == "succeeded"
    by_planner = {entry["planner"]: entry for entry in client.result(job["id"])["results"]}
    full = by_planner["astar_c"]
    assert len(full["expansion"]) == full["metrics"]["expanded"]
    assert full["expansion"][0] == [0, 4, 4] and full["expansion"][-1] == [9, 36, 36]  # start first, goal last
    assert all(0 <= k < 36 and 0 <= j < 40 and 0 <= i < 40 for k, j, i in full["expansion"])
    assert len(by_planner["astar_rr"]["expansion"]) == 25  # the first N only
    assert "expansion" not in by_planner["rg"]  # records nothing
    plain = client.wait(client.submit(planners=["astar_c"], environment_id=stored_env["id"], grid=SMALL_GRID)["id"])
    assert "expansion" not in client.result(plain["id"])["results"][0]


def test_submit_answers_202_with_location(server, stored_env):
    response = httpx.post(f"{server.url}/jobs", json={"planners": ["rg"], "environment_id": stored_env["id"],
                                                      "grid": SMALL_GRID})
    assert response.status_code == 202
    assert response.headers["Location"] == f"/jobs/{response.json()['id']}"


def test_several_queries_give_one_entry_per_query_and_planner_and_the_cache_hits(client):
    environment = small_env(name="queries")
    queries = [{"start": [2, 2, 0], "goal": [18, 18, 90]}, {"start": [18, 2, 0], "goal": [2, 18, 0]}]
    first = client.wait(client.submit(planners=["astar_c", "tcmr"], environment=environment, grid={"resolution": 0.4},
                                      queries=queries)["id"])
    assert first["status"] == "succeeded", first["error"]
    result = client.result(first["id"])
    assert sorted((r["query"], r["planner"]) for r in result["results"]) == [
        (0, "astar_c"), (0, "tcmr"), (1, "astar_c"), (1, "tcmr")]
    assert result["results"][2]["start"][:2] == [18, 2]
    second = client.wait(client.submit(planners=["rg"], environment=environment, grid={"resolution": 0.4})["id"])
    assert client.result(second["id"])["cache"] == "hit"


class HeldPool:
    """An executor that holds the work submitted to it until the test releases it, then runs it here."""

    kind = "local"

    def __init__(self):
        self.events = None
        self.held: list[tuple[str, list]] = []

    def start(self, events) -> None:
        self.events = events

    def submit(self, job_id, tasks, urgent=False) -> None:
        self.held.append((job_id, tasks))

    def release(self) -> None:
        """Run every held job to its end, as a worker would (started, progress, task_done)."""
        work, self.held = self.held, []
        for job_id, tasks in work:
            self.events.started(job_id)
            for index, (name, payload) in enumerate(tasks):
                progress = lambda fraction, message, index=index: self.events.progress(job_id, index, fraction, message)
                self.events.task_done(job_id, index, task_functions.run(name, payload, progress))

    def cancel(self, job_id) -> None:
        self.held = [(held_id, tasks) for held_id, tasks in self.held if held_id != job_id]

    def status(self) -> dict:
        return {"kind": self.kind, "workers": 1}

    def shutdown(self) -> None:
        pass


@pytest.fixture
def held(tmp_path):
    """The API served from a thread of this process over a :class:`HeldPool`: (a client of it, the pool)."""
    pool = HeldPool()
    app = create_app(service=Service(Settings(data_dir=tmp_path / "held"), executor=pool))
    running = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=free_port(), log_level="warning"))
    thread = threading.Thread(target=running.run, name="held-api", daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not running.started:
        assert thread.is_alive() and time.monotonic() < deadline, "the in-process API did not start"
        time.sleep(0.02)
    try:
        with Client(f"http://127.0.0.1:{running.config.port}") as api:
            yield api, pool
    finally:
        running.should_exit = True
        thread.join(timeout=30)


def test_job_keeps_the_revision_it_was_submitted_on(held):
    api, pool = held
    env = api.upload_environment(small_env())
    job = api.submit(planners=["astar_c"], environment_id=env["id"], grid=SMALL_GRID)
    assert (job["status"], job["environment_revision"]) == ("queued", 1)
    # edited while the job waits in the queue: the goal moves
    assert api.update_environment(env["id"], small_env(name="moved", goal=[18, 2, 0]), if_match=1)["revision"] == 2
    assert (api.job(job["id"])["status"], api.job(job["id"])["environment_revision"]) == ("queued", 1)
    pool.release()
    final = api.job(job["id"])
    assert (final["status"], final["environment_revision"]) == ("succeeded", 1), final["error"]
    result = api.result(job["id"])
    (entry,) = result["results"]
    assert result["environment"] == SMALL_ENV["name"]
    assert entry["found"] and entry["path"][-1] == pytest.approx(SMALL_ENV["goal"])  # the goal of revision 1
    # a job submitted after the edit plans on revision 2
    later = api.submit(planners=["astar_c"], environment_id=env["id"], grid=SMALL_GRID)
    pool.release()
    assert api.job(later["id"])["environment_revision"] == 2
    result = api.result(later["id"])
    assert result["environment"] == "moved" and result["results"][0]["path"][-1] == pytest.approx([18, 2, 0])


def test_list_jobs_filters_by_status_and_environment(client, stored_env):
    job = client.wait(client.submit(planners=["wpn"], environment_id=stored_env["id"], grid=SMALL_GRID)["id"])
    mine = client.jobs(environment_id=stored_env["id"])
    assert [j["id"] for j in mine] == [job["id"]]
    assert job["id"] in {j["id"] for j in client.jobs(status="succeeded")}
    assert job["id"] not in {j["id"] for j in client.jobs(status="failed")}


def test_events_stream_progress_until_the_job_ends(client, stored_env):
    job = client.submit(planners=["all"], environment_id=stored_env["id"], grid=SMALL_GRID)
    events = list(client.events(job["id"]))
    assert events and events[-1]["status"] == "succeeded"
    progress = [e["progress"] for e in events]
    assert progress == sorted(progress)


def test_cancel_stops_a_running_job_and_the_pool_goes_on(client):
    job = client.submit(**slow_job(queries=200))
    for event in client.events(job["id"]):
        if event["status"] == "running":
            break
    cancelled = client.cancel(job["id"])
    assert cancelled["status"] == "cancelled" and cancelled["finished_at"]
    with pytest.raises(ApiError) as caught:
        client.result(job["id"])
    assert caught.value.status == 409
    after = client.wait(client.submit(planners=["rg"], environment=small_env(), grid=SMALL_GRID)["id"])
    assert after["status"] == "succeeded"
    assert client.job(job["id"])["status"] == "cancelled"
    assert client.cancel(job["id"])["status"] == "cancelled"  # cancelling an ended job changes nothing


# -- errors -------------------------------------------------------------------


def _error(response: httpx.Response, status: int) -> dict:
    assert response.status_code == status, response.text
    body = response.json()
    assert set(body["error"]) == {"code", "message", "field"}
    assert "Traceback" not in response.text
    return body["error"]


def test_unknown_ids_are_404(server):
    for path in ("/jobs/nope", "/jobs/nope/result", "/jobs/nope/events", "/environments/nope",
                 "/environments/nope/cspace/summary", "/no/such/route"):
        _error(httpx.get(server.url + path), 404)
    _error(httpx.post(f"{server.url}/jobs", json={"planners": ["rg"], "environment_id": "nope"}), 404)


def test_invalid_requests_are_422_with_the_field(server, stored_env):
    url = f"{server.url}/jobs"
    assert _error(httpx.post(url, json={"planners": ["nope"], "environment_id": stored_env["id"]}), 422)["field"] == "planners"
    assert _error(httpx.post(url, json={"planners": []}), 422)["field"] == "planners"
    assert _error(httpx.post(url, json={"planners": ["rg"]}), 422)["field"] == "environment"
    error = _error(httpx.post(url, json={"planners": ["rg"], "environment_id": stored_env["id"],
                                         "queries": [{"start": [10, 10, 0], "goal": [18, 18, 0]}]}), 422)
    assert error["field"] == "start" and "pillar" in error["message"]
    assert _error(httpx.post(url, json={"planners": ["wrn"], "environment_id": stored_env["id"],
                                        "params": {"wrn": {"bogus": 1}}}), 422)["field"].startswith("params.wrn")
    _error(httpx.post(url, content=b"{not json", headers={"content-type": "application/json"}), 422)
    _error(httpx.post(f"{server.url}/environments", content=b"{not json",
                      headers={"content-type": "application/json"}), 422)
    _error(httpx.get(f"{server.url}/environments/{stored_env['id']}/cspace/layers/99", params=SMALL_GRID), 422)
    _error(httpx.get(f"{server.url}/environments/{stored_env['id']}/wavefront/layers/0", params={"goal": "a,b"}), 422)
    _error(httpx.put(f"{server.url}/environments/{stored_env['id']}", json=small_env(), headers={"If-Match": "x"}), 422)


def test_too_large_is_413(server, stored_env):
    _error(httpx.post(f"{server.url}/environments", content=b" " * (6 * 1024 * 1024),
                      headers={"content-type": "application/json"}), 413)
    many = [[10 + 5 * __import__("math").cos(a / 1000), 10 + 5 * __import__("math").sin(a / 1000)] for a in range(0, 6284, 1)]
    big = small_env(obstacles=[{"id": "round", "polygon": many}, {"id": "round2", "polygon": many}], start=[1, 1, 0],
                    goal=[19, 19, 0])
    assert _error(httpx.post(f"{server.url}/environments", json=big), 413)["field"] == "obstacles"
    error = _error(httpx.post(f"{server.url}/jobs", json={"planners": ["rg"], "environment_id": stored_env["id"],
                                                          "grid": {"resolution": 0.001, "theta_steps": 72}}), 413)
    assert error["field"] == "grid" and "voxels" in error["message"]


# -- C-space ------------------------------------------------------------------


def test_cspace_summary_layers_and_cache(client, stored_env):
    summary = client.cspace_summary(stored_env["id"], resolution=0.5, theta_steps=36)
    assert summary["grid"]["shape"] == [36, 40, 40] and len(summary["free_fraction"]) == 36
    assert summary["revision"] == stored_env["revision"]
    assert client.cspace_summary(stored_env["id"], resolution=0.5, theta_steps=36)["cache"] == "hit"
    for k in (0, 9):
        layer = client.cspace_layer(stored_env["id"], k, resolution=0.5, theta_steps=36)
        assert layer["shape"] == [40, 40] and layer["theta_deg"] == pytest.approx(10.0 * k)
        blocked = sum(length for row in layer["rows"] for _, length in row)
        assert 1 - blocked / 1600 == pytest.approx(summary["free_fraction"][k])
        for row in layer["rows"]:
            assert all(a + n < b for (a, n), (b, _) in zip(row, row[1:]))  # separate, ordered runs
    png = client.cspace_layer(stored_env["id"], 0, resolution=0.5, theta_steps=36, format="png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_cspace_build_job_reports_its_summary_and_fills_the_cache(client, server):
    block = {"id": "block", "polygon": [[5, 5], [9, 5], [9, 7], [5, 7]]}
    env = client.upload_environment(small_env(name="build", obstacles=[block]))
    grid = {"resolution": 0.8, "theta_steps": 20}
    job = client.build_cspace(env["id"], **grid)
    assert job["kind"] == "cspace" and job["status"] in ("queued", "running") and job["environment_id"] == env["id"]
    events = list(client.events(job["id"]))
    assert events[-1]["status"] == "succeeded" and events[-1]["progress"] == 1.0
    assert [e["progress"] for e in events] == sorted(e["progress"] for e in events)
    summary = client.result(job["id"])
    assert summary["cache"] == "miss" and summary["mode"] == "exact" and summary["build_ms"] > 0
    assert summary["grid"]["shape"] == [20, 25, 25] and len(summary["free_fraction"]) == 20
    assert (summary["environment_id"], summary["revision"]) == (env["id"], 1)
    # The same grid is now served from the cache: no further job goes through the pool.
    assert client.cspace_summary(env["id"], **grid) | {"cache": "-"} == summary | {"cache": "-"}
    assert client.cspace_summary(env["id"], **grid)["cache"] == "hit"
    layer = client.cspace_layer(env["id"], 5, **grid)
    blocked = sum(length for row in layer["rows"] for _, length in row)
    assert 1 - blocked / (25 * 25) == pytest.approx(summary["free_fraction"][5])
    assert [j["id"] for j in client.jobs(environment_id=env["id"])] == [job["id"]]
    again = client.wait(client.build_cspace(env["id"], **grid)["id"])
    assert again["status"] == "succeeded" and client.result(again["id"])["cache"] == "hit"
    paper = client.wait(client.build_cspace(env["id"], cspace_mode="paper", **grid)["id"])
    assert (client.result(paper["id"])["mode"], client.result(paper["id"])["cache"]) == ("paper", "miss")
    assert client.cspace_summary(env["id"], cspace_mode="paper", **grid)["cache"] == "hit"


def test_cspace_build_job_answers_202_and_refuses_bad_requests(server, stored_env):
    url = f"{server.url}/environments/{stored_env['id']}/cspace/jobs"
    response = httpx.post(url)  # no body: the environment's default grid
    assert response.status_code == 202 and response.headers["Location"] == f"/jobs/{response.json()['id']}"
    _error(httpx.post(f"{server.url}/environments/nope/cspace/jobs", json={}), 404)
    too_big = _error(httpx.post(url, json={"grid": {"resolution": 0.001, "theta_steps": 72}}), 413)
    assert too_big["field"] == "grid"
    assert _error(httpx.post(url, json={"cspace_mode": "fast"}), 422)["field"] == "cspace_mode"
    assert _error(httpx.post(url, json={"resolution": 0.5}), 422)["field"] == "resolution"


def test_wavefront_layer_counts_moves_from_the_goal(client, stored_env):
    layer = client.wavefront_layer(stored_env["id"], 9, goal=(18, 18, 90), resolution=0.5, theta_steps=36)
    k, j, i = layer["goal_voxel"]
    assert (k, layer["shape"]) == (9, [40, 40])
    values = layer["values"]
    assert values[j][i] == 0
    assert values[j][i - 1] == 1 and values[j - 1][i] == 1
    assert min(min(row) for row in values) == -1  # the pillar's C-obstacle
    other = client.wavefront_layer(stored_env["id"], 0, goal=(18, 18, 90), resolution=0.5, theta_steps=36)
    assert min(v for row in other["values"] for v in row if v >= 0) > 0


def test_a_map_uploaded_twice_is_benchmarked_as_two_environments(client):
    # Regression: rows were keyed by name, so two uploads of one map pooled their queries.
    first, second = (client.upload_environment(small_env(name="twice")) for _ in range(2))
    job = client.submit_benchmark(environment_ids=[first["id"], second["id"]], queries=2, seed=1,
                                  resolutions=[1.0], theta_steps=8)
    assert client.wait(job["id"], timeout=180)["status"] == "succeeded"
    result = client.result(job["id"])
    assert result["checks"]["queries"] == 4 and result["checks"]["paths"] == 4 * len(BOX_PUSHING)  # the paper's seven
    assert {row["environment_id"] for row in result["rows"]} == {first["id"], second["id"]}
    assert [(g["environment_id"], g["environment"]) for g in result["cspace"]] == [(first["id"], "twice"), (second["id"], "twice")]


def test_benchmark_fans_out_and_summarises(client):
    first = client.upload_environment(small_env(name="bench-a"))
    second = client.upload_environment(small_env(name="bench-b", goal=[18, 2, 0]))
    job = client.submit_benchmark(environment_ids=[first["id"], second["id"]], queries=2, seed=3,
                                  resolutions=[1.0, 0.5], theta_steps=12)
    assert job["kind"] == "benchmark"
    final = client.wait(job["id"], timeout=180)
    assert final["status"] == "succeeded", final["error"]
    result = client.result(job["id"])
    assert set(result["tables"]["reconfigurations"]) == set(BOX_PUSHING)
    assert {(row["environment"], row["resolution"]) for row in result["rows"]} == {
        ("bench-a", 1.0), ("bench-a", 0.5), ("bench-b", 1.0), ("bench-b", 0.5)}
