"""Load test of the job service on loopback: 20 clients submit 200 jobs in total.

Starts its own API server (local pool, fresh data directory) unless ``--url`` is
given, then each client thread submits its share of small planning jobs and polls
``GET /jobs/{id}`` until they end.  Checks that all jobs complete, none lost or
duplicated, and prints the throughput and the p50/p95 latency of ``GET /jobs/{id}``
measured while the pool is busy.  Bounded: ``--jobs`` jobs and ``--max-seconds``.

It also measures what an interactive user waits for: the p50/p95 client latency of a
warm single query through ``POST /plan`` (environments/c-two-gaps.json at 0.5 x 72,
its own start and goal, all seven planners; C-space and goal cached in every worker
by a warm-up), ``--plan-requests`` requests from ``--plan-clients`` threads, first
while nothing else runs, then while the pool is busy with the job load above.

    .venv/bin/python benchmarks/load_jobs.py [--clients 20] [--jobs 200] [--plan-requests 200] [--plan-clients 4] [--url http://127.0.0.1:PORT]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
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
from planlab.client import ApiError, Client

ENV = {**SMALL_ENVIRONMENT, "name": "load"}
POLL_S = 0.2  # as planlab.client.Client.wait polls
PLANNERS = ["wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg"]
ROOT = Path(__file__).resolve().parents[1]
#: The map and grid of the warm single queries (``POST /plan``): a figure-11 map at 200 x 200 x 72.
PLAN_MAP = ROOT / "environments" / "c-two-gaps.json"
PLAN_GRID = {"resolution": 0.5, "theta_steps": 72}
#: ``wait_ms`` of every ``POST /plan`` (the API's maximum): a busy pool may still answer 202, then followed.
PLAN_WAIT_MS = 10_000
#: Rounds of concurrent warm-up requests, so that every worker holds the C-space and the goal's fields.
PLAN_WARM_ROUNDS = 3


#: Bounded waits of the server this script starts.
SERVER_READY_S = 180.0
SERVER_STOP_S = 15.0


@contextlib.contextmanager
def api_server(**settings: str):
    """``python -m planlab.cli_service api`` on a free port with a fresh data directory and ``settings``
    (``PLANLAB_*`` variables); yields its URL, and stops it (and its worker group) on exit."""
    with tempfile.TemporaryDirectory(prefix="planlab-bench-") as folder:
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        env = {**os.environ, "PLANLAB_DATA_DIR": str(Path(folder) / "data"), "PYTHONUNBUFFERED": "1", **settings}
        env.pop("DATABASE_URL", None)
        log_path = Path(folder) / "server.log"
        with log_path.open("wb") as server_log:
            process = subprocess.Popen(
                [sys.executable, "-m", "planlab.cli_service", "api", "--host", "127.0.0.1", "--port", str(port)],
                env=env, cwd=ROOT, stdout=server_log, stderr=subprocess.STDOUT, start_new_session=True)
        url = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + SERVER_READY_S
            while True:
                if process.poll() is not None:
                    raise RuntimeError(f"the API server exited: {log_path.read_text()[-2000:]}")
                try:
                    if httpx.get(f"{url}/readyz", timeout=2).status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                if time.monotonic() > deadline:
                    raise RuntimeError(f"the API server was not ready after {SERVER_READY_S:g} s")
                time.sleep(0.2)
            yield url
        finally:
            process.terminate()
            try:
                process.wait(timeout=SERVER_STOP_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=5)
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(process.pid, signal.SIGKILL)  # its own group: stray workers of this server only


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


def warm_query(client: Client, env_id: str) -> dict:
    """One ``POST /plan`` of the map's own query with all seven planners (followed to its end if answered 202); the job."""
    answer = client.plan(planners=["all"], environment_id=env_id, grid=PLAN_GRID, wait_ms=PLAN_WAIT_MS)
    job = answer["job"]
    if answer["result"] is None:
        job = client.wait(job["id"], poll=0.01)
        if job["status"] != "succeeded":
            raise ApiError(0, job["status"], f"POST /plan job {job['id']} ended {job['status']}")
        client.result(job["id"])
    return job


def warm_up_plans(url: str, env_id: str, threads: int) -> None:
    """Concurrent rounds of warm queries: each worker builds (or loads) the C-space and caches the goal."""
    def one_round():
        with Client(url, timeout=60) as client:
            warm_query(client, env_id)
    for _ in range(PLAN_WARM_ROUNDS):
        workers = [threading.Thread(target=one_round) for _ in range(threads)]
        for worker in workers:
            worker.start()
        for worker in workers:
            worker.join()


