"""docker-compose.yml is accepted by ``docker-compose config -q`` (a failure under CI=true when the command is missing)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_compose_file_is_valid(missing_service):
    command = shutil.which("docker-compose")
    if command is None:
        missing_service("docker-compose is not installed (apt-get install docker-compose, as .ci/run does)")
    checked = subprocess.run([command, "-f", str(ROOT / "docker-compose.yml"), "config", "-q"], cwd=ROOT,
                             capture_output=True, text=True, timeout=60)
    assert checked.returncode == 0, checked.stderr


def test_compose_has_the_services_of_the_issue():
    text = (ROOT / "docker-compose.yml").read_text()
    for service in ("api:", "scheduler:", "worker:", "workbench:", "postgres:"):
        assert f"\n  {service}" in text
