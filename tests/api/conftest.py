"""Fixtures of the API tests: a session server, a client, extra servers for fault tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # for ``apitools`` (the tests' helpers), whatever the import mode

from apitools import Server, small_env, make_server  # noqa: E402,F401  (make_server: a fixture)

@pytest.fixture(scope="session")
def server(tmp_path_factory):
    running = Server(tmp_path_factory.mktemp("api") / "data").start()
    yield running
    running.stop()


@pytest.fixture(scope="session")
def client(server):
    with server.client() as api:
        yield api




@pytest.fixture
def stored_env(client):
    return client.upload_environment(small_env())
