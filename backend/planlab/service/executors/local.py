"""The local executor: a pool of worker processes with one pipe each.

Unlike :class:`concurrent.futures.ProcessPoolExecutor`, a dead worker does not break
the pool: the supervisor thread notices its exit, fails the job it was running with
the reason, and starts a replacement.  Cancelling (or timing out) a running job
terminates its worker, which stops it at once even inside a compiled kernel, and the
worker is replaced the same way.
"""

from __future__ import annotations

import collections
import logging
import multiprocessing
import os
import signal
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait

from . import Events, Task

log = logging.getLogger("planlab.service")
#: spawn, not fork: the API process has threads (uvicorn, SQLAlchemy) that fork would copy half-way.
CONTEXT = multiprocessing.get_context("spawn")
#: Added to a worker's nice value (Linux: the API keeps a larger share of the CPU).
WORKER_NICENESS = 5


def _die_with_parent() -> None:
    """Linux: have the kernel kill this worker when the API process dies, even by SIGKILL."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _yield_to_the_api() -> None:
    """Run below the API process's priority: a busy pool must not slow down its answers."""
    try:
        os.nice(WORKER_NICENESS)
    except (OSError, AttributeError):
        pass


def worker_main(connection: Connection) -> None:
    """The loop of one worker process: receive a task, run it, send progress and the outcome."""
    _die_with_parent()
    _yield_to_the_api()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C on the server is the supervisor's to handle
    from ...core.errors import InvalidInput
    from .. import tasks

    try:
        tasks.warm_up()
    except Exception:  # a worker that cannot warm up can still try real jobs
        log.exception("worker warm-up failed")
    connection.send(("ready", None, None))
    while True:
        try:
            message = connection.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        job_id, index, name, payload = message

        def progress(fraction: float, text: str) -> None:
            connection.send(("progress", job_id, index, float(fraction), str(text)))

        try:
            output = tasks.run(name, payload, progress)
        except InvalidInput as error:
            connection.send(("error", job_id, index, "invalid_input", str(error), error.field))
        except MemoryError:
            connection.send(("error", job_id, index, "out_of_memory", "the worker ran out of memory", None))
        except Exception as error:  # a bug: report it in one line, log the trace here
            log.exception("task %s of job %s failed", name, job_id)
            connection.send(("error", job_id, index, "task_failed", f"{type(error).__name__}: {error}", None))
        else:
            connection.send(("done", job_id, index, output))


@dataclass
class _Worker:
    process: multiprocessing.Process
    connection: Connection
    task: tuple[str, int] | None = None  # (job id, task index) it runs
    ready: bool = False  # imported and compiled: a job's time limit does not pay for a worker's start

    @property
    def pid(self) -> int | None:
        return self.process.pid


