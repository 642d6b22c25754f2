"""Executors run the tasks of jobs and report back through :class:`Events`.

* :class:`~.local.LocalPool` (``PLANLAB_EXECUTOR=local``): worker processes on this machine.
* :class:`~.dask_executor.DaskExecutor` (``PLANLAB_EXECUTOR=dask://host:port``): an existing
  Dask distributed cluster.

A job is a list of ``(task name, payload)`` pairs (see :mod:`planlab.service.tasks`);
the executor calls ``events.started`` when the job's first task starts, ``progress``
and ``task_done`` per task, and ``failed`` once if a task fails or its worker dies
(the job's other tasks are then dropped).
"""

from __future__ import annotations

from typing import Protocol

Task = tuple[str, dict]


class Events(Protocol):
    def started(self, job_id: str) -> None: ...

    def progress(self, job_id: str, index: int, fraction: float, message: str) -> None: ...

    def task_done(self, job_id: str, index: int, output: dict) -> None: ...

    def failed(self, job_id: str, code: str, message: str, field: str | None = None) -> None: ...


class Executor(Protocol):
    kind: str

    def start(self, events: Events) -> None: ...

    def submit(self, job_id: str, tasks: list[Task], urgent: bool = False) -> None:
        """Run the tasks; ``urgent``: a request waits for them, so they go before queued work."""

    def cancel(self, job_id: str) -> None: ...

    def status(self) -> dict: ...

    def shutdown(self) -> None: ...


def make_executor(spec: str, workers: int) -> Executor:
    """``local`` or ``dask://HOST:PORT`` (also ``tcp://`` and ``inproc://`` addresses)."""
    if spec in ("", "local"):
        from .local import LocalPool

        return LocalPool(workers)
    if spec.startswith("dask://"):
        from .dask_executor import DaskExecutor

        return DaskExecutor("tcp://" + spec[len("dask://"):])
    if spec.startswith(("tcp://", "inproc://", "tls://")):
        from .dask_executor import DaskExecutor

        return DaskExecutor(spec)
    raise ValueError(f"PLANLAB_EXECUTOR: unknown executor {spec!r}; use 'local' or 'dask://HOST:PORT'")
