"""A test server sees only the settings its test gives it (issue 9, item 5).

A developer's shell may export ``PLANLAB_API_TOKEN``, ``PLANLAB_EXECUTOR`` or ``DATABASE_URL``;
the servers the tests start (``apitools.Server``) and the test process itself
(``tests/conftest.py``) drop them, so a test's outcome does not depend on the shell it ran in.
"""

from __future__ import annotations

import os

import httpx

from apitools import clean_environ, small_env

LEAKS = {"PLANLAB_API_TOKEN": "from-the-shell", "PLANLAB_EXECUTOR": "dask://127.0.0.1:9",
         "DATABASE_URL": "postgresql://nobody@127.0.0.1:9/none", "PLANLAB_WORKERS": "7"}


def test_the_suite_runs_without_the_developers_planlab_settings():
    from planlab.service.settings import Settings

    leaked = [k for k in os.environ if k.startswith("PLANLAB_") and k not in ("PLANLAB_TEST_POSTGRES_URL", "PLANLAB_CHROMIUM")]
    assert leaked == [] and "DATABASE_URL" not in os.environ
    assert Settings().api_token is None


def test_clean_environ_drops_planlab_settings_and_keeps_the_rest(monkeypatch):
    for key, value in LEAKS.items():
        monkeypatch.setenv(key, value)
    monkeypatch.setenv("PLANLAB_TEST_POSTGRES_URL", "postgresql://ci@127.0.0.1:1/postgres")
    environ = clean_environ(PLANLAB_WORKERS="2")
    assert not set(LEAKS) - {"PLANLAB_WORKERS"} & set(environ)
    assert environ["PLANLAB_WORKERS"] == "2" and environ["PATH"] == os.environ["PATH"]
    assert environ["PLANLAB_TEST_POSTGRES_URL"].startswith("postgresql://ci@")


def test_a_started_server_ignores_a_token_and_an_executor_exported_in_the_shell(monkeypatch, make_server):
    for key, value in LEAKS.items():
        monkeypatch.setenv(key, value)
    server = make_server("clean").start()
    with httpx.Client(base_url=server.url, timeout=30) as http:
        ready = http.get("/readyz").json()
        assert ready["status"] == "ok" and ready["database"] == "ok", ready
        assert ready["executor"]["kind"] == "local" and ready["executor"]["workers"] == 2, ready
        created = http.post("/environments", json=small_env())  # a write: needs the token only if one is set
        assert created.status_code == 201, created.text