class LocalPool:
    kind = "local"

    def __init__(self, workers: int):
        self.size = max(0, int(workers))
        self._workers: list[_Worker] = []
        self._queue: collections.deque[tuple[str, int, str, dict]] = collections.deque()
        #: Tasks someone waits for (POST /plan, a C-space layer): dispatched before the queue.
        self._urgent: collections.deque[tuple[str, int, str, dict]] = collections.deque()
        self._lock = threading.Lock()
        self._wake_reader, self._wake_writer = CONTEXT.Pipe(duplex=False)
        self._events: Events | None = None
        self._thread: threading.Thread | None = None
        self._stopping = False
        self._to_stop: set[str] = set()

    # -- public ---------------------------------------------------------------

    def start(self, events: Events) -> None:
        self._events = events
        with self._lock:
            for _ in range(self.size):
                self._workers.append(self._spawn())
        self._thread = threading.Thread(target=self._supervise, name="planlab-pool", daemon=True)
        self._thread.start()

    def submit(self, job_id: str, tasks: list[Task], urgent: bool = False) -> None:
        """Queue the job's tasks; ``urgent`` ones go before every ordinary task (first come, first served among them)."""
        with self._lock:
            line = self._urgent if urgent else self._queue
            for index, (name, payload) in enumerate(tasks):
                line.append((job_id, index, name, payload))
        self._wake()

    def cancel(self, job_id: str) -> None:
        """Drop the job's queued tasks and stop the workers running it."""
        with self._lock:
            self._queue = collections.deque(t for t in self._queue if t[0] != job_id)
            self._urgent = collections.deque(t for t in self._urgent if t[0] != job_id)
            self._to_stop.add(job_id)
        self._wake()

    def status(self) -> dict:
        with self._lock:
            alive = [w for w in self._workers if w.process.is_alive()]
            ready = [w for w in alive if w.ready]
            return {"kind": self.kind, "workers": len(alive), "ready": len(ready), "busy": sum(1 for w in alive if w.task),
                    "queued_tasks": len(self._queue) + len(self._urgent), "pids": [w.pid for w in alive]}

    def shutdown(self) -> None:
        self._stopping = True
        self._wake()
        if self._thread:
            self._thread.join(timeout=5)
        with self._lock:
            for worker in self._workers:
                self._stop_process(worker)
            self._workers.clear()

    # -- supervisor -----------------------------------------------------------

    def _wake(self) -> None:
        try:
            self._wake_writer.send_bytes(b"!")
        except OSError:
            pass

    def _spawn(self) -> _Worker:
        parent, child = CONTEXT.Pipe(duplex=True)
        process = CONTEXT.Process(target=worker_main, args=(child,), name="planlab-worker", daemon=True)
        process.start()
        child.close()
        return _Worker(process=process, connection=parent)

    def _supervise(self) -> None:
        while not self._stopping:
            try:
                self._stop_requested()
                self._dispatch()
                with self._lock:
                    by_connection = {w.connection: w for w in self._workers}
                    by_sentinel = {w.process.sentinel: w for w in self._workers}
                ready = wait([self._wake_reader, *by_connection, *by_sentinel], timeout=0.5)
                for item in ready:
                    if item is self._wake_reader:
                        while self._wake_reader.poll():
                            self._wake_reader.recv_bytes()
                    elif item in by_connection:
                        self._receive(by_connection[item])
                for item in ready:
                    if item in by_sentinel and not by_sentinel[item].process.is_alive():
                        self._replace(by_sentinel[item])
            except Exception:  # the supervisor must outlive any single failure
                log.exception("pool supervisor error")
                time.sleep(0.1)

    def _dispatch(self) -> None:
        starting: list[str] = []
        with self._lock:
            for worker in self._workers:
                if not (self._urgent or self._queue):
                    break
                if worker.ready and worker.task is None and worker.process.is_alive():
                    line = self._urgent if self._urgent else self._queue
                    job_id, index, name, payload = line.popleft()
                    try:
                        worker.connection.send((job_id, index, name, payload))
                    except (OSError, ValueError):
                        line.appendleft((job_id, index, name, payload))
                        continue
                    worker.task = (job_id, index)
                    starting.append(job_id)
        for job_id in dict.fromkeys(starting):
            self._events.started(job_id)

    def _receive(self, worker: _Worker) -> None:
        try:
            message = worker.connection.recv()
        except (EOFError, OSError):
            return  # the sentinel reports the death
        kind, job_id, index = message[:3]
        if kind == "ready":
            worker.ready = True
            return
        if worker.task != (job_id, index):
            return  # a late word from a task that was cancelled
        if kind == "progress":
            self._events.progress(job_id, index, message[3], message[4])
            return
        worker.task = None
        if kind == "done":
            self._events.task_done(job_id, index, message[3])
        else:
            self.cancel(job_id)
            self._events.failed(job_id, message[3], message[4], message[5])

    def _replace(self, worker: _Worker) -> None:
        code = worker.process.exitcode
        with self._lock:
            if worker in self._workers:
                self._workers.remove(worker)
            if not self._stopping:
                self._workers.append(self._spawn())
        worker.connection.close()
        if worker.task:
            job_id = worker.task[0]
            how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
            log.warning("worker %s died (%s) while running job %s", worker.pid, how, job_id)
            self.cancel(job_id)
            self._events.failed(
                job_id, "worker_died",
                f"the worker process running this job died ({how}); it may have run out of memory or been killed",
            )
        self._wake()

    def _stop_requested(self) -> None:
        with self._lock:
            stop, self._to_stop = self._to_stop, set()
            doomed = [w for w in self._workers if w.task and w.task[0] in stop]
            for worker in doomed:
                worker.task = None
                self._workers.remove(worker)
                self._workers.append(self._spawn())
        for worker in doomed:
            self._stop_process(worker)

    @staticmethod
    def _stop_process(worker: _Worker) -> None:
        try:
            worker.connection.close()
        except OSError:
            pass
        if worker.process.is_alive():
            worker.process.terminate()
            worker.process.join(timeout=1.0)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join(timeout=1.0)
