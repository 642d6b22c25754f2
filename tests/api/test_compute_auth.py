"""Reads that would compute need the token (issue 8, item 3); the C-space cache keeps its byte budget.

With ``PLANLAB_API_TOKEN`` set, a C-space summary or layer, or a wavefront layer, that is
not cached is refused with 401 before any job row or cache file exists; with the token
it is computed; once cached, it is public.  A server with a tiny
``PLANLAB_CACHE_MAX_BYTES`` keeps one file (the newest) and says so in ``/readyz``.
"""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from apitools import Server, small_env

TOKEN = "compute-token"
WITH_TOKEN = {"Authorization": f"Bearer {TOKEN}"}
#: Grids cheap to build; each test uses its own, so nothing is cached before it asks.
GRID_A = {"resolution": 0.5, "theta_steps": 12}
GRID_B = {"resolution": 0.5, "theta_steps": 8}
GRID_C = {"resolution": 1.0, "theta_steps": 12}


def cache_files(server: Server) -> list[Path]:
    return sorted((server.data_dir / "cspace").glob("*/*.cspace"))


def job_count(http: httpx.Client) -> int:
    return http.get("/jobs").json()["total"]


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    running = Server(tmp_path_factory.mktemp("compute-auth") / "data", PLANLAB_API_TOKEN=TOKEN).start()
    yield running
    running.stop()


@pytest.fixture(scope="module")
def http(guarded):
    with httpx.Client(base_url=guarded.url, timeout=120) as client:
        yield client


@pytest.fixture(scope="module")
def env_id(http):
    response = http.post("/environments", json=small_env(), headers=WITH_TOKEN)
    assert response.status_code == 201, response.text
    return response.json()["id"]


def assert_refused(response: httpx.Response) -> None:
    assert response.status_code == 401, response.text
    error = response.json()["error"]
    assert error["code"] == "unauthorized" and error["field"] == "Authorization"
    assert "computation" in error["message"] and "Bearer" in error["message"]
    assert response.headers["WWW-Authenticate"] == "Bearer"


def test_uncached_cspace_reads_need_the_token_and_start_nothing(guarded, http, env_id):
    summary, layer = f"/environments/{env_id}/cspace/summary", f"/environments/{env_id}/cspace/layers/3"
    jobs_before = job_count(http)
    for path, params in ((summary, GRID_A), (layer, GRID_A), (layer, GRID_A | {"format": "png"})):
        assert_refused(http.get(path, params=params))
        assert_refused(http.get(path, params=params, headers={"Authorization": "Bearer wrong"}))
        assert_refused(http.get(path, params=params, headers={"Authorization": TOKEN}))  # no scheme
    assert job_count(http) == jobs_before and cache_files(guarded) == []

    built = http.get(summary, params=GRID_A, headers=WITH_TOKEN)
    assert built.status_code == 200 and built.json()["cache"] == "miss"
    assert job_count(http) == jobs_before + 1 and len(cache_files(guarded)) == 1

    # cached: public, and no more work
    again = http.get(summary, params=GRID_A)
    assert again.status_code == 200 and again.json()["cache"] == "hit" and again.json()["key"] == built.json()["key"]
    assert http.get(layer, params=GRID_A).json()["layer"] == 3
    assert http.get(layer, params=GRID_A | {"format": "png"}).headers["content-type"] == "image/png"
    assert job_count(http) == jobs_before + 1 and len(cache_files(guarded)) == 1

    # bad input is still answered as such, token or not
    assert http.get(f"/environments/{env_id}/cspace/layers/99", params=GRID_A).status_code == 422
    assert http.get("/environments/nope/cspace/summary", params=GRID_A).status_code == 404


def test_uncached_wavefront_needs_the_token_even_on_a_cached_cspace(guarded, http, env_id):
    assert http.get(f"/environments/{env_id}/cspace/summary", params=GRID_B, headers=WITH_TOKEN).status_code == 200
    wavefront = f"/environments/{env_id}/wavefront/layers/0"
    goal = {"goal": ",".join(str(v) for v in small_env()["goal"])}
    jobs_before, files_before = job_count(http), cache_files(guarded)
    assert_refused(http.get(wavefront, params=GRID_B | goal))
    assert job_count(http) == jobs_before and cache_files(guarded) == files_before

    computed = http.get(wavefront, params=GRID_B | goal, headers=WITH_TOKEN)
    assert computed.status_code == 200, computed.text
    assert job_count(http) == jobs_before + 1
    cached = http.get(wavefront, params=GRID_B | goal)
    assert cached.status_code == 200 and cached.json()["values"] == computed.json()["values"]
    assert job_count(http) == jobs_before + 1

    start = {"goal": ",".join(str(v) for v in small_env()["start"])}  # another goal: another wavefront
    assert_refused(http.get(wavefront, params=GRID_B | start))
    assert job_count(http) == jobs_before + 1


def test_writes_still_need_the_token(http):
    response = http.post("/environments", json=small_env())
    assert response.status_code == 401 and response.json()["error"]["code"] == "unauthorized"


def test_cache_keeps_its_budget_and_readyz_reports_it(make_server):
    server = make_server("budget", PLANLAB_CACHE_MAX_BYTES="1").start()  # every file is over it: only the newest stays
    with httpx.Client(base_url=server.url, timeout=120) as http:
        stats = http.get("/readyz").json()["cache"]
        assert stats == {"items": 0, "bytes": 0, "max_bytes": 1, "evictions": 0}
        env_id = http.post("/environments", json=small_env()).json()["id"]
        keys = [http.get(f"/environments/{env_id}/cspace/summary", params=grid).json()["key"]
                for grid in (GRID_A, GRID_B, GRID_C)]
        (newest,) = cache_files(server)  # built by the workers, which keep the budget the API recorded
        assert newest.name == f"{keys[-1]}.cspace"
        stats = http.get("/readyz").json()["cache"]
        assert stats == {"items": 1, "bytes": newest.stat().st_size, "max_bytes": 1, "evictions": 2}
        schema = http.get("/openapi.json").json()["components"]["schemas"]
        assert set(schema["CacheStats"]["properties"]) == set(stats) and "cache" in schema["Ready"]["required"]
