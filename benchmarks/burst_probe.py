"""Latency of ``GET /jobs/{id}`` during a burst of submissions (issue 8, item 7).

Starts its own API server (local pool, fresh data directory) unless ``--url`` is
given, stores one small environment, then ``--threads`` threads submit ``--jobs``
small planning jobs as fast as the API accepts them, while ``--pollers`` threads
poll ``GET /jobs/{id}`` of the jobs submitted so far every ``--poll-ms``.  Only the
polls issued while submissions are still in flight count: that is the burst.
Prints p50/p95/max of those polls, of the submissions, and the load average.

    .venv/bin/python benchmarks/burst_probe.py [--jobs 300] [--threads 20] [--pollers 4] [--url http://127.0.0.1:PORT]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

from planlab.bench import SMALL_ENVIRONMENT

ENV = {**SMALL_ENVIRONMENT, "name": "burst"}
PLANNERS = ["wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg"]
GRID = {"resolution": 0.5, "theta_steps": 36}


def start_server(data_dir: Path, extra_env: dict[str, str]) -> tuple[subprocess.Popen, str]:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = {**os.environ, "PLANLAB_DATA_DIR": str(data_dir), "PLANLAB_MAX_QUEUED_JOBS": "1000", **extra_env}
    env.pop("DATABASE_URL", None)
    process = subprocess.Popen([sys.executable, "-m", "planlab.cli_service", "api", "--port", str(port)], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/readyz", timeout=2).status_code == 200:
                return process, url
        except httpx.TransportError:
            time.sleep(0.2)
    process.kill()
    raise SystemExit("the API server did not become ready")


def quantiles(values: list[float]) -> str:
    if len(values) < 2:
        return "too few samples"
    cuts = statistics.quantiles(values, n=100, method="inclusive")  # never beyond the samples
    return f"n {len(values)}, p50 {cuts[49]:.1f} ms, p95 {cuts[94]:.1f} ms, max {max(values):.1f} ms"


def burst(url: str, jobs: int, threads: int, pollers: int, poll_s: float) -> dict:
    env_id = httpx.post(f"{url}/environments", json=ENV, timeout=30).json()["id"]
    # one job first, so that the pollers have something to poll from the start
    first = httpx.post(f"{url}/jobs", json={"planners": ["rg"], "environment_id": env_id, "grid": GRID}, timeout=30)
    first.raise_for_status()
    submitted: list[str] = [first.json()["id"]]
    submit_ms: list[float] = []
    poll_ms: list[float] = []
    lock = threading.Lock()
    remaining = iter(range(jobs - 1))
    burst_over = threading.Event()

    def submitter(index: int) -> None:
        with httpx.Client(base_url=url, timeout=60) as http:
            while True:
                with lock:
                    n = next(remaining, None)
                if n is None:
                    return
                body = {"planners": [PLANNERS[n % len(PLANNERS)]], "environment_id": env_id, "grid": GRID}
                while True:
                    started = time.perf_counter()
                    response = http.post("/jobs", json=body)
                    elapsed = (time.perf_counter() - started) * 1000.0
                    if response.status_code != 429:
                        break
                    time.sleep(0.05)
                response.raise_for_status()
                with lock:
                    submitted.append(response.json()["id"])
                    submit_ms.append(elapsed)

    def poller(index: int) -> None:
        with httpx.Client(base_url=url, timeout=60) as http:
            n = index
            while not burst_over.is_set():
                with lock:
                    job_id = submitted[n % len(submitted)]
                n += 7
                started = time.perf_counter()
                response = http.get(f"/jobs/{job_id}")
                elapsed = (time.perf_counter() - started) * 1000.0
                response.raise_for_status()
                if not burst_over.is_set():  # a poll that ended after the burst is not part of it
                    with lock:
                        poll_ms.append(elapsed)
                time.sleep(poll_s)

    load_before = os.getloadavg()
    started = time.monotonic()
    poll_threads = [threading.Thread(target=poller, args=(i,)) for i in range(pollers)]
    submit_threads = [threading.Thread(target=submitter, args=(i,)) for i in range(threads)]
    for thread in poll_threads + submit_threads:
        thread.start()
    for thread in submit_threads:
        thread.join()
    burst_over.set()
    elapsed = time.monotonic() - started
    load_after = os.getloadavg()
    for thread in poll_threads:
        thread.join()
    deadline = time.monotonic() + 300
    pending = set(submitted)
    with httpx.Client(base_url=url, timeout=60) as http:
        while pending and time.monotonic() < deadline:
            pending = {j for j in pending if http.get(f"/jobs/{j}").json()["status"] not in ("succeeded", "failed", "cancelled")}
            time.sleep(0.5)
    return {"submitted": len(submitted), "distinct": len(set(submitted)), "unfinished": len(pending),
            "burst_s": elapsed, "submit_ms": submit_ms, "poll_ms": poll_ms, "load": (load_before, load_after)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=300)
    parser.add_argument("--threads", type=int, default=20, help="submitting threads")
    parser.add_argument("--pollers", type=int, default=4, help="polling threads")
    parser.add_argument("--poll-ms", type=float, default=20.0)
    parser.add_argument("--url", help="an API on loopback to load (default: start one)")
    parser.add_argument("--server-env", action="append", default=[], metavar="NAME=VALUE",
                        help="environment of the server this script starts (repeatable)")
    args = parser.parse_args(argv)
    if args.url and httpx.URL(args.url).host not in ("127.0.0.1", "localhost", "::1"):
        raise SystemExit("loopback only: --url must point at 127.0.0.1 or localhost")
    extra = dict(item.split("=", 1) for item in args.server_env)
    process = None
    with tempfile.TemporaryDirectory(prefix="planlab-burst-") as data_dir:
        if args.url:
            url = args.url
        else:
            process, url = start_server(Path(data_dir), extra)
        try:
            outcome = burst(url, args.jobs, args.threads, args.pollers, args.poll_ms / 1000.0)
        finally:
            if process is not None:
                process.terminate()
                process.wait(timeout=30)
    (before, after) = outcome["load"]
    print(f"{args.jobs} submissions from {args.threads} threads in {outcome['burst_s']:.1f} s "
          f"({outcome['submitted'] / outcome['burst_s']:.0f}/s); distinct {outcome['distinct']}, "
          f"unfinished {outcome['unfinished']}; load average {before[0]:.2f} before, {after[0]:.2f} after")
    print(f"GET /jobs/{{id}} during the burst: {quantiles(outcome['poll_ms'])}")
    print(f"POST /jobs: {quantiles(outcome['submit_ms'])}")
    ok = outcome["submitted"] == outcome["distinct"] == args.jobs and outcome["unfinished"] == 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
