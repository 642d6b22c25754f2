"""The workbench's link to the REST API: one :class:`planlab.client.Client` and a health watch.

All tabs share the client (httpx clients are thread-safe). A background thread polls
``/healthz``; tabs subscribe to hear when the API goes away ("reconnecting") and comes
back, so a restart of the API is a pause, not a broken page.

A read of a C-space layer or a wavefront that the API has not cached makes the API build
it in its worker pool before it answers, which may take as long as a job may run (the
API's ``PLANLAB_JOB_TIMEOUT_S``, 300 s by default); such reads go through
:attr:`ApiLink.computing`, whose timeout is that long, so that a slow build is not taken
for an API that is gone.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from planlab.client import ApiError, Client

#: Seconds between health checks while the API is up, and while it is down.
POLL_UP_S = 2.0
POLL_DOWN_S = 0.5
#: How long an ordinary request, and a read that may build a C-space or a wavefront first, may take.
REQUEST_TIMEOUT_S = 30.0
COMPUTING_TIMEOUT_S = 600.0


def is_unreachable(error: ApiError) -> bool:
    """True when the error means "no answer" (server down, timeout), not a refusal."""
    return error.status == 0 or error.status in (502, 503, 504)


class ApiLink:
    """A shared API client plus the watch that tells every tab whether the API answers."""

    def __init__(self, api_url: str, token: str | None = None):
        self.url = api_url.rstrip("/")
        self.client = Client(self.url, token=token, timeout=REQUEST_TIMEOUT_S)
        #: For reads that may compute (C-space layers, wavefronts): the API answers when the pool has built them.
        self.computing = Client(self.url, token=token, timeout=COMPUTING_TIMEOUT_S)
        self._probe = Client(self.url, token=token, timeout=2.0)
        self.up = False
        self._listeners: list[Callable[[bool], None]] = []
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self.up = self._healthy()
        self._thread = threading.Thread(target=self._watch, name="planlab-api-watch", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.client.close()
        self.computing.close()
        self._probe.close()

    def subscribe(self, listener: Callable[[bool], None]) -> None:
        with self._lock:
            self._listeners.append(listener)

    def unsubscribe(self, listener: Callable[[bool], None]) -> None:
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    def report_failure(self, error: ApiError) -> None:
        """A tab's request got no answer: check now rather than at the next poll."""
        if is_unreachable(error):
            self._wake.set()

    def _healthy(self) -> bool:
        try:
            self._probe.healthz()
            return True
        except ApiError:
            return False

    def _watch(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(POLL_UP_S if self.up else POLL_DOWN_S)
            self._wake.clear()
            if self._stop.is_set():
                return
            healthy = self._healthy()
            if healthy != self.up:
                self.up = healthy
                with self._lock:
                    listeners = list(self._listeners)
                for listener in listeners:
                    threading.Thread(target=listener, args=(healthy,), daemon=True).start()
