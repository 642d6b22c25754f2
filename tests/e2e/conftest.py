"""Real-process fixtures for the browser tests: a `planlab api` subprocess, the workbench, chromium.

The API runs as its own process (``planlab api`` on a free loopback port, with its own
data directory) so that it can be stopped and restarted under the page; the workbench
runs in the test process so the tests can read each tab's scene state; chromium is
Debian's ``/usr/bin/chromium`` driven by Playwright (never ``playwright install``).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from planlab.client import ApiError, Client

from ._page import wait_until

CHROMIUM = os.environ.get("PLANLAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SCREENSHOTS = Path(__file__).resolve().parents[2] / "out" / "screenshots"
PLANLAB = str(Path(sys.executable).with_name("planlab"))

#: Every read of the API by a test (a plan with wait_ms is the longest) answers within this or fails.
CLIENT_TIMEOUT_S = 60.0
# (The time limit of each e2e test, setup and teardown included, is tests/conftest.py's FOLDER_TIMEOUTS_S.)

pytestmark = pytest.mark.e2e


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def api_command(port: int) -> list[str]:
    """The README's `planlab api [--host H] [--port P]`, through the venv's console script."""
    return [PLANLAB, "api", "--host", "127.0.0.1", "--port", str(port)]


class ApiProcess:
    """`planlab api` in a subprocess; stop() and start() again on the same port and data."""

    def __init__(self, data_dir: Path, **settings: str):
        self.settings = settings  # extra PLANLAB_* variables, e.g. a short job time limit
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.data_dir = data_dir
        self.log = data_dir / "api.log"
        self.process: subprocess.Popen | None = None

    def start(self) -> None:
        env = dict(os.environ, PLANLAB_DATA_DIR=str(self.data_dir), PLANLAB_EXECUTOR="local", **self.settings)
        env.pop("DATABASE_URL", None)
        env.pop("PLANLAB_API_TOKEN", None)
        with self.log.open("ab") as log:
            self.process = subprocess.Popen(api_command(self.port),
                                            stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        client = Client(self.url, timeout=2.0)

        def healthy() -> bool:
            if self.process.poll() is not None:
                raise AssertionError(f"planlab api exited with {self.process.returncode}:\n{self.log.read_text()[-3000:]}")
            try:
                client.healthz()
                return True
            except ApiError:
                return False

        try:
            wait_until(healthy, timeout=60, interval=0.2, message="planlab api to answer /healthz")
        finally:
            client.close()

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=5)
        self.process = None


@pytest.fixture(scope="session")
def chromium_path() -> str:
    if not Path(CHROMIUM).exists():  # a missing browser is a broken test machine, not a reason to pass
        pytest.fail(f"chromium is not installed at {CHROMIUM} (apt-get install -y chromium)")
    return CHROMIUM


@contextlib.contextmanager
def running_api(prefix: str = "planlab-e2e-", **settings: str) -> Iterator[ApiProcess]:
    """`planlab api` on a data directory of its own (``settings``: extra PLANLAB_* variables), stopped afterwards."""
    if not Path(PLANLAB).exists():
        pytest.fail(f"the planlab console script is missing at {PLANLAB}")
    data_dir = Path(tempfile.mkdtemp(prefix=prefix))
    process = ApiProcess(data_dir, **settings)
    try:
        process.start()
        yield process
    finally:
        process.stop()
        shutil.rmtree(data_dir, ignore_errors=True)


@contextlib.contextmanager
def running_workbench(api: ApiProcess):
    from planlab_workbench import Workbench

    bench = Workbench(api.url, port=free_port()).start()
    try:
        yield bench
    finally:
        bench.stop()


@pytest.fixture(scope="session")
def api():
    """The API most modules share. A module whose tests depend on what the API holds (the gallery lists the
    oldest environments, a restart) overrides api, client and workbench with ones of its own (stack())."""
    with running_api() as process:
        yield process


@pytest.fixture(scope="session")
def client(api):
    with Client(api.url, timeout=CLIENT_TIMEOUT_S) as c:
        yield c


@pytest.fixture(scope="session")
def workbench(api):
    with running_workbench(api) as bench:
        yield bench


def stack(prefix: str):
    """Module fixtures ``api``, ``client``, ``workbench`` on an API process of the module's own."""
    @pytest.fixture(scope="module")
    def api():
        with running_api(prefix) as process:
            yield process

    @pytest.fixture(scope="module")
    def client(api):
        with Client(api.url, timeout=CLIENT_TIMEOUT_S) as c:
            yield c

    @pytest.fixture(scope="module")
    def workbench(api):
        with running_workbench(api) as bench:
            yield bench

    return api, client, workbench


@pytest.fixture(scope="session")
def browser(chromium_path):
    from playwright.sync_api import sync_playwright

    user_data = tempfile.mkdtemp(prefix="planlab-chromium-")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            user_data, executable_path=chromium_path, headless=True, args=CHROMIUM_FLAGS,
            viewport={"width": 1400, "height": 900})
        yield context
        context.close()
    shutil.rmtree(user_data, ignore_errors=True)


@pytest.fixture(scope="session")
def screenshots() -> Path:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    return SCREENSHOTS
