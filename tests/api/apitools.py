"""Helpers of the API tests: a real API server (``python -m planlab.cli_service api``) on 127.0.0.1, test maps."""

from __future__ import annotations

import copy
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from planlab.bench import SMALL_ENVIRONMENT
from planlab.client import Client

ROOT = Path(__file__).resolve().parents[2]

#: A small map that every planner solves in milliseconds (polygon robot, one pillar).
SMALL_ENV = {**SMALL_ENVIRONMENT, "name": "api-small"}
SMALL_GRID = {"resolution": 0.5, "theta_steps": 36}
#: A grid where one query takes a fraction of a second: many of them make a job that runs for seconds.
SLOW_GRID = {"resolution": 0.1, "theta_steps": 72}


def small_env(**changes) -> dict:
    env = copy.deepcopy(SMALL_ENV)
    env.update(changes)
    return env


def slow_job(queries: int = 40) -> dict:
    query = {"start": SMALL_ENV["start"], "goal": SMALL_ENV["goal"]}
    return {"planners": ["all"], "environment": small_env(), "grid": SLOW_GRID, "queries": [query] * queries}


#: The test suite's own settings (where CI's PostgreSQL and Chromium are): not planlab's.
TEST_KNOBS = ("PLANLAB_TEST_POSTGRES_URL", "PLANLAB_CHROMIUM")


def clean_environ(**settings: str) -> dict[str, str]:
    """``os.environ`` without a developer's planlab settings (``PLANLAB_*``, ``DATABASE_URL``), plus ``settings``.

    A server a test starts sees only what the test gives it: a ``PLANLAB_API_TOKEN`` or a
    ``PLANLAB_EXECUTOR`` exported in the developer's shell does not leak in.
    """
    kept = {k: v for k, v in os.environ.items()
            if not ((k.startswith("PLANLAB_") and k not in TEST_KNOBS) or k == "DATABASE_URL")}
    return {**kept, **settings}


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


#: A bound on a server's start, far above what it takes (a guard against a hang, not a timing check).
START_TIMEOUT_S = 180.0
_compiled = False


def compiled_kernels() -> None:
    """Compile (or load) numba's kernels once in the test process before the first server starts.

    On a fresh clone nothing is cached: the first server's workers would each compile
    every kernel while the test waits for ``/readyz``.  Compiled here once, the cache
    files are written beside the code and every server after loads them.
    """
    global _compiled
    if not _compiled:
        from planlab.bench import warm_up

        warm_up()
        _compiled = True


class Server:
    """One API server process with its own data directory; restartable on the same data."""

    def __init__(self, data_dir: Path, **environment: str):
        self.data_dir = data_dir
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.environment = clean_environ(**{"PLANLAB_DATA_DIR": str(data_dir), "PLANLAB_WORKERS": "2",
                                            "PYTHONUNBUFFERED": "1", **environment})
        self.process: subprocess.Popen | None = None
        self.log = data_dir.parent / f"{data_dir.name}-server.log"

    def start(self, ready_status: int = 200, timeout: float = START_TIMEOUT_S) -> "Server":
        compiled_kernels()
        self.data_dir.mkdir(parents=True, exist_ok=True)
        with self.log.open("ab") as log:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "planlab.cli_service", "api", "--host", "127.0.0.1", "--port", str(self.port)],
                env=self.environment, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, start_new_session=True,
            )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited ({self.process.returncode}): {self.log.read_text()[-3000:]}")
            try:
                if httpx.get(f"{self.url}/readyz", timeout=2).status_code == ready_status:
                    return self
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        raise RuntimeError(f"server not ready after {timeout} s: {self.log.read_text()[-3000:]}")

    def worker_pids(self) -> list[int]:
        return httpx.get(f"{self.url}/readyz", timeout=5).json()["executor"].get("pids", [])

    def kill(self) -> None:
        """SIGKILL the API process only, as a crash would (its workers die with it)."""
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self) -> None:
        if self.process is None:
            return
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=5)
        try:  # our own process group: stray workers of this server only
            os.killpg(self.process.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass

    def client(self, **kwargs) -> Client:
        return Client(self.url, **kwargs)


@pytest.fixture
def make_server(tmp_path):
    """Start extra servers (own data directories under tmp_path); each is stopped afterwards.

    A fixture of the API and fault tests: their conftest files import it.
    """
    started: list[Server] = []

    def make(name: str = "data", **environment: str) -> Server:
        instance = Server(tmp_path / name, **environment)
        started.append(instance)
        return instance

    yield make
    for instance in started:
        instance.stop()
