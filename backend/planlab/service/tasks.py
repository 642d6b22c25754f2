"""The units of work an executor runs: pure functions of a JSON-like payload.

They run in a worker process (local pool) or on a Dask worker, so they take
everything they need from the payload (the environment is a copy, the C-space cache
a directory path) and return picklable values.  ``progress(fraction, message)`` may
raise to stop the work.
"""

from __future__ import annotations

import os
import threading
import zlib
from typing import Callable

import numpy as np

from ..core.cspace import CSpace
from ..core.environment import parse_environment
from ..core.grid import DEFAULT_MAX_VOXELS, make_grid
from ..core.problem import make_problem
from ..pipeline import GOAL_FIELDS
from ..planners.box_pushing._query import voxel_query
from .cache import CSpaceCache, pack

Progress = Callable[[float, str], None]

_caches: dict[str | None, CSpaceCache] = {}
_caches_lock = threading.Lock()


def worker_cache(directory: str | None) -> CSpaceCache:
    """This process's cache for ``directory`` (default: ``$PLANLAB_DATA_DIR/cspace``, else memory only)."""
    if directory is None and os.environ.get("PLANLAB_DATA_DIR"):
        directory = os.path.join(os.environ["PLANLAB_DATA_DIR"], "cspace")
    with _caches_lock:
        if directory not in _caches:
            _caches[directory] = CSpaceCache(directory)
        return _caches[directory]


def _space(payload: dict, progress: Progress):
    env = parse_environment(payload["environment"])
    grid = make_grid(env, payload.get("resolution"), payload.get("theta_steps"),
                     max_voxels=payload.get("max_voxels", DEFAULT_MAX_VOXELS))
    progress(0.0, "looking up the C-space cache")
    nt, ny, nx = grid.shape
    space, status = worker_cache(payload.get("cache_dir")).get_or_build(
        env, grid, payload.get("mode", "exact"),
        on_build=lambda: progress(0.1, f"building the C-space: {nt}x{ny}x{nx} = {grid.voxels:,} voxels"),
        progress=lambda fraction, message: progress(0.1 + 0.8 * fraction, message),
    )
    return env, space, status


def records_expansion(params: dict) -> bool:
    """Whether any planner's params ask for its expansion order (``record_expansion > 0``)."""
    return any((planner_params or {}).get("record_expansion", 0) > 0 for planner_params in params.values())


def plan(payload: dict, progress: Progress) -> dict:
    """One planning job: the ``planlab plan --json`` document.

    Entries of planners that recorded their expansion order carry it as ``expansion``
    (``[k, j, i]`` voxels in settle order), for the workbench's search replay.
    """
    from ..pipeline import run_plan

    env = parse_environment(payload["environment"])
    cache = worker_cache(payload.get("cache_dir"))
    queries = [(q["start"], q["goal"]) for q in payload["queries"]] if payload.get("queries") else None
    params = payload.get("params") or {}
    with_expansion = records_expansion(params)
    document = run_plan(
        env, payload["planners"], resolution=payload.get("resolution"), theta_steps=payload.get("theta_steps"),
        queries=queries, params=params, mode=payload.get("mode", "exact"),
        max_voxels=payload.get("max_voxels", DEFAULT_MAX_VOXELS), family=payload.get("family"),
        provider=cache.get_or_build, progress=progress,
        with_expansion=with_expansion,
    )
    if with_expansion:  # only the planners that recorded one carry the key
        for entry in document["results"]:
            if entry.get("expansion") is None:
                entry.pop("expansion", None)
    return document


def cspace(payload: dict, progress: Progress) -> dict:
    """Build (or load) a C-space; returns its summary and, when the API cannot read it from
    this worker's cache (``cache_dir`` None: Dask; or the file could not be written: disk
    full), its packed file bytes for the API's cache."""
    env, space, status = _space(payload, progress)
    progress(0.9, f"C-space {'built' if status == 'miss' else 'found in the cache'}; summarising")
    output = {"summary": summary(space, status)}
    written = worker_cache(payload.get("cache_dir")).path(space.key)
    if payload.get("cache_dir") is None or written is None or not written.exists():
        output["blob"] = pack(space)
    return output


def wavefront(payload: dict, progress: Progress) -> dict:
    """The wavefront of ``goal`` over the whole C-space, zlib-compressed int32 ``[theta, y, x]``."""
    env, space, status = _space(payload, progress)
    progress(0.5, "wavefront")
    problem = make_problem(env, space, None, payload["goal"])
    # the goal voxel holds the goal; the field is shared with this worker's plan jobs to the same goal
    query = voxel_query(space, space.grid.voxel_of(problem.goal), space.grid.voxel_of(problem.goal), cache=GOAL_FIELDS)
    values = np.ascontiguousarray(query.wavefront.reshape(space.grid.shape), dtype=np.int32)
    return {"shape": list(values.shape), "values": zlib.compress(values.tobytes(), 1), "cache": status,
            "goal_voxel": list(query.goal_voxel)}


def bench_task(payload: dict, progress: Progress) -> dict:
    """One benchmark task (an environment at one resolution), as :func:`planlab.bench.run_task`."""
    from .. import bench

    return bench.run_task(payload["task"])


def summary(space: CSpace, cache_status: str) -> dict:
    grid = space.grid
    return {
        "key": space.key,
        "mode": space.mode,
        "grid": grid.to_json(),
        "bounds": list(grid.bounds),
        "theta_deg": [grid.theta_of(k) for k in range(grid.nt)],
        "free_fraction": space.free_fraction(),
        "build_ms": round(space.build_ms, 3),
        "cache": cache_status,
    }


TASKS: dict[str, Callable[[dict, Progress], dict]] = {
    "plan": plan,
    "cspace": cspace,
    "wavefront": wavefront,
    "bench": bench_task,
}


def warm_up() -> None:
    """Plan a tiny map with every planner, so that the compiled kernels are loaded before a real job."""
    from ..bench import warm_up as load_kernels

    load_kernels()


def run(name: str, payload: dict, progress: Progress) -> dict:
    return TASKS[name](payload, progress)
