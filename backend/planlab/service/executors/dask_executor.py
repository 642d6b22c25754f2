"""The Dask executor: the same tasks on an existing ``distributed`` cluster.

Every task of a job becomes one Dask future, so a benchmark's tasks spread over the
cluster's workers.  Workers need planlab installed; for the C-space file cache they
read ``PLANLAB_DATA_DIR`` (share it as a volume), otherwise they keep C-spaces in
memory only.  Dask cannot interrupt a running task: cancelling drops the job's
futures and its late results are ignored.  A worker that dies is Dask's to handle: it
reruns the task elsewhere and, after repeated deaths, the job fails with the reason.
A scheduler that goes away takes every task with it: the client cancels their futures,
so the jobs in flight fail with ``executor_unavailable``; ``status`` reports no workers
while the client is not connected, and a watcher thread connects a new client once a
scheduler answers at the address again (the Dask client gives up on its own after
``connect_timeout``).
"""

from __future__ import annotations

import logging
import threading
import time

from . import Events, Task

log = logging.getLogger("planlab.service")


def run_remote(name: str, payload: dict) -> dict:
    """What a Dask worker runs (importable by name, so workers need only planlab installed)."""
    from .. import tasks

    return tasks.run(name, payload, lambda fraction, message: None)


#: Dask's priority for tasks a request waits for (higher runs first).
URGENT_PRIORITY = 10
#: How often the watcher looks at the client's connection (and tries a closed one again).
RECONNECT_INTERVAL_S = 1.0


class DaskExecutor:
    kind = "dask"

    def __init__(self, address: str, connect_timeout: float = 10.0):
        self.address = address
        self.connect_timeout = connect_timeout
        self._client = None
        self._events: Events | None = None
        self._futures: dict[str, list] = {}
        self._remaining: dict[str, set[int]] = {}  # task indices of each job not reported yet
        self._lock = threading.Lock()
        self._stopping = threading.Event()

    def start(self, events: Events) -> None:
        self._events = events
        self._client = self._connect()
        threading.Thread(target=self._watch_connection, name="planlab-dask-watch", daemon=True).start()

    def _connect(self):
        from distributed import Client

        return Client(self.address, timeout=self.connect_timeout, set_as_default=False)

    def _watch_connection(self) -> None:
        """Replace a client that gave up on its scheduler with a new one once a scheduler answers."""
        while not self._stopping.wait(RECONNECT_INTERVAL_S):
            client = self._client
            if client is None or client.status != "closed":
                continue
            try:
                fresh = self._connect()
            except Exception as error:  # no scheduler yet: try again later
                log.debug("Dask scheduler at %s still unreachable: %s", self.address, error)
                continue
            if self._stopping.is_set():
                fresh.close()
                return
            self._client = fresh
            log.warning("reconnected to the Dask scheduler at %s", self.address)

    def submit(self, job_id: str, tasks: list[Task], urgent: bool = False) -> None:
        futures = [
            self._client.submit(run_remote, name, payload, key=f"planlab-{job_id}-{index}", pure=False,
                                priority=URGENT_PRIORITY if urgent else 0)
            for index, (name, payload) in enumerate(tasks)
        ]
        with self._lock:
            self._futures[job_id] = futures
            self._remaining[job_id] = set(range(len(futures)))
        self._events.started(job_id)
        for index, future in enumerate(futures):
            future.add_done_callback(lambda done, index=index: self._finished(job_id, index, done))

    def _finished(self, job_id: str, index: int, future) -> None:
        from ...core.errors import InvalidInput

        with self._lock:
            if job_id not in self._futures:
                return  # cancelled or already failed
        if future.cancelled():  # not by us (cancel() drops the job first): the scheduler lost it
            self._fail(job_id, "executor_unavailable",
                       f"the Dask scheduler at {self.address} was lost while this job ran; submit it again")
            return
        try:
            output = future.result()
        except InvalidInput as error:
            self._fail(job_id, "invalid_input", str(error), error.field)
        except MemoryError:
            self._fail(job_id, "out_of_memory", "the Dask worker ran out of memory")
        except Exception as error:
            code = "worker_died" if type(error).__name__ == "KilledWorker" else "task_failed"
            self._fail(job_id, code, f"{type(error).__name__}: {error}")
        else:
            # Forget the job once every task has been *reported*: asking whether all futures are
            # done dropped it while later callbacks were still to come, when tasks ended together.
            with self._lock:
                remaining = self._remaining.get(job_id)
                if remaining is None:
                    return
                remaining.discard(index)
                if not remaining:
                    del self._futures[job_id], self._remaining[job_id]
            self._events.task_done(job_id, index, output)

    def _fail(self, job_id: str, code: str, message: str, field: str | None = None) -> None:
        self.cancel(job_id)
        self._events.failed(job_id, code, message, field)

    def cancel(self, job_id: str) -> None:
        with self._lock:
            futures = self._futures.pop(job_id, [])
            self._remaining.pop(job_id, None)
        if futures and self._client is not None:
            try:
                self._client.cancel(futures)
            except Exception:  # the cluster may be gone; the job is over for us anyway
                log.warning("could not cancel the Dask futures of job %s", job_id)

    def status(self) -> dict:
        client = self._client
        if client is None or client.status != "running":  # asking it would wait for a connect timeout
            state = client.status if client is not None else "not started"
            return {"kind": self.kind, "address": self.address, "workers": 0, "threads": 0,
                    "error": f"the Dask scheduler at {self.address} is unreachable (client {state})"}
        info = client.scheduler_info(n_workers=-1)
        workers = info.get("workers", {})
        return {"kind": self.kind, "address": self.address, "workers": len(workers),
                "threads": sum(w.get("nthreads", 0) for w in workers.values())}

    def shutdown(self) -> None:
        self._stopping.set()
        if self._client is not None:
            self._client.close()
            self._client = None
