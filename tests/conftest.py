"""Shared fixtures: the shipped environments and small helpers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENVIRONMENTS = sorted((ROOT / "environments").glob("*.json"))


@pytest.fixture(scope="session")
def environment_files() -> list[Path]:
    assert ENVIRONMENTS, "environments/ is empty"
    return ENVIRONMENTS


def env_data(name: str) -> dict:
    return json.loads((ROOT / "environments" / f"{name}.json").read_text())
