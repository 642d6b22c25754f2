"""``--mode`` and ``--max-voxels`` through the command line, as a user types them (issue 9, item 2)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ENV = ROOT / "environments" / "c-two-gaps.json"
#: A coarse grid: every run here takes well under a second of planning.
GRID = ("--resolution", "1", "--theta-steps", "36")


def planlab(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "planlab.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=240)


def shape() -> tuple[int, int, int]:
    document = json.loads(planlab("plan", str(ENV), "--planner", "rg", *GRID, "--json").stdout)
    return tuple(document["grid"]["shape"])


def test_mode_reaches_the_cspace_build_of_plan_and_cspace(tmp_path):
    for mode in ("exact", "paper"):
        proc = planlab("plan", str(ENV), "--planner", "rg", *GRID, "--mode", mode, "--json")
        assert proc.returncode == 0, proc.stderr
        assert json.loads(proc.stdout)["cspace_mode"] == mode
    default = json.loads(planlab("plan", str(ENV), "--planner", "rg", *GRID, "--json").stdout)
    assert default["cspace_mode"] == "exact"
    pictures = {}
    for mode in ("exact", "paper"):
        png = tmp_path / f"{mode}.png"
        proc = planlab("cspace", str(ENV), "--layer", "3", *GRID, "--mode", mode, "--png", str(png))
        assert proc.returncode == 0, proc.stderr
        pictures[mode] = png.read_bytes()
    # The paper's construction blocks a different set of voxels than the exact one: the layer drawn differs.
    assert pictures["exact"] != pictures["paper"]


def test_bad_mode_is_refused_by_the_parser():
    proc = planlab("plan", str(ENV), *GRID, "--mode", "fast")
    assert proc.returncode == 2 and "invalid choice: 'fast'" in proc.stderr


def test_max_voxels_refuses_a_grid_one_over_the_limit_and_takes_one_at_it():
    theta, rows, cols = shape()
    voxels = theta * rows * cols
    over = planlab("plan", str(ENV), "--planner", "rg", *GRID, "--max-voxels", str(voxels - 1), "--json")
    assert over.returncode == 2, over.stderr
    assert over.stdout == ""
    assert f"{theta} x {rows} x {cols} = {voxels:,} voxels is over the limit of {voxels - 1:,}" in over.stderr
    assert over.stderr.startswith("error: grid:")
    at = planlab("plan", str(ENV), "--planner", "rg", *GRID, "--max-voxels", str(voxels), "--json")
    assert at.returncode == 0, at.stderr
    assert json.loads(at.stdout)["grid"]["shape"] == [theta, rows, cols]
    layer = planlab("cspace", str(ENV), "--layer", "0", *GRID, "--max-voxels", "10", "--png", "unused.png")
    assert layer.returncode == 2 and "over the limit of 10" in layer.stderr
    assert not (ROOT / "unused.png").exists()
