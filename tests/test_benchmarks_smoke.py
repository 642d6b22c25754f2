"""``benchmarks/speed.py --quick`` runs end to end, with and without its API server, and reports every section.

Only the shape of the report is checked (every section there, every figure a finite
number): the figures themselves are wall-clock times, which tests never assert on.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYTHON = ROOT / ".venv" / "bin" / "python"
SPEED = ROOT / "benchmarks" / "speed.py"
#: A bound on a hung run, far above a quick run's time on a loaded machine; not a timing check.
RUN_TIMEOUT_S = 300
CORE_SECTIONS = ("cspace", "goal_fields", "planners", "verification", "warm_query")


def speed_report(*flags: str) -> dict:
    proc = subprocess.run([str(PYTHON), str(SPEED), "--quick", "--json", *flags], cwd=ROOT, capture_output=True,
                          text=True, timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 0, f"speed.py {' '.join(flags)} exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout)


def numbers(value, where: str = ""):
    """Every number in ``value`` (nested dicts and lists) with its location."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield where, value
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from numbers(item, f"{where}.{key}")
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from numbers(item, f"{where}[{index}]")


def check_report(report: dict, with_api: bool) -> None:
    for section in CORE_SECTIONS:
        assert report[section], f"section {section!r} is empty"
        assert list(report[section]) == ["c-two-gaps"], f"--quick measures one map, {section!r} has {list(report[section])}"
    names = ("in_process", "api") if with_api else ("in_process",)
    assert [row["case"] for row in report["throughput"]] == ["1 goal", "10 goals", "distinct"]
    for row in report["throughput"]:
        for where in names:
            assert row[where]["queries_per_s"] > 0 and row[where]["search_ms_per_query"], (row["case"], where)
        assert with_api == ("api" in row), row
    assert set(report["planners"]["c-two-gaps"]["search_ms"]) == {"wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg"}
    assert report["verification"]["c-two-gaps"]["verified"] == report["verification"]["c-two-gaps"]["paths"] > 0
    assert report["warm_query"]["c-two-gaps"]["found"] == 7
    assert {"plan_ms", "plan_rss_mb", "help_ms"} <= set(report["cli"])
    if with_api:
        api = report["api"]["c-two-gaps"]
        assert {"post_plan_ms", "jobs_poll_ms", "jobs_events_ms"} <= set(api)
        assert {"queued", "run", "cspace", "prepare", "plan", "verify", "http_overhead"} <= set(api["post_plan_split_ms"])
    else:
        assert report["api"] is None
    found = list(numbers(report))
    assert found, "no figures at all"
    bad = [(where, value) for where, value in found if not math.isfinite(value)]
    assert not bad, f"figures that are not finite numbers: {bad}"


@pytest.mark.slow
def test_speed_quick_without_the_api():
    check_report(speed_report("--no-api"), with_api=False)


@pytest.mark.slow
def test_speed_quick_with_the_api():
    check_report(speed_report(), with_api=True)


# ----------------------------------------------------------------- every other benchmark, in a short mode


def run_benchmark(script: str, *flags: str) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(PYTHON), str(ROOT / "benchmarks" / script), *flags], cwd=ROOT, capture_output=True,
                          text=True, timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 0, f"{script} {' '.join(flags)} exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    return proc


def test_goal_fields_speed_short():
    report = json.loads(run_benchmark("goal_fields_speed.py", "--goals", "2", "--repeats", "1", "--json").stdout)
    assert len(report["maps"]) >= 5 and all(row["goals"] == 2 for row in report["maps"])
    # the run-based link distance and the ray-based one it replaced give the same field on every map
    assert all(row["identical"] for row in report["maps"]), [row["map"] for row in report["maps"] if not row["identical"]]
    assert all(row["links_new_ms"] > 0 and row["wavefront_ms"] > 0 for row in report["maps"])


def test_verify_speed_short():
    rows = json.loads(run_benchmark("verify_speed.py", "--moves", "20", "--repeats", "1", "--json").stdout)
    assert len(rows) >= 5 and all(row["moves"] == 20 for row in rows)
    # the fast verifier agrees with the reference one on every map's moves
    assert all(row["agree"] and row["ok"] for row in rows), [row for row in rows if not (row["agree"] and row["ok"])]


@pytest.mark.slow
def test_load_jobs_short():
    out = run_benchmark("load_jobs.py", "--clients", "2", "--jobs", "2", "--plan-requests", "2", "--plan-clients", "1",
                        "--max-seconds", "120").stdout
    assert "succeeded 2, other 0, unfinished 0" in out and "OK: all jobs completed, none lost or duplicated" in out, out


@pytest.mark.slow
def test_burst_probe_short():
    out = run_benchmark("burst_probe.py", "--jobs", "4", "--threads", "2", "--pollers", "1").stdout
    assert "4 submissions from 2 threads" in out and "distinct 4, unfinished 0" in out, out


@pytest.mark.slow
def test_workbench_drag_short():
    out = run_benchmark("workbench_drag.py", "--drags", "1", "--seconds", "1").stdout
    assert "drag 1:" in out and "median:" in out and "release → every path drawn" in out, out


def test_grid_speed_quick_json_reports_every_figure():
    # the line grid_speed.py's docstring shows; its table and --help: tests/planners/grid/test_grid_speed_script.py
    report = json.loads(run_benchmark("grid_speed.py", "--quick", "--json").stdout)
    assert report["map"]["size"] == 200 and report["map"]["repeats"] == 3
    for search in ("dijkstra", "astar_octile"):
        assert report[search]["found"] and report[search]["expanded"] > 0
    assert math.isclose(report["dijkstra"]["cost"], report["astar_octile"]["cost"], rel_tol=1e-12)
    assert set(report["dstar_lite"]) == {"obstacle_ahead", "scattered"}
    for case in report["dstar_lite"].values():
        assert case["same_cost"] is True and case["cells_changed"] > 0 and case["replan_expanded"] > 0
    bad = [(where, value) for where, value in numbers(report) if not math.isfinite(value)]
    assert not bad, bad


def test_make_sample_maps_draws_the_shipped_imports(tmp_path):
    # run from a copy, so that it writes beside the copy: what it draws must be what ships
    (tmp_path / "benchmarks").mkdir()
    script = tmp_path / "benchmarks" / "make_sample_maps.py"
    script.write_bytes((ROOT / "benchmarks" / "make_sample_maps.py").read_bytes())
    proc = subprocess.run([str(PYTHON), str(script), "--measure", "--repeats", "1"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("warehouse.pgm", "warehouse.yaml", "floorplan.svg"):
        assert (tmp_path / "environments" / "imports" / name).read_bytes() == (ROOT / "environments" / "imports" / name).read_bytes(), name
    assert "warehouse" in proc.stdout and "ms" in proc.stdout


def test_cspace_scaling_short():
    report = json.loads(run_benchmark("cspace_scaling.py", "--quick", "--json").stdout)
    assert report["rows"] and all(row["new"]["wall_ms"] > 0 and row["new"]["pieces"] > 0 for row in report["rows"])
