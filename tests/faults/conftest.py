"""Fixtures of the fault-injection tests: API servers of their own (tests/api/apitools.py's Server)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "api"))  # for ``apitools``, whatever the import mode

from apitools import Server  # noqa: E402


@pytest.fixture
def make_server(tmp_path):
    """Start servers on data directories under tmp_path; each is stopped afterwards."""
    started: list[Server] = []

    def make(name: str = "data", **environment: str) -> Server:
        instance = Server(tmp_path / name, **environment)
        started.append(instance)
        return instance

    yield make
    for instance in started:
        instance.stop()
