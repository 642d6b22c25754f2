"""The CLI contract: exit codes, JSON shape, figures."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from planlab import cli

ROOT = Path(__file__).resolve().parents[2]
ENV = ROOT / "environments"


def planlab(*args, check=None):
    proc = subprocess.run([sys.executable, "-m", "planlab.cli", *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    if check is not None:
        assert proc.returncode == check, proc.stderr
    return proc


def test_plan_json_document_shape():
    proc = planlab("plan", ENV / "survey-square.json", "--planner", "all", "--family", "box_pushing", "--json", check=0)
    doc = json.loads(proc.stdout)
    assert doc["environment"] == "survey-square"
    assert set(doc["grid"]) >= {"resolution", "theta_steps", "shape"} and doc["grid"]["shape"] == [1, 21, 21]
    assert set(doc["timings_ms"]) == {"cspace", "cspace_build", "prepare", "plan", "verify"}
    assert [r["planner"] for r in doc["results"]] == ["wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg"]
    for r in doc["results"]:
        assert r["found"] and r["verified"] is True
        assert set(r["metrics"]) >= {"reconfigurations", "length", "rotation_deg", "moves", "expanded", "time_ms"}
        assert r["path"][0] == [0.0, 0.0, 0.0] and r["path"][-1] == [10.0, 10.0, 0.0]
        assert all(set(s) == {"direction", "moves", "start", "end"} for s in r["segments"])


def test_plan_with_repeated_planners_start_goal_seed_and_png(tmp_path):
    png = tmp_path / "paths.png"
    proc = planlab("plan", ENV / "d-symmetric-corridors.json", "--planner", "rg", "--planner", "wrn,tcmr", "astar_c",
                   "--resolution", "2", "--theta-steps", "24", "--start", "6,6,0", "--goal=94,94,0", "--seed", "4",
                   "--json", "--png", png, check=0)
    doc = json.loads(proc.stdout)
    assert [r["planner"] for r in doc["results"]] == ["rg", "wrn", "tcmr", "astar_c"]
    assert doc["grid"]["shape"] == [24, 50, 50]
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_no_path_exits_3_with_valid_json(tmp_path):
    env = json.loads((ENV / "survey-square.json").read_text())
    env["obstacles"].append({"id": "wall", "polygon": [[7, -0.25], [7.3, -0.25], [7.3, 10.25], [7, 10.25]]})
    path = tmp_path / "walled.json"
    path.write_text(json.dumps(env))
    proc = planlab("plan", path, "--planner", "rg", "--json", check=3)
    result = json.loads(proc.stdout)["results"][0]
    assert result["found"] is False and "different free components" in result["reason"]


@pytest.mark.parametrize("args, field", [
    (["--planner", "nope"], "planners"),
    (["--resolution", "0.00001"], "grid"),
    (["--start", "50,-5,0"], "start"),
])
def test_invalid_input_exits_2_naming_the_field(args, field):
    proc = planlab("plan", ENV / "a-away-from-goal.json", *args, check=2)
    assert proc.stderr.startswith(f"error: {field}") and "Traceback" not in proc.stderr


def test_bad_file_exits_2(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"bounds": [0, 0, 10, 10], "obstacles": [{"id": "bow", "polygon": [[0, 0], [4, 4], [4, 0], [0, 4]]}]}))
    proc = planlab("plan", bad, check=2)
    assert 'obstacles[0] (id "bow"): self-intersecting polygon' in proc.stderr


def test_cspace_layer_png(tmp_path, capsys):
    from planlab.core.cspace import build
    from planlab.core.environment import load_environment
    from planlab.core.grid import make_grid

    corridor = ENV / "b-orientation-corridor.json"  # its default grid: 72 θ-layers
    png = tmp_path / "layer.png"
    proc = planlab("cspace", corridor, "--layer", "18", "--png", png, "--resolution", "1", check=0)
    env = load_environment(corridor)
    free = build(env, make_grid(env, 1.0)).free_fraction()[18]  # the same layer, built here
    assert proc.stdout == f"wrote {png}: layer 18 (90°), free {100 * free:.1f} %\n" and proc.stderr == ""
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    refused = tmp_path / "refused.png"
    proc = planlab("cspace", corridor, "--layer", "99", "--png", refused, check=2)
    assert proc.stderr == "error: --layer: must be from 0 to 71 for 72 θ-layers, got 99\n"
    assert proc.stdout == "" and not refused.exists()
    # the same command in this process (no second start-up): below 0, and a point robot's single layer
    for path, layer, allowed in ((corridor, "-1", "must be from 0 to 71 for 72 θ-layers"),
                                 (ENV / "survey-square.json", "1", "must be 0 (this C-space has a single layer)")):
        assert cli.main(["cspace", str(path), "--layer", layer, "--png", str(refused)]) == 2
        assert capsys.readouterr() == ("", f"error: --layer: {allowed}, got {layer}\n") and not refused.exists()


def test_bench_json_shape_and_files(tmp_path):
    proc = planlab("bench", ENV / "survey-square.json", ENV / "d-symmetric-corridors.json", "--queries", "2",
                   "--resolution", "4", "2", "--theta-steps", "12", "--out", tmp_path, "--json", "--quiet",
                   check=0)
    doc = json.loads(proc.stdout)
    assert set(doc["tables"]) == {"reconfigurations", "time_ms", "length"}
    assert set(doc["tables"]["reconfigurations"]["rg"]) >= {"mean", "max", "min", "std"}
    assert set(doc["timings_ms"]) == {"cspace", "wavefront"}
    assert {row["environment_id"] for row in doc["rows"]} == {str(ENV / "survey-square.json"), str(ENV / "d-symmetric-corridors.json")}
    assert len(doc["rows"]) == 2 * 2 * 2 * 7
    assert set(doc["rows"][0]) >= {"environment", "resolution", "query", "planner", "found", "reconfigurations", "length", "time_ms"}
    assert doc["checks"]["unverified"] == 0 and doc["checks"]["astar_rr_beaten"] == 0
    assert (tmp_path / "rows.csv").exists() and (tmp_path / "tables.csv").exists() and (tmp_path / "bench.json").exists()


def test_bench_and_figures_default_to_the_working_directorys_environments(tmp_path):
    # Regression: both read the checkout's maps even where the working directory had its own.
    (tmp_path / "environments").mkdir()
    own = json.loads((ENV / "survey-square.json").read_text()) | {"name": "my-own-map"}
    (tmp_path / "environments" / "mine.json").write_text(json.dumps(own))
    run = lambda *args: subprocess.run([sys.executable, "-m", "planlab.cli", *args], capture_output=True, text=True,
                                       cwd=tmp_path)
    bench = run("bench", "--queries", "1", "--resolution", "1", "--theta-steps", "8", "--json", "--quiet")
    assert bench.returncode == 0, bench.stderr
    assert {row["environment"] for row in json.loads(bench.stdout)["rows"]} == {"my-own-map"}
    figures = run("figures", "--out", "figs", "--resolution", "1")
    assert figures.returncode == 0, figures.stderr
    assert sorted(p.name for p in (tmp_path / "figs").glob("*.json")) == ["mine.json"]


def test_bench_progress_off_a_terminal_is_a_line_per_tenth(tmp_path):
    proc = planlab("bench", ENV / "survey-square.json", "--queries", "20", "--resolution", "2", "--theta-steps", "8",
                   "--json", check=0)
    lines = [line for line in proc.stderr.splitlines() if line.startswith("bench:")]
    assert 1 <= len(lines) <= 10 and lines[-1].startswith("bench: 100% (20/20 queries)"), proc.stderr
    assert "\r" not in proc.stderr


def test_the_documented_workbench_command_starts_with_leading_options():
    # Regression: `planlab workbench --api URL --port P` exited with "unrecognized arguments: --api".
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    command = [str(Path(sys.executable).parent / "planlab"), "workbench", "--api", "http://127.0.0.1:9", "--port", str(port)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    try:
        seen = []
        for line in process.stdout:  # viser's banner comes first
            seen.append(line)
            if line.startswith("planlab workbench: ") or len(seen) > 60:
                break
        assert seen[-1].startswith("planlab workbench: http://") and "(API http://127.0.0.1:9)" in seen[-1], seen
    finally:
        process.terminate()
        process.wait(timeout=30)
