"""``benchmarks/grid_speed.py`` runs as its docstring (and ``--help``) shows, and reports every figure.

The full run (1000 x 1000, five repeats) is a benchmark of a minute on a loaded machine:
its short mode runs here; the full one is run by hand, with the first line its docstring shows.

Only the report's shape and its exactness flags are checked (every figure a finite
number, D* Lite's replans equal to fresh searches); the figures are times and
expansion counts, which tests never hold to a target.
"""

from __future__ import annotations

import subprocess
from pathlib import Path


ROOT = Path(__file__).resolve().parents[3]
PYTHON = ROOT / ".venv" / "bin" / "python"
SCRIPT = ROOT / "benchmarks" / "grid_speed.py"
#: A bound on a hung run, far above a quick run's few seconds on a loaded machine; not a timing check.
RUN_TIMEOUT_S = 300


def run(*flags: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(PYTHON), "benchmarks/grid_speed.py", *flags], cwd=ROOT, capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S)


DOCUMENTED = [line.strip() for line in SCRIPT.read_text().split('"""')[1].splitlines() if line.strip().startswith(".venv/")]


def test_the_documented_commands_are_these():
    assert DOCUMENTED == [".venv/bin/python benchmarks/grid_speed.py", ".venv/bin/python benchmarks/grid_speed.py --quick --json"]


# The quick JSON run's every figure: tests/test_benchmarks_smoke.py::test_grid_speed_quick_json_reports_every_figure


def test_the_table_and_help():
    proc = run("--quick", "--size", "60", "--repeats", "1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.startswith("60 x 60, 20% blocked") and proc.stdout.count("D* Lite") == 2
    helped = run("--help")
    assert helped.returncode == 0 and "--quick" in helped.stdout and "--json" in helped.stdout
    assert ".venv/bin/python benchmarks/grid_speed.py --quick --json" in helped.stdout
