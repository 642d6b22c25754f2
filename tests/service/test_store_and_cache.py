"""The store (SQLite always, PostgreSQL when PLANLAB_TEST_POSTGRES_URL reaches one) and the C-space cache."""

from __future__ import annotations

import os
import uuid

import numpy as np
import pytest
from sqlalchemy import create_engine, text

from planlab.core import cspace as cspace_module
from planlab.core.environment import parse_environment
from planlab.core.grid import make_grid
from planlab.service.cache import CSpaceCache, pack, unpack
from planlab.service.errors import Conflict, NotFound
from planlab.service.settings import Settings
from planlab.service.store import Store

ENV = {"name": "store", "bounds": [0, 0, 10, 10], "robot": {"kind": "polygon", "footprint": [[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]]},
       "obstacles": [{"id": "block", "polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}], "start": [1.5, 1.5, 0], "goal": [8.5, 8.5, 0]}


def _postgres_url() -> tuple[str | None, str | None]:
    """(the test PostgreSQL's URL, None), or (None, why there is none)."""
    url = os.environ.get("PLANLAB_TEST_POSTGRES_URL")
    if not url:
        return None, None
    try:
        with create_engine(Settings(database_url=url).url).connect() as connection:
            connection.execute(text("SELECT 1"))
    except Exception as error:
        return None, f"PLANLAB_TEST_POSTGRES_URL is set but PostgreSQL is not usable: {type(error).__name__}: {error}"
    return url, None


POSTGRES, POSTGRES_ERROR = _postgres_url()


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)])
def store(request, tmp_path, missing_service):
    if request.param == "sqlite":
        running = Store(Settings(data_dir=tmp_path).url)
        yield running
        running.close()
        return
    if POSTGRES_ERROR:  # a wrong URL or a server down is a failure everywhere, never a skip
        pytest.fail(POSTGRES_ERROR)
    if POSTGRES is None:
        missing_service("PLANLAB_TEST_POSTGRES_URL is not set: no PostgreSQL to test the store on (.ci/run starts one)")
    schema = f"planlab_test_{uuid.uuid4().hex[:8]}"
    admin = create_engine(Settings(database_url=POSTGRES).url)
    with admin.begin() as connection:
        connection.execute(text(f"CREATE SCHEMA {schema}"))
    separator = "&" if "?" in POSTGRES else "?"
    running = Store(Settings(database_url=f"{POSTGRES}{separator}options=-csearch_path%3D{schema}").url)
    yield running
    running.close()
    with admin.begin() as connection:
        connection.execute(text(f"DROP SCHEMA {schema} CASCADE"))
    admin.dispose()


def test_environment_revisions_and_conflicts(store):
    stored = store.create_environment(ENV)
    assert stored["revision"] == 1 and stored["created_at"].endswith("+00:00")
    assert store.update_environment(stored["id"], ENV | {"name": "two"}, if_match=1)["revision"] == 2
    with pytest.raises(Conflict):
        store.update_environment(stored["id"], ENV, if_match=1)
    store.delete_environment(stored["id"])
    with pytest.raises(NotFound):
        store.get_environment(stored["id"])


def test_job_transitions_never_overwrite_an_end(store):
    job = store.create_job("plan", {"planners": ["rg"]})
    assert store.unfinished_jobs()[0]["id"] == job["id"]
    assert store.transition(job["id"], only_from=("queued",), status="running")
    assert store.transition(job["id"], status="cancelled")
    assert not store.finish(job["id"], {"results": []}, {})  # a late result loses to the cancellation
    assert store.get_job(job["id"])["status"] == "cancelled" and store.result(job["id"]) is None
    other = store.create_job("plan", {"planners": ["rg"]})
    assert store.finish(other["id"], {"results": [1]}, {"run": 1.0})
    assert store.result(other["id"]) == {"results": [1]}
    assert store.unfinished_jobs() == []


