"""Shared fixtures: the shipped environments, a clean process environment, services a test needs.

* Every test runs with the developer's ``PLANLAB_*`` settings and ``DATABASE_URL`` removed
  from ``os.environ`` (a token or an executor set in the shell must not change what a test
  sees, in process or in the servers it starts); only the test-suite's own knobs stay.
* ``missing_service(reason)``: a service a test needs is absent. Under ``CI=true`` that is a
  failure (CI provides PostgreSQL, Chromium and docker-compose); on a developer's machine a
  skip that names the service.
* Per-test time limits (pytest-timeout): ``DEFAULT_TIMEOUT_S`` in pyproject, longer for the
  browser and fault suites, whose tests start servers and browsers.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENVIRONMENTS = sorted((ROOT / "environments").glob("*.json"))

#: The test suite's own settings, kept in the environment: where CI's PostgreSQL and Chromium are.
TEST_KNOBS = ("PLANLAB_TEST_POSTGRES_URL", "PLANLAB_CHROMIUM")
#: Seconds a test may take in these folders (the rest: ``timeout`` in pyproject.toml).
FOLDER_TIMEOUTS_S = {"e2e": 600, "faults": 600, "docs": 600}


def in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


def developer_settings(environ=os.environ) -> list[str]:
    """The variables a developer's shell may hold that would change planlab's behaviour."""
    return [k for k in environ if (k.startswith("PLANLAB_") and k not in TEST_KNOBS) or k == "DATABASE_URL"]


def pytest_configure(config):
    for key in developer_settings():
        os.environ.pop(key)


def pytest_collection_modifyitems(config, items):
    for item in items:
        parts = Path(str(item.fspath)).relative_to(ROOT).parts
        folder = parts[1] if len(parts) > 2 and parts[0] == "tests" else None
        if folder in FOLDER_TIMEOUTS_S and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(FOLDER_TIMEOUTS_S[folder]))


@pytest.fixture(scope="session")
def missing_service():
    """Call with the reason when a service the test needs is absent: fails in CI, skips elsewhere."""
    def missing(reason: str):
        if in_ci():
            pytest.fail(f"{reason} (CI=true: CI provides it, so its absence is a failure)")
        pytest.skip(reason)
    return missing


@pytest.fixture(scope="session")
def environment_files() -> list[Path]:
    assert ENVIRONMENTS, "environments/ is empty"
    return ENVIRONMENTS


def env_data(name: str) -> dict:
    return json.loads((ROOT / "environments" / f"{name}.json").read_text())
