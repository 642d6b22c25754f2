"""Live re-planning while dragging the goal handle, measured in Chromium on a 200 × 200 × 72 map.

Starts its own API (``planlab api``, local pool, fresh data directory) unless ``--api`` is
given, the workbench in this process, and Debian's ``/usr/bin/chromium`` through
Playwright. It opens ``environments/a-away-from-goal.json`` (0.5 m cells over 100 m × 100 m,
72 θ-layers) with the paper's seven planners checked, then ``--drags`` times drags the goal
handle's x arrow with the mouse for ``--seconds`` and releases it. It prints, per drag and
as medians:

- redraws per second while dragging: fresh answers drawn (any lane) between press and
  release, divided by the drag's duration; and the same per lane (planner family);
- poses per second: the handle's moves the workbench heard from the browser (software
  WebGL on a busy machine processes far fewer pointer moves than the script sends);
- release → drawn: from the moment the workbench heard the released pose (the release, or
  the last move when it had stopped there) until every checked planner's path for it is
  drawn (the session's drawing call; the browser gets it a few ms later).

    .venv/bin/python benchmarks/workbench_drag.py [--drags 3] [--seconds 4] [--api URL]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planlab.client import ApiError, Client  # noqa: E402
from planlab_workbench import Workbench  # noqa: E402
from planlab_workbench._compare import DEFAULT_PLANNERS  # noqa: E402
from planlab_workbench._handles import handle_size  # noqa: E402
from tests.e2e._page import open_page, open_tab, wait_for_camera, wait_until, world_to_screen  # noqa: E402
from tests.e2e.conftest import CHROMIUM, CHROMIUM_FLAGS, api_command, free_port  # noqa: E402

MAP = ROOT / "environments" / "a-away-from-goal.json"


def start_api(data_dir: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = dict(os.environ, PLANLAB_DATA_DIR=str(data_dir), PLANLAB_EXECUTOR="local")
    env.pop("DATABASE_URL", None)
    process = subprocess.Popen(api_command(port), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                               start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    with Client(url, timeout=2.0) as probe:
        def up() -> bool:
            try:
                probe.healthz()
                return True
            except ApiError:
                return False
        wait_until(up, 60, 0.2, "the API")
    return process, url


class Recorder:
    """Wraps the session's drawing of live answers ((time, request number, planners drawn)) and its
    handle callback ((time, pose, phase))."""

    def __init__(self, session):
        self.events: list[tuple[float, int, tuple[str, ...]]] = []
        self.moves: list[tuple[float, list[float], str]] = []
        self.lock = threading.Lock()
        inner_deliver, inner_drag = session.replanner._deliver, session.handles.on_drag

        def deliver(answer, fresh):
            inner_deliver(answer, fresh)
            with self.lock:
                self.events.append((time.monotonic(), answer.request.seq, fresh))

        def on_drag(key, pose, phase):
            with self.lock:
                self.moves.append((time.monotonic(), pose, phase))
            inner_drag(key, pose, phase)

        session.replanner._deliver = deliver
        session.handles.on_drag = on_drag


def drag_once(page, session, recorder: Recorder, goal, distance: float, seconds: float) -> dict:
    size = handle_size(session.draft.environment["robot"])
    x, y = goal[0], goal[1]
    press = world_to_screen(page, session, x + 0.6 * size, y, 0.05)
    release = world_to_screen(page, session, x + 0.6 * size + distance, y, 0.05)
    steps = max(2, int(seconds / 0.05))
    with recorder.lock:
        recorder.events.clear()
        recorder.moves.clear()
    page.mouse.move(*press)
    page.mouse.down()
    pressed = time.monotonic()
    for step in range(1, steps + 1):
        page.mouse.move(press[0] + (release[0] - press[0]) * step / steps, press[1] + (release[1] - press[1]) * step / steps)
        page.wait_for_timeout(1000 * seconds / steps)
    page.mouse.up()
    released = time.monotonic()
    wait_until(lambda: "goal" not in session.handles.dragging and session.draft.environment["goal"][0] != x, 60,
               message="the release")
    assert session.replanner.wait_idle(120), "the re-planning lanes did not settle"
    final = session.replanner.last.seq
    checked = set(session.replanner.last.planners)
    with recorder.lock:
        events, moves = list(recorder.events), list(recorder.moves)
    final_pose = session.draft.environment["goal"]
    heard = next(at for at, pose, _ in moves if pose == final_pose)  # the workbench knew the released pose
    during = [e for e in events if e[0] <= released]
    per_lane: dict[tuple[str, ...], int] = {}
    for _, _, fresh in during:
        per_lane[fresh] = per_lane.get(fresh, 0) + 1
    drawn_at = {}
    for at, seq, fresh in events:
        if seq >= final:
            for planner in fresh:
                drawn_at.setdefault(planner, at)
    missing = checked - set(drawn_at)
    assert not missing, f"no path for the released pose from {sorted(missing)}"
    per_planner = {planner: 1000 * (at - heard) for planner, at in drawn_at.items()}
    return {"seconds": released - pressed, "redraws": len(during), "per_lane": per_lane, "sent": len(session.replanner.sent),
            "poses": sum(1 for _, _, phase in moves if phase == "update"),
            "release_to_drawn_ms": max(per_planner.values()), "per_planner_ms": per_planner}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--api", help="an API to use (default: start one)")
    parser.add_argument("--drags", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=4.0, help="duration of one drag")
    parser.add_argument("--distance", type=float, default=16.0, help="metres the goal moves in one drag (alternating ±)")
    args = parser.parse_args(argv)

    data_dir = Path(tempfile.mkdtemp(prefix="planlab-drag-"))
    process = None
    try:
        if args.api:
            url = args.api
        else:
            process, url = start_api(data_dir)
        environment = json.loads(MAP.read_text())
        with Client(url, timeout=120) as client:
            stored = client.upload_environment(environment)
            answer = client.plan(planners=list(DEFAULT_PLANNERS), environment_id=stored["id"], wait_ms=10_000)
            if answer["result"] is None:  # the C-space build of a fresh API: wait for it once
                client.wait(answer["job"]["id"], timeout=300)
            grid = client.result(answer["job"]["id"])["grid"]
        print(f"map {environment['name']}: grid {grid['shape']} (θ, y, x), planners {', '.join(DEFAULT_PLANNERS)}")
        bench = Workbench(url, port=free_port()).start()
        from playwright.sync_api import sync_playwright
        user_data = tempfile.mkdtemp(prefix="planlab-drag-chromium-")
        try:
            with sync_playwright() as playwright:
                context = playwright.chromium.launch_persistent_context(
                    user_data, executable_path=CHROMIUM, headless=True, args=CHROMIUM_FLAGS,
                    viewport={"width": 1400, "height": 900})
                page = open_page(context, f"{bench.url}/?env={stored['id']}")
                session = wait_until(lambda: bench.session(), 30, message="the tab's session")
                wait_until(lambda: session.draft is not None and session.draft.env_id == stored["id"]
                           and session.handles.handle("goal") is not None, 60, message="the map and its handles")
                open_tab(page, "Compare")
                x0, y0, x1, y1 = environment["bounds"]
                wait_for_camera(session, ((x0 + x1) / 2, (y0 + y1) / 2, 0))
                recorder = Recorder(session)
                runs = []
                for index in range(args.drags):
                    goal = session.draft.environment["goal"]
                    distance = args.distance if index % 2 == 0 else -args.distance
                    run = drag_once(page, session, recorder, goal, distance, args.seconds)
                    runs.append(run)
                    lanes = ", ".join(f"{'+'.join(lane)} {count / run['seconds']:.1f}/s"
                                      for lane, count in sorted(run["per_lane"].items()))
                    print(f"drag {index + 1}: {run['seconds']:.1f} s, {run['redraws']} redraws "
                          f"= {run['redraws'] / run['seconds']:.1f}/s ({lanes}), {run['poses'] / run['seconds']:.1f} poses/s "
                          f"heard; release → all drawn "
                          f"{run['release_to_drawn_ms']:.0f} ms ("
                          + ", ".join(f"{p} {ms:.0f}" for p, ms in sorted(run["per_planner_ms"].items())) + ")")
                rates = [run["redraws"] / run["seconds"] for run in runs]
                latencies = [run["release_to_drawn_ms"] for run in runs]
                print(f"median: {statistics.median(rates):.1f} redraws/s while dragging; "
                      f"release → every path drawn {statistics.median(latencies):.0f} ms")
                context.close()
        finally:
            bench.stop()
            shutil.rmtree(user_data, ignore_errors=True)
    finally:
        if process is not None:
            process.terminate()
            process.wait(timeout=15)
        shutil.rmtree(data_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