def test_requeue_counts_attempts(store):
    job = store.create_job("plan", {})
    store.transition(job["id"], status="running")
    store.requeue(job["id"])
    (unfinished,) = store.unfinished_jobs()
    assert unfinished["status"] == "queued" and unfinished["attempts"] == 2


def test_cache_round_trip_is_exact_and_hits(tmp_path):
    env = parse_environment(ENV)
    grid = make_grid(env, 0.5, 12)
    cache = CSpaceCache(tmp_path)
    space, status = cache.get_or_build(env, grid)
    assert status == "miss"
    again = unpack(pack(space), grid)
    assert np.array_equal(again.bits, space.bits) and again.key == space.key
    fresh = CSpaceCache(tmp_path)  # another process: the file, not the memory
    loaded, status = fresh.get_or_build(env, grid)
    assert status == "hit" and np.array_equal(loaded.bits, space.bits)
    assert cspace_module.content_key(env, make_grid(env, 0.25, 12)) != space.key
    assert len(pack(space)) < space.bits.size // 2  # bit-packed and compressed


def test_damaged_cache_file_is_a_miss(tmp_path):
    env = parse_environment(ENV)
    grid = make_grid(env, 0.5, 12)
    space, _ = CSpaceCache(tmp_path).get_or_build(env, grid)
    CSpaceCache(tmp_path).path(space.key).write_bytes(b"garbage")
    assert CSpaceCache(tmp_path).get_or_build(env, grid)[1] == "miss"
    assert CSpaceCache(tmp_path).get_or_build(env, grid)[1] == "hit"  # the build replaced the damaged file


def _three_spaces():
    """Three small C-spaces (different grids), built without a cache directory."""
    env = parse_environment(ENV)
    builder = CSpaceCache(None)
    return [builder.get_or_build(env, make_grid(env, resolution, theta_steps))[0]
            for resolution, theta_steps in ((0.5, 12), (0.5, 8), (1.0, 12))]


def test_cache_evicts_the_least_recently_used_beyond_its_budget(tmp_path):
    first, second, third = _three_spaces()
    sizes = {space.key: len(pack(space)) for space in (first, second, third)}
    budget = sum(sizes.values()) - 1  # all three do not fit; any two do
    cache = CSpaceCache(tmp_path, max_bytes=budget)
    assert cache.stats() == {"items": 0, "bytes": 0, "max_bytes": budget, "evictions": 0}
    cache.put(first)
    cache.put(second)
    os.utime(cache.path(first.key), (1_000, 1_000))  # both long unused, the first longer
    os.utime(cache.path(second.key), (2_000, 2_000))
    fresh = CSpaceCache(tmp_path)  # another process (a worker): the budget recorded in the directory applies
    assert fresh.get(first.key, first.grid) is not None  # a hit: the first is now the most recently used
    fresh.put(third)
    assert cache.path(first.key).exists() and cache.path(third.key).exists()
    assert not cache.path(second.key).exists()
    assert cache.stats() == {"items": 2, "bytes": sizes[first.key] + sizes[third.key], "max_bytes": budget,
                             "evictions": 1}
    assert fresh.get(second.key, second.grid) is None  # gone: a miss, built again when asked


def test_cache_never_evicts_the_file_just_written(tmp_path):
    first, second, _ = _three_spaces()
    cache = CSpaceCache(tmp_path, max_bytes=1)  # every file is over the budget
    cache.put(first)
    assert cache.path(first.key).exists()
    cache.put(second)
    assert cache.path(second.key).exists() and not cache.path(first.key).exists()
    assert cache.stats() == {"items": 1, "bytes": len(pack(second)), "max_bytes": 1, "evictions": 1}


def test_cache_without_a_budget_keeps_everything(tmp_path):
    spaces = _three_spaces()
    cache = CSpaceCache(tmp_path)
    for space in spaces:
        cache.put(space)
    assert cache.stats() | {"bytes": 0} == {"items": 3, "bytes": 0, "max_bytes": None, "evictions": 0}
