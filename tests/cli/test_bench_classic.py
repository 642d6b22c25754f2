"""``planlab bench --family classic``: the survey's and the chapter's planners, as a user runs it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_bench_classic_reports_every_classic_planner_the_claims_and_the_large_grid(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "planlab.cli", "bench", "--family", "classic", "--queries", "2",
                           "--grid-size", "60", "--repeats", "1", "--quiet", "--json", "--out", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert json.loads((tmp_path / "classic.json").read_text()) == report
    table = report["maps"]["planners"]
    assert set(table) == {"dijkstra", "bellman_ford", "astar", "dstar_lite", "bug1", "bug2", "apf", "apf_pso"}
    rows = report["maps"]["rows"]
    maps = {row["environment"] for row in rows}
    assert {"survey-square", "chapter-map-1", "chapter-map-2", "maze", "u-trap"} <= maps  # the point-robot maps only
    assert "c-two-gaps" not in maps
    for query in {(row["environment"], row["query"]) for row in rows}:
        mine = {row["planner"]: row for row in rows if (row["environment"], row["query"]) == query}
        optimal = [mine[p] for p in ("dijkstra", "bellman_ford", "astar", "dstar_lite")]
        assert len({row["found"] for row in optimal}) == 1  # the four agree on reachability
        if optimal[0]["found"]:
            assert all(abs(row["length"] - optimal[0]["length"]) < 1e-6 for row in optimal), query
            assert all(row["over_optimum"] == 1.0 for row in optimal)
    assert all(s["collision_free"] and s["after"] <= s["before"] + 1e-9 for s in report["maps"]["pso_smoothing"])
    assert set(report["maps"]["claims"]) == {"astar_most_efficient", "bellman_ford_optimal_but_costly",
                                            "bug_suboptimal_and_longer"}
    large = report["large_grid"]
    assert large["map"]["size"] == 60 and large["dijkstra"]["cost"] == large["astar_octile"]["cost"] == large["bellman_ford"]["cost"]
    assert all(case["same_cost"] for case in large["dstar_lite"].values())


def test_bench_classic_table_is_printed():
    proc = subprocess.run([sys.executable, "-m", "planlab.cli", "bench", "environments/survey-square.json", "--family",
                           "classic", "--queries", "1", "--grid-size", "0", "--quiet"],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("Classic planners on the point-robot maps")
    assert "Survey's claims:" in proc.stdout and "corner to corner" not in proc.stdout
