"""Load test of the job service on loopback: 20 clients submit 200 jobs in total.

Starts its own API server (local pool, fresh data directory) unless ``--url`` is
given, then each client thread submits its share of small planning jobs and polls
``GET /jobs/{id}`` until they end.  Checks that all jobs complete, none lost or
duplicated, and prints the throughput and the p50/p95 latency of ``GET /jobs/{id}``
measured while the pool is busy.  Bounded: ``--jobs`` jobs and ``--max-seconds``.

    .venv/bin/python benchmarks/load_jobs.py [--clients 20] [--jobs 200] [--url http://127.0.0.1:PORT]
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

ENV = {**SMALL_ENVIRONMENT, "name": "load"}
POLL_S = 0.2  # as planlab.client.Client.wait polls
PLANNERS = ["wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg"]


def start_server(data_dir: Path) -> tuple[subprocess.Popen, str]:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = {**os.environ, "PLANLAB_DATA_DIR": str(data_dir), "PLANLAB_MAX_QUEUED_JOBS": "1000"}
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


def run_client(url: str, env_id: str, count: int, index: int, deadline: float, latencies: list, submitted: list,
               outcomes: dict, lock: threading.Lock) -> None:
    with httpx.Client(base_url=url, timeout=30) as http:
        mine = []
        for n in range(count):
            planner = PLANNERS[(index + n) % len(PLANNERS)]
            body = {"planners": [planner], "environment_id": env_id,
                    "grid": {"resolution": 0.5, "theta_steps": 36}}
            while True:
                response = http.post("/jobs", json=body)
                if response.status_code != 429:
                    break
                time.sleep(0.2)
            response.raise_for_status()
            mine.append(response.json()["id"])
        with lock:
            submitted.extend(mine)
        pending = set(mine)
        while pending and time.monotonic() < deadline:
            for job_id in list(pending):
                started = time.perf_counter()
                response = http.get(f"/jobs/{job_id}")
                elapsed = (time.perf_counter() - started) * 1000.0
                response.raise_for_status()
                status = response.json()["status"]
                with lock:
                    latencies.append(elapsed)
                if status in ("succeeded", "failed", "cancelled"):
                    pending.discard(job_id)
                    with lock:
                        outcomes[job_id] = status
            time.sleep(POLL_S)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=200)
    parser.add_argument("--max-seconds", type=float, default=300.0)
    parser.add_argument("--url", help="an API on loopback to load (default: start one)")
    args = parser.parse_args(argv)
    if args.url and not httpx.URL(args.url).host in ("127.0.0.1", "localhost", "::1"):
        raise SystemExit("loopback only: --url must point at 127.0.0.1 or localhost")
    process = None
    with tempfile.TemporaryDirectory(prefix="planlab-load-") as data_dir:
        if args.url:
            url = args.url
        else:
            process, url = start_server(Path(data_dir))
        try:
            env_id = httpx.post(f"{url}/environments", json=ENV, timeout=30).json()["id"]
            latencies: list[float] = []
            submitted: list[str] = []
            outcomes: dict[str, str] = {}
            lock = threading.Lock()
            shares = [args.jobs // args.clients + (1 if i < args.jobs % args.clients else 0) for i in range(args.clients)]
            started = time.monotonic()
            deadline = started + args.max_seconds
            threads = [threading.Thread(target=run_client, args=(url, env_id, share, i, deadline, latencies, submitted,
                                                                 outcomes, lock)) for i, share in enumerate(shares)]
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
            elapsed = time.monotonic() - started
            listed = httpx.get(f"{url}/jobs", params={"environment_id": env_id, "limit": 1000}, timeout=30).json()
        finally:
            if process is not None:
                process.terminate()
                process.wait(timeout=30)
    succeeded = sum(1 for s in outcomes.values() if s == "succeeded")
    quantiles = statistics.quantiles(latencies, n=100) if len(latencies) > 1 else [float("nan")] * 99
    print(f"clients {args.clients}, jobs submitted {len(submitted)} (distinct {len(set(submitted))}), "
          f"listed by the API {listed['total']}, succeeded {succeeded}, other {len(outcomes) - succeeded}, "
          f"unfinished {len(submitted) - len(outcomes)}")
    print(f"wall {elapsed:.1f} s, throughput {len(outcomes) / elapsed:.1f} jobs/s")
    print(f"GET /jobs/{{id}}: {len(latencies)} requests, p50 {quantiles[49]:.1f} ms, p95 {quantiles[94]:.1f} ms, "
          f"max {max(latencies):.1f} ms")
    ok = (len(submitted) == len(set(submitted)) == args.jobs == listed["total"] == succeeded)
    print("OK: all jobs completed, none lost or duplicated" if ok else "FAILED: jobs lost, duplicated or unfinished")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