def plan_latencies(url: str, env_id: str, requests: int, threads: int, while_set: threading.Event | None = None) -> dict:
    """Client ms of up to ``requests`` warm queries from ``threads`` threads (with ``while_set``: only while it is set)."""
    latencies: list[float] = []
    queued: list[float] = []
    run: list[float] = []
    failures: list[str] = []
    lock = threading.Lock()
    remaining = [requests]

    def client_loop():
        with Client(url, timeout=60) as client:
            while while_set is None or while_set.is_set():
                with lock:
                    if remaining[0] == 0:
                        return
                    remaining[0] -= 1
                started = time.perf_counter()
                try:
                    job = warm_query(client, env_id)
                except ApiError as error:
                    with lock:
                        failures.append(str(error))
                    continue
                elapsed = (time.perf_counter() - started) * 1000.0
                with lock:
                    latencies.append(elapsed)
                    queued.append(job["timings_ms"].get("queued", float("nan")))
                    run.append(job["timings_ms"].get("run", float("nan")))

    workers = [threading.Thread(target=client_loop) for _ in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    quantiles = statistics.quantiles(latencies, n=100, method="inclusive") if len(latencies) > 1 else [float("nan")] * 99
    middle = (lambda values: statistics.median(values) if values else float("nan"))
    return {"requests": len(latencies), "failures": failures, "p50": quantiles[49], "p95": quantiles[94],
            "max": max(latencies, default=float("nan")), "queued_p50": middle(queued), "run_p50": middle(run)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=200)
    parser.add_argument("--max-seconds", type=float, default=300.0)
    parser.add_argument("--plan-requests", type=int, default=200, help="warm POST /plan queries, idle and again under load")
    parser.add_argument("--plan-clients", type=int, default=4, help="client threads of the warm POST /plan queries")
    parser.add_argument("--url", help="an API on loopback to load (default: start one)")
    args = parser.parse_args(argv)
    if args.url and not httpx.URL(args.url).host in ("127.0.0.1", "localhost", "::1"):
        raise SystemExit("loopback only: --url must point at 127.0.0.1 or localhost")
    with contextlib.ExitStack() as stack:
        url = args.url or stack.enter_context(api_server(PLANLAB_MAX_QUEUED_JOBS="1000"))
        env_id = httpx.post(f"{url}/environments", json=ENV, timeout=30).json()["id"]
        with Client(url) as client:
            plan_env_id = client.upload_environment(PLAN_MAP)["id"]
        warm_up_plans(url, plan_env_id, args.plan_clients)
        idle = plan_latencies(url, plan_env_id, args.plan_requests, args.plan_clients)
        latencies: list[float] = []
        submitted: list[str] = []
        outcomes: dict[str, str] = {}
        lock = threading.Lock()
        shares = [args.jobs // args.clients + (1 if i < args.jobs % args.clients else 0) for i in range(args.clients)]
        started = time.monotonic()
        deadline = started + args.max_seconds
        threads = [threading.Thread(target=run_client, args=(url, env_id, share, i, deadline, latencies, submitted,
                                                             outcomes, lock)) for i, share in enumerate(shares)]
        loaded = threading.Event()
        loaded.set()
        for thread in threads:
            thread.start()
        under_load: dict = {}
        planning = threading.Thread(target=lambda: under_load.update(
            plan_latencies(url, plan_env_id, args.plan_requests, args.plan_clients, while_set=loaded)))
        planning.start()
        for thread in threads:
            thread.join()
        elapsed = time.monotonic() - started
        loaded.clear()
        planning.join()
        listed = httpx.get(f"{url}/jobs", params={"environment_id": env_id, "limit": 1000}, timeout=30).json()
    succeeded = sum(1 for s in outcomes.values() if s == "succeeded")
    quantiles = statistics.quantiles(latencies, n=100, method="inclusive") if len(latencies) > 1 else [float("nan")] * 99
    print(f"clients {args.clients}, jobs submitted {len(submitted)} (distinct {len(set(submitted))}), "
          f"listed by the API {listed['total']}, succeeded {succeeded}, other {len(outcomes) - succeeded}, "
          f"unfinished {len(submitted) - len(outcomes)}")
    print(f"wall {elapsed:.1f} s, throughput {len(outcomes) / elapsed:.1f} jobs/s")
    print(f"GET /jobs/{{id}}: {len(latencies)} requests, p50 {quantiles[49]:.1f} ms, p95 {quantiles[94]:.1f} ms, "
          f"max {max(latencies):.1f} ms")
    print(f"POST /plan, a warm single query ({PLAN_MAP.stem} at {PLAN_GRID['resolution']:g} x {PLAN_GRID['theta_steps']}, "
          f"all seven planners, cached goal), {args.plan_clients} client threads:")
    for label, figures in (("idle pool", idle), ("pool busy with the job load (sent while it ran)", under_load)):
        print(f"  {label}: {figures['requests']} requests, p50 {figures['p50']:.1f} ms, p95 {figures['p95']:.1f} ms, "
              f"max {figures['max']:.1f} ms; the job's median queued {figures['queued_p50']:.1f} ms, run {figures['run_p50']:.1f} ms"
              + (f"; {len(figures['failures'])} FAILED: {figures['failures'][0]}" if figures["failures"] else ""))
    ok = (len(submitted) == len(set(submitted)) == args.jobs == listed["total"] == succeeded)
    print("OK: all jobs completed, none lost or duplicated" if ok else "FAILED: jobs lost, duplicated or unfinished")
    plans_ok = not idle["failures"] and not under_load["failures"]
    if not plans_ok:
        print("FAILED: some warm POST /plan queries did not succeed")
    return 0 if ok and plans_ok else 1


if __name__ == "__main__":
    sys.exit(main())
