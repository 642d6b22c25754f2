"""`planlab serve` as a user starts it: API, worker pool and workbench processes, environments preloaded."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from planlab.client import ApiError, Client

from ._page import canvas_png, open_page, open_tab, wait_until
from .conftest import PLANLAB, free_port

pytestmark = pytest.mark.e2e
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def served(chromium_path):
    api_port, workbench_port = free_port(), free_port()
    data_dir = tempfile.mkdtemp(prefix="planlab-serve-")
    log = Path(data_dir) / "serve.log"
    env = dict(os.environ, PLANLAB_DATA_DIR=data_dir)
    env.pop("DATABASE_URL", None)
    with log.open("wb") as out:
        process = subprocess.Popen([PLANLAB, "serve", "--port", str(api_port), "--workbench-port", str(workbench_port)],
                                   cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    client = Client(f"http://127.0.0.1:{api_port}", timeout=2.0)

    def up() -> bool:
        assert process.poll() is None, f"planlab serve exited:\n{log.read_text()[-3000:]}"
        try:
            return client.list_environments()["total"] > 0
        except ApiError:
            return False

    try:
        wait_until(up, 90, 0.3, "planlab serve to answer with its preloaded environments")
        yield client, f"http://127.0.0.1:{workbench_port}"
    finally:
        client.close()
        _stop_group(process)


def test_serve_preloads_environments_and_the_workbench_plans_one(served, browser, screenshots):
    client, url = served
    page = wait_until(lambda: _try_open(browser, url), 60, 1.0, "the workbench page of planlab serve")
    try:
        names = [item["name"] for item in client.list_environments()["items"]]
        assert "a-away-from-goal" in names
        page.get_by_role("button", name="Open a-away-from-goal").click()
        open_tab(page, "C-space")
        # The first layer of a 200 x 200 x 72 grid: the API builds its C-space (worker processes starting, a few
        # million voxels) before it answers; tens of seconds on a loaded machine.
        page.get_by_text(re.compile(r"Layer 0 of \d+")).wait_for(timeout=180_000)
        open_tab(page, "Compare")
        page.get_by_label("rg", exact=True).check()
        page.get_by_role("button", name="Plan").click()
        row = page.locator("tr", has=page.get_by_role("cell", name="rg", exact=True))
        row.wait_for(timeout=120_000)
        assert "✓" in row.inner_text()
        page.wait_for_timeout(800)
        image = np.asarray(canvas_png(page))
        assert (image.min(axis=2) < 200).mean() > 0.02, "the map is not drawn"
        page.screenshot(path=str(screenshots / "07-serve.png"))
    finally:
        page.close()


def _stop_group(process: subprocess.Popen) -> None:
    """SIGTERM to `planlab serve` and its children (API, workers, workbench); SIGKILL if they are not gone in 20 s."""
    for sig, wait_s in ((signal.SIGTERM, 20), (signal.SIGKILL, 5)):
        try:
            os.killpg(process.pid, sig)
        except ProcessLookupError:  # all gone already
            return
        try:
            process.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def _try_open(browser, url):
    """The workbench page, or None (and no page left open) while the workbench process is still starting."""
    pages = set(browser.pages)
    try:
        return open_page(browser, url)
    except Exception:
        for page in set(browser.pages) - pages:
            page.close()
        return None
