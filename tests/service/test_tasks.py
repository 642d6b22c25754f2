"""The worker tasks in-process: what the C-space task reports and returns."""

from __future__ import annotations

from planlab.service import tasks
from planlab.service.cache import unpack
from planlab.core.environment import parse_environment
from planlab.core.grid import make_grid

ENV = {"name": "tasks", "bounds": [0, 0, 10, 10],
       "robot": {"kind": "polygon", "footprint": [[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]]},
       "obstacles": [{"id": "block", "polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}], "start": [1.5, 1.5, 0],
       "goal": [8.5, 8.5, 0]}


def _run_cspace(payload: dict) -> tuple[dict, list[tuple[float, str]]]:
    reports: list[tuple[float, str]] = []
    output = tasks.cspace(payload, lambda fraction, message: reports.append((fraction, message)))
    return output, reports


def test_cspace_task_reports_its_phases_and_hits_the_cache_the_second_time(tmp_path):
    payload = {"environment": ENV, "resolution": 0.5, "theta_steps": 12, "mode": "exact", "cache_dir": str(tmp_path)}
    first, reports = _run_cspace(payload)
    assert first["summary"]["cache"] == "miss" and first["summary"]["grid"]["shape"] == [12, 20, 20]
    assert [fraction for fraction, _ in reports] == sorted(fraction for fraction, _ in reports)
    assert any("building the C-space: 12x20x20" in message for _, message in reports)
    assert "blob" not in first  # the API reads the worker's cache directory itself
    second, reports = _run_cspace(payload)
    assert second["summary"]["cache"] == "hit" and second["summary"]["key"] == first["summary"]["key"]
    assert not any("building" in message for _, message in reports)


def test_cspace_task_without_a_shared_cache_returns_the_packed_space(monkeypatch):
    monkeypatch.delenv("PLANLAB_DATA_DIR", raising=False)
    output, _ = _run_cspace({"environment": ENV, "resolution": 1.0, "theta_steps": 8, "cache_dir": None})
    env = parse_environment(ENV)
    space = unpack(output["blob"], make_grid(env, 1.0, 8))
    assert space.key == output["summary"]["key"] and space.free_fraction() == output["summary"]["free_fraction"]


def test_records_expansion_only_when_a_planner_asks():
    assert tasks.records_expansion({"astar_c": {"record_expansion": 10}, "rg": {}})
    assert not tasks.records_expansion({"astar_c": {"record_expansion": 0}, "wrn": {"seed": 1}})
    assert not tasks.records_expansion({})
